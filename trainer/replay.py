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

    def rows_oldest_first(self) -> tuple[np.ndarray, np.ndarray]:
        """(storage rows, episode ids) of what the ring holds, oldest first."""
        idx = (self.ptr - self.size + np.arange(self.size)) % self.capacity
        return self.storage[idx], self.episode[idx]

    def refill(self, rows: np.ndarray, episode: np.ndarray) -> None:
        """Hold exactly `rows` (oldest first; the newest `capacity` of them if more)."""
        rows, episode = rows[-self.capacity :], episode[-self.capacity :]
        n = len(rows)
        self.storage[:n], self.episode[:n] = rows, episode
        self.episode[n:] = -1
        self.size, self.ptr = n, n % self.capacity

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

    # --- a checkpoint's copy ---------------------------------------------------------------
    def state_arrays(self) -> dict[str, np.ndarray]:
        """What the replay holds as plain arrays (per stream, oldest first), for a checkpoint."""
        out: dict[str, np.ndarray] = {"added": np.array(self.added, np.int64)}
        for i, ring in enumerate(self.rings):
            out[f"rows_{i}"], out[f"episode_{i}"] = ring.rows_oldest_first()
        return out

    def load_state_arrays(self, arrays: dict[str, np.ndarray]) -> int:
        """Refill from `state_arrays()`'s output; the number of transitions restored.

        ValueError (one line) when the arrays are not this replay's layout (another task, another
        number of actor streams). The restored episodes get ids below every id an actor assigns
        (≤ -2), so that no sequence joins a restored episode to a new one of the same id.
        """
        names = {f"{p}_{i}" for i in range(len(self.rings)) for p in ("rows", "episode")}
        if set(arrays) != names | {"added"}:
            raise ValueError(
                f"the saved replay has other streams than this run's {len(self.rings)}"
            )
        width = self.rings[0].storage.shape[1]
        for i in range(len(self.rings)):
            rows, ep = arrays[f"rows_{i}"], arrays[f"episode_{i}"]
            if rows.ndim != 2 or rows.shape[1] != width or ep.shape != (len(rows),):
                raise ValueError(f"the saved replay's rows are not {width} values wide")
        stored = [arrays[f"episode_{i}"] for i in range(len(self.rings))]
        shift = max((int(e.max()) for e in stored if len(e)), default=0) + 2
        for i, ring in enumerate(self.rings):
            rows = arrays[f"rows_{i}"].astype(np.float32, copy=False)  # float32 as saved: no copy
            ring.refill(rows, stored[i].astype(np.int64, copy=False) - shift)
        self.added = int(arrays["added"])
        return len(self)

    def sample(self, batch: int, length: int) -> dict[str, np.ndarray]:
        """``batch`` sequences of ``length`` steps: arrays [length, batch, ...] per field."""
        rows = self.sample_rows(batch, length)
        return split_fields(rows, self.layout)


def split_fields(rows, layout: dict[str, tuple[slice, tuple[int, ...]]]) -> dict:
    """Per-field views [..., *shape] of rows [..., width] (numpy arrays or torch tensors)."""
    lead = tuple(rows.shape[:-1])
    return {k: rows[..., sl].reshape(*lead, *shape) for k, (sl, shape) in layout.items()}
