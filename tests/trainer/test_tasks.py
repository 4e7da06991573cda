"""Task environments against the dm_control suite and against physics computed independently."""

from __future__ import annotations

import math
import subprocess
import sys

import mujoco
import numpy as np
import pytest
from dm_control import suite
from dm_control.suite import cartpole, humanoid
from support.patience import patient

from trainer.task_specs import TASK_SPECS, get_spec
from trainer.tasks import make_env

ALL = sorted(TASK_SPECS)
CONTROL_TERM_TASKS = [n for n in ALL if not TASK_SPECS[n].velocity_task]


def random_actions(env, n, seed=1):
    rng = np.random.RandomState(seed)
    return rng.uniform(env.action_low, env.action_high, size=(n, env.action_size))


def run(env, actions):
    return [env.reset()] + [env.step(a) for a in actions]


# ---- independent computations from raw physics data ----------------------------------------


def hinge_or_slide_dofs(physics):
    """The dof each actuator drives (every suite actuator here has a 1-dof joint)."""
    joints = physics.model.actuator_trnid[:, 0]
    return physics.model.jnt_dofadr[joints]


def joint_force_norm(physics):
    """‖generalised actuator force‖₂: what the motors push on their joints."""
    return np.linalg.norm(physics.data.qfrc_actuator)


def joint_power(physics):
    """Σ |τ_joint · q̇_joint| from generalised forces and velocities, not actuator space."""
    dofs = hinge_or_slide_dofs(physics)
    return np.abs(physics.data.qfrc_actuator[dofs] * physics.data.qvel[dofs]).sum()


INDEPENDENT_COST = {
    "cartpole-swingup": joint_force_norm,
    "humanoid-stand": joint_force_norm,
    "humanoid-walk": joint_force_norm,
    "cheetah-velocity": joint_power,
}

SUITE_TASK = {  # the suite's own task objects, to score our physics with the suite's reward
    "cartpole-swingup": lambda: cartpole.Balance(swing_up=True, sparse=False),
    "humanoid-stand": lambda: humanoid.Humanoid(move_speed=0, pure_state=False),
    "humanoid-walk": lambda: humanoid.Humanoid(move_speed=1, pure_state=False),
}


def control_factor(u):
    """The suite's small_control factor written out: quadratic tolerance is 1 − u² on |u| ≤ 1."""
    return (4 + np.mean(1 - np.clip(np.abs(u), 0, 1) ** 2)) / 5


def torso_forward_velocity(physics):
    """World-frame x velocity of the torso's frame origin, from MuJoCo's object velocity."""
    out = np.zeros(6)
    torso = physics.model.name2id("torso", "body")
    # XBODY: the body's frame (BODY would be its inertial frame, centred on its own COM).
    mujoco.mj_objectVelocity(physics.model.ptr, physics.data.ptr, mujoco.mjtObj.mjOBJ_XBODY,
                             torso, out, 0)  # fmt: skip
    return out[3]


# ---- shapes, registry and specs -------------------------------------------------------------


@pytest.mark.parametrize("name", ALL)
def test_reset_and_step_shapes(name):
    env = make_env(name, seed=0)
    spec = get_spec(name)
    assert env.spec is spec and env.n_costs == len(spec.cost_names)
    for step in run(env, random_actions(env, 3)):
        assert step.obs.shape == (env.obs_size,) and step.obs.dtype == np.float32
        assert step.goal.shape == (env.goal_size,) and step.goal.dtype == np.float32
        assert step.costs.shape == (env.n_costs,) and step.costs.dtype == np.float32
        assert np.all(np.isfinite(step.obs)) and isinstance(step.reward, float)
        assert step.discount == 1.0 and not step.last
    assert env.action_size == env.action_low.shape[0] == env.action_high.shape[0]
    assert np.all(env.action_low < env.action_high)


@pytest.mark.parametrize("name", ALL)
def test_spec_timing_matches_suite(name):
    spec = get_spec(name)
    suite_env = suite.load(spec.domain, spec.task)
    assert suite_env.control_timestep() == pytest.approx(spec.control_timestep)
    assert suite_env.action_spec().shape == (make_env(name).action_size,)


def test_unknown_task_lists_known_names():
    with pytest.raises(KeyError, match="cartpole-swingup"):
        make_env("cartpole-balance")


def _fresh_python(*args: str) -> subprocess.CompletedProcess:
    """A new interpreter (what a trainer or the backend starts as), so sys.modules is its own."""
    return subprocess.run(
        [sys.executable, *args], capture_output=True, text=True, timeout=patient(120)
    )


