r"""A run's course, window by window: means of its episodes per window of training steps.

    python -m rc_agents.experiments.windows runs/<name> [runs/<name> ...]
    python -m rc_agents.experiments.windows docs/results/runs/*MobileRobot*wc1* \
        --show goal+0.25*progress success --label curriculum seed --switch
    python -m rc_agents.experiments.windows docs/results/runs/*walker-run*auto* \
        --from-switch --start -10000 --stop 50000 --width 10000 --show base action fit_loss
    python -m rc_agents.experiments.windows docs/results/runs/*walker-run*auto* \
        --from-switch --label transition --mean --switch

Each episode record of a run's metrics log belongs to the window ``(w, w + width]`` its last step
falls in (``w`` from ``--start`` to ``--stop``; with ``--from-switch`` counted from the run's own
switch step). The output is one markdown table: a row per run (labelled by ``--label``, config
keys), a column per window, and in each cell the mean over the window's episodes of every
``--show`` quantity, joined by " / " ("–" for a window without episodes). Quantities:

- ``return``, ``report``, ``base``, ``length``: the episode return at the training ``w_c``, at the
  spec's report weight, the base return r_b, the episode length;
- ``success``: the share of episodes with ``is_success``; ``outcome=<name>``: the share that ended
  with that outcome (the robot's ``goal``, ``collision``, ``timeout``);
- a term name (its episode sum, e.g. ``action``), or a linear combination of term sums such as
  ``goal+0.25*progress`` (the robot's r_gp whatever the run's own base reward);
- ``fit_loss``: the mean fit loss J of the window's curriculum checks (the iteration records).

``--switch`` adds the step of the run's switch and the first check whose fit loss was below the
auto rule's threshold (both in k steps). ``--mean`` folds the runs that share every ``--label``
(label by task and transition, not by seed) into one row: a column of how many runs, and in each
cell the mean ± sample std over those runs of their window means (a run without episodes in a
window is left out of it, and the cell says ``(k/n)``: k of the row's n runs). It reads
unfinished runs too: a run still training shows the windows it has reached.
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

from rc_agents.experiments.grouping import BEFORE_CRITICS, BEFORE_TRANSITIONS, Stat, k_steps
from rc_agents.runlog import read_metrics

Record = dict[str, Any]
Mean = Callable[[list[Record], list[Record]], float | None]
"""a window's episodes and checks -> the mean of one quantity (None: no value)."""

Cell = list[float | None]
"""one window's mean of every --show quantity (None: no value)."""
NAMED = {"return": "return", "report": "return_report", "base": "return_base", "length": "length"}
SHARES = ("success", "outcome=")  # quantities printed as shares (two decimals)
TERM = re.compile(r"\s*(?:([0-9.eE-]+)\s*\*\s*)?([A-Za-z_][A-Za-z0-9_]*)\s*")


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
    start: int = 0
    """the first window's first step (negative with --from-switch: before the switch)."""
    stop: int | None = None
    """where the last window ends (default: the longest run's budget, from its switch with
    --from-switch)."""
    from_switch: bool = False
    """count steps from each run's own switch step (every run must have switched)."""
    label: list[str] = field(default_factory=lambda: ["name"])
    """config keys that label a row (``name``: the run folder; ``env_kwargs.base_terms``, ...)."""
    switch: bool = False
    """add the switch step and the first check below the threshold."""
    mean: bool = False
    """one row per distinct --label: mean ± std over its runs, with their number."""


@dataclass(frozen=True)
class RunLog:
    """What the table reads of one run."""

    path: Path
    config: dict[str, Any]
    episodes: list[Record]
    checks: list[Record]
    """the iteration records: one curriculum check each."""

    @property
    def total(self) -> int:
        """The run's budget (the last episode's step for a config without one)."""
        last = max((e["step"] for e in self.episodes), default=0)
        return int(self.config.get("total_timesteps") or last)

    @property
    def switch_step(self) -> int | None:
        """The step at which the run switched to phase 1 (None: it did not)."""
        return next(
            (r["switch_step"] for r in self.checks if r.get("switch_step") is not None), None
        )

    @property
    def first_below(self) -> int | None:
        """The step of the run's first check below its auto threshold (None: none)."""
        return next((r["step"] for r in self.checks if (r.get("below") or 0) >= 1), None)

    def label(self, key: str) -> str | None:
        """Config key ``key`` as text (``a.b``: key ``b`` of dict ``a``; ``name``: the folder);
        None where the run's config does not set it (``transition``: ``hard``, ``critic``:
        ``scalar`` for a run from before they existed)."""
        if key == "name":
            return self.path.name
        value: Any = self.config
        for part in key.split("."):
            if not isinstance(value, dict) or part not in value:
                old = {**BEFORE_TRANSITIONS, **BEFORE_CRITICS}.get(key)
                return None if old is None else str(old)
            value = value[part]
        return str(value)


