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
from trainer.networks import GaussianPolicy, Tanh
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


_HALF_LOG_2PI = 0.5 * float(np.log(2 * np.pi))


def _f64(t: torch.Tensor) -> np.ndarray:
    return t.detach().numpy().astype(np.float64)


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
                self._layers.append(("linear", (_f64(m.weight).T.copy(), _f64(m.bias))))
            elif isinstance(m, torch.nn.LayerNorm):
                self._layers.append(("norm", (_f64(m.weight), _f64(m.bias), m.eps)))
            elif isinstance(m, (Tanh, torch.nn.Tanh)):
                self._layers.append(("tanh", ()))
            elif isinstance(m, torch.nn.ELU):
                self._layers.append(("elu", ()))
            else:  # a layer the numpy replay does not know would silently act differently
                raise TypeError(f"Actor cannot replay a {type(m).__name__} layer in numpy")
        p = self.policy
        # Mean and std heads side by side: one matrix product per step for both.
        self._heads = (
            np.concatenate([_f64(p.mean.weight), _f64(p.std.weight)]).T.copy(),
            np.concatenate([_f64(p.mean.bias), _f64(p.std.bias)]),
        )
        self._action_size = p.mean.out_features

    def _forward(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        for kind, w in self._layers:
            if kind == "linear":
                x = x @ w[0] + w[1]
            elif kind == "norm":
                # mean and variance as dot products: np.mean/np.var cost ~10 µs a call
                n = x.shape[-1]
                d = x - x.sum() / n
                x = d * (w[0] / np.sqrt(d @ d / n + w[2])) + w[1]
            elif kind == "tanh":
                x = np.tanh(x)
            else:
                x = np.where(x > 0, x, np.expm1(np.minimum(x, 0)))
        out = x @ self._heads[0] + self._heads[1]
        mean, s = out[: self._action_size], 1 / (1 + np.exp(-out[self._action_size :]))
        std = self.policy.min_std + (self.policy.max_std - self.policy.min_std) * s
        return mean, std

    def act(
        self, obs: np.ndarray, goal: np.ndarray, sample: bool = True
    ) -> tuple[np.ndarray, float]:
        """(normalised action, its behaviour log-probability); the mean when ``sample`` is off."""
        x = np.concatenate([obs, goal]) if len(goal) else obs
        mean, std = self._forward(x.astype(np.float64))
        if sample:
            noise = self.rng.standard_normal(mean.shape)
            a = mean + std * noise
            sq = float(noise @ noise)
        else:
            a, sq = mean, 0.0
        # log N(a; μ, σ²) = Σ −½ε² − log σ − ½ log 2π with ε the standard normal noise
        logp = -0.5 * sq - float(np.log(std).sum()) - len(std) * _HALF_LOG_2PI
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
        env = self.env
        obs = np.empty((n, env.obs_size), np.float32)
        next_obs = np.empty((n, env.obs_size), np.float32)
        goal = np.empty((n, env.goal_size), np.float32)
        action = np.empty((n, env.action_size), np.float32)
        costs = np.empty((n, env.n_costs), np.float32)
        logp, reward, discount = np.empty(n, np.float32), np.empty(n, np.float32), np.empty(n)
        episode = np.empty(n, np.int64)
        finished: list[dict[str, float]] = []
        ep = self._ep
        for i in range(n):
            s = self.step_
            a, logp[i] = self.policy.act(s.obs, s.goal)
            nxt = env.step(self.policy.to_env(a))
            obs[i], goal[i], action[i], next_obs[i], costs[i] = s.obs, s.goal, a, nxt.obs, nxt.costs
            reward[i], discount[i], episode[i] = nxt.reward, nxt.discount, self.episode
            ep["reward"] += nxt.info.get("task_reward", nxt.reward)
            ep["cost"] += float(nxt.costs.sum())
            ep["steps"] += 1
            if nxt.last:
                steps = ep["steps"]
                finished.append(
                    {
                        "train/episode_reward": ep["reward"] / steps,
                        "train/episode_penalty": ep["cost"] / steps,
                        "train/episode_return": ep["reward"],
                    }
                )
                ep = self._ep = {"reward": 0.0, "cost": 0.0, "steps": 0}
                self.episode += 1
                nxt = env.reset()
            self.step_ = nxt
        tr = Transitions(
            obs=obs, goal=goal, action=action, logp=logp, reward=reward, costs=costs,
            discount=discount.astype(np.float32), next_obs=next_obs, episode=episode,
        )  # fmt: skip
        return tr, finished


def _actor_main(
    cfg_json: str,
    index: int,
    out: Any,
    weights_in: Any,
    stop: Any,
    chunk: int,
    ready: Any,
    go: Any,
) -> None:
    """Body of one actor process: collect chunks until told to stop."""
    torch.set_num_threads(1)
    cfg = TrainConfig.model_validate_json(cfg_json)
    actor = Actor(cfg, seed=cfg.seed + 1000 * (index + 1))
    ready.set()
    go.wait()  # all actors start acting together (see ActorPool)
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
        ready, go = [ctx.Event() for _ in range(cfg.actors)], ctx.Event()
        self.procs = [
            ctx.Process(
                target=_actor_main,
                args=(cfg.model_dump_json(), i, self.out, q, self.stop, chunk, ready[i], go),
                daemon=True,
            )
            for i, q in enumerate(self.weight_queues)
        ]
        self.publish(weights)
        for p in self.procs:
            p.start()
        # Process start-up (imports, physics) takes seconds and differs between actors, while
        # acting runs at thousands of steps/s: without a common start the first actor could
        # fill a short run's replay alone. Wait until every actor is built, then release all.
        while not all(e.wait(timeout=0.05) for e in ready):
            dead = [i for i, p in enumerate(self.procs) if not p.is_alive()]
            if dead:
                self.close()
                raise RuntimeError(f"actor process {dead[0]} exited during start-up")
        go.set()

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
