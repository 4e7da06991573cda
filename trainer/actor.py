"""Actors: run the behaviour policy in an environment and hand transitions to the replay
(Algorithm 1, lines 2–3).

``Actor`` runs in-process (``--actors 1``). ``ActorPool`` runs N of them in
torch.multiprocessing processes that send transition chunks through a queue and pick up new
policy weights whenever the learner publishes them (every ``weight_sync_every`` updates).
"""

from __future__ import annotations

import contextlib
import queue as queue_mod
from collections.abc import Callable
from typing import Any

import numpy as np
import torch
import torch.multiprocessing as mp

from trainer.config import TrainConfig
from trainer.methods import get_method
from trainer.networks import GaussianPolicy
from trainer.replay import Transitions
from trainer.tasks import TaskEnv, make_env


def build_env(cfg: TrainConfig, seed: int, reward_mode: str | None = None) -> TaskEnv:
    """The environment a config describes; ``reward_mode`` defaults to the method's."""
    mode = reward_mode or get_method(cfg).reward_mode
    return make_env(
        cfg.task, seed=seed, reward_mode=mode, target=cfg.target, target_range=cfg.target_range
    )


def build_policy(cfg: TrainConfig, env: TaskEnv) -> GaussianPolicy:
    return GaussianPolicy(
        env.obs_size + env.goal_size, env.action_size, cfg.policy_hidden, cfg.init_std, cfg.max_std
    )


