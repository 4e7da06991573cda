"""The learner: one call of ``Learner.step()`` is one pass of Algorithm 1's update (lines 4–12).

It reads top to bottom like the paper: sample sequences, Retrace targets from the target
networks (Eq. 7), critic and λ' losses (Eq. 8), then MPO's E-step (Eq. 9) and decoupled M-step
(Eqs. 10–12) on the method's action value (Q_λ' for the constrained methods).

It computes exactly that update, arranged for speed on a CPU, where an update is a few hundred
small tensor ops around one large one (the target critic on N sampled actions at every state):
the target passes run without autograd, the critic's state part once per state, both E-steps
in one call, one fit to their summed weights, one backward pass for all three losses, fused
Adam, metrics only when asked for, and (``compile``) the losses through torch.compile.
tests/trainer/test_learner.py checks it, compiled and not, against the plain form of the same
update.
"""

from __future__ import annotations

import copy
import os
import shutil
import sys
import time
from collections.abc import Callable
from typing import Any

import torch

from trainer import losses
from trainer.config import COMPILE_AUTO_MIN_STEPS, TrainConfig
from trainer.methods import Method
from trainer.networks import Critic, GaussianPolicy
from trainer.replay import SequenceReplay, split_fields

METRICS_EVERY = 10
"""the training loop computes learner metrics on every METRICS_EVERY-th update (see loop.py)"""


def wants_compile(cfg: TrainConfig) -> bool:
    """Whether the run compiles its loss computation; ``compile="on"`` without a C++ compiler
    (which torch.compile's CPU backend needs) is a ValueError naming the option."""
    have_compiler = shutil.which(os.environ.get("CXX", "g++")) is not None  # what Inductor runs
    if cfg.compile == "on" and not have_compiler:
        raise ValueError("compile: on needs a C++ compiler (g++) for torch.compile; none found")
    if cfg.compile == "auto":
        return have_compiler and cfg.steps >= COMPILE_AUTO_MIN_STEPS
    return cfg.compile == "on"


