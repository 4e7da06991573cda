"""Algorithm 1's update arranged for speed: the form ``Learner`` runs by default.

The same losses as trainer/learner.py's plain form (``plain_losses``), computed where a CPU
spends less time on them. An update is a few hundred small tensor ops around one large one, the
target critic on N sampled actions at every state, so this form
- runs the target passes without autograd and computes the critic's state part φ_s(s) once per
  state, for the N sampled actions and for the replayed one, with the online critic's λ'
  branching off the same φ_s;
- runs both E-steps (Eq. 9 on Q and MO-MPO's action penalty) in one call, each with its own
  temperature and ε, and fits the policy once to their summed weights (the fit is linear in
  the weights);
- writes the Gaussian log-densities and KLs out instead of building torch.distributions objects;
- returns the three losses for one backward pass (they share no parameters);
- and, with ``compile``, goes through torch.compile (``CompiledLosses``).
tests/trainer/test_learner.py checks it, compiled and not, against the plain form.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import torch

from trainer import losses

if TYPE_CHECKING:
    from trainer.learner import Learner, UpdateLosses


def fused_losses(L: Learner, b: dict[str, torch.Tensor]) -> UpdateLosses:
    """Algorithm 1's lines 5–12 on one batch, fused: what ``plain_losses`` returns."""
    cfg, method, duals = L.cfg, L.method, L.duals
    x, x_ext, r_bar, v_bar = L.inputs(b)

    # Target networks, no autograd: π_old's samples at s_0..s_T, E_π Q' and the traces.
    with torch.no_grad():
        mean_old, std_old = L.target_policy(x_ext)
        samples = losses.gaussian_sample(mean_old, std_old, cfg.num_samples)  # [N, T+1, B, A]
        feat_old = L.target_critic.state_features(x_ext)
        q_samples = L.target_critic.q_from_features(feat_old.unsqueeze(0), samples)
        q_target = L.target_critic.q_from_features(feat_old[:-1], b["action"])
        v_ext = q_samples.mean(0)  # E_π Q'(s, ·)
        if v_bar is not None:  # V̄(s), fixed unless bound_slack is set
            v_bar = losses.state_bound(v_bar, q_samples[:, :-1, ..., 0], L.bound_slack)
        log_pi = losses.gaussian_log_prob(b["action"], mean_old[:-1], std_old[:-1])
        traces = cfg.retrace_lambda * (log_pi - b["logp"]).exp().clamp(max=1.0)
        used = traces if cfg.retrace else torch.ones_like(traces)
        reward = method.transform_reward(b["reward"], r_bar)
        rewards = torch.cat([reward.unsqueeze(-1), b["costs"]], -1)
        discounts = (cfg.gamma * b["discount"]).unsqueeze(-1)
        targets = losses.retrace_targets(  # Eq. 7
            rewards, discounts.expand_as(rewards), v_ext[1:], q_target, used.unsqueeze(-1)
        )

    # Critic and λ' (Eqs. 7, 8) on one φ_s(s).
    feat = L.critic.state_features(x)
    q = L.critic.q_from_features(feat, b["action"])
    loss_q = losses.critic_loss(q, targets, L.head_weights)
    lam = lam_raw = loss_lam = None
    loss_critic = loss_q
    if method.uses_lambda:
        assert v_bar is not None
        lam_raw = L.critic.lambda_raw(x, feat)
        loss_lam, lam = losses.lambda_loss(
            lam_raw, v_ext[:-1, ..., 0], v_bar, L.lam_min, L.lam_max, cfg.lambda_antiwindup
        )
        loss_critic = loss_q + cfg.beta * loss_lam

    # Both E-steps in one call (Eq. 9): [N, 2, T·B] weights, the two duals summed.
    q_old = q_samples[:, :-1]
    q_policy = method.policy_q(q_old[..., 0], q_old[..., 1:].sum(-1), v_bar, lam)
    a = samples[:, :-1].flatten(1, 2)  # [N, T·B, A]
    weights, loss_temperature = losses.e_step(
        torch.stack([q_policy.flatten(1), losses.action_penalty(a)], 1),
        duals.log_temperatures(),
        duals.e_step_epsilons,
    )
    # M-step (Eqs. 10–12): the decoupled fits to the summed weights, one call each.
    mean, std = (t.flatten(0, 1) for t in L.policy(x))
    mu_old, sd_old = mean_old[:-1].flatten(0, 1), std_old[:-1].flatten(0, 1)
    w = weights.sum(1)
    fit = losses.weighted_log_likelihood(a, w, mean, sd_old)
    fit = fit + losses.weighted_log_likelihood(a, w, mu_old, std)
    kl_mean, kl_cov = (k.mean() for k in losses.decoupled_kl(mu_old, sd_old, mean, std))
    alpha_mean, alpha_cov = duals.alpha_mean, duals.alpha_cov
    loss_policy = -fit + alpha_mean * kl_mean + alpha_cov * kl_cov

    aux = dict(
        lam=lam, lam_raw=lam_raw, margin=None if v_bar is None else v_ext[:-1, ..., 0] - v_bar,
        v_bar=v_bar, loss_lam=loss_lam, loss_q=loss_q, q=q, targets=targets, traces=traces,
        kl_mean=kl_mean, kl_cov=kl_cov, weights=weights[:, 0], q_policy=q_policy, std=std,
        mean=mean, alpha_mean=alpha_mean, alpha_cov=alpha_cov, loss_policy=loss_policy,
    )  # fmt: skip
    return loss_critic, loss_policy, loss_temperature, detached(aux)


def detached(aux: dict[str, torch.Tensor | None]) -> dict[str, torch.Tensor | None]:
    """What the dual steps and the metrics read: nothing flows back through them."""
    return {k: None if v is None else v.detach() for k, v in aux.items()}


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
