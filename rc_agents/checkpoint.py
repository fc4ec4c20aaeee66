"""Atomic checkpoints and RNG state capture for exact resumption."""

from __future__ import annotations

import os
import random
from pathlib import Path
from typing import Any

import numpy as np
import torch


def save_atomic(obj: dict[str, Any], path: Path) -> None:
    """``torch.save`` to a temporary file in the same directory, fsync, then rename over ``path``.

    A crash mid-write leaves the previous checkpoint intact (``os.replace`` is atomic on POSIX).
    """
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        torch.save(obj, f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def load(path: Path) -> dict[str, Any]:
    """Load a checkpoint with ``weights_only=True``: tensors and plain Python containers only,
    every tensor mapped to the CPU (a run trained on CUDA loads anywhere; ``load_state_dict``
    then copies the tensors to the run's device)."""
    return torch.load(Path(path), weights_only=True, map_location="cpu")


def rng_state(rng: np.random.Generator) -> dict[str, Any]:
    """States of the run's numpy generator, python's ``random`` and torch's generators."""
    state = {
        "numpy": rng.bit_generator.state,
        "python": random.getstate(),
        "torch": torch.get_rng_state(),
    }
    if torch.cuda.is_initialized():
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def set_rng_state(rng: np.random.Generator, state: dict[str, Any], cuda: bool = True) -> None:
    """Restore what ``rng_state`` captured; the CUDA generators only with ``cuda`` (a run that
    continues on the device it was saved from)."""
    rng.bit_generator.state = state["numpy"]
    version, internal, gauss = state["python"]
    random.setstate((version, tuple(internal), gauss))
    torch.set_rng_state(state["torch"])
    if cuda and "cuda" in state:
        torch.cuda.set_rng_state_all(state["cuda"])
