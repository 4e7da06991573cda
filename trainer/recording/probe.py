"""What the critic believes along a recorded episode and over a λ(s) heatmap grid.

Queries run in batches (one forward pass per episode or grid), without gradients, on the
critic's own device; the learner's networks are only read. λ' is projected into
[λ'_min, λ'_max] as the learner does before using it (Eq. 8), so the values shown are the ones
that weigh Q_r − V̄_r against Q_c in Q_λ' (Eq. 5).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import torch

from trainer.config import TrainConfig
from trainer.recording.heatmap import grid_inputs

if TYPE_CHECKING:
    from trainer.learner import Learner


class CriticProbe:
    def __init__(self, learner: Learner) -> None:
        self.critic = learner.critic
        self.cfg: TrainConfig = learner.cfg
        self.uses_lambda = learner.method.uses_lambda
        self.lam_min, self.lam_max = learner.lam_min, learner.lam_max

    def _inputs(self, obs: np.ndarray, goal: np.ndarray) -> torch.Tensor:
        x = np.concatenate([obs, goal], -1) if goal.shape[-1] else obs
        device = next(self.critic.parameters()).device
        return torch.as_tensor(np.asarray(x, np.float32), device=device)

    @torch.no_grad()
    def lambdas(self, obs: np.ndarray, goal: np.ndarray) -> np.ndarray | None:
        """λ'(s[, z]) per state [N], or None when the method has no λ."""
        return self._lambda(self._inputs(obs, goal)) if self.uses_lambda else None

    def _lambda(self, x: torch.Tensor) -> np.ndarray:
        lam = self.critic.lambda_raw(x).clamp(self.lam_min, self.lam_max)
        return lam.float().cpu().numpy()

    def value_bound(self, goal: np.ndarray) -> np.ndarray | None:
        """V̄_r per step: r̄/(1−γ), or z/(1−γ) for conditional runs (Sec. III-A, III-D)."""
        if self.cfg.conditional:
            return goal[:, 0].astype(np.float64) / (1.0 - self.cfg.gamma)
        if self.cfg.bound is None:
            return None
        return np.full(len(goal), self.cfg.value_bound(), np.float64)

    @torch.no_grad()
    def episode(
        self, obs: np.ndarray, goal: np.ndarray, actions: np.ndarray
    ) -> dict[str, np.ndarray]:
        """Per step t: Q_r(s_t, a_t), Q_c per cost [T, K], V̄_r, Q_r − V̄_r and λ'(s_t).

        `actions` are the policy's normalised actions, the space the critic was trained in.
        Keys without a meaning for the run (no bound, no λ) are left out.
        """
        x = self._inputs(obs, goal)
        a = torch.as_tensor(np.asarray(actions, np.float32), device=x.device)
        q = self.critic.q(x, a).float().cpu().numpy()
        out = {"q_r": q[:, 0], "q_c": q[:, 1:]}
        v_bar = self.value_bound(goal)
        if v_bar is not None:
            out["v_bar"] = v_bar
            out["margin"] = q[:, 0] - v_bar
        if self.uses_lambda:
            out["lambda"] = self._lambda(x)
        return out

    @torch.no_grad()
    def lambda_grid(
        self, ref_obs: np.ndarray, ref_goal: np.ndarray, shape: tuple[int, int]
    ) -> np.ndarray:
        """λ' over the task's heatmap grid of shape (nx, ny): [ny, nx], row 0 = lowest y."""
        obs, goal = grid_inputs(self.cfg.spec.heatmap, ref_obs, ref_goal, shape)
        return self._lambda(self._inputs(obs, goal)).reshape(shape[1], shape[0])
