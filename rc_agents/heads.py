"""The decomposed critic's value heads: one per reward term, and how their squared errors weigh.

A scalar critic learns the value of ``r_cr = terms @ w`` for the curriculum's current weights ``w``;
when ``w`` changes at the switch its targets change and it must relearn. A decomposed critic has
one head per term of the spec, head ``i`` learning the value ``Q_i`` of term ``i`` alone from
step 0 (its TD target is ``r_i + gamma (1 - terminated) Q_targ,i(s', a')``). For a fixed policy
the value of any weighting is exactly ``w . Q`` (linearity of expectation), so every use of a value
(the actor's objective, the twin choice, the fit loss) takes ``w . Q`` with the current weights
and a switch moves only what the actor maximises.

The heads' squared errors add up in one critic loss: ``sum`` adds them as they are; ``range``
weighs head ``i`` by ``(R_max / R_i)^2``, ``R_i`` the span of term ``i``'s discounted return that
the spec's bounds allow (:meth:`rc_envs.RewardSpec.value_range`), so each head's error counts
relative to its own scale and the widest head keeps weight 1. Where every term spans the same
range (DM Control: task in [0, 1], action in [-1, 0]) the two are the same loss.

``decomposed`` puts the heads on the twin critics' shared hidden layers (one wider last layer);
``decomposed-separate`` gives each head hidden layers of its own. Then no head's errors shape
another head's features, and in phase 0, where the weights of the constraint terms are 0, the
actor, the twin choice and the base head's updates are those of a scalar critic of r_b: phase 0
is the paper's, and the constraint heads learn beside it. It costs ``heads`` times the critic's
arithmetic.
"""

from __future__ import annotations

import numpy as np

from rc_envs.spec import RewardSpec

CRITICS = ("scalar", "decomposed", "decomposed-separate")
DECOMPOSED = ("decomposed", "decomposed-separate")
"""The critics with one value head per term: on shared hidden layers, or each on its own."""
HEAD_LOSSES = ("sum", "range")


def term_value_spans(spec: RewardSpec, gamma: float) -> np.ndarray:
    """``R_i = V+_i - V-_i``: the span of each term's discounted return at ``gamma``, from the
    spec's bounds (``ValueError`` when a term declares none)."""
    spans = []
    for i in range(spec.n_terms):
        unit = np.zeros(spec.n_terms)
        unit[i] = 1.0
        low, high = spec.value_range(unit, gamma)
        spans.append(high - low)
    return np.asarray(spans, dtype=np.float64)


def head_loss_weights(spec: RewardSpec, gamma: float, head_loss: str) -> np.ndarray:
    """One weight per term head for the decomposed critic's loss (see the module docstring).

    Raises ``ValueError`` for an unknown ``head_loss``, and for ``range`` when a term declares no
    bounds or its bounds allow a single value.
    """
    if head_loss not in HEAD_LOSSES:
        raise ValueError(f"head_loss must be one of {HEAD_LOSSES}, got {head_loss!r}")
    if head_loss == "sum":
        return np.ones(spec.n_terms)
    try:
        spans = term_value_spans(spec, gamma)
    except ValueError as e:
        raise ValueError(f"--head-loss range weighs the heads by their term bounds: {e}") from None
    flat = [name for name, span in zip(spec.terms, spans, strict=True) if not span > 0]
    if flat:
        raise ValueError(f"--head-loss range: term(s) {flat} have bounds of zero width")
    return (spans.max() / spans) ** 2
