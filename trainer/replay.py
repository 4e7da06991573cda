"""Sequence replay for Retrace: short runs of consecutive transitions of one episode.

Each transition keeps the behaviour policy's log-probability of its action, so the learner can
form the trace coefficients c = min(1, π/b) of Eq. 7. Transitions from different actors arrive
interleaved, so every actor writes its own ring (a "stream"); sequences never cross streams or
episode boundaries.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FIELDS = ("obs", "goal", "action", "logp", "reward", "costs", "discount", "next_obs")


@dataclass
class Transitions:
    """A batch of transitions in time order (arrays with a leading time axis)."""

    obs: np.ndarray
    goal: np.ndarray
    action: np.ndarray
    logp: np.ndarray
    reward: np.ndarray
    costs: np.ndarray
    discount: np.ndarray
    next_obs: np.ndarray
    episode: np.ndarray
    """episode index within the actor that produced them (sequences stay inside one)"""

    def __len__(self) -> int:
        return len(self.reward)


def _layout(shapes: dict[str, tuple[int, ...]]) -> dict[str, tuple[slice, tuple[int, ...]]]:
    """Column range and shape of every field inside one row of a ring's float32 storage."""
    out, start = {}, 0
    for k in FIELDS:
        width = int(np.prod(shapes[k], dtype=np.int64))
        out[k] = (slice(start, start + width), shapes[k])
        start += width
    return out


class _Ring:
    """All fields of a transition side by side in one float32 row, so that sampling a batch is
    a single gather (and one tensor for the learner) instead of one per field."""

    def __init__(self, capacity: int, shapes: dict[str, tuple[int, ...]]) -> None:
        self.capacity = capacity
        self.layout = _layout(shapes)
        width = max(sl.stop for sl, _ in self.layout.values())
        self.storage = np.zeros((capacity, width), np.float32)
        self.episode = np.full(capacity, -1, np.int64)
        self.ptr = 0
        self.size = 0

    def add(self, tr: Transitions) -> None:
        n = len(tr)
        if n > self.capacity:  # only the newest rows fit
            tr = Transitions(**{k: getattr(tr, k)[-self.capacity :] for k in (*FIELDS, "episode")})
            n = self.capacity
        idx = (self.ptr + np.arange(n)) % self.capacity
        for k, (sl, _) in self.layout.items():
            self.storage[idx, sl] = getattr(tr, k).reshape(n, -1)
        self.episode[idx] = tr.episode
        self.ptr = (self.ptr + n) % self.capacity
        self.size = min(self.size + n, self.capacity)

    def sample_starts(self, n: int, length: int, rng: np.random.Generator) -> np.ndarray:
        """Physical indices [n, length] of sequences lying inside one episode."""
        oldest = (self.ptr - self.size) % self.capacity
        out = np.empty((0, length), np.int64)
        for _ in range(100):  # rejection sampling; almost all starts are valid
            logical = rng.integers(0, self.size - length + 1, size=2 * n)
            idx = (oldest + logical[:, None] + np.arange(length)) % self.capacity
            ok = self.episode[idx[:, 0]] == self.episode[idx[:, -1]]
            out = np.concatenate([out, idx[ok]])
            if len(out) >= n:
                return out[:n]
        raise RuntimeError("replay holds no sequence of the requested length inside an episode")


class SequenceReplay:
    """Per-actor ring buffers of transitions; samples [T, B] sequences."""

    def __init__(
        self,
        capacity: int,
        obs_size: int,
        goal_size: int,
        action_size: int,
        n_costs: int,
        streams: int = 1,
        seed: int = 0,
    ) -> None:
        shapes = {
            "obs": (obs_size,),
            "goal": (goal_size,),
            "action": (action_size,),
            "logp": (),
            "reward": (),
            "costs": (n_costs,),
            "discount": (),
            "next_obs": (obs_size,),
        }
        per_stream = max(capacity // streams, 1)
        self.rings = [_Ring(per_stream, shapes) for _ in range(streams)]
        self.rng = np.random.default_rng(seed)
        self.added = 0

    def add(self, tr: Transitions, stream: int = 0) -> None:
        self.rings[stream].add(tr)
        self.added += len(tr)

    def __len__(self) -> int:
        return sum(r.size for r in self.rings)

    def can_sample(self, length: int) -> bool:
        return any(r.size >= length for r in self.rings)

    @property
    def layout(self) -> dict[str, tuple[slice, tuple[int, ...]]]:
        """Where each field lies in a row of ``sample_rows``: (column slice, field shape)."""
        return self.rings[0].layout

    def sample_rows(self, batch: int, length: int) -> np.ndarray:
        """``batch`` sequences of ``length`` steps as one float32 array [length, batch, width]."""
        if len(self.rings) == 1:
            idx = self.rings[0].sample_starts(batch, length, self.rng).T  # [length, batch]
            return self.rings[0].storage[idx]
        sizes = np.array([r.size if r.size >= length else 0 for r in self.rings], float)
        counts = self.rng.multinomial(batch, sizes / sizes.sum())
        parts = [
            ring.storage[ring.sample_starts(int(count), length, self.rng).T]
            for ring, count in zip(self.rings, counts, strict=True)
            if count > 0
        ]
        return parts[0] if len(parts) == 1 else np.concatenate(parts, axis=1)

    def sample(self, batch: int, length: int) -> dict[str, np.ndarray]:
        """``batch`` sequences of ``length`` steps: arrays [length, batch, ...] per field."""
        rows = self.sample_rows(batch, length)
        return split_fields(rows, self.layout)


def split_fields(rows, layout: dict[str, tuple[slice, tuple[int, ...]]]) -> dict:
    """Per-field views [..., *shape] of rows [..., width] (numpy arrays or torch tensors)."""
    lead = tuple(rows.shape[:-1])
    return {k: rows[..., sl].reshape(*lead, *shape) for k, (sl, shape) in layout.items()}
