"""anycost's task environments: registry of builders, one per TaskSpec, and `make_env`.

    env = make_env("cartpole-swingup", seed=0)
    step = env.reset(); step = env.step(action)

Each task family lives in its own module beside this one (cartpole.py, humanoid.py,
cheetah.py) as a dm_control Task with `get_reward` and `get_cost` side by side; env.py wraps
it for the trainer. Static facts (units, bounds, episode length) are in trainer.task_specs.
"""

from __future__ import annotations

import os
from collections.abc import Callable

# dm_control picks an OpenGL backend when it is imported; without a display its first choice
# (GLFW) prints an X11 warning into every job log. The tasks never render pixels (the viewers
# draw the scene from poses), so without a display no GL backend is loaded unless the user
# names one in MUJOCO_GL.
if not os.environ.get("DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "disable")

import numpy as np

from trainer.task_specs import TASK_SPECS, get_spec, goal_mode
from trainer.tasks import cartpole, cheetah, humanoid
from trainer.tasks.base import REWARD_MODES, check_reward_mode
from trainer.tasks.env import Step, TaskEnv

__all__ = ["BUILDERS", "REWARD_MODES", "Step", "TaskEnv", "make_env"]

BUILDERS: dict[str, Callable] = {
    "cartpole-swingup": cartpole.build,
    "humanoid-stand": humanoid.build,
    "humanoid-walk": humanoid.build,
    "cheetah-velocity": cheetah.build,
}
assert BUILDERS.keys() == TASK_SPECS.keys(), "every TaskSpec needs a builder and vice versa"


def make_env(
    name: str,
    seed: int = 0,
    reward_mode: str = "task",
    target: float | None = None,
    target_range: tuple[float, float] | None = None,
) -> TaskEnv:
    """Build task `name` seeded with `seed` (all its randomness comes from this seed).

    reward_mode "task" gives the reward the run is bounded on, "original" the suite's own
    shaped reward. Velocity tasks take a fixed `target` (default: the spec's default bound) or
    a `target_range` (conditional: z ~ U[target_range] per episode). Unknown names raise
    KeyError listing the known tasks; bad options raise ValueError naming the option.
    """
    spec = get_spec(name)
    check_reward_mode(reward_mode)  # before building any physics
    goal = {}
    if goal_mode(spec, target, target_range) != "none":
        z_range = None if target_range is None else (float(target_range[0]), float(target_range[1]))
        goal = {"target": target, "target_range": z_range}
    random = np.random.RandomState(seed)
    return TaskEnv(spec, BUILDERS[name](spec, reward_mode, random, **goal), reward_mode)
