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
have switched by K.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from rc_agents.curriculum import RewardCurriculum

KEPT_DIR = "checkpoints"
"""the folder of a run's kept checkpoints, ``step-<STEP>.pt``."""


def kept_checkpoint(run_dir: Path, step: int) -> Path:
    """Where a run keeps its checkpoint of env step ``step``."""
    return Path(run_dir) / KEPT_DIR / f"step-{step}.pt"


def trunk_dir(checkpoint_path: Path) -> Path:
    """The run folder a checkpoint belongs to (``RUN/checkpoints/step-K.pt`` or
    ``RUN/checkpoint.pt``)."""
    path = Path(checkpoint_path)
    return path.parent.parent if path.parent.name == KEPT_DIR else path.parent


def trunk_log(run_dir: Path, offset: int) -> list[dict[str, Any]]:
    """The records the trunk had logged when it wrote a checkpoint: the first ``offset`` bytes of
    its ``metrics.jsonl``. Raises ``ValueError`` when the log is gone or shorter."""
    path = Path(run_dir) / "metrics.jsonl"
    if not path.is_file():
        raise ValueError(f"{run_dir} has no metrics.jsonl to take the branch's log from")
    with open(path, "rb") as f:
        data = f.read(offset)
    if len(data) < offset:
        raise ValueError(
            f"{path} holds {len(data)} bytes, fewer than the {offset} the checkpoint had logged"
        )
    return [json.loads(line) for line in data.decode("utf-8").splitlines() if line.strip()]


def replay_checks(curriculum: RewardCurriculum, records: list[dict[str, Any]]) -> list[dict]:
    """Offer ``curriculum`` the fit loss of every check in the trunk's ``records`` (its iteration
    records), in order; the records with the curriculum fields of the iteration records rewritten
    to what ``curriculum`` says after each check.

    Raises ``ValueError`` naming the step when ``curriculum`` is or would have been in phase 1 by
    then: its run departs from the trunk's before the branch point.
    """
    if curriculum.phase == 1:
        raise ValueError("the curriculum is off (phase 1 from step 0): it shares no phase 0")
    out = []
    for record in records:
        if record["kind"] == "iteration":
            if record["phase"] != 0:
                raise ValueError(f"the trunk was in phase 1 at step {record['step']}")
            if curriculum.observe(record["step"], record["fit_loss"]):
                raise ValueError(
                    f"this run's curriculum switches at step {record['step']} "
                    f"({curriculum.switch_cause}), by the branch point"
                )
            record = {
                **record,
                "below": curriculum.below,
                "threshold": curriculum.current_threshold,
            }
        out.append(record)
    return out
