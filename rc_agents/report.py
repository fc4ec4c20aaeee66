"""The paper's tables and figures from a folder of finished runs.

    python -m rc_agents.report runs/ --out report/
    python -m rc_agents.report --runs-dir docs/results/runs --out docs/results

Reads every run directory below the runs folder that has ``config.json`` and ``summary.json``
(``metrics.jsonl`` or ``metrics.jsonl.gz`` for the training curves) and writes under ``--out``:

- ``tables/td3_dm.md``, ``tables/sac_dm.md``: the appendix layout, baseline and RC per ``w_c``,
  mean ± std over seeds of ``return_report_last``, the paper's values beside ours;
- ``tables/switch_steps.md``: the auto switch step per task and ``w_c`` (k steps);
- ``tables/robot.md``, ``tables/highway.md``, ``tables/pusht.md``: a task family's return, r_b,
  r_c and success rate per ``w_c``;
- ``tables/all_configs.md``: every configuration (static switches, reset ablations, ...);
- ``tables/runs.md``: every run, one row a seed (return, r_b, r_c, success rate, switch step);
- ``tables/aggregate.md``: rliable's IQM and probability of improvement over tasks (needs the
  ``report`` extra);
- ``figures/*.png`` and ``report.md``, which holds the tables and links the figures.

Runs are grouped by every flag except the seed and the flags that cannot change results
(``IGNORED_KEYS``), so runs that differ in anything else (a static switch step, a budget,
``env_kwargs``) are never averaged together. Tables are byte-for-byte reproducible from the runs.
See docs/report.md.
"""

from __future__ import annotations

import json
import math
from collections import defaultdict
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import tyro

from rc_agents import paper_results, scores, switch_replay
from rc_agents.runlog import read_metrics, window_summary

IGNORED_KEYS = frozenset(
    {"seed", "run_name", "runs_dir", "resume", "progress", "torch_threads", "device"}
    | {"eval_every", "eval_episodes", "checkpoint_every", "code_version"}
    | {"print_every", "metrics_format"}
)
"""config keys that cannot change the training data or are per-run by nature."""
DERIVED_KEYS = frozenset(
    {"algo", "reward_family", "reward_spec", "obs_dim", "action_dim"}
    | {"switch_margin", "base_value_range"}
)
"""config keys that follow from the env flags (``algo`` is kept separately)."""
CURRICULUM_KEYS = ("curriculum", "switch_step", "reset_on_switch")
"""flags that the variant label of a group (baseline, RC, static switch, reset) describes."""
RC_KEYS = ("switch_rule", "switch_threshold", "switch_fraction", "switch_patience")
"""flags of the auto switch only; shown in the variant label where they vary."""
TRANSITION_KEYS = ("transition", "ramp_steps")
"""flags of how phase 1 begins; shown in the variant label where they vary."""
UNUSED = {
    "off": (*RC_KEYS, "switch_step", "reset_on_switch", *TRANSITION_KEYS),
    "auto": ("switch_step",),
    "static": RC_KEYS,
}
"""flags a curriculum mode ignores: dropped from its settings so the baseline pairs with RC."""
ALGO_NAMES = {
    "rc_td3": ("TD3", "RC-TD3"),
    "rc_sac": ("SAC", "RC-SAC"),
    "sb3_td3": ("SB3 TD3", "SB3 RC-TD3"),
    "sb3_sac": ("SB3 SAC", "SB3 RC-SAC"),
}
"""algo -> (baseline name, curriculum name)."""
MISSING = "–"


def task_name(env_id: str) -> str:
    """``rc_envs/finger-spin-v0`` -> ``finger-spin`` (the paper's task names)."""
    name = env_id.rsplit("/", 1)[-1]
    head, _, version = name.rpartition("-v")
    return head if head and version.isdigit() else name


@dataclass(frozen=True)
class Run:
    """One finished run: its directory, resolved settings and summary."""

    path: Path
    algo: str
    family: str | None
    seed: int | None
    settings: dict[str, Any]
    """config minus ``IGNORED_KEYS``, ``DERIVED_KEYS`` and the flags its curriculum ignores;
    ``w_c`` resolved, dict values flattened to ``key.sub``."""
    spec: dict[str, Any]
    summary: dict[str, Any]

    def metrics(self, kind: str) -> list[dict[str, Any]]:
        """The run's metrics records of one kind; [] if it has no metrics log."""
        try:
            return read_metrics(self.path, kind)
        except FileNotFoundError:
            return []


