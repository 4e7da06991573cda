"""Static description of every anycost task: names, units, bounds, episode length, heatmap axes.

This module is imported by the backend to validate job configs before a trainer process starts,
so it must stay free of torch, numpy and dm_control: standard library only. The simulated
environments themselves live in `trainer.tasks`; `tests/trainer/test_tasks.py` checks that the
numbers here agree with the environments they describe.

Observation layouts the heatmap indices refer to (flattened in the suite's own key order):
  cartpole:  [cart x, cos θ, sin θ, cart ẋ, θ̇]                                       (5)
  humanoid:  joint_angles 0–20, head_height 21, extremities 22–33, torso_vertical 34–36
             (zz = 36), com_velocity 37–39, velocity 40–66                              (67)
  cheetah:   qpos[1:] 0–7 (rootz, rooty, 6 joints), qvel 8–16 (qvel[0] = torso ẋ = 8)   (17)
"""

from __future__ import annotations

import math
from collections.abc import MutableSequence
from dataclasses import dataclass

GOAL_INDEX = -1
"""`HeatmapDim.index` value meaning "the goal z" rather than an observation entry."""

ACTION_COSTS = frozenset({"control_norm"})
"""Cost terms that are a function of the executed action alone, so that a critic can add the
immediate cost exactly (``exact_immediate_cost``): control_norm = ‖gear ⊙ u‖₂ of the action u
clipped to its bounds, gear the MuJoCo model's actuator gear (trainer/tasks/base.py computes it
from the physics for the env, trainer/immediate_cost.py from the action for the critic).
power = Σ|τ·q̇| needs the joint velocities too."""


@dataclass(frozen=True)
class HeatmapDim:
    """One axis of a λ(s) heatmap: which input it sweeps and over which range.

    `kind` says how a swept value is written into the network input:
      "obs"   obs[index] = value
      "angle" value is an angle θ (rad) whose observation is the pair (cos θ, sin θ), stored at
              obs[index] and obs[index + 1]; both entries are written, so the state stays on the
              unit circle the network was trained on
      "goal"  goal[0] = value (index is GOAL_INDEX)
    The trainer builds a heatmap by taking one reference input (an observation from `env.reset()`
    or the mean of a replay batch, and the env's goal), copying it once per grid cell and calling
    `apply` for the two axes; every other entry keeps its reference value.
    """

    name: str
    index: int
    low: float
    high: float
    kind: str = "obs"

    def __post_init__(self) -> None:
        if self.kind not in ("obs", "angle", "goal"):
            raise ValueError(f"HeatmapDim {self.name!r}: unknown kind {self.kind!r}")
        if (self.kind == "goal") != (self.index == GOAL_INDEX):
            raise ValueError(f"HeatmapDim {self.name!r}: index -1 is exactly the goal axis")
        if not self.low < self.high:
            raise ValueError(f"HeatmapDim {self.name!r}: low must be < high")

    def grid(self, n: int) -> list[float]:
        """`n` evenly spaced values from low to high inclusive."""
        if n < 2:
            raise ValueError("a heatmap axis needs at least 2 points")
        step = (self.high - self.low) / (n - 1)
        return [self.low + i * step for i in range(n)]

    def apply(
        self, obs: MutableSequence[float], goal: MutableSequence[float], value: float
    ) -> None:
        """Write `value` for this axis into one reference input, in place (works on numpy rows)."""
        if self.kind == "goal":
            if len(goal) == 0:
                raise ValueError(f"heatmap axis {self.name!r} needs a conditional (goal) task")
            goal[0] = value
        elif self.kind == "angle":
            obs[self.index] = math.cos(value)
            obs[self.index + 1] = math.sin(value)
        else:
            obs[self.index] = value


