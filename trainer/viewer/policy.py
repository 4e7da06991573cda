"""A checkpoint opened for viewing: its config, an env to run it in, the policy and the critic.

``trainer/loop.py`` writes checkpoints as ``{"learner": {"policy", "critic", …}, "config",
"env_steps", …}``. The viewer acts with the numpy ``ActingPolicy`` (the policy mean: a viewer
shows what the policy intends, without exploration noise) and asks the torch critic, through
the ``CriticProbe`` the Rerun recorder uses too, for λ(s[, z]) = exp(λ'(s[, z])) with λ' clamped
to [λ'_min, λ'_max] (Sec. III-B, Eq. 5), for the current state and over the task's heatmap grid.
"""

from __future__ import annotations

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
from trainer.scene.probe import CriticProbe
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
        except Exception as e:  # any failure means "not a trainer checkpoint"
            raise CheckpointError(f"checkpoint {path} cannot be read: {e}") from None
        self.path = path
        self.env_steps = int(state.get("env_steps", 0))
        self.method = get_method(self.cfg)
        self.env: TaskEnv = build_env(self.cfg, seed, reward_mode="task")
        env = self.env
        self.acting = ActingPolicy(build_policy(self.cfg, env), env, seed)
        self.acting.load(learner["policy"])
        _, lam_max = lambda_bounds(self.cfg.lambda_epsilon, self.cfg.lambda_min)
        critic = Critic(
            env.obs_size + env.goal_size, env.action_size, self.cfg.critic_hidden,
            env.n_costs, lam_max, self.method.global_lambda, self.cfg.cost_scale,
            immediate_cost_for(self.cfg, env),
        )  # fmt: skip
        critic.load_state_dict(learner["critic"])
        self.probe = CriticProbe(critic.eval().requires_grad_(False), self.cfg, self.method)

    @property
    def conditional(self) -> bool:
        return self.env.goal_size > 0

    def act(self, obs: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """The policy mean, in the environment's action bounds."""
        action, _ = self.acting.act(obs, goal, sample=False)
        return self.acting.to_env(action)