def read_run(path: str | Path) -> RunLog:
    """The run in ``path``; ``ValueError`` naming the folder when it is not one."""
    path = Path(path)
    if not (path / "config.json").exists():
        raise ValueError(f"{path} is not a run directory (no config.json)")
    config = json.loads((path / "config.json").read_text(encoding="utf-8"))
    try:
        records = read_metrics(path)
    except FileNotFoundError as e:
        raise ValueError(str(e)) from None
    episodes = [r for r in records if r.get("kind") == "episode"]
    checks = [r for r in records if r.get("kind") == "iteration"]
    return RunLog(path, config, episodes, checks)


def quantity(name: str, terms: Sequence[str]) -> Mean:
    """The mean of quantity ``name`` over a window (see the module docstring).

    Raises ``ValueError`` naming the quantity when it is none of the known kinds or names a term
    the run does not have (``terms``).
    """
    if name in NAMED:
        key = NAMED[name]
        return lambda episodes, _: _mean([e[key] for e in episodes if e.get(key) is not None])
    if name == "fit_loss":
        return lambda _, checks: _mean(
            [c["fit_loss"] for c in checks if c.get("fit_loss") is not None]
        )
    if name == "success":
        return lambda episodes, _: _mean(
            [float(e["is_success"]) for e in episodes if "is_success" in e]
        )
    if name.startswith("outcome="):
        outcome = name.removeprefix("outcome=")
        return lambda episodes, _: _mean(
            [float(e["outcome"] == outcome) for e in episodes if "outcome" in e]
        )
    weights = _linear_combination(name, terms)
    return lambda episodes, _: _mean(
        [sum(w * e[f"term/{t}"] for t, w in weights.items()) for e in episodes]
    )


def _linear_combination(text: str, terms: Sequence[str]) -> dict[str, float]:
    """``"goal+0.25*progress"`` -> ``{"goal": 1.0, "progress": 0.25}``, every name a term."""
    weights: dict[str, float] = {}
    for part in text.split("+"):
        match = TERM.fullmatch(part)
        if match is None:
            raise ValueError(
                f"--show {text!r}: not return, report, base, length, success, outcome=<name>, "
                "fit_loss, a term name or a sum of [coefficient*]term"
            )
        coefficient, term = match.groups()
        if term not in terms:
            raise ValueError(f"--show {text!r}: the run has no term {term!r} (its terms: {terms})")
        try:
            weight = 1.0 if coefficient is None else float(coefficient)
        except ValueError:
            raise ValueError(f"--show {text!r}: {coefficient!r} is not a number") from None
        weights[term] = weights.get(term, 0.0) + weight
    return weights


def _mean(values: list[float]) -> float | None:
    return sum(values) / len(values) if values else None


def _span(low: int, high: int) -> str:
    """A window's column: ``−50–0k``."""
    return f"{k_steps(low).removesuffix('k')}–{k_steps(high)}"


def _digits(name: str) -> int:
    return 2 if name.startswith(SHARES) else 1


def _cell(cells: list[Cell], names: Sequence[str]) -> str:
    """Mean ± std over runs of each quantity of one window (the mean alone from one run);
    ``(k/n)`` where only k of the n runs have a value in the window."""
    shown = []
    for i, name in enumerate(names):
        stat = Stat.of(c[i] for c in cells if c[i] is not None)
        if stat is None:
            shown.append("–")
        else:
            d = _digits(name)
            shown.append(f"{stat.mean:.{d}f}" + (f" ± {stat.std:.{d}f}" if stat.n > 1 else ""))
    present = sum(any(v is not None for v in c) for c in cells)
    if present == 0:
        return "–"
    return " / ".join(shown) + ("" if present == len(cells) else f" ({present}/{len(cells)})")


