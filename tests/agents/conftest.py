"""The agent tests import their toy envs as ``tests.agents.toy_envs`` (also through gym.make IDs);
make the repository root importable however pytest was started."""

import sys
from pathlib import Path

ROOT = str(Path(__file__).resolve().parents[2])
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)
