"""Diagnostics at every evaluation: what the learner believes against what the rollout did.

The evaluation rollouts of the executed policy (sampled actions) give, for every state s_t, the
discounted Monte-Carlo returns G_r(t) = Σ_k γ^k r_{t+k} and G_c(t) of the policy the critic
estimates. Against them (issue 14's hypotheses):

- critic bias: Q_r(s_t, a_t) − G_r(t) and Q_c(s_t, a_t) − G_c(t), mean and by phase (cartpole:
  swing-up / balance). A Q_r that reads low where the slack Q_r − V̄_r is small keeps λ' at its
  upper clamp in states that in fact meet the bound.
- λ' at λ'_max in the states that meet the bound by the rollout's own return (G_r ≥ V̄_r), and in
  upright states on cartpole: there the cost should be traded, and a clamped λ' ignores it.
- the policy σ in those states: the sampled penalty of a perfect stabiliser grows with σ.

The returns are truncated at the episode's end; the learner bootstraps through the time limit, so
the tail γ^(T−t)·V(s_T) is estimated from the rollout's last rewards (held for ever), and only
states whose tail weighs γ^(T−t) ≤ TAIL_WEIGHT are scored, so an error in that estimate moves
their return by at most 1 % of it.
"""

from __future__ import annotations

import math

import numpy as np
import torch

from trainer.config import TrainConfig
from trainer.methods import Method
from trainer.tasks.env import Step

TAIL_WEIGHT = 0.01
"""score only states whose return's estimated tail has weight γ^(T−t) ≤ this"""
TAIL_STEPS = 100
"""the tail's per-step reward and cost: their means over the rollout's last TAIL_STEPS steps"""


def _upright(obs: np.ndarray) -> np.ndarray:
    """cartpole: cos θ of the pole (observation index 1) above cos 18°: the balance phase."""
    return obs[:, 1] > 0.95


PHASES = {"cartpole-swingup": ("balance", "swingup", _upright)}
"""task → (name of the phase where the mask holds, name of the rest, mask of observations)"""


def discounted_returns(x: np.ndarray, discounts: np.ndarray, gamma: float, tail: np.ndarray):
    """G(t) = x_t + γ d_t G(t+1) for [T, H] per-step values, G(T) = ``tail`` [H] (the value
    after the last step)."""
    out = np.empty_like(x, dtype=np.float64)
    g = tail.astype(np.float64)
    for t in range(len(x) - 1, -1, -1):
        g = x[t] + gamma * discounts[t] * g
        out[t] = g
    return out


