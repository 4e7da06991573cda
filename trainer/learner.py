"""The learner: one call of ``Learner.step()`` is one pass of Algorithm 1's update (lines 4–12).

The update is written out first, the plain way, one short function per step of the paper:
sample sequences; the target networks' pass; Retrace targets (policy evaluation, Eq. 7) and the
critic's loss; the λ' loss (Eq. 8); MPO's E-step (Eq. 9) and decoupled M-step (Eqs. 10–12) on
the method's action value (Q_λ' for the constrained methods). ``Learner(plain=True)`` runs it.
By default the learner runs the same update arranged for speed (trainer/fused_update.py), which
tests/trainer/test_learner.py checks against this one, compiled and not.
"""

from __future__ import annotations

import copy
import os
import shutil
import time
from collections.abc import Callable
from typing import Any, NamedTuple

import torch
from torch.distributions import Normal, kl_divergence

from trainer import losses
from trainer.adam import FusedAdam
from trainer.config import COMPILE_AUTO_MIN_STEPS, TrainConfig
from trainer.duals import MPODuals
from trainer.fused_update import CompiledLosses, detached, fused_losses
from trainer.methods import Method
from trainer.networks import Critic, GaussianPolicy
from trainer.replay import SequenceReplay, split_fields

METRICS_EVERY = 10
"""the training loop computes learner metrics on every METRICS_EVERY-th update (see loop.py)"""
KL_ADAPT_FACTOR = 1.5  # policy_lr_kl_adapt's step per KL-reference period (PPO's adaptive-KL rule)
KL_ADAPT_MIN = 1e-3  # the smallest factor on the scheduled rate

UpdateLosses = tuple[torch.Tensor, torch.Tensor, torch.Tensor, dict[str, torch.Tensor | None]]
"""critic loss (Eqs. 7 + β·8), policy loss (Eqs. 10–12), temperature loss (Eq. 9's dual), and
the detached values the KL duals and the metrics read (see ``plain_losses``)"""


def wants_compile(cfg: TrainConfig) -> bool:
    """Whether the run compiles its loss computation; ``compile="on"`` without a C++ compiler
    (which torch.compile's CPU backend needs) is a ValueError naming the option."""
    have_compiler = shutil.which(os.environ.get("CXX", "g++")) is not None  # what Inductor runs
    if cfg.compile == "on" and not have_compiler:
        raise ValueError("compile: on needs a C++ compiler (g++) for torch.compile; none found")
    if cfg.compile == "auto":
        return have_compiler and cfg.steps >= COMPILE_AUTO_MIN_STEPS
    return cfg.compile == "on"


# --- Algorithm 1, the plain form --------------------------------------------------------------
class TargetPass(NamedTuple):
    """π_old and Q' at every state s_0..s_T of the batch, no gradient: policy evaluation
    (Eq. 7) reads E_π Q', the E-step (Eq. 9) the sampled actions and their values."""

    mean: torch.Tensor  # π_old's μ [T+1, B, A]
    std: torch.Tensor  # π_old's σ [T+1, B, A]
    actions: torch.Tensor  # N samples a ~ π_old(·|s) [N, T+1, B, A]
    q: torch.Tensor  # Q'(s, a) of each, reward head first [N, T+1, B, 1 + K]


def target_pass(L: Learner, x_ext: torch.Tensor) -> TargetPass:
    with torch.no_grad():
        mean, std = L.target_policy(x_ext)
        actions = losses.gaussian_sample(mean, std, L.cfg.num_samples)
        states = x_ext.expand(actions.shape[0], *x_ext.shape)
        return TargetPass(mean, std, actions, L.target_critic.q(states, actions))


def policy_evaluation_targets(
    L: Learner, b: dict[str, torch.Tensor], x: torch.Tensor, old: TargetPass, r_bar
) -> tuple[torch.Tensor, torch.Tensor]:
    """Retrace targets Q^ret_t for every head, reward and costs (Eq. 7), and the traces c_t.

    c_t = min(1, π_old(a_t|s_t) / b(a_t|s_t)) (times ``retrace_lambda``); with ``retrace`` off
    every trace is 1, the uncorrected n-step return (see config).
    """
    cfg = L.cfg
    with torch.no_grad():
        log_pi = Normal(old.mean[:-1], old.std[:-1]).log_prob(b["action"]).sum(-1)
        traces = cfg.retrace_lambda * (log_pi - b["logp"]).exp().clamp(max=1.0)
        used = traces if cfg.retrace else torch.ones_like(traces)
        reward = L.method.transform_reward(b["reward"], r_bar)
        rewards = torch.cat([reward.unsqueeze(-1), b["costs"]], -1)  # heads: r, c_1..c_K
        discounts = (cfg.gamma * b["discount"]).unsqueeze(-1).expand_as(rewards)
        v_next = old.q[:, 1:].mean(0)  # E_π Q'(s_{t+1}, ·)
        q_replayed = L.target_critic.q(x, b["action"])  # Q'(s_t, a_t)
        targets = losses.retrace_targets(rewards, discounts, v_next, q_replayed, used[..., None])
    return targets, traces