def _k(steps: list[int | None]) -> str:
    """Mean ± std of the runs' steps in k, ``(k/n)`` where only k of the n runs have one."""
    stat = Stat.of(s / 1000 for s in steps if s is not None)
    if stat is None:
        return "–"
    text = f"{round(stat.mean, 1):g}" + (f" ± {round(stat.std, 1):g}" if stat.n > 1 else "") + "k"
    return text if stat.n == len(steps) else f"{text} ({stat.n}/{len(steps)})"


def _check_args(args: WindowsArgs) -> None:
    if not args.runs:
        raise ValueError("name one or more run directories")
    for name in ("width", "start") + (("stop",) if args.stop is not None else ()):
        value = getattr(args, name)
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"--{name} must be an integer, got {value!r}")
    if args.width < 1:
        raise ValueError(f"--width must be positive, got {args.width}")
    if args.start < 0 and not args.from_switch:
        raise ValueError(f"--start {args.start} is before the run's first step: use --start >= 0")
    if args.stop is not None and args.stop <= args.start:
        raise ValueError(f"--stop {args.stop} must lie after --start {args.start}")
    if not args.show:
        raise ValueError("--show needs one or more quantities")


def window_table(args: WindowsArgs) -> str:
    """The markdown table of ``args`` (see the module docstring); ``ValueError`` on bad input."""
    _check_args(args)
    runs = [read_run(path) for path in args.runs]
    means = [
        [
            quantity(name, (run.config.get("reward_spec") or {}).get("terms", []))
            for name in args.show
        ]
        for run in runs
    ]
    labels = [[run.label(key) for key in args.label] for run in runs]
    for i, key in enumerate(args.label):
        if all(row[i] is None for row in labels):
            raise ValueError(f"--label {key!r}: no run's config.json has that key")
    offsets = [0] * len(runs)
    if args.from_switch:
        unswitched = [str(run.path) for run in runs if run.switch_step is None]
        if unswitched:
            raise ValueError(f"--from-switch: these runs did not switch: {', '.join(unswitched)}")
        offsets = [run.switch_step for run in runs]
    stop = args.stop
    if stop is None:
        stop = max(run.total - offset for run, offset in zip(runs, offsets, strict=True))
    starts = range(args.start, stop, args.width)

    windows: list[list[Cell]] = []  # a run's cells, window by window
    for run, offset, row_means in zip(runs, offsets, means, strict=True):
        windows.append([])
        for w in starts:
            low, high = offset + w, offset + min(w + args.width, stop)
            episodes = [e for e in run.episodes if low < e["step"] <= high]
            checks = [c for c in run.checks if low < c["step"] <= high]
            windows[-1].append([mean(episodes, checks) for mean in row_means])

    header = [*args.label, *(["runs"] if args.mean else [])]
    if args.switch:
        header += ["switch", "first J < Γ"]
    header += [_span(w, min(w + args.width, stop)) for w in starts]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    shown = [["–" if label is None else label for label in row] for row in labels]
    rows: dict[Any, list[int]] = {}  # a row's runs: those of one label with --mean, else one
    for i, row_labels in enumerate(shown):
        rows.setdefault(tuple(row_labels) if args.mean else i, []).append(i)
    for members in rows.values():
        cells = list(shown[members[0]])
        if args.mean:
            cells.append(str(len(members)))
        if args.switch:
            cells += [_k([runs[i].switch_step for i in members])]
            cells += [_k([runs[i].first_below for i in members])]
        cells += [_cell([windows[i][j] for i in members], args.show) for j in range(len(starts))]
        lines.append("| " + " | ".join(cells) + " |")
    over = "the episodes (fit_loss: the checks)" if "fit_loss" in args.show else "the episodes"
    since = " from each run's switch" if args.from_switch else ""
    caption = (
        f"Cells: {' / '.join(args.show)}, means over {over} that ended in each window of "
        f"{k_steps(args.width)} steps{since}"
        + ("; mean ± std over each row's runs." if args.mean else ".")
    )
    return "\n".join([*lines, "", caption])


def main(args: WindowsArgs) -> None:
    """Print the table; bad flags or folders exit with one line naming the problem."""
    try:
        print(window_table(args))
    except ValueError as e:
        sys.exit(f"error: {e}")


if __name__ == "__main__":
    main(tyro.cli(WindowsArgs, description=__doc__))
