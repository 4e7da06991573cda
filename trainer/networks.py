"""The policy and the one critic model of the paper (Sec. III-C, Algorithm 1).

Actions inside the networks are normalised to [-1, 1] per dimension; the actor maps them to the
environment's bounds. Both networks see the state and, for conditional tasks, the goal z
concatenated to it (Sec. III-D).
"""

from __future__ import annotations

import torch
from torch import nn
from torch.distributions import Independent, Normal


def tanh(x: torch.Tensor) -> torch.Tensor:
    """tanh(x) as 2·sigmoid(2x) − 1: the same function to float precision (≤ 2e-7 apart), in half
    the time on CPU, where the vectorised tanh of ATen and of torch.compile's C++ kernels costs
    twice their sigmoid. The critic applies it to the target critic's N sampled actions at every
    state of the batch, the largest activations of an update (bench/learner.py: 1.1× updates/s
    on cartpole's preset)."""
    return torch.sigmoid(2.0 * x) * 2.0 - 1.0


class Tanh(nn.Module):
    """`tanh` above as a layer (no parameters: checkpoints are unchanged)."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return tanh(x)


def mlp(sizes: tuple[int, ...], first_norm: bool = True) -> nn.Sequential:
    """Linear layers with ELU after each; layer norm + tanh after the first (as in Acme).

    The ELUs work in place on the linear layer's output (which no backward pass needs), saving
    an allocation and a pass over the largest activations of the learner's update.
    """
    layers: list[nn.Module] = []
    for i, (a, b) in enumerate(zip(sizes, sizes[1:], strict=False)):
        layers.append(nn.Linear(a, b))
        layers += [nn.LayerNorm(b), Tanh()] if i == 0 and first_norm else [nn.ELU(inplace=True)]
    return nn.Sequential(*layers)


class GaussianPolicy(nn.Module):
    """π(a | s[, z]) = N(μ(s), diag σ(s)²) with σ in (min_std, max_std)."""

    def __init__(
        self,
        in_size: int,
        action_size: int,
        hidden: tuple[int, ...],
        init_std: float = 0.5,
        max_std: float = 1.0,
        min_std: float = 1e-4,
    ) -> None:
        super().__init__()
        self.torso = mlp((in_size, *hidden))
        self.mean = nn.Linear(hidden[-1], action_size)
        self.std = nn.Linear(hidden[-1], action_size)
        self.min_std, self.max_std = min_std, max_std
        # σ = min + (max − min)·sigmoid(x): bounded, smooth; the bias sets σ = init_std at start.
        frac = (init_std - min_std) / (max_std - min_std)
        frac = min(max(frac, 1e-3), 1 - 1e-3)
        nn.init.zeros_(self.std.weight)
        nn.init.constant_(self.std.bias, float(torch.logit(torch.tensor(frac))))
        nn.init.uniform_(self.mean.weight, -1e-3, 1e-3)
        nn.init.zeros_(self.mean.bias)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        h = self.torso(x)
        std = self.min_std + (self.max_std - self.min_std) * torch.sigmoid(self.std(h))
        return self.mean(h), std

    def dist(self, x: torch.Tensor) -> Independent:
        mean, std = self(x)
        return gaussian(mean, std)


def gaussian(mean: torch.Tensor, std: torch.Tensor) -> Independent:
    """Diagonal Gaussian over the last dimension."""
    return Independent(Normal(mean, std), 1)


class Critic(nn.Module):
    """One model: shared first layer φ, heads Q_r, one Q_c per cost, and λ'(s[, z]).

    The first layer is split into W_s·x + W_a·a so that, for N actions sampled at the same state,
    the state part is computed once. λ' branches off the state part only: it never sees the
    action (Sec. III-C). With ``global_lambda`` the multiplier is one learned scalar instead
    (constraint in expectation, Sec. III-B). With ``immediate_cost`` (trainer/immediate_cost.py)
    each cost head outputs c(a) + its network part: the exact immediate cost of the action, plus
    the learned cost beyond this step (``exact_immediate_cost``).
    """

    def __init__(
        self,
        in_size: int,
        action_size: int,
        hidden: tuple[int, ...],
        n_costs: int,
        lambda_init: float,
        global_lambda: bool = False,
        cost_scale: float = 1.0,
        immediate_cost: nn.Module | None = None,
    ) -> None:
        super().__init__()
        h0 = hidden[0]
        # Q heads output Q_r and Q_c / cost_scale; the scale is applied here so that every caller
        # reads Q_c in the cost's units. Not persistent: it comes from the config, and
        # checkpoints written before it existed still load.
        scale = torch.tensor([1.0] + [float(cost_scale)] * n_costs)
        self.register_buffer("head_scale", scale, persistent=False)
        self.state_in = nn.Linear(in_size, h0)  # φ, state part
        self.action_in = nn.Linear(action_size, h0, bias=False)  # φ, action part
        self.q_norm = nn.LayerNorm(h0)
        self.q_torso = mlp(hidden, first_norm=False)
        self.q_heads = nn.Linear(hidden[-1], 1 + n_costs)  # ψ_r, ψ_c1..ψ_cK
        self.lam_torso = nn.Sequential(nn.LayerNorm(h0), Tanh(), mlp(hidden, first_norm=False))
        self.lam_head = nn.Linear(hidden[-1], 1)  # ψ_λ
        # λ' starts at λ'_max everywhere (Sec. III-B).
        nn.init.zeros_(self.lam_head.weight)
        nn.init.constant_(self.lam_head.bias, lambda_init)
        self.global_lambda = nn.Parameter(torch.tensor(lambda_init)) if global_lambda else None
        self.n_costs = n_costs
        # No parameters, non-persistent buffers: checkpoints are the same with and without it.
        self.immediate_cost = immediate_cost

    def state_features(self, x: torch.Tensor) -> torch.Tensor:
        return self.state_in(x)

    def q_from_features(self, feat: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """Q values [..., 1 + n_costs] (reward first) for features broadcastable against actions.

        In-place add: the action layer's output is not needed by a backward pass, and for N
        sampled actions these are the [N, ..., H] activations.

        The action is clipped to [-1, 1] first, as the environment clips what it executes: an
        out-of-bounds action has exactly the value of its clipped one. Without the clip the
        critic extrapolates beyond the bounds it never sees executed, and MPO's weighted fit
        chases it: on cartpole swing-up |μ| averaged 2.8 (max 5.2) after 10k steps.
        """
        a = action.clamp(-1.0, 1.0)
        if a.shape[-1] == 1:
            # A 1-D action (cartpole) makes the action layer an outer product, which BLAS runs
            # as a slow K = 1 matmul into a fresh buffer; as a broadcast product torch.compile
            # fuses it with the add and the norm (1.04–1.11× updates/s in an interleaved A/B).
            h = feat + a * self.action_in.weight[:, 0]
        else:
            h = self.action_in(a).add_(feat)
        h = tanh(self.q_norm(h))
        q = self.q_heads(self.q_torso(h)) * self.head_scale
        if self.immediate_cost is not None:
            # Q_c(s, a) = c(a) + cost_scale·f_ψ(s, a), c of the clipped action as the env computes
            # it: every caller (critic loss, E-step, diagnostics, probes) reads the same Q_c.
            q = torch.cat([q[..., :1], q[..., 1:] + self.immediate_cost(a)], -1)
        return q

    def q(self, x: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.q_from_features(self.state_features(x), action)

    def q_sampled(self, x: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """Q for N actions per state: x [..., D], actions [N, ..., A] -> [N, ..., 1 + n_costs]."""
        return self.q_from_features(self.state_features(x).unsqueeze(0), actions)

    def lambda_parameters(self) -> list[nn.Parameter]:
        """λ''s own parameters (its torso and head, or the global scalar): what ``lambda_lr``
        steps; the shared first layer φ stays with the Q heads."""
        own = [*self.lam_torso.parameters(), *self.lam_head.parameters()]
        return own + ([self.global_lambda] if self.global_lambda is not None else [])

    def lambda_raw(self, x: torch.Tensor, feat: torch.Tensor | None = None) -> torch.Tensor:
        """Unclamped λ'(s[, z]), shape [...]; the caller projects it into [λ'_min, λ'_max]."""
        if self.global_lambda is not None:
            return self.global_lambda.expand(x.shape[:-1])
        feat = self.state_features(x) if feat is None else feat
        return self.lam_head(self.lam_torso(feat)).squeeze(-1)
