"""When each auto switch rule would have fired on a logged run: the rules replayed on its fit losses.

Every iteration record of a run logs the fit loss ``J_{pi,Q}`` its check was offered. While the
run is in phase 0 those losses come from a critic trained on ``r_b``, whatever rule the run used,
so any rule can be replayed on them with :class:`rc_agents.curriculum.RewardCurriculum` itself,
up to the run's own switch (after it the critic learns ``r``: a rule that had not fired by then is
*censored*, reported as ``> switch``). Runs that never left phase 0 (a static switch beyond the
budget: the base-reward runs) give the whole run.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from rc_agents import rc_sac, rc_td3
from rc_agents.curriculum import RewardCurriculum, headroom_floor, scale_free_margin
from rc_agents.experiments.grouping import k_steps
from rc_agents.experiments.scores import registered_bounds
from rc_envs.spec import RewardSpec

FRACTIONS = (0.05, 0.1, 0.2)
"""the scale-free rule's fractions rho the table replays."""
HEADROOM_FRACTIONS = (0.05,)
"""the headroom rule's fractions rho the table replays."""
PAPER_THRESHOLDS = {
    "rc_td3": rc_td3.DEFAULTS,
    "rc_sac": rc_sac.DEFAULTS,
    "sb3_td3": rc_td3.DEFAULTS,
    "sb3_sac": rc_sac.DEFAULTS,
}


@dataclass(frozen=True)
class LoggedRun:
    """What a replay reads of a run: its settings, spec record and iteration records."""

    name: str
    algo: str
    family: str | None
    task: str
    seed: int | None
    settings: Mapping[str, Any]
    """the report's flattened settings (``env_id``, ``gamma``, ``env_kwargs.<key>``, ...)."""
    spec: Mapping[str, Any]
    iterations: Sequence[Mapping[str, Any]]


@dataclass(frozen=True)
class Replay:
    """One run's phase-0 fit losses and what each rule does with them."""

    run: LoggedRun
    gamma: float
    value_range: tuple[float, float] | None
    """the extreme discounted base returns the bounds allow (None: a base term is unbounded)."""
    logged_switch: int | None
    last_step: int
    """the last step whose fit loss was on r_b (the run's switch, or its end)."""
    fires: dict[str, int | None]
    """rule label -> the step it fires at within the phase-0 record, None if it does not."""


def reward_spec(run: LoggedRun) -> RewardSpec:
    """The run's RewardSpec from its config record, with the bounds the env declares where the
    record predates them."""
    record = dict(run.spec)
    if "bounds" not in record:
        env_kwargs = {
            k.split(".", 1)[1]: v for k, v in run.settings.items() if k.startswith("env_kwargs.")
        }
        registered = registered_bounds(str(run.settings["env_id"]), env_kwargs)
        record["bounds"] = {n: dataclasses.asdict(r) for n, r in registered.items()}
    return RewardSpec.from_json(record)


def phase0_fit_losses(run: LoggedRun) -> tuple[list[tuple[int, float | None]], int | None]:
    """``[(step, fit loss)]`` of the checks whose loss came from the r_b critic, and the run's
    logged switch step (None if it did not switch)."""
    checks, switch = [], None
    for record in run.iterations:
        checks.append((int(record["step"]), record.get("fit_loss")))
        if record.get("switch_step") is not None:
            switch = int(record["switch_step"])
            break
    return checks, switch


def replay(run: LoggedRun, fractions: Sequence[float] = FRACTIONS) -> Replay | None:
    """Replay the paper rule (the algorithm's Gamma for the family), the scale-free rule at each
    fraction and the headroom rule at each of ``HEADROOM_FRACTIONS`` on ``run``; None for a run
    that trained on ``r`` from the start or logged no losses."""
    if run.settings.get("curriculum") == "off":
        return None
    checks, switch = phase0_fit_losses(run)
    if not checks:
        return None
    spec = reward_spec(run)
    gamma = float(run.settings["gamma"])
    patience = int(run.settings.get("switch_patience", 20))
    rules: dict[str, dict] = {}
    threshold = PAPER_THRESHOLDS.get(run.algo, {}).get("switch_threshold", {}).get(run.family)
    if threshold is not None:
        rules["paper"] = {"rule": "paper", "threshold": threshold}
    try:
        value_range = spec.value_range(spec.base_weights(), gamma)
    except ValueError:
        value_range = None
    if value_range is not None:
        for rho in fractions:
            margin = scale_free_margin(spec, gamma, rho)
            rules[f"scale-free {rho:g}"] = {"rule": "scale-free", "margin": margin}
        floor = headroom_floor(spec, gamma)
        for rho in HEADROOM_FRACTIONS:
            rules[f"headroom {rho:g}"] = {"rule": "headroom", "fraction": rho, "floor": floor}
    fires: dict[str, int | None] = {}
    for label, kwargs in rules.items():
        curriculum = RewardCurriculum(spec, mode="auto", patience=patience, **kwargs)
        fires[label] = next((s for s, loss in checks if curriculum.observe(s, loss)), None)
    return Replay(run, gamma, value_range, switch, checks[-1][0], fires)


def _cell(replay: Replay, label: str) -> str:
    if label not in replay.fires:
        return "–"
    step = replay.fires[label]
    if step is not None:
        return k_steps(step)
    return f"> {k_steps(replay.last_step)}" if replay.logged_switch is not None else "never"


def replay_table(runs: Iterable[LoggedRun], fractions: Sequence[float] = FRACTIONS) -> str | None:
    """A markdown table: per run in phase 0, its logged switch and where each rule fires."""
    replays = [r for r in (replay(run, fractions) for run in runs) if r is not None]
    if not replays:
        return None
    labels = [
        "paper",
        *(f"scale-free {rho:g}" for rho in fractions),
        *(f"headroom {rho:g}" for rho in HEADROOM_FRACTIONS),
    ]
    head = ["algo", "task", "run", "seed", "γ", "V⁻ … V⁺ of r_b", "logged switch", *labels]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in sorted(replays, key=lambda r: (r.run.algo, r.run.task, r.run.name)):
        run = r.run
        span = "–" if r.value_range is None else f"{r.value_range[0]:g} … {r.value_range[1]:g}"
        logged = k_steps(r.logged_switch) if r.logged_switch is not None else "none"
        row = [
            run.algo, run.task, run.name, str(run.seed),
            f"{r.gamma:g}", span, logged, *(_cell(r, label) for label in labels),
        ]  # fmt: skip
        lines.append("| " + " | ".join(row) + " |")
    note = (
        "\nEach rule replayed on the fit losses the run logged while its critic learned r_b "
        "(m = the run's patience); `> N` the rule had not fired by the run's own switch at N, "
        "after which the losses are on r; `never` not within the run. paper: the algorithm's "
        "Γ for the family; scale-free ρ: J below its highest value so far J_max by ρ (V⁺ − V⁻); "
        "headroom ρ: J below J_max by ρ (J_max + V⁺), ρ of the way down to the lowest J the "
        "bounds allow.\n"
    )
    return "\n".join(lines) + "\n" + note
