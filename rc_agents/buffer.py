"""TermReplayBuffer: a replay buffer that stores the reward-term vector of every transition.

The paper stores ``(s, a, r_b, r, s')`` (Freitag et al., Sec. III); we store the unweighted term vector
instead, so ``r_b = terms @ base_weights`` and ``r = terms @ weights(w_c)`` are computed at sample time
and any phase or weighting re-labels every stored sample.

Observations are stored once. Rows form chains, one per episode: row ``i`` holds ``s_t`` and, if it is a
transition, ``a_t``, the terms and the terminated flag; its next observation ``s_{t+1}`` is row
``i + 1`` (mod capacity). When an episode ends (terminated *or* truncated) the real final observation
gets a row of its own that is not a transition, and the next episode starts on a fresh row. Each
episode of length ``L`` thus uses ``L + 1`` rows, and ``next_obs`` needs no second copy of the data
(SB3's ``ReplayBuffer`` keeps both copies unless ``optimize_memory_usage``, which drops the final
observation on truncation; here it is kept).
"""

from __future__ import annotations

import numpy as np
import torch


class TermReplayBuffer:
    """Preallocated ring buffer of ``(obs, action, terms, terminated, next_obs)`` transitions.

    Args:
        capacity: number of rows (observations); one row per transition plus one per episode end.
        obs_shape: shape of one observation.
        action_dim: size of one action.
        n_terms: size of one reward-term vector (``RewardSpec.n_terms``), stored float32 in spec order.
        obs_dtype: dtype observations are stored in (the observation space's dtype).
        device: device ``sample`` returns tensors on.
    """

    def __init__(
        self,
        capacity: int,
        obs_shape: tuple[int, ...],
        action_dim: int,
        n_terms: int,
        obs_dtype: np.dtype | type = np.float32,
        device: str | torch.device = "cpu",
    ):
        if int(capacity) != capacity or capacity < 2:
            raise ValueError(f"capacity must be an integer >= 2, got {capacity!r}")
        self.capacity = int(capacity)
        self.device = torch.device(device)
        self.obs = np.zeros((self.capacity, *obs_shape), dtype=obs_dtype)
        self.actions = np.zeros((self.capacity, action_dim), dtype=np.float32)
        self.terms = np.zeros((self.capacity, n_terms), dtype=np.float32)
        self.terminated = np.zeros(self.capacity, dtype=np.bool_)
        # valid[i]: row i is a transition whose next observation is row i + 1.
        self.valid = np.zeros(self.capacity, dtype=np.bool_)
        self.ptr = 0  # next row to write
        self.rows = 0  # rows written so far, at most capacity
        self.open_row = -1  # row holding the current (not yet acted on) observation, or -1
        self.n_valid = 0

    @property
    def bytes_per_row(self) -> int:
        """Bytes of storage per row (one transition, plus one row per episode end)."""
        arrays = (self.obs, self.actions, self.terms, self.terminated, self.valid)
        return sum(a.nbytes for a in arrays) // self.capacity

    def __len__(self) -> int:
        """Number of stored transitions that can be sampled."""
        return self.n_valid

    def _write_obs(self, obs: np.ndarray) -> int:
        row = self.ptr
        if self.valid[row]:  # overwriting the oldest transition
            self.valid[row] = False
            self.n_valid -= 1
        # Rows are written strictly in order, so the row before `row` is the last one written: the
        # open row of this chain (its next observation is exactly this one) or the final row of a
        # finished chain, which is never a transition. No valid row can point at stale data.
        self.obs[row] = obs
        self.ptr = (row + 1) % self.capacity
        self.rows = min(self.rows + 1, self.capacity)
        return row

    def add(
        self,
        obs: np.ndarray,
        action: np.ndarray,
        terms: np.ndarray,
        terminated: bool,
        next_obs: np.ndarray,
        done: bool,
    ) -> None:
        """Store one transition.

        ``terminated``: a true terminal state (no bootstrap). ``done``: the episode ended, by
        termination or truncation; ``next_obs`` is then the real final observation and the next
        ``add`` starts a new chain with its ``obs``.
        """
        if self.open_row < 0:
            self.open_row = self._write_obs(obs)
        row = self.open_row
        self.actions[row] = action
        self.terms[row] = terms
        self.terminated[row] = terminated
        nxt = self._write_obs(next_obs)
        self.valid[row] = True
        self.n_valid += 1
        self.open_row = -1 if done else nxt

    def clear(self) -> None:
        """Forget every stored transition (the ``reset_on_switch=buffer`` ablation)."""
        self.valid[:] = False
        self.ptr = self.rows = self.n_valid = 0
        self.open_row = -1

    def sample_indices(self, batch_size: int, rng: np.random.Generator) -> np.ndarray:
        """``batch_size`` row indices drawn uniformly with replacement among stored transitions."""
        if self.n_valid == 0:
            raise ValueError("cannot sample from an empty buffer")
        idx = rng.integers(0, self.rows, size=batch_size)
        # Rejection sampling: non-transition rows (episode ends, the open row) are about one in an
        # episode length, so this loop almost always ends after one redraw.
        bad = ~self.valid[idx]
        while bad.any():
            idx[bad] = rng.integers(0, self.rows, size=int(bad.sum()))
            bad = ~self.valid[idx]
        return idx

    def sample(self, batch_size: int, rng: np.random.Generator) -> dict[str, torch.Tensor]:
        """A batch as float32 tensors: ``obs, actions, terms, terminated, next_obs``."""
        idx = self.sample_indices(batch_size, rng)
        nxt = idx + 1
        nxt[nxt == self.capacity] = 0
        return self.batch(idx, nxt)

    def batch(self, idx: np.ndarray, nxt: np.ndarray) -> dict[str, torch.Tensor]:
        """The transitions at rows ``idx`` (next observations at rows ``nxt``) as tensors."""

        def t(a: np.ndarray) -> torch.Tensor:
            return torch.from_numpy(np.ascontiguousarray(a, dtype=np.float32)).to(self.device)

        return {
            "obs": t(self.obs[idx]),
            "actions": t(self.actions[idx]),
            "terms": t(self.terms[idx]),
            "terminated": t(self.terminated[idx]),
            "next_obs": t(self.obs[nxt]),
        }

    def state_dict(self) -> dict:
        """Everything needed to restore the buffer exactly (tensors, for ``weights_only`` loading)."""
        n = self.rows  # rows beyond `rows` were never written
        return {
            "capacity": self.capacity,
            "ptr": self.ptr,
            "rows": self.rows,
            "open_row": self.open_row,
            "n_valid": self.n_valid,
            "obs": torch.from_numpy(self.obs[:n].copy()),
            "actions": torch.from_numpy(self.actions[:n].copy()),
            "terms": torch.from_numpy(self.terms[:n].copy()),
            "terminated": torch.from_numpy(self.terminated[:n].copy()),
            "valid": torch.from_numpy(self.valid[:n].copy()),
        }

    def load_state_dict(self, state: dict) -> None:
        """Restore from ``state_dict()``; the capacity and shapes must match."""
        if state["capacity"] != self.capacity:
            raise ValueError(f"buffer capacity {state['capacity']} != {self.capacity}")
        n = int(state["rows"])
        for name in ("obs", "actions", "terms", "terminated", "valid"):
            array = getattr(self, name)
            array[:] = 0
            array[:n] = state[name].numpy()
        self.ptr, self.rows = int(state["ptr"]), n
        self.open_row, self.n_valid = int(state["open_row"]), int(state["n_valid"])
