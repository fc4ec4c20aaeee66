"""RewardCurriculum: the two-phase reward curriculum, its switch rule and its transition.

Phase 0 trains on the base reward ``r_b = terms @ base_weights``, phase 1 on the full reward
``r = terms @ weights(w_c)`` (Freitag et al., Eq. 2, ``r_cr``). The switch mode is one of

- ``auto``: switch once the fit loss ``J_{pi,Q}`` was below a threshold Gamma for ``patience`` (m)
  consecutive checks; the agent makes one check per iteration of ``steps_per_iter`` env steps and
  offers the mean fit loss of the previous iteration's actor updates (Sec. III-C, Algorithm 1);
- ``static``: switch at the first check with ``step >= switch_step`` (the paper's T/8, T/3, T/2);
  ``auto`` with a ``deadline`` also switches at the first check with ``step >= deadline`` if its
  rule has not fired by then (not in the paper: a bound on phase 0 for rewards where the rule may
  never fire);
- ``off``: the baseline, phase 1 from the start.

The ``auto`` threshold comes from a rule:

- ``paper``: an absolute Gamma on the critic's value scale (the paper's -50 on DM Control, -6 / -20
  for TD3 / SAC on the robot);
- ``scale-free``: Gamma follows the reward's scale. ``V-`` and ``V+`` are the lowest and highest
  discounted base return the spec's term bounds allow at the agent's gamma
  (:meth:`rc_envs.RewardSpec.value_range`); the fit loss must lie ``fraction * (V+ - V-)`` below
  the highest fit loss seen so far (the untrained critic's, or the worst the critic reached while
  learning what a poor policy costs). On DM Control (task in [0, 1], gamma 0.999: V+ - V- = 1000)
  with the fit loss near 0 before learning, ``fraction = 0.05`` is the paper's Gamma = -50. Its
  margin is a share of the whole range the bounds allow, which realised returns may span a small
  part of: on a reward that is negative everywhere (Gymnasium's Pendulum) the fit loss can never
  fall that far below its peak.
- ``headroom``: the fit loss must come down a ``fraction`` of the way from the highest fit loss
  seen to the lowest one the bounds allow, ``-V+`` (``J = -Q >= -V+``): Gamma =
  ``J_max - fraction * (J_max + V+)``. With ``J_max`` near 0 it is ``-fraction * V+``: the paper's
  -50 on DM Control (V+ = 1000) and -6.25 on the robot (V+ = 125, the paper's -6) at 0.05; on a
  reward that is negative everywhere (V+ = 0) it asks J to fall by ``fraction * J_max``, the
  share of the critic's own worst cost, which it can reach once the policy improves.

The transition says how phase 1 begins: ``hard`` (the paper: the full reward at once) or ``ramp``
(the weights move linearly from ``r_b``'s to ``r``'s over ``ramp_steps`` env steps after the
switch; for the default base group that is ``w_c`` raised from 0). On a switch the agent reads
``reset_on_switch`` for the paper's ablations (Sec. VI): ``weights`` re-initialises every network
and optimizer, ``buffer`` empties the replay buffer.
"""

from __future__ import annotations

import math

import torch

from rc_envs.spec import RewardSpec

MODES = ("auto", "static", "off")
RESETS = ("none", "weights", "buffer")
RULES = ("paper", "scale-free", "headroom")
RELATIVE_RULES = ("scale-free", "headroom")
"""the rules whose Gamma follows the highest fit loss seen, from the term bounds."""
TRANSITIONS = ("hard", "ramp")


def is_step_count(value: object) -> bool:
    """Whether ``value`` can count env steps: an ``int`` (not a ``bool``) >= 0."""
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0


def base_value_range(spec: RewardSpec, gamma: float, rule: str) -> tuple[float, float]:
    """``(V-, V+)`` of the base reward at ``gamma``; the ``ValueError`` of undeclared bounds names
    the ``rule`` that needs them."""
    try:
        return spec.value_range(spec.base_weights(), gamma)
    except ValueError as e:
        raise ValueError(
            f"the {rule} switch rule derives Gamma from the term bounds: {e}"
        ) from None


def scale_free_margin(spec: RewardSpec, gamma: float, fraction: float) -> float:
    """``fraction * (V+ - V-)``: the drop of the fit loss the ``scale-free`` rule asks for.

    ``V-`` and ``V+`` are the extreme discounted base returns of ``spec`` at ``gamma``; raises
    ``ValueError`` when a base term declares no bounds or ``fraction`` is not in (0, 1].
    """
    fraction = check_fraction(fraction)
    low, high = base_value_range(spec, gamma, "scale-free")
    if not high > low:
        raise ValueError(f"the base reward's value range [{low}, {high}] is empty")
    return float(fraction) * (high - low)