@dataclass(frozen=True)
class TaskSpec:
    """What the trainer, the backend and the dashboard need to know about one task."""

    name: str
    """anycost's name, used on the CLI and in job configs"""
    domain: str
    """dm_control suite domain"""
    task: str
    """dm_control suite task the physics, initial states and "original" reward come from"""
    reward_range: tuple[float, float]
    """range of the per-step task reward; a bound r̄ must lie inside"""
    reward_unit: str
    cost_names: tuple[str, ...]
    cost_units: tuple[str, ...]
    default_bound: float | None
    """per-step reward bound r̄ (Table I: 0.9); for velocity tasks the default target in m/s"""
    velocity_task: bool
    """reward is a velocity and the bound is a target velocity (Sec. IV-B)"""
    target_range: tuple[float, float] | None
    """default training range of z for conditional runs (Sec. III-D); None: not conditional"""
    episode_steps: int
    control_timestep: float
    """seconds per agent step"""
    heatmap: tuple[HeatmapDim, HeatmapDim]
    """the two axes of λ(s) heatmaps"""
    heatmap_fixed_target: tuple[HeatmapDim, HeatmapDim] | None = None
    """a velocity task's axes for a run with one fixed target, which has no goal z to sweep"""

    def __post_init__(self) -> None:
        lo, hi = self.reward_range
        if self.default_bound is not None and not lo <= self.default_bound <= hi:
            raise ValueError(f"{self.name}: default_bound outside reward_range")
        if self.target_range is not None and not (
            self.velocity_task and lo <= self.target_range[0] < self.target_range[1] <= hi
        ):
            raise ValueError(
                f"{self.name}: target_range needs a velocity task and must lie in range"
            )
        if len(self.cost_names) != len(self.cost_units):
            raise ValueError(f"{self.name}: one unit per cost name")

    def heatmap_axes(self, conditional: bool) -> tuple[HeatmapDim, HeatmapDim] | None:
        """The λ(s) heatmap's two axes for a run with a goal input (`conditional`) or without
        one: a goal axis needs the goal, so a fixed-target run sweeps `heatmap_fixed_target`
        instead. None where the run has no axes to sweep."""
        if conditional or all(d.kind != "goal" for d in self.heatmap):
            return self.heatmap
        return self.heatmap_fixed_target

    @property
    def episode_seconds(self) -> float:
        return self.episode_steps * self.control_timestep

    @property
    def costs_from_action(self) -> bool:
        """Every cost term is a function of the executed action alone (``ACTION_COSTS``)."""
        return all(name in ACTION_COSTS for name in self.cost_names)


_UPRIGHT_CONTROL_TASK = dict(
    reward_range=(0.0, 1.0),
    reward_unit="1",
    default_bound=0.9,  # Sec. IV-A: lower bound on the expected per-step reward of 0.9
    velocity_task=False,
    target_range=None,
    episode_steps=1000,
)

# Humanoid heatmaps: head height (stand success) against torso uprightness or forward speed.
_HEAD_HEIGHT = HeatmapDim("head height [m]", 21, 0.0, 1.8)

