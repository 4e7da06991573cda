"""What a critic believes about states: λ'(s[, z]) as the learner uses it, Q_r, Q_c and V̄_r.

One probe serves the Rerun recorder (along an evaluation episode and over a heatmap grid, on
the learner's live critic) and the viser viewer (the current state and the live heatmap, on a
checkpoint's critic). Queries run in batches, without gradients, on the critic's own device; the
networks are only read. λ' is projected into [λ'_min, λ'_max] (Sec. III-B, the bounds of
``losses.lambda_bounds``) as the learner does before using it (Eq. 8), so the values shown are
the ones that weigh Q_r − V̄_r against Q_c in Q_λ' (Eq. 5); λ = exp(λ') is the multiplier.
"""

from __future__ import annotations

import numpy as np
import torch

from trainer.config import TrainConfig
from trainer.losses import lambda_bounds
from trainer.methods import Method
from trainer.networks import Critic
from trainer.scene import heatmap


class CriticProbe:
    def __init__(self, critic: Critic, cfg: TrainConfig, method: Method) -> None:
        self.critic, self.cfg = critic, cfg
        self.uses_lambda = method.uses_lambda
        self.lam_min, self.lam_max = lambda_bounds(cfg.lambda_epsilon, cfg.lambda_min)

    def _inputs(self, obs: np.ndarray, goal: np.ndarray) -> torch.Tensor:
        x = np.concatenate([obs, goal], -1) if np.shape(goal)[-1] else obs
        device = next(self.critic.parameters()).device
        return torch.as_tensor(np.asarray(x, np.float32), device=device)

    def _lambda(self, x: torch.Tensor) -> np.ndarray:
        lam = self.critic.lambda_raw(x).clamp(self.lam_min, self.lam_max)
        return lam.float().cpu().numpy()

    @torch.no_grad()
    def lambdas(self, obs: np.ndarray, goal: np.ndarray) -> np.ndarray | None:
        """λ'(s[, z]) clamped, for one input or a batch [..., D] → [...]; None without λ."""
        return self._lambda(self._inputs(obs, goal)) if self.uses_lambda else None

    def lam(self, obs: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """λ = exp(λ'(s[, z])) for one input or a batch [..., D] → [...]; NaN without λ."""
        raw = self.lambdas(obs, goal)
        return np.full(np.shape(obs)[:-1], np.nan) if raw is None else np.exp(raw)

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

    @property
    def heatmap_available(self) -> bool:
        """A λ heatmap can be drawn: the method has a λ and the run has axes to sweep."""
        return self.uses_lambda and self.cfg.heatmap_axes is not None

    @torch.no_grad()
    def lambda_grid(
        self,
        ref_obs: np.ndarray,
        ref_goal: np.ndarray,
        shape: tuple[int, int],
        axes: heatmap.Axes | None = None,
    ) -> np.ndarray | None:
        """λ' over a heatmap grid of shape (nx, ny) around one reference input: [ny, nx], row 0
        = lowest y; None where no heatmap is available. ``axes`` replaces the task's two axes
        (e.g. a goal axis widened beyond the training range)."""
        if not self.heatmap_available:
            return None
        dims = axes or self.cfg.heatmap_axes
        assert dims is not None  # heatmap_available
        obs, goal = heatmap.grid_inputs(dims, ref_obs, ref_goal, shape)
        return self._lambda(self._inputs(obs, goal)).reshape(shape[1], shape[0])
