"""A checkpoint opened for viewing: its config, an env to run it in, the policy and the critic.

``trainer/loop.py`` writes checkpoints as ``{"learner": {"policy", "critic", …}, "config",
"env_steps", …}``. The viewer acts with the numpy ``ActingPolicy`` (the policy mean: a viewer
shows what the policy intends, without exploration noise) and asks the torch critic for
λ(s[, z]) = exp(λ'(s[, z])) with λ' clamped to [λ'_min, λ'_max] (Sec. III-B, Eq. 5), for the
current state and over the task's heatmap grid (``TaskSpec.heatmap``).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import torch

from trainer.actor import ActingPolicy, build_env, build_policy
from trainer.checkpoint import CheckpointError, load_checkpoint
from trainer.config import TrainConfig
from trainer.immediate_cost import immediate_cost_for
from trainer.losses import lambda_bounds
from trainer.methods import get_method
from trainer.networks import Critic
from trainer.task_specs import HeatmapDim
from trainer.tasks import TaskEnv


class ViewerPolicy:
    """Everything the viewer runs from one checkpoint."""

    def __init__(self, path: str | Path, seed: int = 0) -> None:
        torch.set_num_threads(1)
        path = Path(path)
        state = load_checkpoint(path)  # CheckpointError: missing, unreadable, or not plain data
        try:
            self.cfg = TrainConfig(**state["config"])
            learner = state["learner"]
        except Exception as e:  # noqa: BLE001 - any failure means "not a trainer checkpoint"
            raise CheckpointError(f"checkpoint {path} cannot be read: {e}") from None
        self.path = path
        self.env_steps = int(state.get("env_steps", 0))
        self.method = get_method(self.cfg)
        self.env: TaskEnv = build_env(self.cfg, seed, reward_mode="task")
        env = self.env
        self.acting = ActingPolicy(build_policy(self.cfg, env), env, seed)
        self.acting.load(learner["policy"])
        self.lam_min, self.lam_max = lambda_bounds(self.cfg.lambda_epsilon, self.cfg.lambda_min)
        self.critic = Critic(
            env.obs_size + env.goal_size, env.action_size, self.cfg.critic_hidden,
            env.n_costs, self.lam_max, self.method.global_lambda, self.cfg.cost_scale,
            immediate_cost_for(self.cfg, env),
        )  # fmt: skip
        self.critic.load_state_dict(learner["critic"])
        self.critic.eval().requires_grad_(False)

    @property
    def conditional(self) -> bool:
        return self.env.goal_size > 0

    @property
    def uses_lambda(self) -> bool:
        return self.method.uses_lambda

    def act(self, obs: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """The policy mean, in the environment's action bounds."""
        action, _ = self.acting.act(obs, goal, sample=False)
        return self.acting.to_env(action)

    def _inputs(self, obs: np.ndarray, goal: np.ndarray) -> torch.Tensor:
        x = np.concatenate([obs, goal], -1) if goal.shape[-1] else obs
        return torch.as_tensor(np.asarray(x, np.float32))

    @torch.inference_mode()
    def lam(self, obs: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """λ = exp(clamp(λ'(s[, z]))) for one input or a batch [..., obs]; NaN without λ."""
        shape = np.shape(obs)[:-1]
        if not self.uses_lambda:
            return np.full(shape, math.nan)
        raw = self.critic.lambda_raw(self._inputs(obs, goal))
        return raw.clamp(self.lam_min, self.lam_max).exp().numpy().reshape(shape)

    @property
    def heatmap_available(self) -> bool:
        """False when an axis is the goal z but the run is not conditional."""
        return self.conditional or all(d.kind != "goal" for d in self.env.spec.heatmap)

    def heatmap(
        self,
        obs: np.ndarray,
        goal: np.ndarray,
        n: int = 32,
        axes: tuple[HeatmapDim, HeatmapDim] | None = None,
    ) -> tuple[np.ndarray, tuple[list[float], list[float]]]:
        """λ over the task's two heatmap axes around one reference input: [n (axis 1), n (axis 0)].

        Rows run along the second axis (for velocity tasks the target z), columns along the
        first (the measured velocity); every other input keeps its reference value. ``axes``
        replaces the task's two axes (e.g. a goal axis widened beyond the training range).
        """
        dx, dy = axes or self.env.spec.heatmap
        xs, ys = dx.grid(n), dy.grid(n)
        o = np.tile(np.asarray(obs, np.float32), (n * n, 1))
        z = np.tile(np.asarray(goal, np.float32), (n * n, 1))
        for k in range(n * n):
            row, col = divmod(k, n)
            dx.apply(o[k], z[k], xs[col])
            dy.apply(o[k], z[k], ys[row])
        return self.lam(o, z).reshape(n, n), (xs, ys)


def axis_value(dim: HeatmapDim, obs: np.ndarray, goal: np.ndarray) -> float:
    """Where one input sits on a heatmap axis (the marker's coordinate)."""
    if dim.kind == "goal":
        return float(goal[0])
    if dim.kind == "angle":
        return math.atan2(float(obs[dim.index + 1]), float(obs[dim.index]))
    return float(obs[dim.index])
