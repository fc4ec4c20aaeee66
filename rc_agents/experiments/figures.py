"""The report's figures (matplotlib without pyplot, so no global backend is touched).

- ``scatter_<algo>_<family>.png``: the paper's Fig. 1 a), RC against the baseline per task, one
  panel per training ``w_c``, normalised return at the report weight (raw where undefined);
- ``curves_<algo>_<task>[__<settings>].png``: training curves, one panel per ``w_c``, one line per
  variant (baseline, RC, static switches, resets): the median over seeds with the interquartile
  band of the report-weight episode return as a running mean over the summary window (50k steps),
  and each seed's switch step as a dashed line;
- ``terms_<algo>_<task>[__<settings>].png``: the mechanism behind the curves, a row per ``w_c``:
  the base return r_b and the constraint return r_c (before ``w_c``) of every seed of the baseline
  and of RC, as running means over the summary window, each RC seed's switch step dashed (a
  variant has the same colour in the curves, terms and switch figures, its seeds shades of it);
- ``switch_<algo>_<task>[__<settings>].png``: the auto switch rule at work, a panel per ``w_c``: the
  fit loss J_{pi,Q} of every auto-switch seed per iteration, its threshold Gamma_CR and switch step;
- ``robot.png``, ``highway.png``, ``pusht.png``: a task family's return, r_b, r_c and success
  rate over ``w_c``, mean ± std (a point per variant where the runs have one ``w_c``);
- ``subsets_<algo>_<task>[__<settings>].png``: where runs never switch (trained on one base-reward
  subset throughout, ``TD3 on r_gpv``), the success rate and r_b over training of each subset
  beside the baseline on the full reward (the paper's "Mobile robot base reward" appendix).
"""

from __future__ import annotations

import math
import re
import textwrap
from collections import defaultdict
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure

from rc_agents.curriculum import RELATIVE_RULES
from rc_agents.experiments.grouping import (
    ALGO_NAMES,
    FAMILY_METRICS,
    FAMILY_TITLES,
    Group,
    Labels,
    Run,
    comparisons,
    family_name,
    partitions,
    variant_order,
)

CURVE_POINTS = 200
"""points of a training curve."""
CURVE_LEGEND = "variant (seeds): median, IQR\ndashed: switch steps"


def running_mean(
    steps: np.ndarray, values: np.ndarray, grid: np.ndarray, window: float
) -> np.ndarray:
    """Mean of the ``values`` whose ``steps`` lie in ``(g - window, g]`` for each ``g`` of
    ``grid``; NaN where there are none. ``steps`` must be sorted."""
    sums = np.concatenate([[0.0], np.cumsum(values, dtype=np.float64)])
    hi = np.searchsorted(steps, grid, side="right")
    lo = np.searchsorted(steps, grid - window, side="right")
    count = hi - lo
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, (sums[hi] - sums[lo]) / np.maximum(count, 1), np.nan)


@dataclass(frozen=True)
class Curve:
    """Median and interquartile band over seeds of one group's running-mean return."""

    steps: np.ndarray
    median: np.ndarray
    q25: np.ndarray
    q75: np.ndarray
    switches: tuple[float, ...]


def curve(
    group: Group, metric: str | Callable[[Run, dict], float | None] = "return_report"
) -> Curve | None:
    """The training curve of ``group`` from its runs' episode records (None without any):
    ``metric`` is an episode key or a function of (run, episode record).

    The grid spans the budget; points where a seed has no episode in the window are left out.
    """
    total = group.settings.get("total_timesteps")
    window = float(group.settings.get("summary_window", 50_000))
    per_seed = []
    for run in group.runs:
        value = metric if callable(metric) else (lambda _, e: e.get(metric))
        points = [(e["step"], value(run, e)) for e in run.metrics("episode")]
        points = [(step, v) for step, v in points if v is not None]
        if points:
            steps, values = zip(*points, strict=True)
            per_seed.append((np.array(steps, dtype=np.float64), np.array(values, dtype=np.float64)))
    if not per_seed:
        return None
    end = float(total) if total else max(s[-1] for s, _ in per_seed)
    grid = np.linspace(end / CURVE_POINTS, end, CURVE_POINTS)
    order = [np.argsort(s, kind="stable") for s, _ in per_seed]
    means = np.array(
        [running_mean(s[o], v[o], grid, window) for (s, v), o in zip(per_seed, order, strict=True)]
    )
    keep = np.all(np.isfinite(means), axis=0)
    if not keep.any():
        return None
    means = means[:, keep]
    return Curve(
        steps=grid[keep],
        median=np.median(means, axis=0),
        q25=np.percentile(means, 25, axis=0),
        q75=np.percentile(means, 75, axis=0),
        switches=tuple(group.switch_steps()),
    )


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.=-]+", "_", text).strip("_")


