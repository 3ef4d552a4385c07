"""quartercar-mj: MuJoCo quarter-car models and the ARL-TR-5524 controller studies.

Heavy modules (MuJoCo, logging) are imported lazily by the functions that need them,
so ``import quartercar_mj.linear`` stays cheap for controller design.
"""

__version__ = "0.1.0"