def critic_loss(
    L: Learner, x: torch.Tensor, b: dict[str, torch.Tensor], targets: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Σ_i L(ψ_i, φ) (Eq. 7): each head's squared error to its Retrace target, the cost heads'
    weighted (``Learner.head_weights``); and Q(s_t, a_t)."""
    q = L.critic.q(x, b["action"])
    return losses.critic_loss(q, targets, L.head_weights), q


def lambda_update(
    L: Learner, x: torch.Tensor, q_r: torch.Tensor, v_bar: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """L(ψ_λ, φ) (Eq. 8), with gradient σ(λ')·(Q_r − V̄_r) on each λ'(s) and Q_r = E_π Q'_r(s, ·)
    stopped, λ' projected into [λ'_min, λ'_max]; the loss and λ', clamped and raw."""
    lam_raw = L.critic.lambda_raw(x)
    cfg = L.cfg
    loss, lam = losses.lambda_loss(lam_raw, q_r, v_bar, L.lam_min, L.lam_max, cfg.lambda_antiwindup)
    return loss, lam, lam_raw


def e_step(
    L: Learner, q: torch.Tensor, actions: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The non-parametric policy q(a|s) ∝ π_old(a|s)·exp(Q/η) within KL ε of π_old (Eq. 9) as
    weights on the N sampled actions [N, T·B], and MO-MPO's second E-step on the action-bound
    penalty with its own η and ε; the sum of the two temperature duals."""
    d = L.duals
    weights, dual = losses.e_step(q, d.log_temperature, d.epsilon)
    penalty = losses.action_penalty(actions)
    weights_penalty, dual_penalty = losses.e_step(
        penalty, d.log_temperature_penalty, d.epsilon_penalty
    )
    return weights, weights_penalty, dual + dual_penalty


def m_step(
    L: Learner,
    x: torch.Tensor,
    actions: torch.Tensor,
    weights: tuple[torch.Tensor, ...],
    mean_old: torch.Tensor,
    std_old: torch.Tensor,
) -> tuple[torch.Tensor, ...]:
    """Weighted maximum likelihood of the sampled actions (Eq. 10), decoupled (Eq. 11): the mean
    fitted with σ_old, σ with μ_old, to each E-step's weights, under C_μ ≤ ε_μ and C_Σ ≤ ε_Σ
    (Eq. 12) as the penalties α_μ·C_μ + α_Σ·C_Σ. The loss, C_μ, C_Σ, and the policy's μ and σ."""
    d = L.duals
    mean, std = (t.flatten(0, 1) for t in L.policy(x))

    def fit(w: torch.Tensor, m: torch.Tensor, s: torch.Tensor) -> torch.Tensor:
        return (w * Normal(m, s).log_prob(actions).sum(-1)).sum(0).mean()

    total = sum(fit(w, mean, std_old) + fit(w, mean_old, std) for w in weights)
    pi_old = Normal(mean_old, std_old)
    kl_mean = kl_divergence(pi_old, Normal(mean, std_old)).sum(-1).mean()  # C_μ
    kl_cov = kl_divergence(pi_old, Normal(mean_old, std)).sum(-1).mean()  # C_Σ
    loss = -total + d.alpha_mean * kl_mean + d.alpha_cov * kl_cov
    return loss, kl_mean, kl_cov, mean, std


def plain_losses(L: Learner, b: dict[str, torch.Tensor]) -> UpdateLosses:
    """Algorithm 1's lines 5–12 on one batch, step by step.

    Besides the three losses it returns, detached, what the KL duals and the metrics read: λ'
    (clamped and raw), the margin Q_r − V̄_r, the critic's and λ''s losses, Q(s_t, a_t), the
    targets and traces, C_μ and C_Σ, the task E-step's weights, the policy's Q, μ and σ, α_μ
    and α_Σ before their step, and the policy loss.
    """
    x, x_ext, r_bar, v_bar = L.inputs(b)
    # Critic update (lines 5–10): Σ_i L(ψ_i, φ) + β·L(ψ_λ, φ).
    old = target_pass(L, x_ext)
    if v_bar is not None:  # V̄(s), fixed unless bound_slack is set
        v_bar = losses.state_bound(v_bar, old.q[:, :-1, ..., 0], L.bound_slack)
    targets, traces = policy_evaluation_targets(L, b, x, old, r_bar)  # Eq. 7
    loss_q, q = critic_loss(L, x, b, targets)
    v_r = old.q[:, :-1, ..., 0].mean(0)  # E_π Q'_r(s_t, ·)
    lam = lam_raw = loss_lam = None
    loss_critic = loss_q
    if L.method.uses_lambda:
        assert v_bar is not None
        loss_lam, lam, lam_raw = lambda_update(L, x, v_r, v_bar)  # Eq. 8
        loss_critic = loss_q + L.cfg.beta * loss_lam

    # Policy update (lines 11–12): MPO on the method's action value (Q_λ', Eq. 5) at s_0..s_{T-1}.
    q_old = old.q[:, :-1]
    q_policy = L.method.policy_q(q_old[..., 0], q_old[..., 1:].sum(-1), v_bar, lam)
    actions = old.actions[:, :-1].flatten(1, 2)  # [N, T·B, A]
    weights, weights_penalty, loss_temperature = e_step(L, q_policy.flatten(1), actions)  # Eq. 9
    mean_old, std_old = old.mean[:-1].flatten(0, 1), old.std[:-1].flatten(0, 1)
    loss_policy, kl_mean, kl_cov, mean, std = m_step(  # Eqs. 10–12
        L, x, actions, (weights, weights_penalty), mean_old, std_old
    )
    aux = dict(
        lam=lam, lam_raw=lam_raw, margin=None if v_bar is None else v_r - v_bar,
        v_bar=v_bar, loss_lam=loss_lam, loss_q=loss_q, q=q, targets=targets, traces=traces,
        kl_mean=kl_mean, kl_cov=kl_cov, weights=weights, q_policy=q_policy, std=std,
        mean=mean, alpha_mean=L.duals.alpha_mean, alpha_cov=L.duals.alpha_cov,
        loss_policy=loss_policy,
    )  # fmt: skip
    return loss_critic, loss_policy, loss_temperature, detached(aux)


class Learner:
    """Networks, target networks, optimisers, the MPO duals and checkpoints around the update.

    ``plain`` runs the plain form above and steps each optimiser after its own backward pass,
    in Algorithm 1's order (the check that the fused form's single backward pass gives no loss
    a gradient on another's parameters); ``compile_update`` puts the fused form through
    torch.compile. ``immediate_cost`` is the env's c(a) the critics add to their cost heads
    (``exact_immediate_cost``; trainer/immediate_cost.py).
    """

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
        plain: bool = False,
        immediate_cost: torch.nn.Module | None = None,
    ) -> None:
        if plain and compile_update:
            raise ValueError("the plain update is not compiled: plain and compile_update conflict")
        if (immediate_cost is not None) != cfg.exact_immediate_cost:
            raise ValueError(
                "exact_immediate_cost: the learner takes the env's c(a) exactly when the option is "
                "on (trainer.immediate_cost.immediate_cost_for)"
            )
        self.cfg, self.method, self.replay, self.device = cfg, method, replay, device
        self.lam_min, self.lam_max = losses.lambda_bounds(cfg.lambda_epsilon, cfg.lambda_min)
        in_size = obs_size + goal_size
        self.policy = GaussianPolicy(
            in_size, action_size, cfg.policy_hidden, cfg.init_std, cfg.max_std
        ).to(device)
        self.critic = Critic(
            in_size, action_size, cfg.critic_hidden, n_costs, self.lam_max, method.global_lambda,
            cfg.cost_scale, immediate_cost,
        ).to(device)  # fmt: skip
        self.target_policy = copy.deepcopy(self.policy).requires_grad_(False)
        self.target_critic = copy.deepcopy(self.critic).requires_grad_(False)
        self.duals = MPODuals(cfg).to(device)
        # Fused Adam: one kernel per optimiser step instead of a dozen ops per parameter tensor.
        # torch.optim.Adam(fused=True)'s kernel without torch.optim (trainer/adam.py says why)
        self.policy_opt = FusedAdam(self.policy.parameters(), lr=cfg.policy_lr)
        self.policy_lr = cfg.policy_lr  # in force (it may be scheduled: set_policy_lr)
        # the state-dependent bound's δ in force (bound_slack_at; None: the fixed V̄_r). A
        # float or None read by the update: torch.compile traces it again once, when it is set
        self.bound_slack: float | None = cfg.bound_slack_at(0)
        self.policy_lr_unscaled = cfg.policy_lr  # the schedule's, before policy_lr_kl_adapt
        # mean policy std of the latest metrics update (before the first: the initial std)
        self.std_seen: float = cfg.init_std
        # policy_lr_kl_adapt: the factor on the scheduled rate, and the period's summed mean KL
        self.policy_lr_scale = 1.0
        self._kl_period_sum = torch.zeros((), device=self.device)
        # λ' in its own optimiser only when lambda_lr is set; otherwise one optimiser over the
        # whole critic, Table IV's single critic learning rate.
        lambda_params = self.critic.lambda_parameters() if cfg.lambda_lr is not None else []
        own = {id(p) for p in lambda_params}
        rest = [p for p in self.critic.parameters() if id(p) not in own]
        self.critic_opt = FusedAdam(rest, lr=cfg.critic_lr)
        self.lambda_opt = FusedAdam(lambda_params, lr=cfg.lambda_lr) if lambda_params else None
        self.dual_opt = FusedAdam(self.duals.parameters(), lr=cfg.dual_lr)
        self.updates = 0
        self.has_goal = goal_size > 0
        self._critic_params = list(self.critic.parameters())
        self._policy_params = list(self.policy.parameters())
        # The cost heads' error is taken on their scaled outputs (Q_c / cost_scale): weight /s².
        cost_weight = cfg.cost_loss_weight / cfg.cost_scale**2
        self.head_weights = torch.tensor([1.0] + [cost_weight] * n_costs, device=device)
        self.plain = plain
        self._losses: Callable[..., UpdateLosses] = plain_losses if plain else fused_losses
        self.compiled: CompiledLosses | None = None
        if compile_update:
            self.compiled = CompiledLosses(fused_losses, on_compile_fail)
            self._losses = self.compiled

    # --- the batch ----------------------------------------------------------------------------
    def _batch(self) -> dict[str, torch.Tensor]:
        """Sequences [T, B, ...] per field: one gather in the replay, one tensor, views of it."""
        rows = self.replay.sample_rows(self.cfg.batch_size, self.cfg.seq_len)
        return split_fields(torch.from_numpy(rows).to(self.device), self.replay.layout)

    def inputs(self, b: dict[str, torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor, Any, Any]:
        """The networks' inputs at s_0..s_{T-1} and at s_0..s_T (with z when conditional), the
        per-step bound r̄ and V̄_r = r̄/(1−γ) (both None for a method without a bound)."""
        if self.has_goal:
            x = torch.cat([b["obs"], b["goal"]], -1)
            x_last = torch.cat([b["next_obs"][-1:], b["goal"][-1:]], -1)
        else:
            x, x_last = b["obs"], b["next_obs"][-1:]
        x_ext = torch.cat([x, x_last], 0)  # next_obs[t] is obs[t+1] inside a sequence
        r_bar = self._bound(b["goal"])
        v_bar = None if r_bar is None else r_bar / (1.0 - self.cfg.gamma)
        return x, x_ext, r_bar, v_bar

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
        loss_critic, loss_policy, loss_temperature, aux = self._losses(self, b)  # lines 5–12
        self._optimise(loss_critic, loss_policy, loss_temperature)
        self.duals.kl_step_(aux["kl_mean"], aux["kl_cov"])
        self.updates += 1
        if self.cfg.policy_lr_kl_adapt:
            self._kl_period_sum += aux["kl_mean"].detach()
        if self.updates % self.cfg.target_update_period == 0:
            self.update_targets()
            if self.cfg.policy_lr_kl_adapt:
                self._adapt_policy_lr()
        if not with_metrics:
            return {}
        metrics = self._metrics(aux)
        self.std_seen = metrics["mpo/std_mean"]  # what policy_lr_std_ref scales the rate by
        return metrics

    def _optimise(
        self, loss_critic: torch.Tensor, loss_policy: torch.Tensor, loss_temperature: torch.Tensor
    ) -> None:
        """Gradient steps on the critic (line 10), the policy (line 12) and the temperatures,
        gradients clipped; then the temperatures projected into their bounds."""
        critic_opts = (self.critic_opt,) + ((self.lambda_opt,) if self.lambda_opt else ())
        steps = (
            (loss_critic, critic_opts, self._critic_params),
            (loss_policy, (self.policy_opt,), self._policy_params),
            (loss_temperature, (self.dual_opt,), None),
        )
        for _, opts, _ in steps:
            for opt in opts:
                opt.zero_grad(set_to_none=True)
        if not self.plain:  # one backward pass: the three losses share no parameters
            torch.autograd.backward([loss for loss, _, _ in steps])
        for loss, opts, params in steps:
            if self.plain:  # each loss's backward after the step before it
                loss.backward()
            if params is not None:  # the critic's norm is clipped over all of it, λ' included
                torch.nn.utils.clip_grad_norm_(params, self.cfg.grad_clip)
            for opt in opts:
                opt.step()
        self.duals.project_temperatures_()

    def _metrics(self, aux: dict[str, Any]) -> dict[str, float]:
        metrics: dict[str, float] = {}
        if aux["lam"] is not None:
            metrics.update(
                self._lambda_metrics(aux["lam"], aux["lam_raw"], aux["margin"], aux["loss_lam"])
            )
            metrics["lagrange/bound_mean"] = aux["v_bar"].mean().item()  # V̄(s) (bound_slack)
        q, targets = aux["q"], aux["targets"]
        metrics.update(
            {
                "critic/loss": aux["loss_q"].item(),
                "critic/q_r_mean": q[..., 0].mean().item(),
                "critic/q_c_mean": q[..., 1:].sum(-1).mean().item(),
                "critic/target_r_mean": targets[..., 0].mean().item(),
                "critic/retrace_c_mean": aux["traces"].mean().item(),
                "mpo/temperature": self.duals.log_temperature.exp().item(),
                "mpo/temperature_penalty": self.duals.log_temperature_penalty.exp().item(),
                "mpo/kl_mean": aux["kl_mean"].item(),
                "mpo/kl_cov": aux["kl_cov"].item(),
                "mpo/alpha_mean": aux["alpha_mean"].item(),
                "mpo/alpha_cov": aux["alpha_cov"].item(),
                "mpo/epsilon_cov": self.duals.epsilon_cov,  # ε_Σ in force (it may be scheduled)
                "mpo/policy_lr": self.policy_lr,  # likewise
                "mpo/kl_weights": _kl_from_uniform(aux["weights"]).item(),
                "mpo/q_policy_mean": aux["q_policy"].mean().item(),
                "mpo/policy_loss": aux["loss_policy"].item(),
                "mpo/std_mean": aux["std"].mean().item(),
                "mpo/mean_abs": aux["mean"].abs().mean().item(),
                "learner/updates": float(self.updates),
            }
        )
        return metrics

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

    def set_policy_lr(self, lr: float) -> None:
        """The policy's learning rate from the next update on (``policy_lr_at`` of the env step),
        times the KL-adapted factor (1 unless policy_lr_kl_adapt)."""
        self.policy_lr_unscaled = lr
        self.policy_lr = lr * self.policy_lr_scale
        self.policy_opt.lr = self.policy_lr

    def _adapt_policy_lr(self) -> None:
        """policy_lr_kl_adapt, at the end of a KL-reference period: a smaller step after a period
        whose mean KL broke ε_μ, a larger one (up to the schedule's) after one well inside it."""
        kl = self._kl_period_sum.item() / self.cfg.target_update_period  # one sync a period
        self._kl_period_sum.zero_()
        eps = self.duals.epsilon_mean
        if kl > eps:
            self.policy_lr_scale = max(self.policy_lr_scale / KL_ADAPT_FACTOR, KL_ADAPT_MIN)
        elif kl < eps / 2:
            self.policy_lr_scale = min(self.policy_lr_scale * KL_ADAPT_FACTOR, 1.0)
        self.set_policy_lr(self.policy_lr_unscaled)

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
            **({"lambda_opt": self.lambda_opt.state_dict()} if self.lambda_opt else {}),
            "duals": {k: v.cpu() for k, v in self.duals.state_dict().items()},
            "updates": self.updates,
            "policy_lr_scale": self.policy_lr_scale,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if (self.lambda_opt is None) != ("lambda_opt" not in state):
            raise ValueError(
                "lambda_lr: the checkpoint's run and this one differ in whether λ' "
                "has its own optimiser; resume with the checkpoint's lambda_lr"
            )
        for name in ("policy", "critic", "target_policy", "target_critic"):
            getattr(self, name).load_state_dict(state[name])
        for name in ("policy_opt", "critic_opt", "dual_opt"):
            getattr(self, name).load_state_dict(state[name])
        if self.lambda_opt is not None:
            self.lambda_opt.load_state_dict(state["lambda_opt"])
        self.duals.load_state_dict(state["duals"])
        self.updates = int(state["updates"])
        self.policy_lr_scale = float(state.get("policy_lr_scale", 1.0))  # older checkpoints: 1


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
