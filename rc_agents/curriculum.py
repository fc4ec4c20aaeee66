"""RewardCurriculum: the two-phase reward curriculum and its switch rule (Freitag et al., Sec. III).

Phase 0 trains on the base reward ``r_b = terms @ base_weights``, phase 1 on the full reward
``r = terms @ weights(w_c)`` (Eq. 2, ``r_cr``). The switch rule is one of

- ``auto``: switch once the fit loss ``J_{pi,Q}`` was below ``threshold`` (Gamma_CR) for ``patience``
  (m) consecutive checks; the agent makes one check per iteration of ``steps_per_iter`` env steps and
  offers the mean fit loss of the previous iteration's actor updates (Sec. III-C, Algorithm 1);
- ``static``: switch at the first check with ``step >= switch_step`` (the paper's T/8, T/3, T/2);
- ``off``: the baseline, phase 1 from the start.

On a switch the agent reads ``reset_on_switch`` for the paper's ablations (Sec. VI): ``weights``
re-initialises every network and optimizer, ``buffer`` empties the replay buffer.
"""

from __future__ import annotations

import math

import torch

from rc_envs.spec import RewardSpec

MODES = ("auto", "static", "off")
RESETS = ("none", "weights", "buffer")


class RewardCurriculum:
    """Curriculum phase, switch rule and the reward weights the update uses.

    Args:
        spec: the environment's reward spec; phase 1 uses ``spec.weights()`` (the env's ``w_c``).
        mode: ``auto``, ``static`` or ``off``.
        threshold: Gamma_CR of the ``auto`` rule.
        patience: m, the number of consecutive checks below ``threshold`` the ``auto`` rule needs.
        switch_step: the env step of the ``static`` rule.
        reset_on_switch: ``none``, ``weights`` or ``buffer``.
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
        device: str | torch.device = "cpu",
    ):
        if mode not in MODES:
            raise ValueError(f"curriculum mode must be one of {MODES}, got {mode!r}")
        if reset_on_switch not in RESETS:
            raise ValueError(f"reset_on_switch must be one of {RESETS}, got {reset_on_switch!r}")
        if mode == "auto":
            if threshold is None or not math.isfinite(threshold):
                raise ValueError(f"the auto curriculum needs a finite threshold, got {threshold!r}")
            if int(patience) != patience or patience < 1:
                raise ValueError(f"patience must be an integer >= 1, got {patience!r}")
        if mode == "static" and (switch_step is None or switch_step < 0):
            raise ValueError(f"the static curriculum needs a switch_step >= 0, got {switch_step!r}")
        self.mode = mode
        self.threshold = threshold
        self.patience = int(patience)
        self.static_step = switch_step
        self.reset_on_switch = reset_on_switch
        self._weights = (
            torch.as_tensor(spec.base_weights(), dtype=torch.float32, device=device),
            torch.as_tensor(spec.weights(), dtype=torch.float32, device=device),
        )
        self.phase = 1 if mode == "off" else 0
        self.below = 0  # consecutive checks below the threshold (auto)
        self.switch_step: int | None = None  # env step at which phase 1 began (None: not yet / off)
        self.last_fit_loss: float | None = None

    def weights(self) -> torch.Tensor:
        """Term weights of the current phase: ``r_cr = terms @ weights()`` (Eq. 2)."""
        return self._weights[self.phase]

    def observe(self, step: int, fit_loss: float | None) -> bool:
        """One check at env step ``step``, offered the previous iteration's mean fit loss.

        ``fit_loss`` is ``None`` when there were no actor updates (warm-up); such a check is not a
        check below the threshold and restarts the count. Returns ``True`` iff the phase switched now.
        """
        self.last_fit_loss = fit_loss
        if self.phase == 1:
            return False
        if self.mode == "auto":
            below = fit_loss is not None and fit_loss < self.threshold
            self.below = self.below + 1 if below else 0
            switch = self.below >= self.patience
        else:  # static
            switch = step >= self.static_step
        if switch:
            self.phase, self.switch_step = 1, int(step)
        return switch

    def state_dict(self) -> dict:
        """The mutable state, for checkpoints."""
        return {
            "phase": self.phase,
            "below": self.below,
            "switch_step": self.switch_step,
            "last_fit_loss": self.last_fit_loss,
        }

    def load_state_dict(self, state: dict) -> None:
        """Restore from ``state_dict()``."""
        self.phase = int(state["phase"])
        self.below = int(state["below"])
        self.switch_step = state["switch_step"]
        self.last_fit_loss = state["last_fit_loss"]
