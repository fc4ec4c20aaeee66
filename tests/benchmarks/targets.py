"""The speed targets' guard (a target whose measurements did not run fails, it does not skip) and
the record of a benchmark's results under .benchmarks/."""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping
from pathlib import Path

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


def record(name: str, threads: int, algo: str, row: dict) -> None:
    """Add ``row`` as ``algo``'s entry to ``.benchmarks/<name>.json`` (with the thread count) and
    print it."""
    out = Path(".benchmarks") / f"{name}.json"
    out.parent.mkdir(exist_ok=True)
    table = json.loads(out.read_text()) if out.exists() else {}
    table.update({"threads": threads, algo: row})
    out.write_text(json.dumps(table, indent=2))
    print(json.dumps({algo: row}, indent=2))
