"""Environments that narrow the CPU-dispatched numerics, for the cross-machine tests.

The numbers of a run depend on the machine through libraries that pick their kernels by
CPU at run time (measured in ``quartercar_mj/studies/compare.py``): OpenBLAS (its kernel
per CPU family, ``OPENBLAS_CORETYPE``), numpy's universal functions (their SIMD targets,
``NPY_DISABLE_CPU_FEATURES``) and Numba (the CPU LLVM compiles for, ``NUMBA_CPU_NAME``).
"""

from __future__ import annotations

import os


def numpy_dispatch_targets() -> list[str]:
    """numpy's dispatched SIMD targets this CPU runs (above the build's baseline)."""
    try:
        from numpy._core import _multiarray_umath as umath  # numpy >= 2
    except ImportError:  # numpy 1.26
        from numpy.core import _multiarray_umath as umath
    return [t for t in umath.__cpu_dispatch__ if umath.__cpu_features__.get(t)]


def narrowed_env(base: dict[str, str] | None = None) -> dict[str, str]:
    """``base`` (default ``os.environ``) with every CPU-dispatched path narrowed.

    numpy runs its baseline only (every dispatched target disabled), OpenBLAS its
    Sandy Bridge kernels (AVX, no FMA: another kernel than any AVX2 or AVX-512 machine
    picks), Numba compiles for a generic CPU. On an x86-64 machine this moves the
    floating-point rounding of every BLAS call and vectorized ufunc, as another machine
    would.
    """
    env = dict(os.environ if base is None else base)
    env["NPY_DISABLE_CPU_FEATURES"] = " ".join(numpy_dispatch_targets())
    env["OPENBLAS_CORETYPE"] = "Sandybridge"
    env["NUMBA_CPU_NAME"] = "generic"
    return env
