"""MPO's dual variables: the E-step temperatures η (Eq. 9) and the M-step's KL multipliers α_μ,
α_Σ (Eq. 11), with the bounds each is held in. The paper's own multiplier λ' is not here: it is
an output of the critic (trainer/networks.py), learned by the λ' loss (Eq. 8).
"""

from __future__ import annotations

import torch
from torch import nn

from trainer import losses
from trainer.config import TrainConfig

LOG_TEMPERATURE_MIN, LOG_TEMPERATURE_MAX = -6.9, 6.9
"""the temperatures' projection after each Adam step: η in e^±6.9 ≈ [1.0e-3, 992], i.e. the
[1e-3, 1e3] of the E-step (as η → 0 its softmax over Q/η turns one-hot, as η grows uniform)"""
ALPHA_MIN, ALPHA_MAX = 1e-2, 1e6
"""α_μ and α_Σ's range in ``losses.kl_dual_step``. The floor bounds how far α sinks while a KL
stays below its bound, and so how long it takes to hold the KL again: from 1e-2 back to 1 in
ln(100)/(10·dual_lr) = 46 updates at dual_lr 1e-2 (the step's clip at 10). The cap keeps α·KL
finite: log α would otherwise grow without end while a KL stays above its bound."""

# Initial values, in log space: η ≈ 1 (both E-steps), α_μ ≈ 1, α_Σ ≈ e^2.3 ≈ 10. Acme's α ≈ e^10
# holds the policy mean still (KL ≈ 0) for the first ~20k updates on cartpole, a large part of a
# CPU run; from α ≈ 1 the mean moves from the first updates.
LOG_TEMPERATURE_INIT = 0.0
LOG_ALPHA_MEAN_INIT = 0.0
LOG_ALPHA_COV_INIT = 2.3


class MPODuals(nn.Module):
    """log η, log η_penalty (parameters: Adam on the E-steps' dual, Eq. 9) and log α_μ, log α_Σ
    (buffers: the relative steps of ``losses.kl_dual_step``, Eq. 11), with the KL bounds ε they
    enforce. ``state_dict()`` holds exactly the four logs: checkpoints keep their "duals" format.
    """

    def __init__(self, cfg: TrainConfig) -> None:
        super().__init__()
        self.log_temperature = nn.Parameter(torch.tensor(LOG_TEMPERATURE_INIT))
        self.log_temperature_penalty = nn.Parameter(torch.tensor(LOG_TEMPERATURE_INIT))
        self.register_buffer("log_alpha_mean", torch.tensor(LOG_ALPHA_MEAN_INIT))
        self.register_buffer("log_alpha_cov", torch.tensor(LOG_ALPHA_COV_INIT))
        self.epsilon, self.epsilon_penalty = cfg.epsilon, cfg.epsilon_penalty  # Eq. 9's ε
        self.epsilon_mean, self.epsilon_cov = cfg.epsilon_mean, cfg.epsilon_cov  # Eq. 11's
        self.lr = cfg.dual_lr
        # Both E-steps' bounds as one [2, 1] column, for the stacked E-step of the fused update
        # (made once: not part of a checkpoint).
        both = torch.tensor([[cfg.epsilon], [cfg.epsilon_penalty]])
        self.register_buffer("e_step_epsilons", both, persistent=False)

    def log_temperatures(self) -> torch.Tensor:
        """[log η, log η_penalty] as a [2, 1] column, beside ``e_step_epsilons``."""
        return torch.stack([self.log_temperature, self.log_temperature_penalty]).unsqueeze(-1)

    @property
    def alpha_mean(self) -> torch.Tensor:
        return self.log_alpha_mean.exp()

    @property
    def alpha_cov(self) -> torch.Tensor:
        return self.log_alpha_cov.exp()

    def project_temperatures_(self) -> None:
        """Clamp both temperatures into their bounds (after each optimiser step)."""
        with torch.no_grad():
            self.log_temperature.clamp_(LOG_TEMPERATURE_MIN, LOG_TEMPERATURE_MAX)
            self.log_temperature_penalty.clamp_(LOG_TEMPERATURE_MIN, LOG_TEMPERATURE_MAX)

    def kl_step_(self, kl_mean: torch.Tensor, kl_cov: torch.Tensor) -> None:
        """Step α_μ and α_Σ towards the level that holds C_μ ≤ ε_μ and C_Σ ≤ ε_Σ (Eq. 11)."""
        for log_alpha, kl, epsilon in (
            (self.log_alpha_mean, kl_mean, self.epsilon_mean),
            (self.log_alpha_cov, kl_cov, self.epsilon_cov),
        ):
            losses.kl_dual_step(log_alpha, kl, epsilon, self.lr, ALPHA_MIN, ALPHA_MAX)
