"""Run directory logging: ``metrics.jsonl``, TensorBoard events and the end-of-run ``summary.json``."""

from __future__ import annotations

import gzip
import json
import math
import os
from pathlib import Path
from typing import Any

# Keys whose values depend on wall-clock time; everything else in metrics.jsonl is deterministic.
WALL_CLOCK_KEYS = ("sps", "time")

METRICS_FORMAT = 2
"""What the keys of ``metrics.jsonl`` mean, recorded as ``metrics_format`` in ``config.json``. 2:
both agents log ``actor_loss`` (the loss their actor optimiser minimised) and ``fit_loss_iter``
(the iteration's mean fit loss J_{pi,Q}). 1 (no ``metrics_format``): RC-TD3's ``actor_loss`` held
its fit loss -Q1 (the same value unless the actor loss was edited) and it logged no
``fit_loss_iter``. ``fit_loss``, the value each check saw, means the same in both."""


def _clean(value: Any) -> Any:
    """JSON-safe scalars: NaN/inf become None (strict JSON has no NaN)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


class RunLogger:
    """Append-only ``metrics.jsonl`` (one JSON object per line, with ``kind`` and ``step``) plus
    TensorBoard scalars under ``<kind>/<key>``.

    ``offset`` truncates ``metrics.jsonl`` to that many bytes first and purges TensorBoard events
    after ``purge_step``: a resumed run drops what was logged after its checkpoint.
    """

    def __init__(self, run_dir: Path, offset: int | None = None, purge_step: int | None = None):
        self.run_dir = Path(run_dir)
        self.path = self.run_dir / "metrics.jsonl"
        if offset is not None and self.path.exists():
            with open(self.path, "r+b") as f:
                f.truncate(offset)
        self._file = open(self.path, "a", encoding="utf-8")  # noqa: SIM115 (closed in close())
        from torch.utils.tensorboard import SummaryWriter  # slow import; only when a run starts

        self._tb = SummaryWriter(str(self.run_dir), purge_step=purge_step)

    def log(self, kind: str, step: int, values: dict[str, Any]) -> None:
        """Write one record and its numeric values as TensorBoard scalars."""
        record = {"kind": kind, "step": int(step), **{k: _clean(v) for k, v in values.items()}}
        self._file.write(json.dumps(record) + "\n")
        for key, value in values.items():
            if (
                isinstance(value, (int, float))
                and not isinstance(value, bool)
                and value is not None
            ):
                self._tb.add_scalar(f"{kind}/{key}", value, step)

    def flush(self) -> int:
        """Flush both sinks; returns the byte size of ``metrics.jsonl`` (a resume offset)."""
        self._file.flush()
        os.fsync(self._file.fileno())
        self._tb.flush()
        return self.path.stat().st_size

    def close(self) -> None:
        """Flush and close."""
        self.flush()
        self._file.close()
        self._tb.close()


METRICS_FILES = ("metrics.jsonl", "metrics.jsonl.gz")
"""a run's metrics log, as written during training and as published (gzipped)."""


def read_metrics(run_dir: Path, kind: str | None = None) -> list[dict[str, Any]]:
    """The records of the run's ``metrics.jsonl`` or ``metrics.jsonl.gz`` (of one ``kind`` if
    given). Raises FileNotFoundError when the run has neither."""
    for name in METRICS_FILES:
        path = Path(run_dir) / name
        if path.exists():
            opener = gzip.open if name.endswith(".gz") else open
            with opener(path, "rt", encoding="utf-8") as f:
                # a line without the kind's name cannot be of that kind: skip parsing it
                lines = [line for line in f if line.strip() and (kind is None or kind in line)]
            records = (json.loads(line) for line in lines)
            return [r for r in records if kind is None or r.get("kind") == kind]
    raise FileNotFoundError(f"{run_dir} has no {' or '.join(METRICS_FILES)}")


def window_summary(episodes: list[dict[str, Any]], total_steps: int, window: int) -> dict[str, Any]:
    """Means of the episode records that ended within the last ``window`` of ``total_steps``.

    ``return_report_last``: mean episode return at the spec's ``report_w_c`` over those episodes
    (the paper's "last 50k steps", Sec. V/VI); likewise ``return_last``, ``return_base_last``,
    ``length_last``, every ``term/<name>_last`` and ``success_rate_last`` where episodes report
    ``is_success``. A key whose episodes hold no value is ``None``.
    """
    episodes = [e for e in episodes if e["step"] > total_steps - window]
    summary: dict[str, Any] = {"total_steps": total_steps, "window": window}
    summary["episodes_in_window"] = len(episodes)
    keys = ["return_report", "return", "return_base", "length"]
    if episodes:
        keys += [k for k in episodes[-1] if k.startswith("term/")]
    for key in keys:
        values = [e[key] for e in episodes if e.get(key) is not None]
        summary[f"{key}_last"] = sum(values) / len(values) if values else None
    successes = [e["is_success"] for e in episodes if "is_success" in e]
    if successes:
        summary["success_rate_last"] = sum(successes) / len(successes)
    return summary


def summarize(run_dir: Path, total_steps: int, window: int, extra: dict[str, Any]) -> dict:
    """:func:`window_summary` of the run's episodes with ``extra``, written to ``summary.json``."""
    means = window_summary(read_metrics(run_dir, "episode"), total_steps, window)
    summary = {"total_steps": total_steps, "window": window, **extra, **means}
    write_json(Path(run_dir) / "summary.json", summary)
    return summary


def write_json(path: Path, record: dict[str, Any]) -> None:
    """Write ``record`` as indented JSON (config.json, summary.json)."""
    with open(path, "w", encoding="utf-8") as f:
        json.dump(record, f, indent=2)
