"""The paper's losses as small pure functions: Retrace (Eq. 7), the constraint (Eqs. 3, 5, 8) and
MPO's E-step and decoupled M-step (Eqs. 9–12). ``detach()`` sits exactly where the maths stops a
gradient. The learner strings them together: plainly in trainer/learner.py, fused for speed in
trainer/fused_update.py.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F

_HALF_LOG_2PI = 0.5 * math.log(2 * math.pi)


# --- policy evaluation ------------------------------------------------------------------------
def retrace_targets(
    rewards: torch.Tensor,
    discounts: torch.Tensor,
    v_next: torch.Tensor,
    q_target: torch.Tensor,
    traces: torch.Tensor,
) -> torch.Tensor:
    """Retrace targets Q^ret_t for t = 0..T-1 of a replayed sequence (Eq. 7).

    All inputs are [T, B, ...]: ``rewards`` r_t, ``discounts`` γ·d_t (0 after a true terminal),
    ``v_next`` = E_π Q'(s_{t+1}, ·), ``q_target`` = Q'(s_t, a_t) and ``traces`` c_t =
    min(1, π(a_t|s_t)/b(a_t|s_t)). Written recursively,
        Q^ret_t = r_t + γ d_t [V(s_{t+1}) + c_{t+1} (Q^ret_{t+1} − Q'(s_{t+1}, a_{t+1}))],
    and the sum is truncated after T steps by bootstrapping with V(s_T) (Appendix A-B).
    """
    steps = rewards.shape[0]
    out = torch.empty_like(rewards)
    ret = rewards[-1] + discounts[-1] * v_next[-1]
    out[-1] = ret
    for t in range(steps - 2, -1, -1):
        correction = traces[t + 1] * (ret - q_target[t + 1])
        ret = rewards[t] + discounts[t] * (v_next[t] + correction)
        out[t] = ret
    return out


# --- the constraint ---------------------------------------------------------------------------
def lambda_bounds(epsilon: float, lambda_min: float) -> tuple[float, float]:
    """[λ'_min, λ'_max] with (exp(λ'_max) + 1)⁻¹ = ε (Sec. III-B)."""
    return lambda_min, math.log(1.0 / epsilon - 1.0)


def state_bound(
    v_bar: torch.Tensor, q_r_samples: torch.Tensor, slack: float | None
) -> torch.Tensor:
    """V̄(s) = min(V̄_r, max_i Q_r(s, a_i) − δ), a_i ~ π_old: the state-dependent lower bound
    Sec. III-B allows ("the lower bound can also be made state-dependent").

    A fixed V̄_r cannot be met where no action reaches it (cartpole's swing-up, where the bound's
    V̄_r = 90 lies above every return), so λ' sits at λ'_max there and the cost is ignored. Capped
    at the best sampled action's return less the slack δ, the bound asks there for a policy
    within δ of the best it knows, and leaves V̄_r wherever an action clears V̄_r + δ. ``slack``
    None: the fixed V̄_r. ``q_r_samples`` is [N, ...] (target critic, no gradient)."""
    if slack is None:
        return v_bar
    return torch.minimum(v_bar, q_r_samples.max(0).values - slack)


def constrained_q(
    q_r: torch.Tensor, q_c: torch.Tensor, v_bar: torch.Tensor | float, lam: torch.Tensor
) -> torch.Tensor:
    """Q_λ' = (exp(λ')(Q_r − V̄_r) − Q_c) / (exp(λ') + 1)  (Eq. 3, per state λ' as in Eq. 5).

    Written with sigmoids, exp(λ')/(exp(λ')+1) = σ(λ') and 1/(exp(λ')+1) = σ(−λ'), so a large λ'
    cannot overflow. A convex combination: |Q_λ'| ≤ max(|Q_r − V̄_r|, |Q_c|).
    """
    return torch.sigmoid(lam) * (q_r - v_bar) - torch.sigmoid(-lam) * q_c


def lambda_loss(
    lam_raw: torch.Tensor,
    q_r_mean: torch.Tensor,
    v_bar: torch.Tensor | float,
    lam_min: float,
    lam_max: float,
    antiwindup: bool = False,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Loss whose gradient descent step is Eq. 8's update of λ', and the clamped λ'.

    λ' learns only through the first term of Q_λ''s numerator, exp(λ')·(Q_r − V̄_r), with Q_r
    stopped (``q_r_mean`` is E_π Q_r(s, ·), no gradient) and the denominator held fixed, so the
    gradient per state is σ(λ')·(Q_r − V̄_r): λ' rises while the bound is violated and falls once it
    holds. The clamp to [λ'_min, λ'_max] is a projection: gradients that would push a value already
    at a bound further out are dropped, the others pass (a sigmoid bound would saturate instead).

    The projection only stops a state's own outward gradient: through the weights it shares with
    other states the raw output can still drift past a bound (13 → 27 in 20k updates on cartpole)
    and then needs many updates to come back once the margin changes sign. ``antiwindup`` adds
    ½(λ'_raw − clip(λ'_raw))², whose gradient pulls a raw value that left the box back to it.
    """
    lam = lam_raw.clamp(lam_min, lam_max)
    grad = torch.sigmoid(lam.detach()) * (q_r_mean.detach() - v_bar)
    # Descent moves λ' by −grad: at the top, grad < 0 pushes out; at the bottom, grad > 0 does.
    blocked = ((lam_raw >= lam_max) & (grad < 0)) | ((lam_raw <= lam_min) & (grad > 0))
    grad = torch.where(blocked, torch.zeros_like(grad), grad)
    loss = (lam_raw * grad.detach()).mean()
    if antiwindup:
        loss = loss + 0.5 * (lam_raw - lam.detach()).pow(2).mean()
    return loss, lam.detach()


# --- sampling -------------------------------------------------------------------------------
def gaussian_sample(mean: torch.Tensor, std: torch.Tensor, n: int) -> torch.Tensor:
    """``n`` reparameterised samples per state from N(mean, diag std²): [n, *mean.shape]."""
    return mean + std * torch.randn((n, *mean.shape), device=mean.device, dtype=mean.dtype)


# --- MPO E-step -----------------------------------------------------------------------------
def e_step(
    q: torch.Tensor, log_temperature: torch.Tensor, epsilon: float | torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Non-parametric policy weights and the temperature dual loss (Eq. 9).

    ``q`` is [N, B]: N sampled actions per state. The weights are softmax_N(Q/η) with Q and η
    stopped; the dual g(η) = η·ε + η·mean_B log mean_N exp(Q/η) is minimised over η (in log space).

    Several E-steps with their own temperatures run as one: ``q`` [N, K, B] with
    ``log_temperature`` and ``epsilon`` of shape [K, 1]; the duals of the K objectives are summed
    (each temperature only sees its own term, so the gradients are those of K separate calls).
    """
    temperature = log_temperature.exp()
    q = q.detach()
    weights = torch.softmax(q / temperature.detach(), dim=0)
    log_mean_exp = torch.logsumexp(q / temperature, dim=0) - math.log(q.shape[0])
    dual = temperature * epsilon + temperature * log_mean_exp.mean(-1, keepdim=True)
    return weights, dual.sum()


# --- MPO M-step -------------------------------------------------------------------------------
def decoupled_kl(
    mean_old: torch.Tensor, std_old: torch.Tensor, mean: torch.Tensor, std: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """C_μ and C_Σ of Eq. 12 per state, summed over action dimensions (diagonal Gaussians).

    C_μ = KL(N(μ_old, Σ_old) ‖ N(μ, Σ_old)) = ½ (μ − μ_old)ᵀ Σ_old⁻¹ (μ − μ_old)
    C_Σ = KL(N(μ_old, Σ_old) ‖ N(μ_old, Σ)) = ½ (tr(Σ⁻¹ Σ_old) − n + ln(|Σ| / |Σ_old|))
    (the paper's text swaps the two labels; the mean part is the one with μ in it).
    """
    var_old, var = std_old.pow(2), std.pow(2)
    kl_mean = 0.5 * ((mean - mean_old).pow(2) / var_old).sum(-1)
    kl_cov = 0.5 * (var_old / var - 1.0 + torch.log(var / var_old)).sum(-1)
    return kl_mean, kl_cov


def gaussian_log_prob(x: torch.Tensor, mean: torch.Tensor, std: torch.Tensor) -> torch.Tensor:
    """log N(x; μ, diag σ²), summed over the last (action) dimension.

    Written out instead of through torch.distributions.Normal: the learner calls it on every
    update and building the distribution object costs more than the arithmetic.
    """
    z = (x - mean) / std
    return (-0.5 * z.pow(2) - std.log()).sum(-1) - x.shape[-1] * _HALF_LOG_2PI


def weighted_log_likelihood(
    actions: torch.Tensor, weights: torch.Tensor, mean: torch.Tensor, std: torch.Tensor
) -> torch.Tensor:
    """Σ_N w·log N(a; μ, diag σ²), averaged over states (Eq. 10's objective).

    ``actions`` [N, B, A], ``weights`` [N, B], ``mean``/``std`` [B, A]. Linear in ``weights``, so
    the fits to two E-steps' weights on the same actions are one fit to their sum.
    """
    return (weights * gaussian_log_prob(actions, mean, std)).sum(0).mean()


def kl_dual_step(
    log_alpha: torch.Tensor,
    kl: torch.Tensor,
    epsilon: float,
    lr: float,
    floor: float,
    cap: float,
) -> None:
    """In-place update of a KL dual α in log space: log α += lr·clip((KL − ε)/ε, −1, 10).

    A relative, clipped step instead of Adam on α·(ε − KL): Adam-driven duals drift down and then
    jump by five orders of magnitude within 2k updates (measured on cartpole), freezing the policy.
    α grows while the KL exceeds ε and shrinks when it is below, inside [``floor``, ``cap``]
    (trainer/duals.py names the learner's bounds).
    """
    with torch.no_grad():
        step = ((kl.detach() - epsilon) / epsilon).clamp(-1.0, 10.0)
        log_alpha.add_(lr * step).clamp_(min=math.log(floor), max=math.log(cap))


def action_penalty(actions: torch.Tensor) -> torch.Tensor:
    """−‖a − clip(a, −1, 1)‖ per sampled action: MO-MPO's out-of-bounds objective (Acme)."""
    return -(actions - actions.clamp(-1.0, 1.0)).norm(dim=-1)


def critic_loss(
    q: torch.Tensor, targets: torch.Tensor, head_weights: torch.Tensor | None = None
) -> torch.Tensor:
    """Σ over heads of the mean squared error to the (stopped) Retrace targets (Eq. 7), each
    head's term times ``head_weights`` [H] when given."""
    per_head = F.mse_loss(q, targets.detach(), reduction="none").mean(dim=tuple(range(q.dim() - 1)))
    return (per_head if head_weights is None else per_head * head_weights).sum()
