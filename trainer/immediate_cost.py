"""The immediate cost c(a) in torch, for a critic that adds it exactly (``exact_immediate_cost``).

On tasks whose cost is a function of the executed action alone (``TaskSpec.costs_from_action``)
each cost head outputs Q_c(s, a) = c(a) + f(s, a): the network learns only the discounted cost
beyond this step. A learned Q_c smooths |gear·u| near u = 0 into ≈ u² (the slope at |u| = 0.01 is
0.4 instead of 10 on cartpole), so the E-step sees almost no price on small forces; added exactly,
every sampled action carries its own cost at its true slope.

c(a) is computed from the critic's normalised action a the way the env computes the cost: a
clipped to [-1, 1] (the env's clip to the action bounds, in normalised units), mapped to the
bounds (the actor's ``to_env``), times the MuJoCo model's actuator gear, and normed
(``trainer.tasks.base.actuator_force_norm``). The gear and bounds come from the env: no second
copy of the task's constants. Buffers only, not persistent: the option adds nothing to a
checkpoint.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from trainer.config import TrainConfig
from trainer.tasks import TaskEnv
from trainer.tasks.base import control_norm_gear


class ImmediateCost(nn.Module):
    """c(a) = ‖gear ⊙ (center + scale·clip(a, −1, 1))‖₂ for a normalised action a, [..., A] ->
    [..., 1]: the value of every cost head's immediate term (each is control_norm, ``from_env``)."""

    def __init__(self, gear: np.ndarray, low: np.ndarray, high: np.ndarray) -> None:
        super().__init__()
        # The gear folded into the map to the bounds: gear·u = gear·center + gear·scale·a.
        center, scale = (high + low) / 2, (high - low) / 2
        for name, value in (("offset", gear * center), ("slope", gear * scale)):
            self.register_buffer(name, torch.tensor(value, dtype=torch.float32), persistent=False)

    def forward(self, a: torch.Tensor) -> torch.Tensor:
        # The clip is the env's (the critic has clipped a already; a second clip costs nothing
        # beside the critic's layers and keeps this function right on its own).
        force = a.clamp(-1.0, 1.0) * self.slope + self.offset
        if force.shape[-1] == 1:  # one actuator (cartpole): |gear·u|, cheaper than a norm
            return force.abs()
        return torch.linalg.vector_norm(force, dim=-1, keepdim=True)

    @classmethod
    def from_env(cls, env: TaskEnv) -> ImmediateCost:
        """The env's own cost as a function of the action; ValueError where it is not one."""
        spec = env.spec
        if not spec.costs_from_action:
            costs = ", ".join(spec.cost_names)
            raise ValueError(f"{spec.name}: its cost ({costs}) is not a function of the action")
        assert set(spec.cost_names) == {"control_norm"}, "ACTION_COSTS has one kind so far"
        gear = control_norm_gear(env.physics)
        return cls(gear, env.action_low.astype(np.float64), env.action_high.astype(np.float64))


def immediate_cost_for(cfg: TrainConfig, env: TaskEnv) -> ImmediateCost | None:
    """What the run's critics add to their cost heads: c(a) with ``exact_immediate_cost``."""
    return ImmediateCost.from_env(env) if cfg.exact_immediate_cost else None
