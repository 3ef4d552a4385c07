"""Hardware in the loop: the plant and the controller in two processes over UDP.

:mod:`.protocol` is the wire format (docs/hil.md), :mod:`.plant` the plant side (a
controller proxy for :func:`quartercar_mj.loop.drive`, paced to the wall clock or in
lockstep) and :mod:`.client` the controller side.
"""