class DiagnosticsProbe:
    """Collects the sampled evaluation episodes and scores the learner's critic on them."""

    def __init__(self, learner, method: Method, cfg: TrainConfig) -> None:
        self.learner, self.method, self.cfg = learner, method, cfg
        self.phases = PHASES.get(cfg.task)
        self._episodes: list[dict[str, np.ndarray]] = []
        self._current: dict[str, list] | None = None

    # --- collecting (evaluate.run_episode calls these) ----------------------------------------
    def start(self, step: Step) -> None:
        self._current = {"x": [], "goal": [], "action": [], "reward": [], "cost": [], "disc": []}
        self._obs, self._goal = step.obs, step.goal

    def record(self, action: np.ndarray, step: Step) -> None:
        cur = self._current
        assert cur is not None, "start() first"
        cur["x"].append(self._obs)
        cur["goal"].append(self._goal)
        cur["action"].append(np.asarray(action, dtype=np.float32))
        cur["reward"].append(self._learned_reward(step))
        cur["cost"].append(step.costs)
        cur["disc"].append(step.discount)
        self._obs, self._goal = step.obs, step.goal

    def finish(self) -> None:
        if self._current and self._current["x"]:
            self._episodes.append({k: np.asarray(v) for k, v in self._current.items()})
        self._current = None

    def _learned_reward(self, step: Step) -> float:
        """The reward Q_r learns: the suite's for `original`, min(r, r̄) for clipped-penalty."""
        key = "original_reward" if self.method.reward_mode == "original" else "task_reward"
        r = float(step.info.get(key, step.reward))
        if self.method.clip_reward:
            r = min(r, float(step.goal[0]) if len(step.goal) else float(self.cfg.bound))
        return r

    # --- scoring ------------------------------------------------------------------------------
    def metrics(self) -> dict[str, float]:
        """``diag/…`` metrics over the episodes collected since the last call."""
        episodes, self._episodes = self._episodes, []
        if not episodes:
            return {}
        gamma = self.cfg.gamma
        horizon = math.ceil(math.log(TAIL_WEIGHT) / math.log(gamma))
        rows: dict[str, list[np.ndarray]] = {}
        for ep in episodes:
            values = np.concatenate([ep["reward"][:, None], ep["cost"]], 1)  # [T, 1 + K]
            tail = values[-TAIL_STEPS:].mean(0) / (1.0 - gamma)
            returns = discounted_returns(values, ep["disc"], gamma, tail)
            keep = slice(0, max(len(values) - horizon, 0))  # states whose tail weighs ≤ 1 %
            for key, v in self._scored(ep, returns).items():
                rows.setdefault(key, []).append(v[keep])
        return _summarise({k: np.concatenate(v) for k, v in rows.items()}, self)

    @torch.no_grad()
    def _scored(self, ep: dict[str, np.ndarray], returns: np.ndarray) -> dict[str, np.ndarray]:
        """Per state: the critic's Q, λ', σ and the rollout's returns."""
        learner = self.learner
        x = ep["x"] if not ep["goal"].shape[-1] else np.concatenate([ep["x"], ep["goal"]], -1)
        xt = torch.as_tensor(x, dtype=torch.float32, device=learner.device)
        at = torch.as_tensor(ep["action"], dtype=torch.float32, device=learner.device)
        q = learner.critic.q(xt, at).cpu().numpy()
        _, std = learner.policy(xt)
        out = {
            "q_r": q[:, 0], "q_c": q[:, 1:].sum(-1), "g_r": returns[:, 0],
            "g_c": returns[:, 1:].sum(-1), "std": std.mean(-1).cpu().numpy(),
            "x": x.astype(np.float32),
            "v_bar": (ep["goal"][:, 0] if ep["goal"].shape[-1] else
                      np.full(len(x), np.nan if self.cfg.bound is None else self.cfg.bound))
            / (1.0 - self.cfg.gamma),
        }  # fmt: skip
        if self.method.uses_lambda:
            lam = learner.critic.lambda_raw(xt).clamp(learner.lam_min, learner.lam_max)
            out["at_max"] = (lam >= learner.lam_max - 1e-4).float().cpu().numpy()
        return out


def _summarise(s: dict[str, np.ndarray], probe: DiagnosticsProbe) -> dict[str, float]:
    if len(s["q_r"]) == 0:
        return {}
    bias_r, bias_c = s["q_r"] - s["g_r"], s["q_c"] - s["g_c"]
    out = {
        "diag/q_r_bias": float(bias_r.mean()),
        "diag/q_c_bias": float(bias_c.mean()),
        "diag/q_r_bias_abs": float(np.abs(bias_r).mean()),
        "diag/std_mean": float(s["std"].mean()),
    }
    masks: dict[str, np.ndarray] = {}
    if probe.phases is not None:
        on, off, mask_of = probe.phases
        mask = mask_of(s["x"])
        masks[on], masks[off] = mask, ~mask
    meets = s["g_r"] >= s["v_bar"]  # by the rollout's own return (NaN bound: never)
    masks["meeting"] = meets
    out["diag/meeting_frac"] = float(meets.mean())
    for name, mask in masks.items():
        if not mask.any():
            continue
        out[f"diag/q_r_bias_{name}"] = float(bias_r[mask].mean())
        out[f"diag/q_c_bias_{name}"] = float(bias_c[mask].mean())
        out[f"diag/std_{name}"] = float(s["std"][mask].mean())
        if "at_max" in s:
            out[f"diag/lambda_at_max_{name}"] = float(s["at_max"][mask].mean())
    if "at_max" in s:
        out["diag/lambda_at_max"] = float(s["at_max"].mean())
    return out


def penalty_gap(metrics: dict[str, float]) -> dict[str, float]:
    """Sampled-minus-mean penalty per window: the part of the executed penalty that is σ's."""
    out = {}
    for window in ("full", "last_half"):
        sampled, mean = (metrics.get(f"eval/{p}/penalty_{window}") for p in ("sampled", "mean"))
        if sampled is not None and mean is not None:
            out[f"diag/penalty_gap_{window}"] = sampled - mean
    return out