class Learner:
    def __init__(
        self,
        cfg: TrainConfig,
        method: Method,
        obs_size: int,
        goal_size: int,
        action_size: int,
        n_costs: int,
        replay: SequenceReplay,
        device: torch.device,
        compile_update: bool = False,
        on_compile_fail: Callable[[str], None] | None = None,
    ) -> None:
        self.cfg, self.method, self.replay, self.device = cfg, method, replay, device
        self.lam_min, self.lam_max = losses.lambda_bounds(cfg.lambda_epsilon, cfg.lambda_min)
        in_size = obs_size + goal_size
        self.policy = GaussianPolicy(
            in_size, action_size, cfg.policy_hidden, cfg.init_std, cfg.max_std
        ).to(device)
        self.critic = Critic(
            in_size,
            action_size,
            cfg.critic_hidden,
            n_costs,
            self.lam_max,
            method.global_lambda,
            cfg.cost_scale,
        ).to(device)
        self.target_policy = copy.deepcopy(self.policy).requires_grad_(False)
        self.target_critic = copy.deepcopy(self.critic).requires_grad_(False)
        # Duals in log space. Starting at η ≈ 1, α_μ ≈ 1, α_Σ ≈ 10 (probe notes: Acme's e^10 kept
        # the policy mean frozen for ~20k updates).
        self.log_temperature = torch.zeros((), device=device, requires_grad=True)
        self.log_temperature_penalty = torch.zeros((), device=device, requires_grad=True)
        self.log_alpha_mean = torch.zeros((), device=device)
        self.log_alpha_cov = torch.full((), 2.3, device=device)
        # Fused Adam: one kernel per optimiser step instead of a dozen ops per parameter tensor.
        self.policy_opt = torch.optim.Adam(self.policy.parameters(), lr=cfg.policy_lr, fused=True)
        self.critic_opt = torch.optim.Adam(self.critic.parameters(), lr=cfg.critic_lr, fused=True)
        self.dual_opt = torch.optim.Adam(
            [self.log_temperature, self.log_temperature_penalty], lr=cfg.dual_lr, fused=True
        )
        self.updates = 0
        self.has_goal = goal_size > 0
        self._critic_params = list(self.critic.parameters())
        self._policy_params = list(self.policy.parameters())
        self._epsilons = torch.tensor([[cfg.epsilon], [cfg.epsilon_penalty]], device=device)
        # The cost heads' error is taken on their scaled outputs (Q_c / cost_scale): weight /s².
        cost_weight = cfg.cost_loss_weight / cfg.cost_scale**2
        self._head_weights = torch.tensor([1.0] + [cost_weight] * n_costs, device=device)
        self.compiled: CompiledLosses | None = None
        if compile_update:
            self.compiled = CompiledLosses(self._losses, on_compile_fail)
            self._losses = self.compiled

    # --- helpers ------------------------------------------------------------------------------
    def _batch(self) -> dict[str, torch.Tensor]:
        """Sequences [T, B, ...] per field: one gather in the replay, one tensor, views of it."""
        rows = self.replay.sample_rows(self.cfg.batch_size, self.cfg.seq_len)
        return split_fields(torch.from_numpy(rows).to(self.device), self.replay.layout)

    def _bound(self, goal: torch.Tensor) -> torch.Tensor | None:
        """Per-step bound r̄ for every state: the goal z when conditional, else the fixed one."""
        if self.has_goal:
            return goal[..., 0]
        if self.cfg.bound is None:
            return None
        # Made per call, not cached on self: an attribute set inside a compiled function
        # would make torch.compile trace the update a second time.
        return torch.full(goal.shape[:-1], self.cfg.bound, device=self.device)

    # --- Algorithm 1 --------------------------------------------------------------------------
    def step(self, with_metrics: bool = True) -> dict[str, float]:
        """One learner update; returns its metrics (namespaced keys), or {} without
        ``with_metrics`` (the loop asks only on updates whose metrics it logs: computing them
        costs dozens of small ops per update)."""
        b = self._batch()  # line 4: sample sequences [T, B, ...]
        loss_critic, loss_policy, loss_temp, aux = self._losses(b)
        cfg = self.cfg
        for opt in (self.critic_opt, self.policy_opt, self.dual_opt):
            opt.zero_grad(set_to_none=True)
        torch.autograd.backward([loss_critic, loss_policy, loss_temp])
        self._apply(aux["kl_mean"], aux["kl_cov"])

        self.updates += 1
        if self.updates % cfg.target_update_period == 0:
            self.update_targets()
        if not with_metrics:
            return {}
        metrics: dict[str, float] = {}
        lam, kl_mean, kl_cov = aux["lam"], aux["kl_mean"], aux["kl_cov"]
        q, targets, std, mean = aux["q"], aux["targets"], aux["std"], aux["mean"]
        if lam is not None:
            metrics.update(
                self._lambda_metrics(lam, aux["lam_raw"], aux["margin"], aux["loss_lam"])
            )
        metrics.update(
            {
                "critic/loss": aux["loss_q"].item(),
                "critic/q_r_mean": q[..., 0].mean().item(),
                "critic/q_c_mean": q[..., 1:].sum(-1).mean().item(),
                "critic/target_r_mean": targets[..., 0].mean().item(),
                "critic/retrace_c_mean": aux["traces"].mean().item(),
                "mpo/temperature": self.log_temperature.exp().item(),
                "mpo/temperature_penalty": self.log_temperature_penalty.exp().item(),
                "mpo/kl_mean": kl_mean.item(),
                "mpo/kl_cov": kl_cov.item(),
                "mpo/alpha_mean": aux["alpha_mean"].item(),
                "mpo/alpha_cov": aux["alpha_cov"].item(),
                "mpo/kl_weights": _kl_from_uniform(aux["weights"][:, 0]).item(),
                "mpo/q_policy_mean": aux["q_policy"].mean().item(),
                "mpo/policy_loss": loss_policy.item(),
                "mpo/std_mean": std.mean().item(),
                "mpo/mean_abs": mean.abs().mean().item(),
                "learner/updates": float(self.updates),
            }
        )
        return metrics

    def _losses(
        self, b: dict[str, torch.Tensor]
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, dict[str, torch.Tensor]]:
        """Algorithm 1's lines 5–12 on one batch: the three losses and what the metrics need."""
        cfg, method = self.cfg, self.method
        if self.has_goal:
            x = torch.cat([b["obs"], b["goal"]], -1)  # s_0..s_{T-1} (with z)
            x_last = torch.cat([b["next_obs"][-1:], b["goal"][-1:]], -1)
        else:
            x, x_last = b["obs"], b["next_obs"][-1:]
        x_ext = torch.cat([x, x_last], 0)  # s_0..s_T: next_obs[t] is obs[t+1] inside a sequence
        r_bar = self._bound(b["goal"])
        v_bar = None if r_bar is None else r_bar / (1.0 - cfg.gamma)  # V̄_r = r̄/(1−γ)

        # Target networks: π_old samples at every state, E_π Q' and the Retrace traces, all
        # without autograd (the target critic's pass over the N sampled actions is the bulk of
        # an update). The state part φ_s(s) is computed once per state, for the N sampled
        # actions and for Q'(s_t, a_t) of the replayed ones.
        with torch.no_grad():
            mean_old, std_old = self.target_policy(x_ext)
            samples = losses.gaussian_sample(mean_old, std_old, cfg.num_samples)  # [N, T+1, B, A]
            feat_old = self.target_critic.state_features(x_ext)
            q_samples = self.target_critic.q_from_features(feat_old.unsqueeze(0), samples)
            q_target = self.target_critic.q_from_features(feat_old[:-1], b["action"])
            v_ext = q_samples.mean(0)  # E_π Q'(s, ·)
            log_pi = losses.gaussian_log_prob(b["action"], mean_old[:-1], std_old[:-1])
            traces = cfg.retrace_lambda * (log_pi - b["logp"]).exp().clamp(max=1.0)  # min(1, π/b)
            # Without Retrace every trace is 1: the uncorrected n-step return (see config).
            used = traces if cfg.retrace else torch.ones_like(traces)
            reward = method.transform_reward(b["reward"], r_bar)
            rewards = torch.cat([reward.unsqueeze(-1), b["costs"]], -1)  # heads: r, c_1..c_K
            discounts = (cfg.gamma * b["discount"]).unsqueeze(-1)
            targets = losses.retrace_targets(  # Eq. 7
                rewards, discounts.expand_as(rewards), v_ext[1:], q_target, used.unsqueeze(-1)
            )

        # Critic loss (lines 5–10): Σ_i L(ψ_i, φ) + β·L(ψ_λ, φ).
        feat = self.critic.state_features(x)
        q = self.critic.q_from_features(feat, b["action"])
        loss_q = losses.critic_loss(q, targets, self._head_weights)
        lam = lam_raw = loss_lam = None
        loss_critic = loss_q
        if method.uses_lambda:
            assert v_bar is not None
            lam_raw = self.critic.lambda_raw(x, feat)
            loss_lam, lam = losses.lambda_loss(  # Eq. 8, Q_r = E_π Q_r(s, ·) stopped
                lam_raw,
                v_ext[:-1, ..., 0],
                v_bar,
                self.lam_min,
                self.lam_max,
                cfg.lambda_antiwindup,
            )
            loss_critic = loss_q + cfg.beta * loss_lam

        # Policy loss (lines 11–12): MPO on the method's action value at s_0..s_{T-1}. It does
        # not depend on the online critic (targets and λ' are stopped), so the critic, policy
        # and dual losses share one backward pass and each optimiser steps on its own gradients.
        q_old = q_samples[:, :-1]
        q_policy = method.policy_q(q_old[..., 0], q_old[..., 1:].sum(-1), v_bar, lam)
        a = samples[:, :-1].flatten(1, 2)  # [N, T·B, A]
        # Both E-steps (Eq. 9 on Q and MO-MPO's action penalty) in one call: [N, 2, T·B].
        weights, loss_temp = losses.e_step(
            torch.stack([q_policy.flatten(1), losses.action_penalty(a)], 1),
            torch.stack([self.log_temperature, self.log_temperature_penalty]).unsqueeze(-1),
            self._epsilons,
        )
        mean, std = (t.flatten(0, 1) for t in self.policy(x))
        mu_old, sd_old = mean_old[:-1].flatten(0, 1), std_old[:-1].flatten(0, 1)
        # Decoupled fits, mean with σ_old and σ with μ_old, to both weight sets at once.
        w = weights.sum(1)
        fit = losses.weighted_log_likelihood(a, w, mean, sd_old)
        fit = fit + losses.weighted_log_likelihood(a, w, mu_old, std)
        kl_mean, kl_cov = (k.mean() for k in losses.decoupled_kl(mu_old, sd_old, mean, std))
        alpha_mean, alpha_cov = self.log_alpha_mean.exp(), self.log_alpha_cov.exp()
        loss_policy = -fit + alpha_mean * kl_mean + alpha_cov * kl_cov  # Eq. 11 as a penalty

        # What the dual steps and the metrics read, detached: nothing flows back through them.
        aux = dict(
            lam=lam, lam_raw=lam_raw, margin=None if v_bar is None else v_ext[:-1, ..., 0] - v_bar,
            loss_lam=loss_lam, loss_q=loss_q, q=q, targets=targets, traces=traces,
            kl_mean=kl_mean, kl_cov=kl_cov, weights=weights, q_policy=q_policy, std=std,
            mean=mean, alpha_mean=alpha_mean, alpha_cov=alpha_cov,
        )  # fmt: skip
        aux = {k: None if v is None else v.detach() for k, v in aux.items()}
        return loss_critic, loss_policy, loss_temp, aux

    def _apply(self, kl_mean: torch.Tensor, kl_cov: torch.Tensor) -> None:
        """Clip the gradients, step the optimisers and the KL duals."""
        cfg = self.cfg
        torch.nn.utils.clip_grad_norm_(self._critic_params, cfg.grad_clip)
        torch.nn.utils.clip_grad_norm_(self._policy_params, cfg.grad_clip)
        self.critic_opt.step()
        self.policy_opt.step()
        self.dual_opt.step()
        with torch.no_grad():  # keep the temperatures inside [1e-3, 1e3]
            self.log_temperature.clamp_(-6.9, 6.9)
            self.log_temperature_penalty.clamp_(-6.9, 6.9)
        losses.kl_dual_step(self.log_alpha_mean, kl_mean, cfg.epsilon_mean, cfg.dual_lr)
        losses.kl_dual_step(self.log_alpha_cov, kl_cov, cfg.epsilon_cov, cfg.dual_lr)

    def _lambda_metrics(
        self, lam: torch.Tensor, raw: torch.Tensor, margin: torch.Tensor, loss: torch.Tensor
    ) -> dict[str, float]:
        lam_exp = lam.exp()
        return {
            "lagrange/log_lambda_mean": lam.mean().item(),
            "lagrange/lambda_mean": lam_exp.mean().item(),
            "lagrange/lambda_std": lam_exp.std().item() if lam.numel() > 1 else 0.0,
            "lagrange/lambda_min": lam_exp.min().item(),
            "lagrange/lambda_max": lam_exp.max().item(),
            "lagrange/frac_at_max": (lam >= self.lam_max - 1e-4).float().mean().item(),
            "lagrange/frac_at_min": (lam <= self.lam_min + 1e-4).float().mean().item(),
            "lagrange/raw_max": raw.max().item(),  # past λ'_max: wind-up
            "lagrange/margin_mean": margin.mean().item(),  # Q_r − V̄_r
            "lagrange/satisfied_frac": (margin >= 0).float().mean().item(),
            "lagrange/loss": loss.item(),
        }

    # --- targets, actors, checkpoints ---------------------------------------------------------
    def update_targets(self) -> None:
        """Copy the online weights into the target networks (every K updates, Appendix A-B)."""
        self.target_policy.load_state_dict(self.policy.state_dict())
        self.target_critic.load_state_dict(self.critic.state_dict())

    def policy_weights(self) -> dict[str, torch.Tensor]:
        """Policy weights on the CPU, for actors."""
        return {k: v.detach().cpu().clone() for k, v in self.policy.state_dict().items()}

    def state_dict(self) -> dict[str, Any]:
        return {
            "policy": self.policy.state_dict(),
            "critic": self.critic.state_dict(),
            "target_policy": self.target_policy.state_dict(),
            "target_critic": self.target_critic.state_dict(),
            "policy_opt": self.policy_opt.state_dict(),
            "critic_opt": self.critic_opt.state_dict(),
            "dual_opt": self.dual_opt.state_dict(),
            "duals": {
                "log_temperature": self.log_temperature.detach().cpu(),
                "log_temperature_penalty": self.log_temperature_penalty.detach().cpu(),
                "log_alpha_mean": self.log_alpha_mean.cpu(),
                "log_alpha_cov": self.log_alpha_cov.cpu(),
            },
            "updates": self.updates,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        for name in ("policy", "critic", "target_policy", "target_critic"):
            getattr(self, name).load_state_dict(state[name])
        for name in ("policy_opt", "critic_opt", "dual_opt"):
            opt = getattr(self, name)
            opt.load_state_dict(state[name])
            for group in opt.param_groups:  # a checkpoint's groups bring their own flags
                group.update(fused=True, foreach=None)
        with torch.no_grad():
            for name, value in state["duals"].items():
                getattr(self, name).copy_(value.to(self.device))
        self.updates = int(state["updates"])


class CompiledLosses:
    """A loss function through torch.compile, falling back to the function itself if compiling
    fails (a missing toolchain, an op the compiler does not support).

    One graph for the forward pass of all three losses and, through AOTAutograd, their backward:
    on a CPU an update is hundreds of small ops, and fusing them is where the time goes (about
    1.2× more updates per second here, bench/learner.py). The backward is compiled on the first
    call too (not lazily inside ``backward()``), so that a failure to compile it is caught here.
    Random draws go through ATen's generator as in eager mode (``fallback_random``): a seed gives
    the same samples compiled or not.
    """

    def __init__(self, fn: Callable, on_fail: Callable[[str], None] | None = None) -> None:
        self.eager, self.on_fail = fn, on_fail
        self.compiled = torch.compile(fn, fullgraph=True, options={"fallback_random": True})
        self.failure: str | None = None
        self._traced = False  # the first call traces and compiles, the backward included

    @property
    def active(self) -> bool:
        """True while the compiled function is in use (False after a fallback)."""
        return self.failure is None

    def __call__(self, *args: Any) -> Any:
        if self.failure is not None:
            return self.eager(*args)
        try:
            if not self._traced:
                import torch._functorch.config as functorch_config

                with functorch_config.patch(force_non_lazy_backward_lowering=True):
                    out = self.compiled(*args)
            else:
                out = self.compiled(*args)
        except Exception as e:
            first = (str(e).strip().splitlines() or [""])[0]
            self.failure = f"{type(e).__name__}: {first}"[:300]  # one line for logs and events
            print(f"torch.compile failed ({self.failure}); running eagerly", file=sys.stderr)
            if self.on_fail is not None:
                self.on_fail(self.failure)
            return self.eager(*args)
        self._traced = True
        return out


def _kl_from_uniform(weights: torch.Tensor) -> torch.Tensor:
    """KL(q ‖ uniform) of the E-step weights, averaged over states (what ε bounds)."""
    n = weights.shape[0]
    return (weights * (weights.clamp_min(1e-12) * n).log()).sum(0).mean()


def timed_steps(learner: Learner, n: int) -> tuple[dict[str, float], float]:
    """Run ``n`` updates as the training loop does (metrics on every METRICS_EVERY-th); the
    last metrics computed and the updates per second."""
    start = time.perf_counter()
    metrics: dict[str, float] = {}
    for _ in range(n):
        want = (learner.updates + 1) % METRICS_EVERY == 0 or not metrics
        metrics = learner.step(with_metrics=want) or metrics
    return metrics, n / max(time.perf_counter() - start, 1e-9)
