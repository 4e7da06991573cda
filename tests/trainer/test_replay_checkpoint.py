"""The replay saved beside the checkpoint a run writes when it stops: what it held comes back,
oldest first, in the streams it was in; restored episodes never join new ones into a sequence; a
file that holds anything but numbers is refused; and a run resumed from it learns on at once
instead of refilling `learning_starts` steps."""

from __future__ import annotations

import io
import pickle
import zipfile
from pathlib import Path

import numpy as np
import pytest

from storage import Store
from storage.tracker import Tracker
from trainer.checkpoint import CheckpointError, load_replay, save_replay
from trainer.config import TrainConfig
from trainer.loop import Trainer
from trainer.replay import SequenceReplay, Transitions

OBS, GOAL, ACT, COSTS = 3, 1, 2, 1


def _transitions(start: int, n: int, episode_len: int = 7) -> Transitions:
    """n transitions whose values count up from `start`, so each row is recognisable."""
    t = np.arange(start, start + n, dtype=np.float32)
    col = t[:, None]
    return Transitions(
        obs=np.repeat(col, OBS, 1), goal=np.repeat(col, GOAL, 1), action=np.repeat(col, ACT, 1),
        logp=t, reward=t, costs=np.repeat(col, COSTS, 1), discount=np.ones(n, np.float32),
        next_obs=np.repeat(col + 0.5, OBS, 1), episode=(np.arange(start, start + n) // episode_len),
    )  # fmt: skip


def _replay(capacity: int = 40, streams: int = 2) -> SequenceReplay:
    return SequenceReplay(capacity, OBS, GOAL, ACT, COSTS, streams=streams, seed=0)


def _round_trip(replay: SequenceReplay, tmp_path: Path) -> dict[str, np.ndarray]:
    save_replay(tmp_path / "replay.npz", replay.state_arrays())
    return load_replay(tmp_path / "replay.npz")


def test_a_saved_replay_comes_back_oldest_first_in_its_streams(tmp_path: Path) -> None:
    old = _replay()
    old.add(_transitions(0, 30), stream=0)  # wraps its ring of 20: rows 10–29 remain
    old.add(_transitions(100, 5), stream=1)
    new = _replay()
    assert new.load_state_arrays(_round_trip(old, tmp_path)) == len(old) == 25
    assert new.added == old.added == 35
    for ring_old, ring_new in zip(old.rings, new.rings, strict=True):
        rows_old, _ = ring_old.rows_oldest_first()
        rows_new, _ = ring_new.rows_oldest_first()
        np.testing.assert_array_equal(rows_new, rows_old)
    assert new.rings[0].rows_oldest_first()[0][0, 0] == 10.0  # the oldest row kept
    # a new transition goes after the restored ones, and the oldest is the one overwritten
    new.add(_transitions(30, 1), stream=0)
    rows, _ = new.rings[0].rows_oldest_first()
    assert rows[0, 0] == 11.0 and rows[-1, 0] == 30.0


def test_restored_episodes_never_join_new_ones_into_a_sequence(tmp_path: Path) -> None:
    old = _replay(capacity=200, streams=1)
    old.add(_transitions(0, 14, episode_len=100))  # one episode, id 0, cut by the stop
    new = _replay(capacity=200, streams=1)
    new.load_state_arrays(_round_trip(old, tmp_path))
    _, ids = new.rings[0].rows_oldest_first()
    assert set(ids.tolist()) == {-2}  # below any id an actor assigns
    new.add(_transitions(100, 14, episode_len=1000))  # a restarted actor: episode 0 again
    rows = new.sample(400, 4)["reward"]  # [T, B]
    # every sampled sequence counts up by one: none spans the restored/new boundary
    np.testing.assert_array_equal(np.diff(rows, axis=0), np.ones((3, 400)))


def test_a_smaller_replay_keeps_the_newest_rows(tmp_path: Path) -> None:
    old = _replay(capacity=40, streams=1)
    old.add(_transitions(0, 40))
    new = _replay(capacity=10, streams=1)
    assert new.load_state_arrays(_round_trip(old, tmp_path)) == 10
    assert new.rings[0].rows_oldest_first()[0][:, 0].tolist() == list(range(30, 40))


def test_a_replay_of_another_layout_is_refused_in_one_line(tmp_path: Path) -> None:
    old = _replay(streams=1)
    old.add(_transitions(0, 5))
    saved = _round_trip(old, tmp_path)
    with pytest.raises(ValueError, match="streams"):
        _replay(streams=2).load_state_arrays(saved)
    wider = SequenceReplay(40, OBS + 1, GOAL, ACT, COSTS, streams=1)
    with pytest.raises(ValueError, match="values wide"):
        wider.load_state_arrays(saved)


def test_a_replay_file_holding_a_pickle_is_refused_before_it_runs(tmp_path: Path) -> None:
    class Boom:
        def __reduce__(self):
            return (Path("/tmp/anycost-replay-pwned").touch, ())

    evil = tmp_path / "evil.npz"
    with zipfile.ZipFile(evil, "w") as zf, zf.open("rows_0.npy", "w") as f:
        np.lib.format.write_array(f, np.array([Boom()], dtype=object), allow_pickle=True)
    with pytest.raises(CheckpointError, match="refused"):
        load_replay(evil)
    assert not Path("/tmp/anycost-replay-pwned").exists()
    (tmp_path / "junk.npz").write_bytes(pickle.dumps({"rows_0": 1}))
    with pytest.raises(CheckpointError, match="refused"):
        load_replay(tmp_path / "junk.npz")


# ---- a real run, stopped and resumed ------------------------------------------------------------

FAST = dict(
    task="cartpole-swingup", steps=200, learning_starts=50, eval_every=10_000, eval_episodes=1,
    eval_max_steps=20, log_every=100, checkpoint_every=10_000, policy_hidden=(16, 16),
    critic_hidden=(16, 16), batch_size=8, seq_len=3, num_samples=4,
)  # fmt: skip


def _attempt(db: Path, run_id: int | None, resume: bool, **kw) -> tuple[Trainer, str]:
    cfg = TrainConfig(**{**FAST, **kw})
    tracker = Tracker.from_uri(f"sqlite:///{db}", data_dir=db.parent)
    tracker.start_run(config=cfg.model_dump(mode="json"), task=cfg.task, run_id=run_id)
    out = io.StringIO()
    trainer = Trainer(cfg, tracker, out=out)
    if resume:
        assert trainer.resume()
    assert trainer.run() == "succeeded"
    tracker.close()
    return trainer, out.getvalue()


@pytest.mark.slow  # trains (in this process), twice per case
@pytest.mark.parametrize("with_replay", [True, False], ids=["replay-saved", "no-replay"])
def test_a_resumed_run_learns_on_at_once_from_the_saved_replay(
    tmp_path: Path, with_replay: bool
) -> None:
    db = tmp_path / "anycost.db"
    first, _ = _attempt(db, None, False, checkpoint_replay=with_replay)
    run_id = first.tracker.run_id
    second, out = _attempt(db, run_id, True, steps=400, checkpoint_replay=with_replay)
    assert second.env_steps == 400
    more = second.learner.updates - first.learner.updates
    if with_replay:
        assert "replay of 200 transitions restored" in out
        assert len(second.replay) == 400  # the first attempt's 200 and the second's
        assert more == 200  # one update per env step from the first step after the resume
    else:
        assert "replay of" not in out
        assert len(second.replay) == 200
        assert more == 400 - (200 + 50) + 1  # waited for learning_starts fresh steps


@pytest.mark.slow  # trains (in this process)
def test_a_replay_that_cannot_be_saved_leaves_the_run_succeeded(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def disk_full(self: Trainer) -> str:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(Trainer, "save_replay", disk_full)
    trainer, out = _attempt(tmp_path / "anycost.db", None, False, steps=120)
    assert "replay not saved (OSError" in out and "a resume refills it" in out
    store = Store(f"sqlite:///{tmp_path / 'anycost.db'}", tmp_path)
    assert store.get_run(trainer.tracker.run_id).status == "succeeded"
    assert [a.kind for a in store.list_artifacts(trainer.tracker.run_id)] == ["checkpoint"]
    store.close()
