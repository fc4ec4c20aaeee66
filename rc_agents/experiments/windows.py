"""A run's course, window by window: means of its episodes per window of training steps.

    python -m rc_agents.experiments.windows runs/<name> [runs/<name> ...]
    python -m rc_agents.experiments.windows docs/results/runs/*MobileRobot*wc1* \
        --show goal+0.25*progress success --label curriculum seed --switch

Each episode record of a run's metrics log belongs to the window ``(w, w + width]`` its last step
falls in. The output is one markdown table: a row per run (labelled by ``--label``, config keys),
a column per window, and in each cell the mean over the window's episodes of every ``--show``
quantity, joined by " / " ("–" for a window without episodes). Quantities:

- ``return``, ``report``, ``base``, ``length``: the episode return at the training ``w_c``, at the
  spec's report weight, the base return r_b, the episode length;
- ``success``: the share of episodes with ``is_success``; ``outcome=<name>``: the share that ended
  with that outcome (the robot's ``goal``, ``collision``, ``timeout``);
- a term name (its episode sum, e.g. ``action``), or a linear combination of term sums such as
  ``goal+0.25*progress`` (the robot's r_gp whatever the run's own base reward).

``--switch`` adds the step of the run's switch and the first check whose fit loss was below the
auto rule's threshold (both in k steps). It reads unfinished runs too: a run still training shows
the windows it has reached.
"""

from __future__ import annotations

import json
import re
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any

import tyro

from rc_agents.runlog import read_metrics

Episode = dict[str, Any]

NAMED = {"return": "return", "report": "return_report", "base": "return_base", "length": "length"}
SHARES = ("success", "outcome=")  # quantities printed as shares (two decimals)
TERM = re.compile(r"\s*(?:([0-9.eE+-]+)\s*\*\s*)?([A-Za-z_][A-Za-z0-9_]*)\s*")


@dataclass
class WindowsArgs:
    """Flags of the window table."""

    runs: Annotated[list[str], tyro.conf.Positional, tyro.conf.arg(metavar="RUN_DIR")] = field(
        default_factory=list
    )
    """run directories (each with config.json and metrics.jsonl or metrics.jsonl.gz)."""
    show: list[str] = field(default_factory=lambda: ["report", "base"])
    """the quantities of each cell (see the module docstring)."""
    width: int = 50_000
    """training steps per window."""
    label: list[str] = field(default_factory=lambda: ["name"])
    """config keys that label a row (``name``: the run folder; ``env_kwargs.base_terms``, ...)."""
    switch: bool = False
    """add the switch step and the first check below the threshold."""


def quantity(name: str, terms: Sequence[str]) -> Callable[[list[Episode]], float | None]:
    """The function that turns a window's episodes into the mean of quantity ``name``.

    Raises ``ValueError`` naming the quantity when it is none of the module docstring's kinds or
    names a term the run does not have (``terms``).
    """
    if name in NAMED:
        key = NAMED[name]
        return lambda episodes: _mean([e[key] for e in episodes if e.get(key) is not None])
    if name == "success":
        return lambda episodes: _mean(
            [float(e["is_success"]) for e in episodes if "is_success" in e]
        )
    if name.startswith("outcome="):
        outcome = name.removeprefix("outcome=")
        return lambda episodes: _mean(
            [float(e["outcome"] == outcome) for e in episodes if "outcome" in e]
        )
    weights = _linear_combination(name, terms)
    return lambda episodes: _mean(
        [sum(w * e[f"term/{t}"] for t, w in weights.items()) for e in episodes]
    )


def _linear_combination(text: str, terms: Sequence[str]) -> dict[str, float]:
    """``"goal+0.25*progress"`` -> ``{"goal": 1.0, "progress": 0.25}``, every name a term."""
    weights: dict[str, float] = {}
    for part in text.split("+"):
        match = TERM.fullmatch(part)
        if match is None:
            raise ValueError(
                f"--show {text!r}: not return, report, base, length, success, outcome=<name>, a "
                "term name or a sum of [coefficient*]term"
            )
        coefficient, term = match.groups()
        if term not in terms:
            raise ValueError(f"--show {text!r}: the run has no term {term!r} (its terms: {terms})")
        try:
            weights[term] = weights.get(term, 0.0) + (
                1.0 if coefficient is None else float(coefficient)
            )
        except ValueError:
            raise ValueError(f"--show {text!r}: {coefficient!r} is not a number") from None
    return weights


