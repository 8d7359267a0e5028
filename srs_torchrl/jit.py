"""``@njit`` for the scalar twins of the package's torch rules (numba when installed, else plain Python).

Each rule a compiled kernel needs (a move, a reward, a draw, a shaping step, a TD update, an
episode end) is written once for one element, as a small function decorated with :func:`njit`,
beside the torch function of the same rule; ``tests/test_scalar_rules.py`` checks each pair on
the same inputs. Without numba the decorator returns the function itself, so the twins still run.
"""
from __future__ import annotations

try:  # numba is a dependency; the guard only keeps the torch paths usable without it
    from numba import njit as _numba_njit
except ImportError:  # pragma: no cover
    _numba_njit = None

__all__ = ["njit", "numba_available"]


def numba_available() -> bool:
    return _numba_njit is not None


def njit(fn):
    """``numba.njit(cache=True, nogil=True)`` (or ``fn`` itself without numba)."""
    return fn if _numba_njit is None else _numba_njit(cache=True, nogil=True, inline="always")(fn)
