"""RewardSpec: the reward interface shared by every environment and agent.

An environment's reward is a weighted sum of named terms, ``r = r_b + w_c * r_c`` (Freitag et al., Eq. 1):

- ``r_b = sum(base[k] * term[k])`` over the *base* group (what teaches the task),
- ``r_c = sum(constraint[k] * term[k])`` over the *constraint* group (how the task should be done).

Every term belongs to exactly one group, so ``r = terms @ spec.weights(w_c)`` and
``r_b = terms @ spec.base_weights()`` for the term vector ``terms`` in ``spec.terms`` order.

A curriculum may also train its first phase on some constraint terms (the paper's base-reward
subsets, App. A): ``base_constraints`` names them. They stay in the constraint group, so ``r`` is
the same whatever the subset, and enter ``r_b`` at their full-reward weight ``w_c * constraint[k]``,
so ``r_b`` is still a sub-sum of ``r``.

Each term may declare its bounds (:class:`TermRange`): the values it takes per step, or once per
episode for a sparse bonus or a terminal penalty. They give the range of discounted returns a critic
can hold (:meth:`RewardSpec.value_range`), MO-Gymnasium's ``reward_space`` and the report's
normalised scores.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    import gymnasium as gym


def check_finite_terms(terms: Mapping[str, float]) -> None:
    """Raise ``ValueError`` naming the first term of one step's ``{name: value}`` that is NaN or
    infinite (every env checks the terms of each step it returns, so a bad one stops that step)."""
    for name, value in terms.items():
        if not math.isfinite(value):
            raise ValueError(f"reward term {name!r} is {value}: every reward term must be finite")


def check_weight(name: str, value: float) -> float:
    """Return ``value`` as a float, or raise ``ValueError`` if it is negative or not finite."""
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a non-negative finite number, got {value!r}") from None
    if not math.isfinite(value) or value < 0.0:
        raise ValueError(f"{name} must be a non-negative finite number, got {value!r}")
    return value


@dataclass(frozen=True)
class TermRange:
    """The values a reward term takes: ``[low, high]`` per step, or, with ``once``, on at most one
    step of an episode (a sparse bonus or a terminal penalty; 0 on every other step).

    Raises ``ValueError`` unless ``low`` and ``high`` are finite with ``low <= high``.
    """

    low: float
    high: float
    once: bool = False

    def __post_init__(self) -> None:
        try:
            low, high = float(self.low), float(self.high)
        except (TypeError, ValueError):
            low = high = math.nan
        if not (math.isfinite(low) and math.isfinite(high) and low <= high):
            raise ValueError(f"needs finite low <= high, got low={self.low!r}, high={self.high!r}")
        if not isinstance(self.once, bool):
            raise ValueError(f"once must be a bool, got {self.once!r}")
        object.__setattr__(self, "low", low)
        object.__setattr__(self, "high", high)


BoundsLike = TermRange | tuple[float, float] | tuple[float, float, bool]
"""A term's bounds as :class:`RewardSpec` accepts them: a TermRange, ``(low, high)`` or
``(low, high, once)``."""


def _term_range(name: str, value: BoundsLike) -> TermRange:
    """``value`` as a TermRange; ``ValueError`` naming the term if it is none."""
    if isinstance(value, TermRange):
        return value
    try:
        return TermRange(*value)
    except TypeError:
        raise ValueError(
            f"bounds of term {name!r} must be a TermRange, (low, high) or (low, high, once), "
            f"got {value!r}"
        ) from None
    except ValueError as err:
        raise ValueError(f"bounds of term {name!r}: {err}") from None


@dataclass(frozen=True, repr=False)
class RewardSpec:
    """Named reward terms, their split into base and constraint groups, and their weights.

    Args:
        terms: term names in a fixed order; term vectors and replay-buffer columns follow it.
        base: term -> weight inside ``r_b``.
        constraint: term -> weight inside ``r_c`` (before ``w_c`` is applied).
        w_c: the constraint weight this environment instance trains with.
        report_w_c: the fixed constraint weight results are reported with, so runs trained with
            different ``w_c`` compare directly.
        base_constraints: constraint terms that ``r_b`` also includes, at weight
            ``w_c * constraint[k]`` (see :meth:`with_base_terms`).
        family: the environment family (``"dmc"``, ``"robot"``, ...) that picks the agents'
            per-family defaults; ``None`` for an env of no known family.
        bounds: term -> :class:`TermRange` (or ``(low, high)`` / ``(low, high, once)``), the
            values each term takes; a term left out has undeclared bounds. Kept in ``terms``
            order; not shown in the repr.
    """

    terms: tuple[str, ...]
    base: Mapping[str, float]
    constraint: Mapping[str, float]
    w_c: float = 1.0
    report_w_c: float = 1.0
    base_constraints: tuple[str, ...] = ()
    family: str | None = None
    bounds: Mapping[str, TermRange] = field(default_factory=dict)
    _index: dict[str, int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        terms = tuple(self.terms)
        if not terms or len(set(terms)) != len(terms):
            raise ValueError(f"terms must be a non-empty tuple of unique names, got {terms!r}")
        base = {k: float(v) for k, v in self.base.items()}
        constraint = {k: float(v) for k, v in self.constraint.items()}
        both = set(base) & set(constraint)
        if both:
            raise ValueError(f"terms {sorted(both)} are in both the base and the constraint group")
        grouped = set(base) | set(constraint)
        if grouped != set(terms):
            missing, unknown = set(terms) - grouped, grouped - set(terms)
            raise ValueError(
                f"every term must be in exactly one group: ungrouped {sorted(missing)}, "
                f"unknown {sorted(unknown)}"
            )
        for name, weight in {**base, **constraint}.items():
            if not math.isfinite(weight):
                raise ValueError(f"weight of term {name!r} must be finite, got {weight!r}")
        base_constraints = tuple(self.base_constraints)
        stray = [name for name in base_constraints if name not in constraint]
        if stray:
            raise ValueError(
                f"base_constraints {stray} are not constraint terms {sorted(constraint)}"
            )
        if self.family is not None and not (isinstance(self.family, str) and self.family):
            raise ValueError(f"family must be None or a non-empty str, got {self.family!r}")
        stray = sorted(set(self.bounds) - set(terms))
        if stray:
            raise ValueError(f"bounds for unknown terms {stray}; terms: {list(terms)}")
        bounds = {
            name: _term_range(name, self.bounds[name]) for name in terms if name in self.bounds
        }
        object.__setattr__(self, "bounds", bounds)
        object.__setattr__(self, "base_constraints", base_constraints)
        object.__setattr__(self, "terms", terms)
        object.__setattr__(self, "base", base)
        object.__setattr__(self, "constraint", constraint)
        object.__setattr__(self, "w_c", check_weight("w_c", self.w_c))
        object.__setattr__(self, "report_w_c", check_weight("report_w_c", self.report_w_c))
        object.__setattr__(self, "_index", {name: i for i, name in enumerate(terms)})

    @property
    def n_terms(self) -> int:
        """Number of reward terms."""
        return len(self.terms)

    def weights(self, w_c: float | None = None) -> np.ndarray:
        """Weight vector of the full reward ``r = r_b + w_c r_c`` (``w_c`` defaults to the spec's)."""
        w_c = self.w_c if w_c is None else check_weight("w_c", w_c)
        return self._group_weights(self.base) + w_c * self.constraint_weights()

    def base_weights(self, w_c: float | None = None) -> np.ndarray:
        """Weight vector of the base reward ``r_b`` (``w_c`` defaults to the spec's).

        Zero on constraint terms, except those in ``base_constraints``, which keep their
        full-reward weight ``w_c * constraint[k]``.
        """
        weights = self._group_weights(self.base)
        if self.base_constraints:
            w_c = self.w_c if w_c is None else check_weight("w_c", w_c)
            for name in self.base_constraints:
                weights[self._index[name]] = w_c * self.constraint[name]
        return weights

    def constraint_weights(self) -> np.ndarray:
        """Weight vector of the constraint reward ``r_c`` before ``w_c`` (zero on base terms)."""
        return self._group_weights(self.constraint)

    def _group_weights(self, group: Mapping[str, float]) -> np.ndarray:
        return np.array([group.get(name, 0.0) for name in self.terms], dtype=np.float64)

    def with_w_c(self, w_c: float) -> RewardSpec:
        """A copy of this spec training with constraint weight ``w_c``."""
        return replace(self, w_c=w_c)

    def with_base_terms(self, names: tuple[str, ...] | list[str]) -> RewardSpec:
        """A copy whose base reward ``r_b`` also includes the constraint terms ``names``.

        The full reward ``r`` is unchanged at every ``w_c`` (the terms stay in the constraint
        group and keep their weight ``w_c * constraint[k]``); ``r_b`` becomes a larger sub-sum of
        it. Names already in the base group are accepted and change nothing.
        """
        unknown = set(names) - set(self.terms)
        if unknown:
            raise ValueError(f"unknown terms {sorted(unknown)}; known: {list(self.terms)}")
        moved = tuple(name for name in self.terms if name in set(names) and name in self.constraint)
        return replace(self, base_constraints=moved)

    def value_range(self, weights: np.ndarray, gamma: float) -> tuple[float, float]:
        """The lowest and highest discounted return of the reward ``terms @ weights`` that a critic
        bootstrapping through truncation can hold.

        Each term of nonzero weight ``w`` adds ``[min, max](w low, w high) / (1 - gamma)``, or that
        range once for a ``once`` term, widened to take in 0 (an episode may never pay it). Raises ``ValueError`` for ``gamma`` outside ``[0, 1)``, a
        weight vector of the wrong shape, or terms of nonzero weight without declared bounds.
        """
        gamma = float(gamma)
        if not 0.0 <= gamma < 1.0:
            raise ValueError(f"gamma must lie in [0, 1), got {gamma!r}")
        weights = np.asarray(weights, dtype=np.float64)
        if weights.shape != (self.n_terms,):
            raise ValueError(f"weights must have shape ({self.n_terms},), got {weights.shape}")
        used = [(name, float(w)) for name, w in zip(self.terms, weights, strict=True) if w != 0.0]
        undeclared = [name for name, _ in used if name not in self.bounds]
        if undeclared:
            raise ValueError(
                f"term(s) {undeclared} declare no bounds: pass bounds= to RewardSpec / "
                "DecomposedReward"
            )
        low = high = 0.0
        for name, w in used:
            r = self.bounds[name]
            lo, hi = sorted((w * r.low, w * r.high))
            if r.once:  # paid at most once: an episode may also never pay it
                lo, hi = min(lo, 0.0), max(hi, 0.0)
            else:
                lo, hi = lo / (1.0 - gamma), hi / (1.0 - gamma)
            low, high = low + lo, high + hi
        return low, high

    def to_json(self) -> dict[str, Any]:
        """The spec as JSON-ready builtins (what ``config.json`` records); see :meth:`from_json`."""
        return {
            "terms": list(self.terms),
            "base": dict(self.base),
            "constraint": dict(self.constraint),
            "w_c": self.w_c,
            "report_w_c": self.report_w_c,
            "base_constraints": list(self.base_constraints),
            "family": self.family,
            "bounds": {name: asdict(r) for name, r in self.bounds.items()},
        }

    @classmethod
    def from_json(cls, record: Mapping[str, Any]) -> RewardSpec:
        """The spec that :meth:`to_json` wrote; a record without ``family`` or ``bounds`` (from
        before they were recorded) gets ``None`` and undeclared bounds."""
        return cls(
            terms=tuple(record["terms"]),
            base=record["base"],
            constraint=record["constraint"],
            w_c=record["w_c"],
            report_w_c=record["report_w_c"],
            base_constraints=tuple(record.get("base_constraints", ())),
            family=record.get("family"),
            bounds={
                name: (r["low"], r["high"], r["once"])
                for name, r in (record.get("bounds") or {}).items()
            },
        )

    def __repr__(self) -> str:
        extra = f", base_constraints={self.base_constraints!r}" if self.base_constraints else ""
        extra += f", family={self.family!r}" if self.family is not None else ""
        return (
            f"RewardSpec(terms={self.terms!r}, base={self.base!r}, constraint={self.constraint!r}, "
            f"w_c={self.w_c!r}, report_w_c={self.report_w_c!r}{extra})"
        )

    def term_vector(self, reward_terms: Mapping[str, float]) -> np.ndarray:
        """The terms of one step, ``{name: value}``, as a float64 vector in ``terms`` order."""
        return np.array([reward_terms[name] for name in self.terms], dtype=np.float64)

    def term_matrix(self, reward_terms: Mapping[str, object]) -> np.ndarray:
        """Terms as a matrix in ``terms`` order, one row per step or per sub-environment.

        Accepts one step's ``info["reward_terms"]`` (``{name: float}`` -> shape ``(1, n_terms)``) or a
        vector env's merged info (``{name: array of n_envs}`` -> shape ``(n_envs, n_terms)``).
        """
        missing = [name for name in self.terms if name not in reward_terms]
        if missing:
            raise KeyError(f"reward_terms lacks {missing}; has {sorted(reward_terms)}")
        columns = [
            np.asarray(reward_terms[name], dtype=np.float64).reshape(-1) for name in self.terms
        ]
        return np.stack(columns, axis=1)


def reward_spec_of(env: gym.Env) -> RewardSpec:
    """The RewardSpec of ``env``, found on it, any wrapper around it, or its unwrapped env.

    Raises ``TypeError`` naming the env when it carries none.
    """
    try:
        spec = env.get_wrapper_attr("reward_spec")
    except AttributeError:
        spec = None
    if not isinstance(spec, RewardSpec):
        raise TypeError(
            f"{env} has no RewardSpec: use an rc_envs ID or wrap it in rc_envs.DecomposedReward"
        )
    return spec
