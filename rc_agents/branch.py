"""Branching: a new run that starts from a kept checkpoint of another run (``--branch-from``).

Runs that differ only in their curriculum are the same run until the first of them switches:
phase 0 trains on ``r_b`` whatever the rule, the schedule or the ablation, and the curriculum
only watches the fit loss. So the paper's ablations (static switches at T/8, T/3, T/2, resets at
the auto switch) can share one phase-0 trunk: the trunk keeps checkpoints at chosen steps
(``--keep-checkpoints``), and each variant branches from the last one before its own switch.

A branch takes the trunk's networks, optimisers, buffer, RNGs, episode state and log up to the
kept step K. Its curriculum is its own, brought to step K by offering it the fit losses the trunk's
checks saw (they are in the trunk's ``metrics.jsonl``); the log's curriculum fields (``below``,
``threshold``) are rewritten to what that curriculum says, so the branch's ``metrics.jsonl`` is
the one a run with its flags writes from scratch. The branch is refused when its curriculum would
have switched by K. Given the trunk's folder instead of a checkpoint, the branch starts from the
latest kept checkpoint before its curriculum would switch (:func:`branch_point`).
"""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

from rc_agents.curriculum import RewardCurriculum

KEPT_DIR = "checkpoints"
"""the folder of a run's kept checkpoints, ``step-<STEP>.pt``."""


def kept_checkpoint(run_dir: Path, step: int) -> Path:
    """Where a run keeps its checkpoint of env step ``step``."""
    return Path(run_dir) / KEPT_DIR / f"step-{step}.pt"


def kept_steps(run_dir: Path) -> list[int]:
    """The env steps of the run's kept checkpoints, in order."""
    paths = (Path(run_dir) / KEPT_DIR).glob("step-*.pt")
    return sorted(int(p.stem.removeprefix("step-")) for p in paths if p.stem[5:].isdigit())


def required_kept_steps(run_dir: Path) -> list[int]:
    """:func:`kept_steps`, raising ``ValueError`` when the run kept none."""
    steps = kept_steps(run_dir)
    if not steps:
        raise ValueError(f"{run_dir} kept no checkpoints (run it with --keep-checkpoints)")
    return steps


def trunk_dir(checkpoint_path: Path) -> Path:
    """The run folder a checkpoint belongs to (``RUN/checkpoints/step-K.pt`` or
    ``RUN/checkpoint.pt``)."""
    path = Path(checkpoint_path)
    return path.parent.parent if path.parent.name == KEPT_DIR else path.parent


def trunk_log(run_dir: Path, offset: int | None = None) -> list[dict[str, Any]]:
    """The records the trunk had logged when it wrote a checkpoint: the first ``offset`` bytes of
    its ``metrics.jsonl`` (None: every complete line so far, of a trunk that may be running).
    Raises ``ValueError`` when the log is gone or shorter."""
    path = Path(run_dir) / "metrics.jsonl"
    if not path.is_file():
        raise ValueError(f"{run_dir} has no metrics.jsonl to take the branch's log from")
    with open(path, "rb") as f:
        data = f.read() if offset is None else f.read(offset)
    if offset is None:
        data = data[: data.rfind(b"\n") + 1]
    elif len(data) < offset:
        raise ValueError(
            f"{path} holds {len(data)} bytes, fewer than the {offset} the checkpoint had logged"
        )
    return [json.loads(line) for line in data.decode("utf-8").splitlines() if line.strip()]


def branch_point(run_dir: Path, curriculum: RewardCurriculum) -> Path:
    """The latest kept checkpoint of the trunk in ``run_dir`` that a run with ``curriculum`` can
    branch from: the last before the first check at which that curriculum would switch, or the
    trunk left phase 0 (the latest kept so far when neither has happened yet). ``curriculum`` is
    not changed. Raises ``ValueError`` when there is none."""
    steps = required_kept_steps(run_dir)
    departure = None
    try:
        replay_checks(copy.deepcopy(curriculum), trunk_log(run_dir))
    except DepartureError as e:
        departure = e.step
    usable = [k for k in steps if departure is None or k < departure]
    if not usable:
        raise ValueError(
            f"{run_dir} kept no checkpoint before step {departure}, where this run departs from "
            f"it (kept: {', '.join(map(str, steps))})"
        )
    return kept_checkpoint(run_dir, usable[-1])


class DepartureError(ValueError):
    """A branch's run departs from the trunk's at ``step``, before the branch point."""

    def __init__(self, message: str, step: int):
        super().__init__(message)
        self.step = step


def replay_checks(curriculum: RewardCurriculum, records: list[dict[str, Any]]) -> list[dict]:
    """Offer ``curriculum`` the fit loss of every check in the trunk's ``records`` (its iteration
    records), in order; the records with the curriculum fields of the iteration records rewritten
    to what ``curriculum`` says after each check.

    Raises ``ValueError`` naming the step when ``curriculum`` is or would have been in phase 1 by
    then: its run departs from the trunk's before the branch point.
    """
    if curriculum.phase == 1:
        raise DepartureError("the curriculum is off (phase 1 from step 0): no phase 0 to share", 0)
    out = []
    for record in records:
        if record["kind"] == "iteration":
            step = record["step"]
            if record["phase"] != 0:
                raise DepartureError(f"the trunk was in phase 1 at step {step}", step)
            if curriculum.observe(step, record["fit_loss"]):
                raise DepartureError(
                    f"this run's curriculum switches at step {step} "
                    f"({curriculum.switch_cause}), by the branch point",
                    step,
                )
            record = {
                **record,
                "below": curriculum.below,
                "threshold": curriculum.current_threshold,
            }
        out.append(record)
    return out
