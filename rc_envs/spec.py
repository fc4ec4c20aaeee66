"""RewardSpec: the reward interface shared by every environment and agent.

An environment's reward is a weighted sum of named terms, ``r = r_b + w_c * r_c`` (Freitag et al., Eq. 1):

- ``r_b = sum(base[k] * term[k])`` over the *base* group (what teaches the task),
- ``r_c = sum(constraint[k] * term[k])`` over the *constraint* group (how the task should be done).

Every term belongs to exactly one group, so ``r = terms @ spec.weights(w_c)`` and
``r_b = terms @ spec.base_weights()`` for the term vector ``terms`` in ``spec.terms`` order.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np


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
class RewardSpec:
    """Named reward terms, their split into base and constraint groups, and their weights.

    Args:
        terms: term names in a fixed order; term vectors and replay-buffer columns follow it.
        base: term -> weight inside ``r_b``.
        constraint: term -> weight inside ``r_c`` (before ``w_c`` is applied).
        w_c: the constraint weight this environment instance trains with.
        report_w_c: the fixed constraint weight results are reported with, so runs trained with
            different ``w_c`` compare directly.
    """

    terms: tuple[str, ...]
    base: Mapping[str, float]
    constraint: Mapping[str, float]
    w_c: float = 1.0
    report_w_c: float = 1.0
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
        return self.base_weights() + w_c * self.constraint_weights()

    def base_weights(self) -> np.ndarray:
        """Weight vector of the base reward ``r_b`` (zero on constraint terms)."""
        return np.array([self.base.get(name, 0.0) for name in self.terms], dtype=np.float64)

    def constraint_weights(self) -> np.ndarray:
        """Weight vector of the constraint reward ``r_c`` before ``w_c`` (zero on base terms)."""
        return np.array([self.constraint.get(name, 0.0) for name in self.terms], dtype=np.float64)

    def with_w_c(self, w_c: float) -> RewardSpec:
        """A copy of this spec training with constraint weight ``w_c``."""
        return replace(self, w_c=w_c)

    def with_base_terms(self, names: tuple[str, ...] | list[str]) -> RewardSpec:
        """A copy with ``names`` moved into the base group, keeping their weights.

        ``r`` at ``w_c = 1`` is unchanged by the move; ``r_b`` becomes a larger sub-sum of it.
        """
        unknown = set(names) - set(self.terms)
        if unknown:
            raise ValueError(f"unknown terms {sorted(unknown)}; known: {list(self.terms)}")
        base = dict(self.base)
        constraint = dict(self.constraint)
        for name in names:
            if name in constraint:
                base[name] = constraint.pop(name)
        return replace(self, base=base, constraint=constraint)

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
