"""The single-file agents of ``standalone/``, loaded from their files the way a copy of one in
another repository runs: no package, nothing of ``rc_agents`` imported."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

STANDALONE = Path(__file__).resolve().parents[2] / "standalone"


def load(name: str) -> ModuleType:
    """``standalone/<name>.py`` as a module."""
    spec = importlib.util.spec_from_file_location(f"standalone_{name}", STANDALONE / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


standalone_td3 = load("rc_td3")
standalone_sac = load("rc_sac")