def test_task_specs_import_without_heavy_dependencies():
    out = _fresh_python(
        "-c",
        "import sys, trainer.task_specs as t; "
        "bad = {'numpy', 'torch', 'dm_control', 'mujoco'} & set(sys.modules); "
        "assert not bad, bad; print(len(t.TASK_SPECS))",
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == str(len(ALL))


def test_a_trainer_usage_error_loads_neither_torch_nor_the_database_layer():
    """`python -m trainer` parses its arguments with the torch-free config and storage's parser:
    a mistyped flag is answered before torch, dm_control or SQLAlchemy load (they are most of a
    trainer process's start-up), and so is the backend's validation of a job config."""
    out = _fresh_python(
        "-c",
        "import sys, trainer.config, storage.cli, storage.limits; "
        "bad = {'torch', 'dm_control', 'sqlalchemy'} & set(sys.modules); assert not bad, bad; "
        "import storage; storage.Store; assert 'sqlalchemy' in sys.modules",
    )
    assert out.returncode == 0, out.stderr
    bad_flag = _fresh_python("-m", "trainer", "--no-such-flag")
    assert bad_flag.returncode == 2
    assert bad_flag.stderr.strip().splitlines() == ["error: unrecognized arguments: --no-such-flag"]


# ---- costs ----------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ALL)
def test_cost_is_nonnegative_and_matches_physics(name):
    env = make_env(name, seed=0)
    env.reset()
    for action in random_actions(env, 20):
        step = env.step(action)
        assert np.all(step.costs >= 0)
        expected = INDEPENDENT_COST[name](env.physics)
        assert step.costs[0] == pytest.approx(expected, rel=1e-5, abs=1e-5)
    assert step.costs[0] > 0  # random actions do work and push


@pytest.mark.parametrize("u, force", [(0.3, 3.0), (-0.7, 7.0), (5.0, 10.0), (0.0, 0.0)])
def test_cartpole_cost_is_slider_force(u, force):
    # gear 10: cost = |10·u| N, with u clipped to [−1, 1] first.
    env = make_env("cartpole-swingup")
    env.reset()
    assert env.step(np.array([u])).costs[0] == pytest.approx(force, rel=1e-6)


# ---- rewards --------------------------------------------------------------------------------


@pytest.mark.parametrize("name", CONTROL_TERM_TASKS)
def test_task_reward_is_suite_reward_without_control_factor(name):
    env = make_env(name, seed=3)
    suite_task = SUITE_TASK[name]()
    env.reset()
    for action in random_actions(env, 30) * 0.6:
        step = env.step(action)
        assert 0.0 <= step.reward <= 1.0
        factor = control_factor(action)
        assert factor < 1.0  # the test really exercises the control term
        suite_reward = suite_task.get_reward(env.physics)
        assert step.reward == pytest.approx(suite_reward / factor, rel=1e-6, abs=1e-12)
        assert step.info["original_reward"] == pytest.approx(suite_reward, rel=1e-9, abs=1e-12)


def test_control_term_vanishes_at_zero_action():
    env = make_env("humanoid-stand", seed=0)
    env.reset()
    step = env.step(np.zeros(env.action_size))
    assert step.info["task_reward"] == pytest.approx(step.info["original_reward"])


def test_cheetah_reward_is_torso_velocity():
    env = make_env("cheetah-velocity", seed=0)
    env.reset()
    for action in random_actions(env, 50):
        step = env.step(action)
        assert step.reward == pytest.approx(torso_forward_velocity(env.physics), abs=1e-9)
        assert step.info["velocity"] == step.reward and step.info["target"] == 0.5


@pytest.mark.parametrize("name", ALL)
def test_original_mode_matches_suite_over_a_full_episode(name):
    spec = get_spec(name)
    env = make_env(name, seed=7, reward_mode="original")
    suite_env = suite.load(spec.domain, spec.task, task_kwargs={"random": 7})
    ts = suite_env.reset()
    actions = random_actions(env, spec.episode_steps)
    steps = run(env, actions)
    flat = lambda obs: np.concatenate([np.ravel(v) for v in obs.values()])  # noqa: E731
    assert np.allclose(steps[0].obs, flat(ts.observation), atol=1e-6)
    for i, (step, action) in enumerate(zip(steps[1:], actions, strict=True)):
        ts = suite_env.step(action)
        assert step.reward == pytest.approx(ts.reward, abs=1e-9)
        assert step.last == ts.last() == (i == spec.episode_steps - 1)
        assert step.discount == 1.0
    assert np.allclose(step.obs, flat(ts.observation), atol=1e-4)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(actions[0])


# ---- goals, seeding, heatmaps ---------------------------------------------------------------


def test_conditional_goal_sampled_in_range_and_settable():
    env = make_env("cheetah-velocity", seed=0, target_range=(0.2, 0.8))
    assert env.goal_size == 1
    goals = []
    for _ in range(8):
        step = env.reset()
        z = float(step.goal[0])
        assert 0.2 <= z <= 0.8 and step.info["target"] == pytest.approx(z)
        goals.append(z)
    assert len(set(goals)) == len(goals)
    env.set_goal(0.6)
    step = env.step(np.zeros(env.action_size))
    assert step.goal[0] == pytest.approx(0.6) and step.info["target"] == 0.6
    assert env.reset().goal[0] != pytest.approx(0.6)  # a new episode draws a new z


def test_fixed_target_has_no_goal():
    env = make_env("cheetah-velocity", target=0.3)
    step = env.reset()
    assert env.goal_size == 0 and step.goal.shape == (0,) and step.info["target"] == 0.3
    with pytest.raises(ValueError, match="not conditional"):
        env.set_goal(0.4)
    with pytest.raises(ValueError):
        make_env("cartpole-swingup").set_goal(0.4)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"name": "cartpole-swingup", "target": 0.5}, "target"),
        ({"name": "humanoid-walk", "target_range": (0, 1)}, "target_range"),
        ({"name": "cheetah-velocity", "target": 0.5, "target_range": (0, 1)}, "target"),
        ({"name": "cheetah-velocity", "target_range": (1.0, 0.5)}, "target_range"),
        ({"name": "cheetah-velocity", "target": math.inf}, "target"),
        ({"name": "cartpole-swingup", "reward_mode": "shaped"}, "reward_mode"),
    ],
)
def test_bad_options_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=f"^{field}:"):
        make_env(**kwargs)