def headroom_floor(spec: RewardSpec, gamma: float) -> float:
    """``-V+``: the lowest fit loss ``J = -Q`` a critic within the base reward's bounds can give,
    the ``headroom`` rule's reference (``ValueError`` when a base term declares no bounds)."""
    _, high = base_value_range(spec, gamma, "headroom")
    return 0.0 - float(high)  # 0.0, not -0.0, for a reward that is never positive


def check_fraction(fraction: object) -> float:
    """``fraction`` as a float in (0, 1], else ``ValueError``."""
    if not (isinstance(fraction, int | float) and 0 < fraction <= 1):
        raise ValueError(f"the switch fraction must be in (0, 1], got {fraction!r}")
    return float(fraction)


class RewardCurriculum:
    """Curriculum phase, switch rule, transition and the reward weights the update uses.

    Args:
        spec: the environment's reward spec; phase 1 uses ``spec.weights()`` (the env's ``w_c``).
        mode: ``auto``, ``static`` or ``off``.
        threshold: Gamma of the ``auto`` mode's ``paper`` rule.
        patience: m, the number of consecutive checks below the threshold ``auto`` needs.
        switch_step: the env step of the ``static`` mode.
        reset_on_switch: ``none``, ``weights`` or ``buffer``.
        rule: ``paper`` (absolute ``threshold``), ``scale-free`` (``margin`` below the highest
            fit loss seen; :func:`scale_free_margin`) or ``headroom`` (``fraction`` of the way
            from the highest fit loss seen down to ``floor``; :func:`headroom_floor`).
        margin: the fit-loss drop of the ``scale-free`` rule, on the critic's value scale.
        fraction: the ``headroom`` rule's share of the way down to ``floor``.
        floor: the ``headroom`` rule's lowest fit loss the bounds allow, ``-V+``.
        transition: ``hard`` or ``ramp``.
        ramp_steps: env steps of the ``ramp`` from ``r_b`` to ``r`` (0: a hard switch).
        deadline: the env step by which ``auto`` switches at the latest (None: no deadline).
        device: device of the weight tensors returned by ``weights()``.
    """

    def __init__(
        self,
        spec: RewardSpec,
        mode: str = "auto",
        threshold: float | None = None,
        patience: int = 20,
        switch_step: int | None = None,
        reset_on_switch: str = "none",
        rule: str = "paper",
        margin: float | None = None,
        fraction: float | None = None,
        floor: float | None = None,
        transition: str = "hard",
        ramp_steps: int = 0,
        deadline: int | None = None,
        device: str | torch.device = "cpu",
    ):
        if mode not in MODES:
            raise ValueError(f"curriculum mode must be one of {MODES}, got {mode!r}")
        if reset_on_switch not in RESETS:
            raise ValueError(f"reset_on_switch must be one of {RESETS}, got {reset_on_switch!r}")
        if rule not in RULES:
            raise ValueError(f"switch rule must be one of {RULES}, got {rule!r}")
        if transition not in TRANSITIONS:
            raise ValueError(f"transition must be one of {TRANSITIONS}, got {transition!r}")
        if not is_step_count(ramp_steps):
            raise ValueError(f"ramp_steps must be an integer >= 0, got {ramp_steps!r}")
        if mode == "off" and transition != "hard":
            raise ValueError("a ramp needs a curriculum that switches (auto or static), not off")
        if mode == "auto":
            if rule == "paper" and (threshold is None or not math.isfinite(threshold)):
                raise ValueError(f"the paper rule needs a finite threshold, got {threshold!r}")
            if rule == "scale-free" and (
                margin is None or not (math.isfinite(margin) and margin > 0)
            ):
                raise ValueError(f"the scale-free rule needs a positive margin, got {margin!r}")
            if rule == "headroom":
                check_fraction(fraction)
                if floor is None or not math.isfinite(floor):
                    raise ValueError(f"the headroom rule needs a finite floor, got {floor!r}")
            if int(patience) != patience or patience < 1:
                raise ValueError(f"patience must be an integer >= 1, got {patience!r}")
        if deadline is not None:
            if mode != "auto":
                raise ValueError(f"a switch deadline needs the auto curriculum, not {mode!r}")
            if not is_step_count(deadline):
                raise ValueError(f"the switch deadline must be an integer >= 0, got {deadline!r}")
        if mode == "static" and (switch_step is None or switch_step < 0):
            raise ValueError(f"the static curriculum needs a switch_step >= 0, got {switch_step!r}")
        self.mode, self.rule, self.transition = mode, rule, transition
        self.threshold = threshold
        self.margin = margin
        self.fraction, self.floor = fraction, floor
        self.patience = int(patience)
        self.static_step = switch_step
        self.deadline = deadline
        self.reset_on_switch = reset_on_switch
        self.ramp_steps = ramp_steps if transition == "ramp" else 0
        self._base = torch.as_tensor(spec.base_weights(), dtype=torch.float32, device=device)
        self._full = torch.as_tensor(spec.weights(), dtype=torch.float32, device=device)
        self.phase = 1 if mode == "off" else 0
        self.below = 0  # consecutive checks below the threshold (auto)
        self.switch_step: int | None = None  # env step at which phase 1 began (None: not yet / off)
        self.switch_cause: str | None = None  # "rule", "deadline" or "static" once switched
        self.last_fit_loss: float | None = None
        self.highest_fit_loss: float | None = None  # the scale-free rule's reference
        self.last_step: int | None = None

    @property
    def current_threshold(self) -> float | None:
        """Gamma of the ``auto`` mode's next comparison (None before any fit loss, or not auto)."""
        if self.mode != "auto":
            return None
        if self.rule == "paper":
            return self.threshold
        if self.highest_fit_loss is None:
            return None
        if self.rule == "headroom":
            headroom = max(self.highest_fit_loss - self.floor, 0.0)
            return self.highest_fit_loss - self.fraction * headroom
        return self.highest_fit_loss - self.margin

    @property
    def progress(self) -> float:
        """How far the weights have moved from ``r_b``'s to ``r``'s: 0 in phase 0, 1 once phase 1
        is fully in force (at the switch for ``hard``, ``ramp_steps`` after it for ``ramp``)."""
        if self.phase == 0:
            return 0.0
        if self.switch_step is None or self.ramp_steps == 0:
            return 1.0
        return min(max((self.last_step - self.switch_step) / self.ramp_steps, 0.0), 1.0)

    def weights(self) -> torch.Tensor:
        """Term weights of the update: ``r_cr = terms @ weights()`` (Eq. 2; mid-ramp a blend)."""
        progress = self.progress
        if progress == 0.0:
            return self._base
        if progress == 1.0:
            return self._full
        return self._base + progress * (self._full - self._base)

    def observe(self, step: int, fit_loss: float | None) -> bool:
        """One check at env step ``step``, offered the previous iteration's mean fit loss.

        ``fit_loss`` is ``None`` when there were no actor updates (warm-up); such a check is not a
        check below the threshold and restarts the count. Returns ``True`` iff the phase switched now.
        """
        self.last_fit_loss = fit_loss
        self.last_step = int(step)
        if fit_loss is not None and (
            self.highest_fit_loss is None or fit_loss > self.highest_fit_loss
        ):
            self.highest_fit_loss = float(fit_loss)
        if self.phase == 1:
            return False
        if self.mode == "auto":
            threshold = self.current_threshold
            below = fit_loss is not None and fit_loss < threshold
            self.below = self.below + 1 if below else 0
            if self.below >= self.patience:
                cause = "rule"
            elif self.deadline is not None and step >= self.deadline:
                cause = "deadline"
            else:
                cause = None
        else:  # static
            cause = "static" if step >= self.static_step else None
        if cause is not None:
            self.phase, self.switch_step, self.switch_cause = 1, int(step), cause
        return cause is not None

    def state_dict(self) -> dict:
        """The mutable state, for checkpoints."""
        return {
            "phase": self.phase,
            "below": self.below,
            "switch_step": self.switch_step,
            "switch_cause": self.switch_cause,
            "last_fit_loss": self.last_fit_loss,
            "highest_fit_loss": self.highest_fit_loss,
            "last_step": self.last_step,
        }

    def load_state_dict(self, state: dict) -> None:
        """Restore from ``state_dict()`` (states of checkpoints from before the scale-free rule,
        the ramp and the deadline lack their keys: those runs used none of them)."""
        self.phase = int(state["phase"])
        self.below = int(state["below"])
        self.switch_step = state["switch_step"]
        self.switch_cause = state.get("switch_cause")
        if self.switch_cause is None and self.switch_step is not None:  # an older checkpoint
            self.switch_cause = "static" if self.mode == "static" else "rule"
        self.last_fit_loss = state["last_fit_loss"]
        self.highest_fit_loss = state.get("highest_fit_loss")
        self.last_step = state.get("last_step")
