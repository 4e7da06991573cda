"""What each ``--method`` changes, as data: one code path serves all six.

Every method learns Q_r and one Q_c per cost with the same critic (the cost heads are also the
diagnostics of the unconstrained runs); they differ only in the reward stream the env gives,
how that reward is transformed before Q_r learns it, and which combination of the Q heads the
policy improves:

    constrained         Q_λ'(s,a) with a state-dependent λ'(s[, z])        (Sec. III-C, Eq. 5)
    constrained-global  Q_λ'(s,a) with one learned λ'                      (Sec. III-B, Eq. 3)
    fixed-penalty       Q_r − α·ΣQ_c, i.e. the return of r − α·c
    clipped-penalty     Q_r − α·ΣQ_c with Q_r learned on min(r, r̄)          (Table II baseline)
    unconstrained       Q_r of the task reward, no cost
    original            Q_r of the suite's own shaped reward (Table I)
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from trainer.config import TrainConfig
from trainer.losses import constrained_q


@dataclass(frozen=True)
class Method:
    name: str
    reward_mode: str
    """make_env reward_mode: "task" or "original\""""
    objective: str
    """"lagrange" (Q_λ'), "penalty" (Q_r − α ΣQ_c) or "reward" (Q_r)"""
    global_lambda: bool = False
    clip_reward: bool = False
    alpha: float = 0.0

    @property
    def uses_lambda(self) -> bool:
        return self.objective == "lagrange"

    def transform_reward(self, reward: torch.Tensor, bound: torch.Tensor | None) -> torch.Tensor:
        """The reward Q_r learns: min(r, r̄) for clipped-penalty, r otherwise."""
        if self.clip_reward:
            assert bound is not None
            return torch.minimum(reward, bound)
        return reward

    def policy_q(
        self,
        q_r: torch.Tensor,
        q_c: torch.Tensor,
        v_bar: torch.Tensor | None,
        lam: torch.Tensor | None,
    ) -> torch.Tensor:
        """The action value the policy improves; ``q_c`` is already summed over cost heads."""
        if self.objective == "lagrange":
            assert v_bar is not None and lam is not None
            return constrained_q(q_r, q_c, v_bar, lam)
        if self.objective == "penalty":
            return q_r - self.alpha * q_c
        return q_r


def get_method(cfg: TrainConfig) -> Method:
    """The Method a validated config asks for."""
    alpha = cfg.alpha or 0.0
    table = {
        "constrained": Method("constrained", "task", "lagrange"),
        "constrained-global": Method("constrained-global", "task", "lagrange", global_lambda=True),
        "fixed-penalty": Method("fixed-penalty", "task", "penalty", alpha=alpha),
        "clipped-penalty": Method(
            "clipped-penalty", "task", "penalty", clip_reward=True, alpha=alpha
        ),
        "unconstrained": Method("unconstrained", "task", "reward"),
        "original": Method("original", "original", "reward"),
    }
    return table[cfg.method]
