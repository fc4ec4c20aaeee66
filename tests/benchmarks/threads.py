"""The torch thread count of the agent benchmarks: ``RC_BENCH_THREADS`` (default 1)."""

from __future__ import annotations

import os

import pytest
import torch

THREADS = int(os.environ.get("RC_BENCH_THREADS", "1"))


@pytest.fixture(autouse=True)
def bench_threads():
    """Run the test with ``THREADS`` torch threads, restoring the count after it."""
    before = torch.get_num_threads()
    torch.set_num_threads(THREADS)
    yield
    torch.set_num_threads(before)
