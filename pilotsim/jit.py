"""numba's ``njit`` when numba is installed (the optional extra ``fast``), else a decorator that
returns the function unchanged, so that the scalar kernels of ``model.wrapping`` and
``model.muscle_law`` run as plain Python with the same values (tests/test_wrap_fast.py)."""
from __future__ import annotations

try:  # pragma: no cover - depends on the environment
    from numba import njit
    HAVE_NUMBA = True
except ImportError:  # pragma: no cover
    HAVE_NUMBA = False

    def njit(*args, **kwargs):
        """Without numba: ``@njit`` and ``@njit(...)`` leave the function as it is."""
        if args and callable(args[0]):
            return args[0]
        return lambda f: f

__all__ = ["HAVE_NUMBA", "njit"]
