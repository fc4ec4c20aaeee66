"""The benchmarks import their helpers as ``tests.benchmarks.*``: make the repository root
importable however pytest was started (``pytest tests/benchmarks/...`` as well as ``python -m``)."""

import sys
from pathlib import Path

ROOT = str(Path(__file__).resolve().parents[2])
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)