def _suptitle(fig: Figure, text: str, fontsize: float = 12) -> None:
    """The figure's title, wrapped to its width (a long settings label would be cut off)."""
    chars = max(20, int(fig.get_figwidth() * 72 / (0.6 * fontsize)))
    fig.suptitle(textwrap.fill(text, chars, break_on_hyphens=False), fontsize=fontsize)


def _save(fig: Figure, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def _grid(n: int, width: float = 4.2, height: float = 3.2, cols: int = 3) -> tuple[Figure, list]:
    cols = min(n, cols)
    rows = -(-n // cols)
    fig = Figure(figsize=(width * cols, height * rows))
    axes = fig.subplots(rows, cols, squeeze=False).ravel().tolist()
    for ax in axes[n:]:
        ax.set_visible(False)
    return fig, axes[:n]


def scatter_figures(groups: list[Group], out_dir: Path) -> list[Path]:
    """Fig. 1 a) per (algo, family): RC against the baseline, a point per task, a panel per w_c
    that 2+ tasks were run at (none such: no figure)."""
    sets: dict[tuple, list] = defaultdict(list)
    for c in comparisons(groups):
        if c.baseline is not None and c.rc is not None:
            sets[(c.algo, family_name(c.family))].append(c)
    paths = []
    for (algo, family), comps in sorted(sets.items()):
        w_cs = [
            w
            for w in sorted({c.w_c for c in comps})
            if len({c.task for c in comps if c.w_c == w}) >= 2
        ]
        if not w_cs:
            continue
        comps = [c for c in comps if c.w_c in w_cs]
        normalised = all(g.normalised() is not None for c in comps for g in (c.baseline, c.rc))
        fig, axes = _grid(len(w_cs), width=4.4, height=4.2)
        base_name, rc_name = ALGO_NAMES.get(algo, ("baseline", algo))
        what = "normalised return" if normalised else "return (raw: no normalisation defined)"
        for ax, w in zip(axes, w_cs, strict=True):
            points = []
            for c in (c for c in comps if c.w_c == w):
                xy = []
                for g in (c.baseline, c.rc):
                    norm = g.normalised()
                    stat = g.stat(norm if normalised and norm else "return_report_last")
                    xy.append(np.nan if stat is None else stat.mean)
                points.append((c.row, *xy))
            xs = np.array([p[1] for p in points])
            ys = np.array([p[2] for p in points])
            ax.scatter(xs, ys, marker="x", color="C3")
            for label, x, y in points:
                ax.annotate(label, (x, y), fontsize=6, xytext=(3, 3), textcoords="offset points")
            finite = np.concatenate([xs, ys])
            finite = finite[np.isfinite(finite)]
            lo, hi = (0.0, 1.0) if normalised or not finite.size else (np.inf, -np.inf)
            if finite.size:
                lo, hi = min(lo, finite.min()), max(hi, finite.max())
            pad = 0.05 * (hi - lo or 1.0)
            ax.plot([lo - pad, hi + pad], [lo - pad, hi + pad], color="0.5", lw=1, ls="--")
            ax.set_xlim(lo - pad, hi + pad)
            ax.set_ylim(lo - pad, hi + pad)
            ax.set_aspect("equal")
            ax.set_title(f"w_c = {w:g}", fontsize=10)
            ax.set_xlabel(f"{base_name}: {what}", fontsize=8)
            ax.set_ylabel(f"{rc_name}: {what}", fontsize=8)
            ax.grid(alpha=0.3)
        _suptitle(fig, f"{rc_name} vs {base_name} ({family}), report weight, last-window mean")
        paths.append(_save(fig, out_dir / f"scatter_{algo}_{family}.png"))
    return paths


def task_sets(
    groups: list[Group], keep: Callable[[Group], bool] = lambda g: True
) -> Iterator[tuple[str, Labels, str, list[Group]]]:
    """The figure sets of the per-task figures: ``(algo, labels, settings, groups)`` per
    (algo, family) partition and (task, differing settings), of the groups ``keep`` accepts."""
    for (algo, _), labels in partitions(groups).items():
        sets: dict[tuple[str, str], list[Group]] = defaultdict(list)
        for g in labels.groups:
            if keep(g):
                sets[(g.env_id, labels.context(g))].append(g)
        for (_, context), members in sorted(sets.items(), key=lambda kv: kv[0]):
            yield algo, labels, context, members


def _task_title(algo: str, task: str, context: str) -> str:
    return f"{algo} {task}" + (f" ({context})" if context else "")


def _task_path(out_dir: Path, kind: str, algo: str, task: str, context: str) -> Path:
    name = f"{kind}_{algo}_{task}" + (f"__{_slug(context)}" if context else "")
    return out_dir / f"{_slug(name)}.png"


SEED_SHADES = (0.0, 0.45, -0.35, 0.7)
"""how the seeds of a variant shade its colour: towards white (> 0) or black (< 0)."""


def variant_colours(labels: Labels, env_id: str, context: str) -> dict[str, str]:
    """One colour per variant of a task and settings, the same in its curves, terms and switch
    figures: the variants in the report's order (baseline, auto, static; resets after)."""
    members = [g for g in labels.groups if g.env_id == env_id and labels.context(g) == context]
    names: list[str] = []
    for g in sorted(members, key=lambda g: (variant_order(g), labels.variant(g))):
        if labels.variant(g) not in names:
            names.append(labels.variant(g))
    return {name: f"C{i % 10}" for i, name in enumerate(names)}


def seed_colour(colour: str, position: int) -> tuple[float, float, float]:
    """The colour of a variant's ``position``-th seed: the variant's, shaded (``SEED_SHADES``)."""
    mix = SEED_SHADES[position % len(SEED_SHADES)]
    target = 1.0 if mix > 0 else 0.0
    r, g, b = to_rgb(colour)
    return tuple(c + (target - c) * abs(mix) for c in (r, g, b))  # type: ignore[return-value]


def curve_figures(groups: list[Group], out_dir: Path) -> list[Path]:
    """Training curves per (algo, task, settings): panels per w_c, a line per variant."""
    paths = []
    for algo, labels, context, members in task_sets(groups):
        curves = {id(g): curve(g) for g in members}
        w_cs = sorted({g.w_c for g in members if curves[id(g)] is not None})
        if not w_cs:
            continue
        fig, axes = _grid(len(w_cs))
        task = members[0].task
        colours = variant_colours(labels, members[0].env_id, context)
        for ax, w in zip(axes, w_cs, strict=True):
            panel = sorted(
                (g for g in members if g.w_c == w and curves[id(g)] is not None),
                key=lambda g: (variant_order(g), labels.variant(g)),
            )
            for g in panel:
                c, color = curves[id(g)], colours[labels.variant(g)]
                assert c is not None
                label = f"{labels.variant(g)} ({len(g.runs)})"
                k = c.steps / 1000
                ax.plot(k, c.median, color=color, lw=1.3, label=label)
                ax.fill_between(k, c.q25, c.q75, color=color, alpha=0.2, lw=0)
                for s in c.switches:
                    ax.axvline(s / 1000, color=color, ls="--", lw=0.8, alpha=0.7)
            ax.set_title(f"w_c = {w:g}", fontsize=10)
            ax.set_xlabel("env steps [k]", fontsize=8)
            ax.set_ylabel("return at report w_c, running mean", fontsize=8)
            ax.legend(fontsize=6, title=CURVE_LEGEND, title_fontsize=6)
            ax.grid(alpha=0.3)
        _suptitle(fig, _task_title(algo, task, context), fontsize=10)
        paths.append(_save(fig, _task_path(out_dir, "curves", algo, task, context)))
    return paths


TERM_PANELS = (("r_b: base return", "base"), ("r_c: constraint return (before w_c)", "constraint"))
"""(panel title, spec group) of the term figures."""


def seed_curves(
    run: Run, weight_sets: list[dict[str, float]], window: float
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per ``weights`` of ``weight_sets``: ``sum_k weights[k] * term_k`` per episode of ``run`` as a
    running mean over ``window`` steps on a grid over its budget, as (steps, values) with the grid
    points without episodes left out. The run's episodes are read once for all sets."""
    episodes = sorted(run.metrics("episode"), key=lambda e: e["step"])
    if not episodes:
        return [(np.empty(0), np.empty(0)) for _ in weight_sets]
    steps = np.array([e["step"] for e in episodes], dtype=np.float64)
    end = float(run.settings.get("total_timesteps") or steps[-1])
    grid = np.linspace(end / CURVE_POINTS, end, CURVE_POINTS)
    curves = []
    for weights in weight_sets:
        values = np.array(
            [
                math.fsum(w * e.get(f"term/{k}", np.nan) for k, w in weights.items())
                for e in episodes
            ]
        )
        mean = running_mean(steps, values, grid, window)
        keep = np.isfinite(mean)
        curves.append((grid[keep], mean[keep]))
    return curves


def term_figures(groups: list[Group], out_dir: Path) -> list[Path]:
    """Per (algo, task, settings) with a baseline or an RC group whose spec names its base and
    constraint terms: r_b and r_c per seed over training, a row of two panels per ``w_c``."""
    paths = []

    def keep(g: Group) -> bool:
        return (g.is_baseline or g.is_rc) and bool(g.spec.get("base") and g.spec.get("constraint"))

    for algo, labels, context, members in task_sets(groups, keep):
        w_cs = sorted({g.w_c for g in members})
        cols = len(TERM_PANELS)
        fig, axes = _grid(cols * len(w_cs), width=4.6, cols=cols)
        task = members[0].task
        colours = variant_colours(labels, members[0].env_id, context)
        for row, w in enumerate(w_cs):
            row_axes = axes[row * cols : (row + 1) * cols]
            runs = [
                (g, position, run)
                for g in sorted((g for g in members if g.w_c == w), key=variant_order)
                for position, run in enumerate(g.runs)  # group_runs orders them by seed
            ]
            for g, position, run in runs:
                window = float(g.settings.get("summary_window", 50_000))
                weight_sets = [g.spec[group_name] for _, group_name in TERM_PANELS]
                c = seed_colour(colours[labels.variant(g)], position)
                switch = run.summary.get("switch_step")
                for ax, (steps, values) in zip(
                    row_axes, seed_curves(run, weight_sets, window), strict=True
                ):
                    ax.plot(
                        steps / 1000,
                        values,
                        color=c,
                        lw=1.1,
                        label=f"{labels.variant(g)} s{run.seed}",
                    )
                    if switch is not None:
                        ax.axvline(switch / 1000, color=c, ls="--", lw=0.8, alpha=0.8)
            for ax, (title, _) in zip(row_axes, TERM_PANELS, strict=True):
                ax.set_title(f"{title}, w_c = {w:g}", fontsize=9)
                ax.set_xlabel("env steps [k]", fontsize=8)
                ax.grid(alpha=0.3)
            row_axes[0].set_ylabel("per episode, running mean", fontsize=8)
            row_axes[0].legend(
                fontsize=6, title="variant, seed\ndashed: switch step", title_fontsize=6
            )
        what = _task_title(algo, task, context)
        _suptitle(fig, f"{what}: the reward's two parts per seed", fontsize=10)
        paths.append(_save(fig, _task_path(out_dir, "terms", algo, task, context)))
    return paths


def threshold_curve(run: Run) -> tuple[np.ndarray, np.ndarray]:
    """The Gamma of each check of ``run`` where it logged one that varies (scale-free, headroom):
    (steps, values) up to its switch; empty for a constant Gamma (drawn as a line) or none."""
    if run.settings.get("switch_rule") not in RELATIVE_RULES:
        return np.empty(0), np.empty(0)
    points = []
    for r in run.metrics("iteration"):
        if r.get("threshold") is not None:
            points.append((r["step"], r["threshold"]))
        if r.get("switch_step") is not None:
            break
    if not points:
        return np.empty(0), np.empty(0)
    steps, values = zip(*points, strict=True)
    return np.array(steps, dtype=np.float64), np.array(values, dtype=np.float64)


def fit_loss_curve(run: Run) -> tuple[np.ndarray, np.ndarray]:
    """The fit loss ``J_{pi,Q}`` the switch rule checks, per iteration of ``run``: (steps, values),
    the warm-up's iterations without actor updates left out."""
    points = [(r["step"], r["fit_loss"]) for r in run.metrics("iteration")]
    points = sorted((s, v) for s, v in points if v is not None)
    if not points:
        return np.empty(0), np.empty(0)
    steps, values = zip(*points, strict=True)
    return np.array(steps, dtype=np.float64), np.array(values, dtype=np.float64)


def switch_figures(groups: list[Group], out_dir: Path) -> list[Path]:
    """Per (algo, task, settings) with auto-switch groups: the fit loss of every seed against its
    threshold Gamma_CR, each seed's switch step dashed, a panel per ``w_c`` (Sec. III-C)."""
    paths = []
    for algo, labels, context, members in task_sets(groups, lambda g: g.curriculum == "auto"):
        curves = {id(r): fit_loss_curve(r) for g in members for r in g.runs}
        w_cs = sorted({g.w_c for g in members})
        fig, axes = _grid(len(w_cs), width=4.6)
        task = members[0].task
        colours = variant_colours(labels, members[0].env_id, context)
        for ax, w in zip(axes, w_cs, strict=True):
            panel = sorted(
                (g for g in members if g.w_c == w),
                key=lambda g: (variant_order(g), labels.variant(g)),
            )
            runs = [(g, position, run) for g in panel for position, run in enumerate(g.runs)]
            legend = "variant, seed\ndashed: switch step"
            for g, position, run in runs:
                steps, values = curves[id(run)]
                c = seed_colour(colours[labels.variant(g)], position)
                label = f"{labels.variant(g)} s{run.seed}"
                ax.plot(steps / 1000, values, color=c, lw=1.0, label=label)
                t_steps, t_values = threshold_curve(run)
                if t_steps.size:
                    ax.plot(t_steps / 1000, t_values, color=c, ls=":", lw=0.9)
                    legend = "variant, seed\ndashed: switch step\ndotted: its relative Γ"
                if run.summary.get("switch_step") is not None:
                    ax.axvline(run.summary["switch_step"] / 1000, color=c, ls="--", lw=0.8)
            rules = {
                (g.settings.get("switch_threshold"), g.settings.get("switch_patience"))
                for g in panel
            }
            for threshold, patience in sorted(r for r in rules if r[0] is not None):
                label = f"Γ = {threshold:g}, m = {patience}"
                ax.axhline(threshold, color="k", ls=":", lw=1.0, label=label)
            ax.set_title(f"w_c = {w:g}", fontsize=10)
            ax.set_xlabel("env steps [k]", fontsize=8)
            ax.set_ylabel("fit loss J_π,Q, per iteration", fontsize=8)
            ax.legend(fontsize=6, title=legend, title_fontsize=6)
            ax.grid(alpha=0.3)
        what = _task_title(algo, task, context)
        _suptitle(fig, f"{what}: the switch rule's fit loss", fontsize=10)
        paths.append(_save(fig, _task_path(out_dir, "switch", algo, task, context)))
    return paths


def family_lines(groups: list[Group], family: str) -> dict[tuple, list[Group]]:
    """The lines of a family figure: its groups by (not the baseline, algo, line label), the
    label naming the variant, the task where the family has several and the differing settings."""
    lines: dict[tuple, list[Group]] = defaultdict(list)
    for (_, fam), labels in partitions(groups).items():
        if fam != family:
            continue
        tasks = {g.task for g in labels.groups}
        for g in labels.groups:
            extra = [g.task] if len(tasks) > 1 else []  # highway and racetrack: a line each
            extra += [labels.context(g)] if labels.context(g) else []
            name = labels.variant(g) + (f" ({', '.join(extra)})" if extra else "")
            lines[(variant_order(g)[0] > 0, g.algo, name)].append(g)
    return lines


def family_figures(groups: list[Group], out_dir: Path) -> list[Path]:
    """Per task family outside DM Control (the paper's robot figure): a panel per metric, a line
    per algo, variant (and task, where a family has several) over the training w_c;
    ``<family>.png``."""
    paths = []
    for family, title in FAMILY_TITLES.items():
        lines = family_lines(groups, family)
        if not lines:
            continue
        w_cs = sorted({g.w_c for members in lines.values() for g in members})
        fig, axes = _grid(len(FAMILY_METRICS), width=4.0, height=3.3, cols=4)
        for ax, (metric_title, metric, _) in zip(axes, FAMILY_METRICS, strict=True):
            for i, key in enumerate(sorted(lines)):
                stats = [(g.w_c, g.stat(metric)) for g in sorted(lines[key], key=lambda g: g.w_c)]
                points = [(w, s.mean, s.std) for w, s in stats if s is not None]
                if not points:
                    continue
                w, mean, std = zip(*points, strict=True)
                n = "/".join(sorted({str(s.n) for _, s in stats if s is not None}))
                # one training w_c: a point per variant beside the others, not a line over w_c
                x = [i] if len(w_cs) == 1 else w
                ax.errorbar(
                    x, mean, yerr=std, marker="o", ms=4, capsize=3, color=f"C{i % 10}",
                    ls="none" if len(w_cs) == 1 else "-", label=f"{key[-1]} (n={n})",
                )  # fmt: skip
            ax.set_title(metric_title, fontsize=10)
            if len(w_cs) == 1:
                ax.set_xticks(range(len(lines)), [""] * len(lines))
                ax.set_xlabel(f"variant (training w_c = {w_cs[0]:g}; see the legend)", fontsize=8)
                ax.set_xlim(-0.7, len(lines) - 0.3)
            else:
                ax.set_xlabel("training w_c", fontsize=8)
            ax.grid(alpha=0.3)
        axes[0].legend(fontsize=7)
        _suptitle(fig, f"{title}: last-window means, mean ± std over seeds")
        paths.append(_save(fig, out_dir / f"{family}.png"))
    return paths


def episode_base_return(run: Run, episode: dict) -> float | None:
    """r_b of one episode record: the base group alone at its weights (the same for every
    ``base_terms`` subset, whose episode ``return_base`` includes the subset)."""
    weights = run.spec.get("base", {})
    values = [episode.get(f"term/{k}") for k in weights]
    if not weights or any(v is None for v in values):
        return None
    return math.fsum(w * v for w, v in zip(weights.values(), values, strict=True))


SUBSET_PANELS = (
    ("success rate", "is_success"),
    ("r_b: base return", episode_base_return),
)
"""(panel title, episode metric) of the base-subset figures."""


def subset_figures(groups: list[Group], out_dir: Path) -> list[Path]:
    """The paper's "Mobile robot base reward" experiment, per (algo, task, settings, w_c) with a
    run that never switches (``TD3 on r_gp``, ``on r_gpv``, ...): the success rate and r_b over
    training of each base subset beside the baseline on the full reward;
    ``subsets_<algo>_<task>[__<settings>].png``."""
    paths = []
    for algo, labels, context, members in task_sets(groups):
        never = [g for g in members if g.never_switches]
        if not never:
            continue
        shown = sorted(
            [g for g in members if g.is_baseline and g.w_c in {n.w_c for n in never}] + never,
            key=lambda g: (g.w_c, variant_order(g), labels.variant(g)),
        )
        fig, axes = _grid(len(SUBSET_PANELS), cols=2)
        for ax, (title, metric) in zip(axes, SUBSET_PANELS, strict=True):
            for i, g in enumerate(shown):
                c = curve(g, metric)
                if c is None:
                    continue
                name = "full reward" if g.is_baseline else labels.variant(g).rsplit(" on ", 1)[1]
                label = f"{name}, w_c {g.w_c:g} ({len(g.runs)})"
                k, color = c.steps / 1000, f"C{i % 10}"
                ax.plot(k, c.median, color=color, lw=1.3, label=label)
                ax.fill_between(k, c.q25, c.q75, color=color, alpha=0.2, lw=0)
            ax.set_title(title, fontsize=10)
            ax.set_xlabel("env steps [k]", fontsize=8)
            ax.grid(alpha=0.3)
        axes[0].legend(fontsize=6, title="trained on (seeds): median, IQR", title_fontsize=6)
        task = members[0].task
        _suptitle(fig, f"{_task_title(algo, task, context)}: base-reward subsets, running means")
        paths.append(_save(fig, _task_path(out_dir, "subsets", algo, task, context)))
    return paths


def draw_all(groups: list[Group], out_dir: Path) -> list[Path]:
    """Every figure the runs have data for; returns their paths."""
    return (
        scatter_figures(groups, out_dir)
        + curve_figures(groups, out_dir)
        + term_figures(groups, out_dir)
        + switch_figures(groups, out_dir)
        + family_figures(groups, out_dir)
        + subset_figures(groups, out_dir)
    )