TASK_SPECS: dict[str, TaskSpec] = {
    spec.name: spec
    for spec in (
        TaskSpec(
            name="cartpole-swingup",
            domain="cartpole",
            task="swingup",
            # Cost = |gear·u| = |slider force| (gear 10, so 0–10 N); the paper's cartpole
            # penalties (1.918 unconstrained) only fit force units.
            cost_names=("control_norm",),
            cost_units=("N",),
            control_timestep=0.01,
            # θ = 0 upright, ±π hanging; the swing-up starts at π.
            heatmap=(
                HeatmapDim("pole angle θ [rad]", 1, -math.pi, math.pi, kind="angle"),
                HeatmapDim("pole angular velocity θ̇ [rad/s]", 4, -10.0, 10.0),
            ),
            **_UPRIGHT_CONTROL_TASK,
        ),
        TaskSpec(
            name="humanoid-stand",
            domain="humanoid",
            task="stand",
            # Cost = L2 norm of the 21 hinge torques gear·u (gears 20–120 N·m).
            cost_names=("control_norm",),
            cost_units=("N·m",),
            control_timestep=0.025,
            heatmap=(_HEAD_HEIGHT, HeatmapDim("torso upright (z·z)", 36, -1.0, 1.0)),
            **_UPRIGHT_CONTROL_TASK,
        ),
        TaskSpec(
            name="humanoid-walk",
            domain="humanoid",
            task="walk",
            cost_names=("control_norm",),
            cost_units=("N·m",),
            control_timestep=0.025,
            heatmap=(_HEAD_HEIGHT, HeatmapDim("centre-of-mass velocity x [m/s]", 37, -1.0, 3.0)),
            **_UPRIGHT_CONTROL_TASK,
        ),
        TaskSpec(
            name="cheetah-velocity",
            domain="cheetah",
            task="run",
            # Reward = forward velocity of the torso (m/s); the range spans what a trained
            # cheetah reaches (the suite's run reward saturates at 10 m/s) and going backwards.
            reward_range=(-5.0, 15.0),
            reward_unit="m/s",
            # Cost = mechanical power Σ|τ·q̇| of the 6 joint motors (W).
            cost_names=("power",),
            cost_units=("W",),
            default_bound=0.5,
            velocity_task=True,
            # The paper's Minitaur trained on z ∈ [0, 0.5] m/s with ~0.2 m legs, i.e. Froude
            # numbers v²/(g·L) up to ≈ 0.13; the cheetah's hips stand ≈ 0.6 m high, so the same
            # dynamic range is z up to ≈ 0.9 m/s, rounded to 1 m/s.
            target_range=(0.0, 1.0),
            episode_steps=1000,
            control_timestep=0.01,
            heatmap=(
                HeatmapDim("torso forward velocity [m/s]", 8, -0.5, 2.0),
                HeatmapDim("target velocity z [m/s]", GOAL_INDEX, 0.0, 1.0, kind="goal"),
            ),
            # One fixed target: λ(s) against the speed and the torso's pitch, the state that
            # decides whether the next strides keep the speed (a pitched torso is a stumble).
            heatmap_fixed_target=(
                HeatmapDim("torso forward velocity [m/s]", 8, -0.5, 3.5),
                HeatmapDim("torso pitch (rooty) [rad]", 1, -1.0, 1.0),
            ),
        ),
    )
}


def get_spec(name: str) -> TaskSpec:
    """The spec of task `name`; KeyError naming the known tasks otherwise."""
    try:
        return TASK_SPECS[name]
    except KeyError:
        known = ", ".join(sorted(TASK_SPECS))
        raise KeyError(f"unknown task {name!r}; known tasks: {known}") from None


def goal_mode(
    spec: TaskSpec,
    target: float | None = None,
    target_range: tuple[float, float] | None = None,
) -> str:
    """Which goal setup a (task, target, target_range) request means; ValueError naming the field.

    Returns "none" (not a velocity task), "fixed" (one target, `target` or the spec's default
    bound) or "conditional" (z ~ U[target_range] each episode, observed by the agent).
    """
    if not spec.velocity_task:
        if target is not None:
            raise ValueError(f"target: task {spec.name} has no target velocity")
        if target_range is not None:
            raise ValueError(f"target_range: task {spec.name} has no target velocity")
        return "none"
    if target is not None and target_range is not None:
        raise ValueError("target: give either a fixed target or a target_range, not both")
    if target_range is not None:
        lo, hi = (float(v) for v in target_range)
        if not (_in_range(spec, lo) and _in_range(spec, hi) and lo < hi):
            raise ValueError(
                f"target_range: need z_min < z_max inside {_range_text(spec)}, got {target_range!r}"
            )
        return "conditional"
    if target is not None and not _in_range(spec, float(target)):
        raise ValueError(f"target: must lie inside {_range_text(spec)}, got {target!r}")
    return "fixed"


def _in_range(spec: TaskSpec, value: float) -> bool:
    lo, hi = spec.reward_range
    return math.isfinite(value) and lo <= value <= hi


def _range_text(spec: TaskSpec) -> str:
    lo, hi = spec.reward_range
    return f"[{lo:g}, {hi:g}] {spec.reward_unit}"
