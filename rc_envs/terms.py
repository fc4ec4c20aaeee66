"""Reward terms shared by several environment families: pure, vectorised numpy functions."""

from __future__ import annotations

import numpy as np


def action_l1_penalty(action: np.ndarray) -> np.ndarray | float:
    """The paper's DM Control constraint term ``r_c = -||a||_1 / d`` (Freitag et al., Sec. V-A).

    ``action`` has shape ``(..., d)`` with entries in ``[-1, 1]``; the result lies in ``[-1, 0]``
    and is ``0`` only for the zero action.
    """
    action = np.asarray(action, dtype=np.float64)
    return -np.abs(action).sum(axis=-1) / action.shape[-1]