class ActingPolicy:
    """A CPU copy of the policy that acts on single observations in normalised action space.

    Acting runs one small MLP per env step, where torch's per-call overhead costs more than the
    maths; the forward pass is therefore replayed in numpy from the torch module's weights
    (same layers, same order), which keeps the acting loop close to raw simulator speed.
    """

    def __init__(self, policy: GaussianPolicy, env: TaskEnv, seed: int) -> None:
        self.policy = policy.cpu().eval().requires_grad_(False)
        self.center = (env.action_high + env.action_low) / 2
        self.scale = (env.action_high - env.action_low) / 2
        self.rng = np.random.default_rng(seed)
        self.load(self.policy.state_dict())

    def load(self, weights: dict[str, torch.Tensor]) -> None:
        self.policy.load_state_dict(weights)
        self._layers: list[tuple[str, tuple[np.ndarray, ...]]] = []
        for m in self.policy.torso:
            if isinstance(m, torch.nn.Linear):
                self._layers.append(("linear", (m.weight.numpy().T.copy(), m.bias.numpy().copy())))
            elif isinstance(m, torch.nn.LayerNorm):
                self._layers.append(("norm", (m.weight.numpy().copy(), m.bias.numpy().copy())))
            else:
                self._layers.append(("tanh" if isinstance(m, torch.nn.Tanh) else "elu", ()))
        p = self.policy
        self._mean = (p.mean.weight.numpy().T.copy(), p.mean.bias.numpy().copy())
        self._std = (p.std.weight.numpy().T.copy(), p.std.bias.numpy().copy())

    def _forward(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        for kind, w in self._layers:
            if kind == "linear":
                x = x @ w[0] + w[1]
            elif kind == "norm":
                x = (x - x.mean()) / np.sqrt(x.var() + 1e-5) * w[0] + w[1]
            elif kind == "tanh":
                x = np.tanh(x)
            else:
                x = np.where(x > 0, x, np.expm1(np.minimum(x, 0)))
        mean = x @ self._mean[0] + self._mean[1]
        s = 1 / (1 + np.exp(-(x @ self._std[0] + self._std[1])))
        std = self.policy.min_std + (self.policy.max_std - self.policy.min_std) * s
        return mean, std

    def act(
        self, obs: np.ndarray, goal: np.ndarray, sample: bool = True
    ) -> tuple[np.ndarray, float]:
        """(normalised action, its behaviour log-probability); the mean when ``sample`` is off."""
        mean, std = self._forward(np.concatenate([obs, goal]).astype(np.float64))
        noise = self.rng.standard_normal(mean.shape) if sample else np.zeros_like(mean)
        a = mean + std * noise
        logp = float(np.sum(-0.5 * noise**2 - np.log(std) - 0.5 * np.log(2 * np.pi)))
        return a.astype(np.float32), logp

    def to_env(self, action: np.ndarray) -> np.ndarray:
        return self.center + self.scale * action


class Actor:
    """Steps one environment with the behaviour policy; collects transitions and episode stats."""

    def __init__(self, cfg: TrainConfig, seed: int, policy: GaussianPolicy | None = None) -> None:
        self.env = build_env(cfg, seed)
        self.policy = ActingPolicy(policy or build_policy(cfg, self.env), self.env, seed + 7919)
        self.step_ = self.env.reset()
        self.episode = 0
        self._ep: dict[str, float] = {"reward": 0.0, "cost": 0.0, "steps": 0}

    def collect(self, n: int) -> tuple[Transitions, list[dict[str, float]]]:
        """``n`` environment steps; the transitions and the stats of episodes that ended."""
        rows: dict[str, list] = {k: [] for k in Transitions.__dataclass_fields__}
        finished: list[dict[str, float]] = []
        for _ in range(n):
            s = self.step_
            action, logp = self.policy.act(s.obs, s.goal)
            nxt = self.env.step(self.policy.to_env(action))
            for key, value in (
                ("obs", s.obs), ("goal", s.goal), ("action", action), ("logp", logp),
                ("reward", nxt.reward), ("costs", nxt.costs), ("discount", nxt.discount),
                ("next_obs", nxt.obs), ("episode", self.episode),
            ):  # fmt: skip
                rows[key].append(value)
            self._ep["reward"] += nxt.info.get("task_reward", nxt.reward)
            self._ep["cost"] += float(nxt.costs.sum())
            self._ep["steps"] += 1
            if nxt.last:
                steps = self._ep["steps"]
                finished.append(
                    {
                        "train/episode_reward": self._ep["reward"] / steps,
                        "train/episode_penalty": self._ep["cost"] / steps,
                        "train/episode_return": self._ep["reward"],
                    }
                )
                self._ep = {"reward": 0.0, "cost": 0.0, "steps": 0}
                self.episode += 1
                nxt = self.env.reset()
            self.step_ = nxt
        tr = Transitions(**{k: np.asarray(v, dtype=np.float32) for k, v in rows.items()})
        tr.episode = tr.episode.astype(np.int64)
        return tr, finished


def _actor_main(
    cfg_json: str,
    index: int,
    out: Any,
    weights_in: Any,
    stop: Any,
    chunk: int,
) -> None:
    """Body of one actor process: collect chunks until told to stop."""
    torch.set_num_threads(1)
    cfg = TrainConfig.model_validate_json(cfg_json)
    actor = Actor(cfg, seed=cfg.seed + 1000 * (index + 1))
    while not stop.is_set():
        with contextlib.suppress(queue_mod.Empty):
            actor.policy.load(weights_in.get_nowait())
        tr, finished = actor.collect(chunk)
        out.put((index, tr, finished))


class ActorPool:
    """N actor processes; ``drain`` moves what they sent into a callback."""

    def __init__(self, cfg: TrainConfig, weights: dict[str, torch.Tensor], chunk: int = 50) -> None:
        ctx = mp.get_context("spawn")
        self.out = ctx.Queue(maxsize=64)
        self.stop = ctx.Event()
        self.weight_queues = [ctx.Queue(maxsize=1) for _ in range(cfg.actors)]
        self.procs = [
            ctx.Process(
                target=_actor_main,
                args=(cfg.model_dump_json(), i, self.out, q, self.stop, chunk),
                daemon=True,
            )
            for i, q in enumerate(self.weight_queues)
        ]
        self.publish(weights)
        for p in self.procs:
            p.start()

    def publish(self, weights: dict[str, torch.Tensor]) -> None:
        """Offer new weights to every actor; an actor that has not taken the last set keeps it."""
        for q in self.weight_queues:
            with contextlib.suppress(queue_mod.Full):
                q.put_nowait(weights)

    def drain(
        self, handle: Callable[[int, Transitions, list[dict[str, float]]], None], timeout: float
    ) -> int:
        """Pass every waiting chunk to ``handle``; wait up to ``timeout`` s for the first."""
        n = 0
        try:
            item = self.out.get(timeout=timeout)
            while True:
                handle(*item)
                n += len(item[1])
                item = self.out.get_nowait()
        except queue_mod.Empty:
            return n

    def close(self) -> None:
        self.stop.set()
        # Empty the queue so blocked puts return and the processes can see the stop flag.
        for _ in range(200):
            try:
                self.out.get(timeout=0.05)
            except queue_mod.Empty:
                if not any(p.is_alive() for p in self.procs):
                    break
        for p in self.procs:
            p.join(timeout=5)
            if p.is_alive():
                p.terminate()
