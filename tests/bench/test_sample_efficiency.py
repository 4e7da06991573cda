"""bench/sample_efficiency.py on tiny budgets: the shared evaluation, the clock, the JSON line and
its errors; SB3's side only where its venv is already installed (the bench installs it)."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from support.patience import patient

BENCH = Path(__file__).resolve().parents[2] / "bench"
sys.path.insert(0, str(BENCH))

import eval_protocol  # noqa: E402
import sample_efficiency  # noqa: E402

from trainer.actor import ActingPolicy, build_policy  # noqa: E402
from trainer.config import TrainConfig  # noqa: E402
from trainer.tasks import make_env  # noqa: E402

SCRIPT = str(BENCH / "sample_efficiency.py")
SB3_PYTHON = BENCH / ".peers" / "sb3-venv" / "bin" / "python"


def _random_policy(seed: int) -> tuple[ActingPolicy, object]:
    """Our policy with a mean head big enough to push the cart around (fresh ones act ≈ 0)."""
    cfg = TrainConfig(task="cartpole-swingup", method="original")
    env = make_env("cartpole-swingup", seed=eval_protocol.EVAL_SEED, reward_mode="original")
    torch.manual_seed(seed)
    net = build_policy(cfg, env)
    torch.nn.init.normal_(net.mean.weight, std=2.0)
    return ActingPolicy(net, env, seed), env


def test_the_bench_scores_a_policy_by_the_suite_return_our_env_trains_it_on():
    policy, env = _random_policy(0)
    no_goal = np.zeros(0, np.float32)

    def act(obs):
        return policy.to_env(policy.act(obs, no_goal, sample=False)[0])

    # The same policy mean in the trainer's own env (same seed, the suite's reward): the sum of
    # the reward it trains on, episode by episode.
    ours = []
    for _ in range(2):
        step, total = env.reset(), 0.0
        while not step.last:
            step = env.step(act(step.obs))
            total += step.reward
        ours.append(total)
    bench = eval_protocol.suite_returns(act, episodes=2)
    assert bench == pytest.approx(ours, abs=1e-3)
    assert ours[0] != ours[1]  # two episodes from different initial states
    assert min(bench) > 0.0 and max(bench) < 1000.0
    # Every evaluation starts from the same states, whichever agent it scores.
    assert eval_protocol.suite_returns(act, episodes=2) == bench


def test_training_clock_leaves_out_the_paused_evaluation():
    clock = eval_protocol.TrainingClock()
    clock.start()
    time.sleep(0.05)

    def slow_policy(obs):
        time.sleep(0.0002)  # 5 episodes x 1000 steps: >= 1 s of evaluation
        return np.zeros(1)

    point = eval_protocol.evaluate_point(1000, slow_policy, clock, episodes=5)
    assert point["eval_s"] >= 1.0
    assert 0.04 <= point["wall_s"] < 0.5
    assert point["step"] == 1000 and len(point["returns"]) == 5
    assert point["return"] == pytest.approx(np.mean(point["returns"]), abs=0.01)
    time.sleep(0.05)
    assert 0.09 <= clock.seconds()[0] < 0.6  # running again after the evaluation


def test_steps_to_800_is_the_first_evaluation_at_or_above_it():
    curve = [
        {"step": 10_000, "return": 300.0, "wall_s": 10.0},
        {"step": 20_000, "return": 800.0, "wall_s": 25.0},
        {"step": 30_000, "return": 850.0, "wall_s": 40.0},
    ]
    assert sample_efficiency.steps_to(curve) == (20_000, 25.0)
    assert sample_efficiency.steps_to(curve[:1]) == (None, None)


@pytest.mark.slow  # the bench trains in a process of its own
def test_tiny_run_ends_with_the_json_line():
    proc = subprocess.run(
        [sys.executable, SCRIPT, "--steps", "1500", "--eval-every", "500", "--no-sac"],
        capture_output=True, text=True, timeout=patient(240),
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = proc.stdout.strip().splitlines()
    result = json.loads(lines[-1])
    for key in ("ours_steps_to_800", "sac_steps_to_800", "ours_wall_s_to_800", "sac_wall_s_to_800"):
        assert key in result
    assert result["ours_steps_to_800"] is None  # 1500 steps cannot swing up
    assert result["curves"]["sac"] is None and result["target_met"] is None and not result["sac"]
    curve = result["curves"]["ours"]
    assert [p["step"] for p in curve] == [500, 1000, 1500]
    assert all(len(p["returns"]) == 5 and 0 <= p["return"] < 1000 for p in curve)
    walls = [p["wall_s"] for p in curve]
    assert walls == sorted(walls)  # training time only grows
    assert sum(line.startswith("ours step") for line in lines) == 3  # progress before the JSON


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--quick", "--steps", "1000"], "--quick"),
        (["--steps", "25000"], "multiple of --eval-every"),
        (["--eval-episodes", "3"], "--eval-episodes"),
        (["--steps", "0"], "--steps"),
        (["--steps", str(10**8)], "--steps"),
        (["--seed", "-1"], "--seed"),
        (["--bogus"], "--bogus"),
    ],
)
def test_bad_arguments_are_one_line_and_exit_2(args, needle):
    proc = subprocess.run([sys.executable, SCRIPT, *args], capture_output=True, text=True)
    assert proc.returncode == 2
    assert needle in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert proc.stdout == ""


@pytest.mark.slow  # SB3's SAC trains in a process of its own
@pytest.mark.skipif(not SB3_PYTHON.exists(), reason="SB3 venv not installed (the bench does it)")
def test_sac_peer_reports_curve_points_after_go_and_exits_when_the_bench_goes():
    cmd = [str(SB3_PYTHON), str(BENCH / "sac_dmc.py"), "--eval-every", "500"]
    with subprocess.Popen(
        [*cmd, "--steps", "1000"], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    ) as proc:
        about = json.loads(proc.stdout.readline())
        assert about["ready"] and about["settings"]["learning_starts"] == 5000
        assert about["settings"]["policy_kwargs"] == {"net_arch": [256, 256]}  # as given to SAC
        proc.stdin.write("go\n")
        proc.stdin.flush()
        points = [json.loads(proc.stdout.readline()) for _ in range(2)]
        assert json.loads(proc.stdout.readline()) == {"done": True}
        proc.stdin.close()
        assert proc.wait(timeout=patient(60)) == 0
    assert [p["step"] for p in points] == [500, 1000]
    assert all(len(p["returns"]) == 5 and 0 <= p["return"] < 1000 for p in points)
    # A bench that dies mid-run (its end of the pipe closes) takes SAC with it.
    with subprocess.Popen(
        [*cmd, "--steps", "1000000"], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    ) as proc:
        assert json.loads(proc.stdout.readline())["ready"]
        proc.stdin.write("go\n")
        proc.stdin.close()
        assert proc.wait(timeout=patient(30)) != 0
