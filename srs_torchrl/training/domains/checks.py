"""The value checks every domain's spec shares (one rule each)."""
from __future__ import annotations

import math

__all__ = ["finite_rate"]


def finite_rate(key: str, value) -> float:
    """``value`` as a float, or a ``ValueError`` naming ``key``: a step size, a discount or an
    eta must be a finite number >= 0."""
    v = float(value)
    if not math.isfinite(v) or v < 0:
        raise ValueError(f"{key}={value}: expected a finite number >= 0")
    return v
