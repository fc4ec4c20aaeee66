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
    # Fast path: a sum is finite unless some entry is NaN/inf (or the sum overflows, checked exactly).
    if not math.isfinite(sum(a.tolist())) and not np.isfinite(a).all():
        raise ValueError(f"action must be finite, got {action!r}")
    return np.minimum(np.maximum(a, low), high)


_FLOAT_DTYPES = (np.dtype(np.float32), np.dtype(np.float64))


def clip_unit_action(action: object, shape: tuple[int, ...]) -> tuple[np.ndarray, float]:
    """Check and clip an action of a ``[-1, 1]^d`` Box; return it with its L1 norm ``sum |a_i|``.

    The same checks and clipping as :func:`clip_action`, fused with the norm that action penalties
    need, at about half the cost per step: an action already inside the box is returned as is (a
    float32 or float64 array keeps its dtype and may be the caller's own; anything else becomes
    float64). The norm is summed in order over the clipped entries, so for ``d < 8`` it equals
    ``np.abs(clipped).sum()`` in float64 bit for bit.
    """
    a = np.asarray(action)
    if a.dtype not in _FLOAT_DTYPES:
        a = a.astype(np.float64)
    if a.shape != shape:
        raise ValueError(f"action must have shape {shape}, got shape {a.shape}: {action!r}")
    values = a.tolist() if a.ndim == 1 else a.ravel().tolist()
    norm = sum(map(abs, values))  # NaN or inf anywhere makes it non-finite
    if not math.isfinite(norm) and not np.isfinite(a).all():
        raise ValueError(f"action must be finite, got {action!r}")
    if min(values) >= -1.0 and max(values) <= 1.0:
        return a, norm
    a = np.clip(a, -1.0, 1.0)
    return a, sum(map(abs, a.ravel().tolist()))
