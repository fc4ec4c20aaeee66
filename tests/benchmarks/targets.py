"""The speed targets' guard: a target whose measurements did not run fails, it does not skip."""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import pytest


def require(measured: Mapping, keys: Iterable, how: str) -> None:
    """Fail the calling target test unless every key in ``keys`` was measured (not None) in this run.

    A measurement is missing when its test was deselected (run the whole file), skipped (a missing
    optional package) or failed, or when ``--benchmark-disable`` timed nothing.
    """
    missing = [k for k in keys if measured.get(k) is None]
    if missing:
        pytest.fail(
            f"missing measurements {missing} (their tests were deselected, skipped or failed, or "
            f"--benchmark-disable timed nothing): {how}",
            pytrace=False,
        )


def timed(benchmark) -> bool:
    """Whether ``benchmark`` recorded timings (not under ``--benchmark-disable``)."""
    return benchmark.stats is not None