def _flatten(config: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in config.items():
        if isinstance(value, dict):
            out.update({f"{key}.{k}": v for k, v in _flatten(value).items()})
        else:
            out[key] = value
    return out


def load_run(path: Path) -> Run:
    """The run in directory ``path`` (which has ``config.json`` and ``summary.json``)."""
    config = json.loads((path / "config.json").read_text(encoding="utf-8"))
    summary = json.loads((path / "summary.json").read_text(encoding="utf-8"))
    spec = config.get("reward_spec") or {}
    settings = {k: v for k, v in config.items() if k not in IGNORED_KEYS and k not in DERIVED_KEYS}
    if settings.get("w_c") is None:
        settings["w_c"] = spec.get("w_c")
    # Runs from before the switch rules and transitions used the paper rule and a hard switch.
    settings.setdefault("transition", "hard")
    settings.setdefault("ramp_steps", None)
    if settings.get("curriculum") == "auto":  # each rule's parameters: only the rule's own
        rule = settings.setdefault("switch_rule", "paper")
        settings.pop("switch_fraction" if rule == "paper" else "switch_threshold", None)
    for key in UNUSED.get(settings.get("curriculum"), ()):
        settings.pop(key, None)
    return Run(
        path=path,
        algo=str(config.get("algo") or summary.get("algo")),
        family=config.get("reward_family") or spec.get("family"),
        seed=config.get("seed", summary.get("seed")),
        settings=_flatten(settings),
        spec=spec,
        summary=summary,
    )


def rewindowed(run: Run, window: int) -> Run:
    """``run`` with its summary's last-window means recomputed over its last ``window`` training
    steps from its episode records (and ``summary_window`` in its settings), for runs shorter
    than, or compared at another window than, the one they were summarised with."""
    if not window > 0:
        raise ValueError(f"the summary window must be a positive number of steps, got {window}")
    means = window_summary(run.metrics("episode"), int(run.summary["total_steps"]), window)
    return replace(
        run, settings={**run.settings, "summary_window": window}, summary={**run.summary, **means}
    )


def load_runs(runs_dir: Path, window: int | None = None) -> list[Run]:
    """Every finished run below ``runs_dir`` (directories with config.json and summary.json);
    ``window``: each :func:`rewindowed` to it."""
    paths = sorted(p.parent for p in Path(runs_dir).rglob("summary.json"))
    runs = [load_run(p) for p in paths if (p / "config.json").exists()]
    return runs if window is None else [rewindowed(run, window) for run in runs]


def _key(value: Any) -> str:
    return json.dumps(value, sort_keys=True)


@dataclass(frozen=True)
class Stat:
    """Mean and sample standard deviation (0 for one value) of ``n`` values."""

    mean: float
    std: float
    n: int

    @classmethod
    def of(cls, values: Iterable[float]) -> Stat | None:
        """The statistic of the values, None if there are none."""
        v = [float(x) for x in values]
        if not v:
            return None
        mean = math.fsum(v) / len(v)
        var = math.fsum((x - mean) ** 2 for x in v) / (len(v) - 1) if len(v) > 1 else 0.0
        return cls(mean, math.sqrt(var), len(v))


@dataclass(frozen=True)
class Group:
    """The runs of one configuration, one per seed, sorted by seed."""

    algo: str
    family: str | None
    settings: dict[str, Any]
    runs: tuple[Run, ...]

    @property
    def env_id(self) -> str:
        return str(self.settings.get("env_id"))

    @property
    def task(self) -> str:
        return task_name(self.env_id)

    @property
    def w_c(self) -> float:
        return float(self.settings["w_c"])

    @property
    def curriculum(self) -> str:
        return str(self.settings.get("curriculum"))

    @property
    def spec(self) -> dict[str, Any]:
        return self.runs[0].spec

    @property
    def is_baseline(self) -> bool:
        return self.curriculum == "off"

    @property
    def is_rc(self) -> bool:
        """The paper's method: auto switch, nothing reset."""
        return self.curriculum == "auto" and self.settings.get("reset_on_switch") == "none"

    def values(self, fn: Callable[[Run], float | None]) -> list[float]:
        """``fn`` of every run, Nones dropped."""
        return [v for v in (fn(r) for r in self.runs) if v is not None]

    def stat(self, metric: str | Callable[[Run], float | None]) -> Stat | None:
        """Mean ± std over seeds of a summary key (or of ``fn(run)``)."""
        fn = metric if callable(metric) else (lambda r: r.summary.get(metric))
        return Stat.of(self.values(fn))

    def switch_steps(self) -> list[float]:
        """The switch step of every run that switched."""
        return self.values(lambda r: r.summary.get("switch_step"))

    def normalised(self) -> Callable[[Run], float | None] | None:
        """Run -> normalised ``return_report_last`` (see ``rc_agents.scores``), None if undefined.

        The episode length is the family's, or the env's ``time_limit`` kwarg, cut by a
        ``max_episode_steps`` kwarg (``gym.make``'s truncation) where that is shorter. The term
        bounds are the spec record's, or, in a record from before it held them, the env's
        registered spec's."""
        limits = (
            self.settings.get("env_kwargs.time_limit")
            or scores.EPISODE_STEPS.get(str(self.family)),
            self.settings.get("env_kwargs.max_episode_steps"),
        )
        known = [int(x) for x in limits if x is not None]
        if not known or not self.spec:
            return None
        term_bounds = scores.recorded_bounds(self.spec)
        if term_bounds is None:
            config = json.loads((self.runs[0].path / "config.json").read_text(encoding="utf-8"))
            term_bounds = scores.registered_bounds(self.env_id, config.get("env_kwargs") or {})
        bounds = scores.return_bounds(self.spec, term_bounds, min(known))
        if bounds is None:
            return None

        def fn(run: Run) -> float | None:
            value = run.summary.get("return_report_last")
            return None if value is None else scores.normalise(value, bounds)

        return fn


def _seed_order(run: Run) -> tuple:
    """Integer seeds in numeric order (2 before 10), then any other seed, then the path."""
    numeric = isinstance(run.seed, int)
    return (not numeric, run.seed if numeric else 0, _key(run.seed), str(run.path))


def group_runs(runs: Iterable[Run]) -> list[Group]:
    """Runs grouped by everything but the seed, sorted by algo, family and settings."""
    groups: dict[tuple, list[Run]] = defaultdict(list)
    for run in runs:
        groups[(run.algo, run.family, _key(run.settings))].append(run)
    out = []
    for (algo, family, _), members in groups.items():
        members.sort(key=_seed_order)
        seeds = [r.seed for r in members]
        twice = sorted({_key(s) for s in seeds if seeds.count(s) > 1})
        if twice:
            paths = ", ".join(str(r.path) for r in members if _key(r.seed) in twice)
            raise ValueError(
                f"one configuration holds seed(s) {', '.join(twice)} more than once ({paths}): "
                "a copied or re-named run would count as another seed; remove the duplicates"
            )
        out.append(Group(algo, family, members[0].settings, tuple(members)))
    return sorted(out, key=lambda g: (g.algo, str(g.family), g.env_id, _key(g.settings)))


def _show(value: Any) -> str:
    return value if isinstance(value, str) else json.dumps(value, sort_keys=True)


@dataclass
class Labels:
    """Labels of the groups of one (algo, family): which settings tell them apart.

    ``context`` names the differing flags outside the curriculum (budget, env kwargs, ...),
    ``variant`` the curriculum: baseline, RC, static switch, reset, and differing switch rules.
    """

    groups: list[Group]
    varying: list[str] = field(init=False)

    def __post_init__(self) -> None:
        keys = sorted({k for g in self.groups for k in g.settings} - {"env_id", "w_c"})
        self.varying = []
        for key in keys:
            users = [g for g in self.groups if key not in UNUSED.get(g.curriculum, ())]
            if len({_key(g.settings.get(key, MISSING)) for g in users}) > 1:
                self.varying.append(key)

    def _label(self, group: Group, keys: Iterable[str]) -> str:
        return ", ".join(
            f"{k}={_show(group.settings.get(k, MISSING))}"
            for k in keys
            if k in self.varying and k not in UNUSED.get(group.curriculum, ())
        )

    def context(self, group: Group) -> str:
        """The differing flags outside the curriculum, e.g. ``total_timesteps=500000``."""
        skip = set(CURRICULUM_KEYS) | set(RC_KEYS) | set(TRANSITION_KEYS)
        return self._label(group, [k for k in self.varying if k not in skip])

    def switch_rule(self, group: Group) -> str:
        """The differing flags of the auto switch that the group's rule has, e.g.
        ``switch_threshold=-30.0`` or ``switch_rule=scale-free, switch_fraction=0.05``."""
        return self._label(group, [k for k in RC_KEYS if k in group.settings])

    def row(self, group: Group) -> str:
        """The task, with the context and switch rule in brackets where they differ."""
        extra = "; ".join(x for x in (self.context(group), self.switch_rule(group)) if x)
        return f"{group.task} ({extra})" if extra else group.task

    def variant(self, group: Group) -> str:
        """``TD3``, ``RC-TD3``, ``RC-TD3 static T/8``, ``RC-TD3, reset weights``, ..."""
        base, rc = ALGO_NAMES.get(group.algo, (f"{group.algo} off", group.algo))
        s = group.settings
        if group.is_baseline:
            return base
        name = rc
        step, total = s.get("switch_step"), s.get("total_timesteps")
        if group.curriculum == "static" and _never(step, total):
            return f"{base} on r_b"  # the switch lies beyond the budget: phase 0 throughout
        if group.curriculum == "static":
            name += f" static {_fraction(step, total)}"
        elif group.curriculum != "auto":
            name += f" {group.curriculum}"
        if s.get("transition", "hard") == "ramp":
            name += f", ramp {_fraction(s.get('ramp_steps'), None)}"
        if s.get("reset_on_switch", "none") != "none":
            name += f", reset {s['reset_on_switch']}"
        extra = self.switch_rule(group)
        return f"{name} ({extra})" if extra else name


def _never(step: Any, total: Any) -> bool:
    """Whether a static switch at ``step`` lies beyond a budget of ``total`` steps."""
    return isinstance(step, (int, float)) and isinstance(total, (int, float)) and step > total


def _fraction(step: Any, total: Any) -> str:
    """``T/8`` where the step is (nearly) a whole fraction of the budget, else ``12.5k``."""
    if isinstance(step, (int, float)) and isinstance(total, (int, float)) and step > 0:
        ratio = total / step
        if abs(ratio - round(ratio)) < 0.01 * ratio:
            return f"T/{round(ratio)}"
    return f"{step / 1000:g}k" if isinstance(step, (int, float)) else str(step)


def variant_order(group: Group) -> tuple:
    """Baseline, auto, static (by step); within each, no reset before resets."""
    mode = {"off": 0, "auto": 1, "static": 2}.get(group.curriculum, 3)
    reset = {"none": 0, "weights": 1, "buffer": 2}.get(group.settings.get("reset_on_switch"), 0)
    return (mode, float(group.settings.get("switch_step") or 0), reset)


def partitions(groups: Iterable[Group]) -> dict[tuple[str, str | None], Labels]:
    """Groups per (algo, family), each with its labels."""
    parts: dict[tuple[str, str | None], list[Group]] = defaultdict(list)
    for g in groups:
        parts[(g.algo, g.family)].append(g)
    return {k: Labels(v) for k, v in sorted(parts.items(), key=lambda kv: _key(kv[0]))}


@dataclass(frozen=True)
class Comparison:
    """Baseline and RC (auto switch, no reset) of one algo, task, context and w_c."""

    algo: str
    family: str | None
    env_id: str
    context: str
    rc_label: str
    w_c: float
    baseline: Group | None
    rc: Group | None

    @property
    def task(self) -> str:
        return task_name(self.env_id)

    @property
    def row(self) -> str:
        """The task, with the context and a non-default RC variant in brackets."""
        extra = "; ".join(x for x in (self.context, self.rc_label) if x)
        return f"{self.task} ({extra})" if extra else self.task


def comparisons(groups: Iterable[Group]) -> list[Comparison]:
    """Every baseline / RC pair of the groups (a side may be missing), sorted."""
    out = []
    for (algo, family), labels in partitions(groups).items():
        cells: dict[tuple, dict[str, Group]] = defaultdict(dict)
        rc_labels: dict[tuple, set[str]] = defaultdict(set)
        for g in labels.groups:
            if not (g.is_baseline or g.is_rc):
                continue
            where = (g.env_id, labels.context(g))
            if g.is_rc:
                label = labels.switch_rule(g)
                rc_labels[where].add(label)
                cells[(*where, label, g.w_c)]["rc"] = g
        for g in labels.groups:
            if g.is_baseline:
                where = (g.env_id, labels.context(g))
                for label in rc_labels[where] or {""}:
                    cells[(*where, label, g.w_c)]["baseline"] = g
        for (env_id, context, label, w_c), pair in cells.items():
            out.append(
                Comparison(
                    algo, family, env_id, context, label, w_c, pair.get("baseline"), pair.get("rc")
                )
            )
    return sorted(out, key=lambda c: (c.algo, str(c.family), c.row, c.w_c))


# ----------------------------------------------------------------------------- tables


def num(x: float, digits: int = 0) -> str:
    """Fixed-point ``x`` without a negative zero."""
    return f"{round(x, digits) + 0.0:.{digits}f}"


def pm(mean: float, std: float, digits: int = 0) -> str:
    """``mean ± std`` in fixed point."""
    return f"{num(mean, digits)} ± {num(std, digits)}"


def cell(stat: Stat | None, digits: int = 0, n: int | None = None) -> str:
    """``mean ± std`` (the mean alone for one seed), with ``(n=k)`` where the seed count is not
    ``n``."""
    if stat is None:
        return MISSING
    text = num(stat.mean, digits) if stat.n < 2 else pm(stat.mean, stat.std, digits)
    return text if n is None or stat.n == n else f"{text} (n={stat.n})"


def marks(a: Stat | None, b: Stat | None) -> tuple[str, str]:
    """The paper's marks of two cells: ``u`` on the higher mean, ``b`` (instead) where the
    ±std bands do not overlap (both need 2+ seeds); ``""`` otherwise and on ties."""
    if a is None or b is None or a.mean == b.mean:
        return "", ""
    hi, lo = (a, b) if a.mean > b.mean else (b, a)
    mark = "b" if hi.n > 1 and lo.n > 1 and hi.mean - hi.std > lo.mean + lo.std else "u"
    return (mark, "") if hi is a else ("", mark)


def marked(text: str, mark: str) -> str:
    """Markdown of a mark: bold or underlined."""
    return {"b": f"**{text}**", "u": f"<u>{text}</u>"}.get(mark, text)


def _table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(c.replace("|", "\\|") for c in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def _common_n(groups: Iterable[Group | None]) -> int | None:
    counts = [len(g.runs) for g in groups if g is not None]
    return max(set(counts), key=lambda c: (counts.count(c), c)) if counts else None


def _report_w_c(groups: Iterable[Group]) -> str:
    return " / ".join(sorted({_show(g.spec.get("report_w_c", MISSING)) for g in groups}))


def _window(groups: Iterable[Group]) -> str:
    windows = sorted({int(g.settings.get("summary_window", 50_000)) for g in groups})
    return " / ".join(f"{w / 1000:g}k" for w in windows)


def dm_table(groups: list[Group], algo: str) -> str | None:
    """The appendix table of ``algo`` on DM Control (tab:td3_dm / tab:sac_dm), or None."""
    comps = [c for c in comparisons(groups) if c.algo == algo and c.family == "dmc"]
    if not comps:
        return None
    base_name, rc_name = ALGO_NAMES.get(algo, ("baseline", algo))
    paper = paper_results.DM_RETURNS.get(algo, {})
    paper_wcs = {w for cells in paper.values() for w in cells}
    w_cs = sorted({c.w_c for c in comps})
    n = _common_n(g for c in comps for g in (c.baseline, c.rc))
    header = ["task"]
    for w in w_cs:
        header += [f"{base_name} w_c={w:g}", f"{rc_name} w_c={w:g}"]
        if w in paper_wcs:
            header += [f"paper {base_name} w_c={w:g}", f"paper {rc_name} w_c={w:g}"]
    by_row: dict[tuple[str, str], dict[float, Comparison]] = defaultdict(dict)
    for c in comps:
        by_row[(c.row, c.task)][c.w_c] = c
    rows = []
    for (row_name, task), per_wc in sorted(by_row.items()):
        row = [row_name]
        for w in w_cs:
            c = per_wc.get(w)
            b = c.baseline.stat("return_report_last") if c and c.baseline else None
            r = c.rc.stat("return_report_last") if c and c.rc else None
            mb, mr = marks(b, r)
            row += [marked(cell(b, 0, n), mb), marked(cell(r, 0, n), mr)]
            if w in paper_wcs:
                cells = paper.get(task, {}).get(w)
                if cells is None:
                    row += [MISSING, MISSING]
                else:
                    pb, pr = (Stat(m, s, paper_results.SEEDS) for m, s in cells)
                    mb, mr = marks(pb, pr)
                    row += [marked(cell(pb), mb), marked(cell(pr), mr)]
        rows.append(row)
    all_groups = [g for c in comps for g in (c.baseline, c.rc) if g is not None]
    return (
        f"Episode return at the report weight w_c = {_report_w_c(all_groups)} by training w_c: "
        f"mean ± std over seeds "
        f"({n} per cell unless marked n=) of each run's mean over the episodes that ended in its "
        f"last {_window(all_groups)} steps. <u>Underlined</u>: the higher mean; **bold**: the "
        f"±std bands do not overlap (the paper's marks, applied to its values too). Paper: "
        f"its appendix table ({paper_results.SEEDS} seeds, 2M steps).\n\n" + _table(header, rows)
    )


def switch_mark(switched: int, seeds: int) -> str:
    """The paper's marks of seeds that switched: none if all, * 3/4, † 2/4, else ``(k/n)``."""
    if switched == seeds:
        return ""
    return {(3, 4): " *", (2, 4): " †"}.get((switched, seeds), f" ({switched}/{seeds})")


def switch_cell(steps: list[float], seeds: int) -> str:
    """Mean ± std of the switch steps in k steps, with the mark of how many seeds switched."""
    if not steps:
        return f"never (0/{seeds})"
    stat = Stat.of(s / 1000 for s in steps)
    assert stat is not None
    digits = 0 if all(s % 1000 == 0 for s in steps) else 1  # 2250: "2.2", not "2"
    return cell(stat, digits) + switch_mark(len(steps), seeds)


def switch_table(groups: list[Group]) -> str | None:
    """Auto switch steps per algo, task and w_c (tab:autoswitch), or None without auto runs."""
    sections, with_paper = [], False
    for (algo, family), labels in partitions(groups).items():
        rc = [g for g in labels.groups if g.is_rc]
        if not rc:
            continue
        _, rc_name = ALGO_NAMES.get(algo, ("", algo))
        paper = paper_results.SWITCH_STEPS_K.get(algo, {}) if family == "dmc" else {}
        with_paper = with_paper or bool(paper)
        w_cs = sorted({g.w_c for g in rc})
        header = ["task"]
        for w in w_cs:
            header += [f"w_c={w:g}"] + ([f"paper w_c={w:g}"] if paper else [])
        by_row: dict[tuple[str, str], dict[float, Group]] = defaultdict(dict)
        for g in rc:
            by_row[(labels.row(g), g.task)][g.w_c] = g
        rows = []
        for (row_name, task), per_wc in sorted(by_row.items()):
            row = [row_name]
            for w in w_cs:
                g = per_wc.get(w)
                row.append(MISSING if g is None else switch_cell(g.switch_steps(), len(g.runs)))
                if paper:
                    p = paper.get(task, {}).get(w)
                    mark = "" if p is None else switch_mark(p[2], paper_results.SEEDS)
                    row.append(MISSING if p is None else pm(p[0], p[1]) + mark)
            rows.append(row)
        sections.append(
            f"### {rc_name}, {family or 'other'}: switch step [k steps]\n\n" + _table(header, rows)
        )
    if not sections:
        return None
    return (
        "Env step of the automatic switch to the full reward, mean ± std over the seeds that "
        "switched; * = 3 of 4 seeds switched, † = 2 of 4, (k/n) otherwise."
        + (" Paper: its switch-step table (DM Control)." if with_paper else "")
        + "\n\n"
        + "\n".join(sections)
    )


def configurations(groups: list[Group]) -> Iterator[tuple[Labels, Group]]:
    """Every group with its partition's labels, in the order of the configuration tables: by
    algo and family, then task, settings, ``w_c`` and variant."""
    for labels in partitions(groups).values():
        for g in sorted(
            labels.groups,
            key=lambda g: (g.env_id, labels.context(g), g.w_c, variant_order(g), labels.variant(g)),
        ):
            yield labels, g


def all_configs_table(groups: list[Group]) -> str:
    """Every configuration, one row each (static switches, resets, budgets, env kwargs...)."""
    rows = []
    for labels, g in configurations(groups):
        norm = g.normalised()
        switched = g.switch_steps()
        rows.append(
            [
                g.algo,
                g.task,
                labels.context(g) or MISSING,
                f"{g.w_c:g}",
                labels.variant(g),
                str(len(g.runs)),
                cell(g.stat("return_report_last"), 1, len(g.runs)),
                cell(g.stat("return_base_last"), 1, len(g.runs)),
                cell(g.stat(norm), 3, len(g.runs)) if norm else MISSING,
                MISSING if g.is_baseline else f"{len(switched)}/{len(g.runs)}",
                cell(Stat.of(s / 1000 for s in switched), 1),
            ]
        )
    header = ["algo", "task", "settings", "w_c", "variant", "seeds", "return (report w_c)"]
    header += ["base return", "normalised", "switched", "switch step [k]"]
    return (
        f"Every configuration of the runs (one row each; seeds averaged, nothing else): "
        f"mean ± std over seeds of the last-{_window(groups)}-steps means. *settings*: the flags "
        f"that tell the configurations of an algorithm apart.\n\n" + _table(header, rows)
    )


def runs_table(groups: list[Group]) -> str:
    """Every run, one row each, in the order of the configurations table: the per-seed numbers
    behind its means (the success rate where the runs report one)."""
    with_success = any(
        r.summary.get("success_rate_last") is not None for g in groups for r in g.runs
    )
    rows = []
    for labels, g in configurations(groups):
        for run in g.runs:
            switch = run.summary.get("switch_step")
            row = [
                g.algo,
                g.task,
                labels.context(g) or MISSING,
                f"{g.w_c:g}",
                labels.variant(g),
                MISSING if run.seed is None else str(run.seed),
                *(
                    MISSING if v is None else num(v, 1)
                    for v in (
                        run.summary.get("return_report_last"),
                        base_return(run),
                        constraint_return(run),
                    )
                ),
            ]
            if with_success:
                rate = run.summary.get("success_rate_last")
                row.append(MISSING if rate is None else num(rate, 3))
            row.append(MISSING if switch is None else num(switch / 1000, 1))
            rows.append(row)
    header = ["algo", "task", "settings", "w_c", "variant", "seed", "return (report w_c)", "r_b"]
    header += ["r_c"] + (["success rate"] if with_success else []) + ["switch step [k]"]
    return (
        f"Every run (one row each): its means over the episodes that ended in its last {_window(groups)} "
        f"steps; r_b and r_c are the base and constraint returns (r_c before w_c).\n\n"
        + _table(header, rows)
    )


def constraint_return(run: Run) -> float | None:
    """``r_c = sum_k constraint[k] * term_k`` of the last-window means (before ``w_c``)."""
    return _weighted(run, run.spec.get("constraint", {}))


def base_return(run: Run) -> float | None:
    """``r_b = sum_k base[k] * term_k`` of the last-window means: the base group alone, the same
    for every ``base_terms`` subset (the summary's ``return_base`` includes the subset)."""
    return _weighted(run, run.spec.get("base", {}))


def _weighted(run: Run, weights: dict[str, float]) -> float | None:
    values = [run.summary.get(f"term/{k}_last") for k in weights]
    if not weights or any(v is None for v in values):
        return None
    return math.fsum(w * v for w, v in zip(weights.values(), values, strict=True))


FAMILY_METRICS: tuple[tuple[str, str | Callable[[Run], float | None], int], ...] = (
    ("return (report w_c)", "return_report_last", 1),
    ("r_b", base_return, 1),
    ("r_c", constraint_return, 1),
    ("success rate", "success_rate_last", 3),
)
"""(column, summary key or function of a run, decimals) of the family tables and figures."""
FAMILY_TITLES = {"robot": "Mobile robot", "highway": "Highway driving", "pusht": "PushT"}
"""the task families outside DM Control that get a table and a figure over w_c, by title."""


def weighted_sum_text(weights: dict[str, float]) -> str:
    """``{"goal": 1, "progress": 0.25}`` -> ``goal + 0.25 progress``."""
    return " + ".join(name if w == 1 else f"{w:g} {name}" for name, w in weights.items())


def group_text(groups: list[Group], group: str) -> str:
    """The spec group (``base`` or ``constraint``) of ``groups`` as a weighted sum; per task
    (``task: ...; task: ...``) where the tasks' specs differ, as highway's and racetrack's do."""
    per_task = {g.task: weighted_sum_text(g.spec.get(group, {})) for g in groups}
    if len(set(per_task.values())) == 1:
        return next(iter(per_task.values()))
    return "; ".join(f"{task}: {text}" for task, text in sorted(per_task.items()))


def robot_switch_rows(labels: Labels, algo: str) -> list[list[str]]:
    """The auto switch step of an algo's RC groups pooled over w_c (per differing settings), with
    the paper's robot value beside it."""
    by_context: dict[str, list[float]] = defaultdict(list)
    for g in labels.groups:
        if g.is_rc:
            by_context[labels.context(g)] += [s / 1000 for s in g.switch_steps()]
    paper = paper_results.ROBOT_SWITCH_STEPS_K.get(algo)
    rows = []
    for context, steps in sorted(by_context.items()):
        if steps:
            name = ALGO_NAMES.get(algo, ("", algo))[1] + (f" ({context})" if context else "")
            rows.append([name, cell(Stat.of(steps)), MISSING if paper is None else pm(*paper)])
    return rows


def family_table(groups: list[Group], family: str) -> str | None:
    """One task family per algo, variant and w_c: the return at the report weight, r_b, r_c and
    the success rate (for the robot, the paper's robot figure as numbers, and its switch steps)."""
    rows, pooled, members = [], [], []
    for (algo, fam), labels in partitions(groups).items():
        if fam != family:
            continue
        members += labels.groups
        for g in sorted(
            labels.groups,
            key=lambda g: (g.task, labels.context(g), variant_order(g), labels.variant(g), g.w_c),
        ):
            n, norm = len(g.runs), g.normalised()
            row = [g.task, labels.variant(g), labels.context(g) or MISSING, f"{g.w_c:g}", str(n)]
            row += [cell(g.stat(metric), digits, n) for _, metric, digits in FAMILY_METRICS]
            row.append(cell(g.stat(norm), 3, n) if norm else MISSING)
            row.append(switch_cell(g.switch_steps(), n) if g.curriculum == "auto" else MISSING)
            rows.append(row)
        if family == "robot":
            pooled += robot_switch_rows(labels, algo)
    if not rows:
        return None
    header = ["task", "variant", "settings", "w_c", "seeds"]
    header += [name for name, _, _ in FAMILY_METRICS]
    header += ["normalised", "switch step [k]"]
    text = (
        f"Mean ± std over seeds of each run's means over its last {_window(members)} steps: the "
        f"return at the report weight w_c = {_report_w_c(members)}, r_b = the base group alone "
        f"({group_text(members, 'base')}), r_c = the constraint terms "
        f"({group_text(members, 'constraint')}, before w_c), the success rate.\n\n"
        + _table(header, rows)
    )
    if pooled:
        text += "\nAuto switch step over all w_c [k steps]:\n\n"
        text += _table(["algo", "ours", "paper"], pooled)
    return text


def score_matrices(comps: list[Comparison]) -> tuple[np.ndarray, np.ndarray] | None:
    """Normalised scores (seeds x tasks) of the baselines and RCs of complete comparisons.

    Each matrix keeps the lowest seed count over the tasks (runs sorted by seed), since rliable
    needs one number of runs per task. None if a score is undefined, nothing is complete or a side
    keeps a single run (a bootstrap of one run per task has no spread to give an interval).
    """
    complete = [c for c in comps if c.baseline is not None and c.rc is not None]
    columns: tuple[list[list[float]], list[list[float]]] = ([], [])
    for c in complete:
        for side, group in zip(columns, (c.baseline, c.rc), strict=True):
            assert group is not None
            norm = group.normalised()
            if norm is None:
                return None
            side.append(group.values(norm))
    if not complete or not all(all(col) for col in columns):
        return None
    base, rc = (np.array([col[: min(map(len, cols))] for col in cols]).T for cols in columns)
    if min(len(base), len(rc)) < 2:
        return None
    return base, rc


def aggregate_table(groups: list[Group], reps: int, seed: int) -> str | None:
    """rliable's IQM and probability of improvement over tasks per algo, family and w_c."""
    sets: dict[tuple, list[Comparison]] = defaultdict(list)
    for c in comparisons(groups):
        sets[(c.algo, str(c.family), c.context, c.rc_label, c.w_c)].append(c)
    rows = []
    for (algo, family, context, rc_label, w_c), comps in sorted(sets.items()):
        matrices = score_matrices(comps)
        if matrices is None:
            continue
        agg = scores.aggregate(*matrices, reps=reps, seed=seed)
        base_name, rc_name = ALGO_NAMES.get(algo, ("baseline", algo))
        rows.append(
            [
                family,
                f"{rc_name} vs {base_name}",
                "; ".join(x for x in (context, rc_label) if x) or MISSING,
                f"{w_c:g}",
                str(matrices[0].shape[1]),
                f"{matrices[0].shape[0]} / {matrices[1].shape[0]}",
                *(_ci(v) for v in (agg.iqm_baseline, agg.iqm_rc, agg.improvement)),
            ]
        )
    if not rows:
        return None
    header = ["family", "algo", "settings", "w_c", "tasks", "seeds (baseline / RC)"]
    header += ["IQM baseline", "IQM RC", "P(RC > baseline)"]
    return (
        "Over tasks, on normalised returns at the report weight (0 worst, 1 best; see "
        "docs/report.md): interquartile mean of the runs and the probability that RC beats the "
        f"baseline on a task, with 95% stratified-bootstrap CIs ({reps} replicates, seed {seed}) "
        "[rliable]. The bootstrap takes one number of runs per task: where the tasks have "
        "different seed counts, each task contributes its lowest-numbered seeds up to the "
        "smallest count (the *seeds* column); a configuration with a single seed on a side has "
        "no row.\n\n" + _table(header, rows)
    )


def _ci(value: tuple[float, float, float]) -> str:
    return f"{num(value[0], 3)} [{num(value[1], 3)}, {num(value[2], 3)}]"


# ----------------------------------------------------------------------------- CLI


@dataclass
class ReportArgs:
    """Flags of the report."""

    runs: Annotated[str | None, tyro.conf.Positional, tyro.conf.arg(metavar="RUNS_DIR")] = None
    """folder holding run directories (each with config.json and summary.json)."""
    runs_dir: str | None = None
    """the same folder, as a flag (runs/ when neither is given)."""
    out: str = "report"
    """write tables/, figures/ and report.md here."""
    figures: bool = True
    """draw the figures (matplotlib)."""
    bootstrap_reps: int = 2000
    """bootstrap replicates of the aggregate CIs."""
    bootstrap_seed: int = 0
    """seed of the bootstrap (fixed: the aggregate table is reproducible)."""
    window: int | None = None
    """recompute every run's last-window means over this many final steps from its metrics
    (default: its summary.json, the last 50k steps unless the run set --summary-window)."""


TABLES = (
    "td3_dm", "sac_dm", "switch_steps", "switch_rules", *FAMILY_TITLES, "aggregate", "all_configs",
    "runs",
)  # fmt: skip
TITLES = {
    "td3_dm": "RC-TD3 vs TD3 on DM Control",
    "sac_dm": "RC-SAC vs SAC on DM Control",
    "switch_steps": "Switch steps",
    "switch_rules": "Switch rules replayed on the logged fit losses",
    **FAMILY_TITLES,
    "aggregate": "Aggregate over tasks",
    "all_configs": "All configurations",
    "runs": "Every run",
}


def switch_rules_table(groups: list[Group]) -> str | None:
    """When each auto rule would have fired on every run that trained on r_b first
    (``rc_agents.switch_replay``)."""
    logged = [
        switch_replay.LoggedRun(
            name=run.path.name,
            algo=run.algo,
            family=run.family,
            task=task_name(str(run.settings["env_id"])),
            seed=run.seed,
            settings=run.settings,
            spec=run.spec,
            iterations=run.metrics("iteration"),
        )  # fmt: skip
        for g in groups
        if not g.is_baseline
        for run in g.runs
    ]
    return switch_replay.replay_table(logged)


def tables(groups: list[Group], args: ReportArgs) -> dict[str, str]:
    """Every table that the runs have data for, by name; notes what was skipped."""
    out: dict[str, str | None] = {
        "td3_dm": dm_table(groups, "rc_td3"),
        "sac_dm": dm_table(groups, "rc_sac"),
        "switch_steps": switch_table(groups),
        "switch_rules": switch_rules_table(groups),
        **{family: family_table(groups, family) for family in FAMILY_TITLES},
    }
    try:
        import rliable  # noqa: F401
    except ImportError:
        print('note: aggregate skipped: rliable is not installed (pip install -e ".[report]")')
    else:
        out["aggregate"] = aggregate_table(groups, args.bootstrap_reps, args.bootstrap_seed)
    out["all_configs"] = all_configs_table(groups)
    out["runs"] = runs_table(groups)
    return {k: v for k, v in out.items() if v is not None}


def main(args: ReportArgs) -> dict[str, str]:
    """Write the tables, figures and report.md; returns the tables by name."""
    runs_dir = Path(args.runs or args.runs_dir or "runs")
    if args.window is not None and args.window <= 0:
        raise SystemExit(f"error: --window must be a positive number of steps, got {args.window}")
    runs = load_runs(runs_dir, args.window)
    if not runs:
        raise SystemExit(f"error: no finished runs (summary.json + config.json) under {runs_dir}")
    try:
        groups = group_runs(runs)
    except ValueError as e:
        raise SystemExit(f"error: {e}") from None
    out = Path(args.out)
    (out / "tables").mkdir(parents=True, exist_ok=True)
    written = tables(groups, args)
    for name, text in written.items():
        (out / "tables" / f"{name}.md").write_text(f"# {TITLES[name]}\n\n{text}", encoding="utf-8")
    figure_paths: list[Path] = []
    if args.figures:
        from rc_agents import figures

        figure_paths = figures.draw_all(groups, out / "figures")
    doc = ["# Results\n", f"{len(runs)} runs in {len(groups)} configurations.\n"]
    for name in TABLES:
        if name in written:
            doc.append(f"## {TITLES[name]}\n\n{written[name]}")
    if figure_paths:
        doc.append("## Figures\n")
        doc += [f"![{p.stem}](figures/{p.name})\n" for p in figure_paths]
    (out / "report.md").write_text("\n".join(doc), encoding="utf-8")
    print(f"{len(runs)} runs in {len(groups)} configurations from {runs_dir}")
    print(f"wrote {out / 'report.md'}, tables: {', '.join(written)}")
    if figure_paths:
        print(f"figures: {', '.join(p.name for p in figure_paths)}")
    return written


if __name__ == "__main__":
    main(tyro.cli(ReportArgs))
