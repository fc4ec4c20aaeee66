"""Action checks shared by every environment: fail loudly on bad input, clip finite overshoot."""

from __future__ import annotations

import math

import numpy as np


def clip_action(action: object, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Return ``action`` as a float64 array clipped to ``[low, high]``.

    Raises ``ValueError`` naming the value if the shape differs from ``low.shape`` or any entry is
    NaN or infinite. Finite out-of-range entries are clipped, as MuJoCo clamps limited controls.
    """
    a = np.asarray(action, dtype=np.float64)
    if a.shape != low.shape:
        raise ValueError(f"action must have shape {low.shape}, got shape {a.shape}: {action!r}")
    # One reduction is the fast path: a sum is finite unless some entry is NaN/inf (or it overflows).
    if not math.isfinite(np.add.reduce(a)) and not np.isfinite(a).all():
        raise ValueError(f"action must be finite, got {action!r}")
    return np.minimum(np.maximum(a, low), high)