def _mean(values: list[float]) -> float | None:
    return sum(values) / len(values) if values else None


def _k(step: int | None) -> str:
    return "–" if step is None else f"{step / 1000:g}k"


def _cell(values: list[float | None], names: Sequence[str]) -> str:
    if all(v is None for v in values):
        return "–"
    shown = []
    for value, name in zip(values, names, strict=True):
        digits = 2 if name.startswith(SHARES) else 1
        shown.append("–" if value is None else f"{value:.{digits}f}")
    return " / ".join(shown)


def _config_value(config: dict[str, Any], key: str, run_dir: Path) -> str | None:
    """The value of config key ``key`` (``a.b``: key ``b`` of dict ``a``) as text; None: not set."""
    if key == "name":
        return run_dir.name
    value: Any = config
    for part in key.split("."):
        if not isinstance(value, dict) or part not in value:
            return None
        value = value[part]
    return str(value)


def switch_steps(iterations: list[dict[str, Any]]) -> tuple[int | None, int | None]:
    """The step of the run's switch and of its first check below the auto threshold (None: none)."""
    switch = next((r["switch_step"] for r in iterations if r.get("switch_step") is not None), None)
    first_below = next((r["step"] for r in iterations if (r.get("below") or 0) >= 1), None)
    return switch, first_below


def window_table(args: WindowsArgs) -> str:
    """The markdown table of ``args`` (see the module docstring)."""
    if not args.runs:
        raise ValueError("name one or more run directories")
    if isinstance(args.width, bool) or not isinstance(args.width, int) or args.width < 1:
        raise ValueError(f"--width must be a positive integer, got {args.width!r}")
    if not args.show:
        raise ValueError("--show needs one or more quantities")
    rows = []
    for run in args.runs:
        run_dir = Path(run)
        config_path = run_dir / "config.json"
        if not config_path.exists():
            raise ValueError(f"{run_dir} is not a run directory (no config.json)")
        config = json.loads(config_path.read_text(encoding="utf-8"))
        terms = list((config.get("reward_spec") or {}).get("terms", []))
        means = [quantity(name, terms) for name in args.show]
        try:
            records = read_metrics(run_dir)
        except FileNotFoundError as e:
            raise ValueError(str(e)) from None
        episodes = [r for r in records if r.get("kind") == "episode"]
        total = int(config.get("total_timesteps") or max((e["step"] for e in episodes), default=0))
        labels = [_config_value(config, key, run_dir) for key in args.label]
        iterations = [r for r in records if r.get("kind") == "iteration"]
        rows.append((labels, episodes, total, means, iterations))
    for i, key in enumerate(args.label):
        if all(row[0][i] is None for row in rows):
            raise ValueError(f"--label {key!r}: no run's config.json has that key")
    total = max(row[2] for row in rows)
    starts = range(0, total, args.width)
    header = [*args.label]
    if args.switch:
        header += ["switch", "first J < Γ"]
    header += [f"{w / 1000:g}–{min(w + args.width, total) / 1000:g}k" for w in starts]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for labels, episodes, _, means, iterations in rows:
        cells = ["–" if label is None else label for label in labels]
        if args.switch:
            cells += [_k(step) for step in switch_steps(iterations)]
        for w in starts:
            window = [e for e in episodes if w < e["step"] <= w + args.width]
            cells.append(_cell([mean(window) for mean in means], args.show))
        lines.append("| " + " | ".join(cells) + " |")
    caption = (
        f"Cells: {' / '.join(args.show)}, means over the episodes that ended in each window of "
        f"{args.width / 1000:g}k steps."
    )
    return "\n".join([*lines, "", caption])


def main(args: WindowsArgs) -> None:
    try:
        print(window_table(args))
    except ValueError as e:
        sys.exit(f"error: {e}")


if __name__ == "__main__":
    main(tyro.cli(WindowsArgs, description=__doc__))
