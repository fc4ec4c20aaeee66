"""Finished runs loaded from their folders, grouped into configurations and labelled.

A run directory with ``config.json`` and ``summary.json`` (``metrics.jsonl`` or ``metrics.jsonl.gz``
for the training curves) is one ``Run``. Runs are grouped by every flag except the seed and the
flags that cannot change results (``IGNORED_KEYS``), so runs that differ in anything else (a static
switch step, a budget, ``env_kwargs``) are never averaged together: one ``Group`` per configuration.
``Labels`` name the groups of an algorithm and family by the settings that tell them apart, and
``comparisons`` pairs each baseline with its RC. The tables (``rc_agents.experiments.tables``), the
aggregate statistics (``aggregate``) and the figures (``figures``) all read runs through this module.
"""

from __future__ import annotations

import functools
import inspect
import json
import math
from collections import defaultdict
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from rc_agents.experiments import scores
from rc_agents.runlog import read_metrics, window_summary

IGNORED_KEYS = frozenset(
    {"seed", "run_name", "runs_dir", "resume", "progress", "torch_threads", "device", "compile"}
    | {"eval_every", "eval_episodes", "checkpoint_every", "code_version"}
    | {"print_every", "metrics_format", "platform", "resumed_on", "notes"}
    | {"keep_checkpoints", "branch_from", "branched_from"}
)
"""config keys that cannot change the training data or are per-run by nature (a branch is the
run its flags give from scratch: ``rc_agents.branch``)."""
DERIVED_KEYS = frozenset(
    {"algo", "reward_family", "reward_spec", "obs_dim", "action_dim"}
    | {"switch_margin", "fit_loss_floor", "base_value_range", "episode_steps"}
)
"""config keys that follow from the env flags (``algo`` is kept separately)."""
CURRICULUM_KEYS = ("curriculum", "switch_step", "reset_on_switch", "env_kwargs.base_terms")
"""flags that the variant label of a group (baseline, RC, static switch, reset, the base-reward
subset a never-switching run trains on) describes."""
RC_KEYS = ("switch_rule", "switch_threshold", "switch_fraction", "switch_patience")
"""flags of the auto switch's rule; shown in the variant label where they vary."""
AUTO_KEYS = (*RC_KEYS, "switch_deadline")
"""flags of the auto switch only (a deadline is labelled as one of the phases)."""
TRANSITION_KEYS = ("transition", "ramp_steps")
"""flags of how phase 1 begins; shown in the variant label where they vary."""
BEFORE_TRANSITIONS = {"transition": "hard", "ramp_steps": None}
"""The transition settings of a run from before they existed: the paper's hard switch."""
CRITIC_KEYS = ("critic", "head_loss")
"""flags of the critic's value heads; a decomposed critic is shown in the variant label."""
BEFORE_CRITICS = {"critic": "scalar"}
"""The critic of a run from before the decomposed critic existed: the paper's scalar one."""
UNUSED = {
    "off": (*AUTO_KEYS, "switch_step", "reset_on_switch", *TRANSITION_KEYS),
    "auto": ("switch_step",),
    "static": AUTO_KEYS,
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
    """``rc_envs/finger-spin-v0`` -> ``finger-spin`` (the paper's task names);
    ``my_envs:PendulumTerms-v0`` -> ``PendulumTerms`` (a ``module:ID`` without its module)."""
    name = env_id.rsplit(":", 1)[-1].rsplit("/", 1)[-1]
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
    # Runs from before the switch rules, transitions and deadline used the paper rule, a hard
    # switch and no deadline.
    for key, value in {**BEFORE_TRANSITIONS, **BEFORE_CRITICS}.items():
        settings.setdefault(key, value)
    if settings["critic"] == "scalar":  # the head loss weighs the heads of a decomposed critic
        settings.pop("head_loss", None)
    if settings.get("curriculum") == "auto":  # each rule's parameters: only the rule's own
        settings.setdefault("switch_deadline", None)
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
    runs = with_env_defaults([load_run(p) for p in paths if (p / "config.json").exists()])
    return runs if window is None else [rewindowed(run, window) for run in runs]


def with_env_defaults(runs: list[Run]) -> list[Run]:
    """Each run with the constructor default of every ``env_kwargs`` key that another run of the
    same env gives: a run without ``--env-kwargs base_terms=gp`` trained on the same env as one
    with it, and is grouped and labelled with it."""
    given: dict[str, set[str]] = defaultdict(set)
    for run in runs:
        env_id = str(run.settings.get("env_id"))
        given[env_id] |= {k for k in run.settings if k.startswith("env_kwargs.")}
    out = []
    for run in runs:
        env_id = str(run.settings.get("env_id"))
        missing = {k.split(".", 1)[1] for k in given[env_id] if k not in run.settings}
        defaults = env_kwarg_defaults(env_id) if missing else {}
        filled = {f"env_kwargs.{k}": defaults[k] for k in sorted(missing) if k in defaults}
        out.append(replace(run, settings={**run.settings, **filled}) if filled else run)
    return out


@functools.cache
def env_kwarg_defaults(env_id: str) -> dict[str, Any]:
    """The keyword defaults of a registered env's constructor, with its registered kwargs on top
    (empty for an ID that is not registered here)."""
    import gymnasium as gym

    import rc_envs  # noqa: F401 (registers the suite)

    try:
        spec = gym.spec(env_id)
        creator = gym.envs.registration.load_env_creator(spec.entry_point)
    except (gym.error.Error, ImportError, AttributeError, ValueError):
        return {}
    parameters = inspect.signature(creator).parameters.values()
    defaults = {p.name: p.default for p in parameters if p.default is not inspect.Parameter.empty}
    return {**defaults, **spec.kwargs}


def _key(value: Any) -> str:
    return json.dumps(value, sort_keys=True)


@dataclass(frozen=True)
class Stat:
    """Mean and sample standard deviation (``n − 1``; 0 for one value) of ``n`` values, and the
    values where they are known (not for the paper's cells)."""

    mean: float
    std: float
    n: int
    values: tuple[float, ...] = field(default=(), compare=False, repr=False)

    @classmethod
    def of(cls, values: Iterable[float]) -> Stat | None:
        """The statistic of the values, None if there are none."""
        v = [float(x) for x in values]
        if not v:
            return None
        mean = math.fsum(v) / len(v)
        var = math.fsum((x - mean) ** 2 for x in v) / (len(v) - 1) if len(v) > 1 else 0.0
        return cls(mean, math.sqrt(var), len(v), tuple(v))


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
    def never_switches(self) -> bool:
        """A static switch beyond the budget: trained on the base reward (subset) throughout."""
        s = self.settings
        return self.curriculum == "static" and _never(
            s.get("switch_step"), s.get("total_timesteps")
        )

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

    def deadline_switches(self) -> int:
        """How many runs switched at their ``--switch-deadline``, not by their rule."""
        return sum(r.summary.get("switch_cause") == "deadline" for r in self.runs)

    def normalised(self) -> Callable[[Run], float | None] | None:
        """Run -> normalised ``return_report_last`` (see ``rc_agents.experiments.scores``), None if undefined.

        The episode length is the family's, or the env's ``time_limit`` kwarg, or the time limit
        the run recorded (config.json ``episode_steps``), cut by a ``max_episode_steps`` kwarg
        (``gym.make``'s truncation) where that is shorter. The term
        bounds are the spec record's, or, in a record from before it held them, the env's
        registered spec's."""
        config = json.loads((self.runs[0].path / "config.json").read_text(encoding="utf-8"))
        limits = (
            self.settings.get("env_kwargs.time_limit")
            or scores.EPISODE_STEPS.get(str(self.family))
            or config.get("episode_steps"),
            self.settings.get("env_kwargs.max_episode_steps"),
        )
        known = [int(x) for x in limits if x is not None]
        if not known or not self.spec:
            return None
        term_bounds = scores.recorded_bounds(self.spec)
        if term_bounds is None:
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


def family_name(family: str | None) -> str:
    """How tables and figure names call a family: its name, ``other`` for envs without one."""
    return family or "other"


def show_value(value: Any) -> str:
    return value if isinstance(value, str) else json.dumps(value, sort_keys=True)


def k_steps(step: float) -> str:
    """A step count in thousands: ``12500`` -> ``12.5k``, ``-10000`` -> ``−10k``."""
    return f"{step / 1000:g}k".replace("-", "−")


@dataclass
class Labels:
    """Labels of the groups of one (algo, family): which settings tell them apart.

    ``context`` names the differing flags outside the curriculum (budget, env kwargs, ...),
    ``variant`` the curriculum: baseline, RC, static switch, reset, and differing switch rules.
    A setting differs where two groups of one task (``env_id``) hold different values: tasks
    trained with budgets or schedules of their own are not labelled by them.
    """

    groups: list[Group]
    varying: list[str] = field(init=False)

    def __post_init__(self) -> None:
        keys = sorted({k for g in self.groups for k in g.settings} - {"env_id", "w_c"})
        tasks = defaultdict(list)
        for g in self.groups:
            tasks[g.env_id].append(g)
        self.varying = []
        for key in keys:
            for groups in tasks.values():
                users = [g for g in groups if key not in UNUSED.get(g.curriculum, ())]
                if len({_key(g.settings.get(key, MISSING)) for g in users}) > 1:
                    self.varying.append(key)
                    break

    def _label(self, group: Group, keys: Iterable[str]) -> str:
        return ", ".join(
            f"{k}={show_value(group.settings.get(k, MISSING))}"
            for k in keys
            if k in self.varying and k not in UNUSED.get(group.curriculum, ())
        )

    def context(self, group: Group) -> str:
        """The differing flags outside the curriculum, e.g. ``total_timesteps=500000``."""
        skip = set(CURRICULUM_KEYS) | set(AUTO_KEYS) | set(TRANSITION_KEYS) | set(CRITIC_KEYS)
        return self._label(group, [k for k in self.varying if k not in skip])

    def switch_rule(self, group: Group) -> str:
        """The differing flags of the auto switch that the group's rule has, e.g.
        ``switch_threshold=-30.0`` or ``switch_rule=scale-free, switch_fraction=0.05``."""
        return self._label(group, [k for k in RC_KEYS if k in group.settings])

    def phases(self, group: Group) -> list[str]:
        """How the group's phases differ from the paper's: ``base r_gpv`` (phase 0 on another
        subset than the env's default), ``deadline T/2`` (an auto switch at the latest there),
        ``ramp 100k`` (a ramped transition), ``decomposed critic`` (one value head per term)."""
        s, out = group.settings, []
        subset = s.get("env_kwargs.base_terms")
        default = env_kwarg_defaults(group.env_id).get("base_terms")
        if (
            "env_kwargs.base_terms" in self.varying
            and isinstance(subset, str)
            and subset != default
        ):
            out.append(f"base r_{subset}")
        if s.get("switch_deadline") is not None and group.curriculum == "auto":
            out.append(f"deadline {_fraction(s['switch_deadline'], s.get('total_timesteps'))}")
        if s.get("transition", "hard") == "ramp":
            out.append(f"ramp {_fraction(s.get('ramp_steps'), None)}")
        if s.get("critic", "scalar") != "scalar":
            loss = s.get("head_loss")
            out.append(
                "decomposed critic"
                + (", separate layers" if s["critic"] == "decomposed-separate" else "")
                + (f", head loss {loss}" if loss != "sum" else "")
            )
        return out

    def qualifier(self, group: Group) -> str:
        """The context, the phases and the switch rule where they differ, ``; ``-joined (empty
        for a group with the shared settings and the paper's phases), e.g. ``ramp 100k``."""
        parts = [self.context(group), *self.phases(group), self.switch_rule(group)]
        return "; ".join(x for x in parts if x)

    def row(self, group: Group) -> str:
        """The task, with its :meth:`qualifier` in brackets (``MobileRobot (ramp 100k)``)."""
        extra = self.qualifier(group)
        return f"{group.task} ({extra})" if extra else group.task

    def variant(self, group: Group) -> str:
        """``TD3``, ``RC-TD3``, ``RC-TD3 static T/8``, ``RC-TD3, reset weights``, ..."""
        base, rc = ALGO_NAMES.get(group.algo, (f"{group.algo} off", group.algo))
        s = group.settings
        if group.is_baseline:
            return base
        name = rc
        step, total = s.get("switch_step"), s.get("total_timesteps")
        if group.never_switches:
            # the switch lies beyond the budget: phase 0 throughout, on the base subset if named
            subset = s.get("env_kwargs.base_terms")
            return f"{base} on r_{subset}" if isinstance(subset, str) else f"{base} on r_b"
        if group.curriculum == "static":
            name += f" static {_fraction(step, total)}"
        elif group.curriculum != "auto":
            name += f" {group.curriculum}"
        name += "".join(f", {phase}" for phase in self.phases(group))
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
    return k_steps(step) if isinstance(step, (int, float)) else str(step)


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
