"""The controllers' own error type: they import nothing of the simulator, so they can drive a rig."""


class DesignError(ValueError):
    """A control law cannot be designed or identified from what it was given.

    Bad weights, horizons or options, or identification data that cannot support the
    model. The ``quartercar`` command line reports it as bad input (exit status 2).
    """
