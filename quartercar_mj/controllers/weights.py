"""Helpers shared by the LQR and GPC designs: weight validation, serial BLAS."""

from __future__ import annotations

import numpy as np
from threadpoolctl import ThreadpoolController

from .errors import DesignError

# Relative tolerance on symmetry and on the smallest eigenvalue of a weight matrix.
SYMMETRY_RTOL = 1e-10


def check_weight(name: str, w, size: int, *, definite: bool) -> np.ndarray:
    """Return ``w`` as a symmetric (size, size) array, or raise on a bad weight.

    Parameters
    ----------
    name : str
        Used in the error message, e.g. ``"Q"``.
    w : array_like, shape (size, size)
    size : int
    definite : bool
        Require positive definite (``R``) rather than semidefinite (``Q``).

    Raises
    ------
    DesignError
        Not numeric, wrong shape, non-finite, asymmetric, or an eigenvalue below zero
        (semidefinite) or not above zero (definite), relative to the largest.
    """
    try:
        a = np.atleast_2d(np.asarray(w, dtype=float))
    except (TypeError, ValueError):
        raise DesignError(f"weight {name}={w!r} is not a numeric array") from None
    if a.shape != (size, size):
        raise DesignError(f"weight {name} has shape {a.shape}, expected ({size}, {size})")
    if not np.isfinite(a).all():
        raise DesignError(f"weight {name} has non-finite entries")
    scale = max(float(np.max(np.abs(a))), np.finfo(float).tiny)
    asym = float(np.max(np.abs(a - a.T)))
    if asym > SYMMETRY_RTOL * scale:
        raise DesignError(f"weight {name} is not symmetric (max |{name} - {name}'| = {asym:.3g})")
    eig_min = float(np.min(np.linalg.eigvalsh(a)))
    if definite and eig_min <= SYMMETRY_RTOL * scale:
        raise DesignError(f"weight {name} must be positive definite (smallest eigenvalue {eig_min:.3g} <= 0)")
    if not definite and eig_min < -SYMMETRY_RTOL * scale:
        raise DesignError(f"weight {name} must be positive semidefinite (smallest eigenvalue {eig_min:.3g} < 0)")
    return a


def serial_blas():
    """Context manager running BLAS/LAPACK single-threaded.

    The designs factor small dense matrices; multithreaded OpenBLAS on a loaded 2-core
    machine took 136 ms for one 394 x 31 SVD that takes 0.26 ms on one thread.
    """
    global _POOLS
    if _POOLS is None:
        # Finding the loaded BLAS libraries costs about 3-9 ms a call (it walks the process's
        # shared objects); they are found once, after SciPy's LAPACK is loaded.
        import scipy.linalg  # noqa: F401

        _POOLS = ThreadpoolController()
    return _POOLS.limit(limits=1)


_POOLS: ThreadpoolController | None = None