def test_bad_actions_are_rejected():
    env = make_env("cheetah-velocity")
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(6))
    env.reset()
    for bad in (np.zeros(5), np.array([np.nan] * 6)):
        with pytest.raises(ValueError, match="action"):
            env.step(bad)


@pytest.mark.parametrize("name", ALL)
def test_seeding_is_reproducible(name):
    kwargs = {"target_range": (0.0, 1.0)} if get_spec(name).velocity_task else {}
    a, b, c = (make_env(name, seed=s, **kwargs) for s in (4, 4, 5))
    actions = random_actions(a, 15)
    for sa, sb in zip(run(a, actions), run(b, actions), strict=True):
        assert np.array_equal(sa.obs, sb.obs) and np.array_equal(sa.goal, sb.goal)
        assert sa.reward == sb.reward and np.array_equal(sa.costs, sb.costs)
    assert not np.array_equal(a.reset().obs, c.reset().obs)


HEATMAP_QUANTITY = {  # what each heatmap axis must read, straight from the physics
    "pole angle θ [rad]": lambda p: p.named.data.qpos["hinge_1"][0],
    "pole angular velocity θ̇ [rad/s]": lambda p: p.named.data.qvel["hinge_1"][0],
    "head height [m]": lambda p: p.named.data.xpos["head", "z"],
    "torso upright (z·z)": lambda p: p.named.data.xmat["torso", "zz"],
    "centre-of-mass velocity x [m/s]": lambda p: p.named.data.sensordata["torso_subtreelinvel"][0],
    "torso forward velocity [m/s]": torso_forward_velocity,
}


@pytest.mark.parametrize("name", ALL)
def test_heatmap_axes_read_what_they_name(name):
    kwargs = {"target_range": (0.0, 1.0)} if get_spec(name).velocity_task else {}
    env = make_env(name, seed=2, **kwargs)
    step = run(env, random_actions(env, 10))[-1]
    for dim in env.spec.heatmap:
        if dim.kind == "goal":
            assert step.goal[0] == pytest.approx(env.goal[0])
            continue
        value = HEATMAP_QUANTITY[dim.name](env.physics)
        # Writing the measured value into a copy of the observation must reproduce it.
        obs, goal = step.obs.copy(), step.goal.copy()
        obs[dim.index] += 5.0
        if dim.kind == "angle":
            obs[dim.index + 1] += 5.0
        dim.apply(obs, goal, value)
        assert np.allclose(obs, step.obs, atol=1e-5)
        assert len(dim.grid(5)) == 5 and dim.grid(5)[0] == dim.low


def test_goal_axis_needs_a_conditional_env():
    dim = get_spec("cheetah-velocity").heatmap[1]
    with pytest.raises(ValueError, match="conditional"):
        dim.apply(np.zeros(17), np.zeros(0), 0.3)


# ---- the per-step fast paths equal the suite's functions -----------------------------------


def test_scalar_tolerances_equal_the_suites():
    from dm_control.utils import rewards

    from trainer.tasks.base import gaussian_tolerance

    values = [0.0, -0.0, 1e-9, -1e-9, 0.3, -0.7, 2.0, -2.0, 5.0, 17.0, -123.4]
    for margin in (2.0, 5.0):
        for x in values:
            expected = float(rewards.tolerance(x, margin=margin))
            assert gaussian_tolerance(x, margin) == pytest.approx(expected, rel=1e-15, abs=0)


@pytest.mark.parametrize("name", CONTROL_TERM_TASKS)
def test_control_factor_and_force_norm_equal_the_suites_formulas(name):
    from dm_control.utils import rewards

    from trainer.tasks.base import actuator_force_norm, suite_control_factor

    env = make_env(name, seed=2)
    env.reset()
    actions = random_actions(env, 10) * 1.5  # some beyond the bounds, clipped by the env
    actions[0] = 0.0
    for action in actions:
        env.step(action)
        physics = env.physics
        small = rewards.tolerance(
            physics.control(), margin=1, value_at_margin=0, sigmoid="quadratic"
        )
        assert suite_control_factor(physics) == pytest.approx((4 + np.mean(small)) / 5, rel=1e-15)
        gear = physics.model.actuator_gear[:, 0]
        expected = np.linalg.norm(gear * physics.data.actuator_force)
        assert actuator_force_norm(physics) == pytest.approx(expected, rel=1e-12)
