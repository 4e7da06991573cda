"""The one typed training config shared by the CLI, the REST API and the dashboard's launch form.

Torch-free and dm_control-free: the backend imports it to validate a job before it runs.
Hyperparameters default to the paper's Table IV preset for the chosen task; a value given
explicitly wins over the preset. Departures from Table IV made so a run fits a 2-core CPU
are listed in ``CPU_DEPARTURES`` and named in the field docstrings.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationInfo,
    field_validator,
    model_validator,
)

from storage.limits import INT32_MAX
from trainer.task_specs import TASK_SPECS, HeatmapDim, TaskSpec, get_spec

METHODS = (
    "constrained",
    "constrained-global",
    "fixed-penalty",
    "clipped-penalty",
    "unconstrained",
    "original",
)
"""Every value ``method`` accepts; see trainer/methods.py for what each one means."""

# Table IV of the paper, per task family. Keys are TrainConfig field names.
_TABLE_IV_CARTPOLE: dict[str, Any] = {
    "policy_hidden": (100, 100),
    "critic_hidden": (200, 200),
    "gamma": 0.99,
    "policy_lr": 1e-5,
    "critic_lr": 1e-4,
    "beta": 1.0,
    "epsilon": 0.1,
    "epsilon_mean": 1e-2,
    "epsilon_cov": 1e-5,
}
_TABLE_IV_HUMANOID: dict[str, Any] = {
    **_TABLE_IV_CARTPOLE,
    "policy_hidden": (300, 200),
    "critic_hidden": (400, 300),
}
# The paper's locomotion column is Minitaur (an LSTM policy on hardware-like dynamics); the
# cheetah stand-in takes its MLP sizes, rates and β, without the LSTM.
_TABLE_IV_MINITAUR: dict[str, Any] = {
    **_TABLE_IV_CARTPOLE,
    "policy_hidden": (300, 200),
    "critic_hidden": (300, 200),
    "critic_lr": 3e-4,
    "beta": 1e-3,
    "epsilon": 1e-2,
    "epsilon_mean": 1e-4,
    "epsilon_cov": 1e-6,
}

CPU_DEPARTURES: dict[str, str] = {
    "epsilon": "with epsilon_mean and epsilon_cov: on cheetah-velocity ε 0.1, ε_μ 1e-2, ε_Σ "
    "1e-5 (Table IV's cartpole column) instead of the Minitaur column's 1e-2 / 1e-4 / 1e-6, which were set for 100 actors: "
    "with one actor and these, constrained at 1 m/s reached 0.94 m/s at 314 W (sampled actions, "
    "100k steps, seed 0) against 0.84 m/s at 494 W (results/cheetah_screen.md); critic_lr 1e-3 "
    "as on cartpole",
    "cost_scale": "300 on cheetah-velocity: Q_c in W-steps reaches ≈ 4·10⁴ against Q_r ≤ 300, "
    "so the cost heads learn Q_c / 300 and their squared error no longer dwarfs Q_r's in the "
    "torso they share",
    "policy_lr": "3e-4 instead of Table IV's 1e-5: with one actor instead of 32 the run sees "
    "far fewer updates per wall-clock hour, and 1e-5 barely moves the policy in 300k steps",
    "actors": "1 instead of Table IV's 32/100 actors: the machine has 2 cores",
    "epsilon_mean": "5e-2 on cartpole: with one actor's few updates, larger steps of the policy "
    "mean learn faster; Table IV's 1e-2 measured no better at 100k steps (2 seeds, "
    "results/table1_cartpole_100k_eps_mean_1e-2.md: constrained 0.806 / 1.537 N against 0.814 / "
    "1.537 N)",
    "num_samples": "10 on cartpole instead of Acme's 20 (the paper gives no number): the target "
    "critic on the sampled actions is the bulk of an update, and 10 samples ran 1.2x more updates "
    "per second here with an equal learning curve to 60k steps (one seed, README)",
    "critic_lr": "1e-3 on cartpole instead of Table IV's 1e-4: one actor's run makes one update "
    "per env step, and at 1e-4 the critic learns the swing-up's values too slowly: in "
    "results/sample_efficiency_screen.md the suite return at 50k steps was 832, 768 and 653 "
    "(seeds 0-2) at 1e-3 against 459 at 1e-4 (seed 0)",
    "epsilon_cov_final": "on cartpole ε_Σ is Table IV's 1e-5 for the first 25k env steps, then "
    "1e-3: at 1e-5, σ can fall by ≈ 0.45 % per KL-reference period and the sampled actions' "
    "penalty stays ≈ 8σ N after the swing-up is learned; 1e-3 from the start let σ wander and "
    "seed 1 never learned the swing-up. In results/ablations_cartpole.md (50k steps, seeds 0 "
    "and 1) the schedule's sampled last-half penalty was 0.20 and 0.24 N against 1.64 N (mean) "
    "with 1e-5 throughout",
    "policy_lr_kl_adapt": "on cartpole the policy's learning rate follows the M-step's mean KL "
    "(÷1.5 after a period over ε_μ, ×1.5 back after one under ε_μ/2): Adam moves the mean a "
    "near-fixed distance per update, a KL that grows as σ falls, past ε_μ, and α_μ then climbed "
    "to 1e5 and the reward fell (0.48 at 80k). A fixed fall to 3e-5 at 50k held the constrained "
    "agent but came before the unconstrained agent had learned its balance (last half 0.920, "
    "results/table1_cartpole_100k_policy_lr.md); adapted, the KL held at ≈ 0.04 with α_μ at its "
    "floor and the unconstrained agent reached 0.997 / 0.989 (last half, sampled, 2 seeds) with "
    "the constrained one within a seed's swing of the fixed fall (results/ablations_cartpole.md)",
    "retrace": "off on cartpole: uncorrected n-step targets over each replayed sequence instead "
    "of Eq. 7's traces; with one actor the replay is old data and min(1, π/b) ≈ 0.3–0.7 cut the "
    "targets to 1–2 steps",
}
"""Preset values that depart from Table IV so runs fit this machine, and why."""

PRESETS: dict[str, dict[str, Any]] = {
    "cartpole-swingup": {
        **_TABLE_IV_CARTPOLE,
        "policy_lr": 3e-4,
        "critic_lr": 1e-3,
        "epsilon_mean": 5e-2,
        "epsilon_cov_final": 1e-3,
        "epsilon_cov_after": 25_000,
        "policy_lr_kl_adapt": True,
        "num_samples": 10,
        "retrace": False,
        "epsilon_penalty": 1e-2,
        "cost_loss_weight": 1e-2,
    },
    "humanoid-stand": {**_TABLE_IV_HUMANOID, "policy_lr": 3e-4},
    "humanoid-walk": {**_TABLE_IV_HUMANOID, "policy_lr": 3e-4},
    "cheetah-velocity": {
        **_TABLE_IV_MINITAUR,
        "policy_lr": 3e-4,
        # one actor's policy steps (Table IV's cartpole column) and critic rate, and cost heads
        # of Q_r's size: results/cheetah_screen.md
        "epsilon": 0.1,
        "epsilon_mean": 1e-2,
        "epsilon_cov": 1e-5,
        "critic_lr": 1e-3,
        "cost_scale": 300.0,
    },
}
"""Hyperparameter presets per task: Table IV with the CPU departures above applied."""

DEVICES = ("auto", "cpu", "cuda")
COMPILE_MODES = ("auto", "on", "off")
COMPILE_AUTO_MIN_STEPS = 50_000
"""``compile="auto"`` compiles runs of at least this many env steps: the compile takes 10–40 s
once, which a shorter run does not win back"""

# Ranges of the numeric fields (Field bounds below; they appear in GET /api/jobs/schema, the
# launch form and `anycost train --help`). Upper bounds keep a config within what one machine
# can hold and a database column can store, not what is sensible for a task.
MAX_STEPS = 10**10
"""env steps: far beyond any run here, well inside the int64 step column"""
MAX_SEED = INT32_MAX
"""runs.seed is a 32-bit INTEGER column (and numpy seeds take < 2**32)"""
MAX_REPLAY = 10_000_000
"""transitions in replay: ~1 GB per 10 observation floats per transition at the cap"""
MAX_HIDDEN = 4096
MAX_LAYERS = 8
_HIDDEN_ITEMS = {"items": {"type": "integer", "minimum": 1, "maximum": MAX_HIDDEN}}

_NUMBER_TYPES = (int, float, int | None, float | None)

_CHOICES: dict[str, tuple[str, tuple[str, ...]]] = {
    "task": ("task", tuple(sorted(TASK_SPECS))),
    "method": ("method", METHODS),
    "device": ("device", DEVICES),
    "compile": ("compile mode", COMPILE_MODES),
}
"""Fields with a fixed set of values: the name their error uses, and the values allowed."""


class TrainConfig(BaseModel):
    """Everything one training run needs; ``TrainConfig.model_json_schema()`` feeds the UI."""

    # allow_inf_nan=False: JSON has no NaN, a stored NaN came back as null and failed validation
    model_config = ConfigDict(extra="forbid", use_attribute_docstrings=True, allow_inf_nan=False)

    # --- what to train -------------------------------------------------------------------
    task: str = Field("cartpole-swingup", json_schema_extra={"enum": sorted(TASK_SPECS)})
    """task name, one of trainer.task_specs.TASK_SPECS"""
    method: str = Field("constrained", json_schema_extra={"enum": list(METHODS)})
    """constrained | constrained-global | fixed-penalty | clipped-penalty | unconstrained | original"""
    bound: float | None = None
    """per-step reward lower bound r̄ (default: the task's); for velocity tasks the target speed"""
    alpha: float | None = Field(None, ge=0, le=1e6)
    """penalty weight α of fixed-penalty and clipped-penalty (r − α·c)"""
    target: float | None = None
    """velocity tasks: fixed target velocity (m/s)"""
    target_range: tuple[float, float] | None = None
    """velocity tasks: train a conditional policy on z ~ U[lo, hi] per episode (Sec. III-D)"""
    steps: int = Field(200_000, gt=0, le=MAX_STEPS)
    """environment steps to train for (over all actors)"""
    seed: int = Field(0, ge=0, le=MAX_SEED)
    """seed for torch, numpy and the environments"""

    # --- schedule ------------------------------------------------------------------------
    eval_every: int = Field(10_000, gt=0, le=MAX_STEPS)
    """env steps between evaluations (also one at the end)"""
    eval_episodes: int = Field(5, gt=0, le=1000)
    """episodes per evaluation for each protocol (sampled actions, policy mean)"""
    eval_max_steps: int | None = Field(None, gt=0, le=10_000_000)
    """cut evaluation episodes after this many steps (None: the full episode; tests use less)"""
    eval_grid: int = Field(5, gt=0, le=100)
    """conditional runs: number of targets evaluated across target_range"""
    eval_extra_targets: tuple[float, ...] = Field((), max_length=20)
    """conditional runs: targets evaluated besides the grid, e.g. one outside target_range
    (Table III); logged per target (eval/…/z=…/…), left out of the averaged eval/… keys"""
    checkpoint_every: int = Field(20_000, gt=0, le=MAX_STEPS)
    """env steps between checkpoints (also on SIGTERM/SIGINT and at the end)"""
    system_metrics: bool = True
    """log the process's sys/cpu_percent and sys/rss_mb (and GPU use where NVML is installed)
    at every log interval (storage/system_metrics.py)"""
    checkpoint_replay: bool = True
    """save the replay beside the checkpoint written when the run stops (SIGTERM/SIGINT or the
    end), so that a resumed run learns on at once instead of refilling learning_starts steps"""
    log_every: int = Field(1_000, gt=0, le=MAX_STEPS)
    """env steps between train/learner metric points and progress lines"""
    actors: int = Field(1, gt=0, le=256)
    """1: act in-process; N > 1: N actor processes feeding the learner"""
    device: str = Field("auto", json_schema_extra={"enum": list(DEVICES)})
    """auto | cpu | cuda"""
    compile: str = Field("auto", json_schema_extra={"enum": list(COMPILE_MODES)})
    """auto | on | off: torch.compile the learner's loss computation (auto: on for runs of
    ≥ 50k steps when a C++ compiler is present)"""
    record_rollouts: bool = False
    """record evaluation rollouts for the viewers (handled by the rollout recorder)"""
    rerun_live: bool = False
    """stream the training recording live to a Rerun gRPC endpoint on 127.0.0.1 (URL on the run page)"""

    # --- networks (Table IV) -------------------------------------------------------------
    policy_hidden: tuple[int, ...] = Field(
        (100, 100), min_length=1, max_length=MAX_LAYERS, json_schema_extra=_HIDDEN_ITEMS
    )
    """hidden units of the policy MLP"""
    critic_hidden: tuple[int, ...] = Field(
        (200, 200), min_length=1, max_length=MAX_LAYERS, json_schema_extra=_HIDDEN_ITEMS
    )
    """hidden units of the critic torso (first layer shared by Q_r, Q_c and λ')"""
    init_std: float = Field(0.5, gt=0, le=10)
    """initial policy standard deviation (in units of half the action range)"""
    max_std: float = Field(1.0, gt=0, le=10)
    """cap on the policy standard deviation: actions are clipped at ±1, so every sample past the
    bound scores alike and the M-step's weighted fit would widen σ without end"""

    # --- optimisation (Table IV) ---------------------------------------------------------
    gamma: float = Field(0.99, gt=0, lt=1)
    """discount γ"""
    policy_lr: float = Field(1e-5, gt=0, le=1)
    """Adam learning rate of the policy"""
    policy_lr_final: float | None = Field(None, gt=0, le=1)
    """policy learning rate from env step policy_lr_after on (None: policy_lr throughout). Adam
    moves each weight by about the learning rate per update whatever the gradient, so the mean
    moves a fixed distance per KL-reference period; as σ falls that distance is a growing KL
    (∝ 1/σ²), past ε_μ, and α_μ climbs until the policy stops learning (issue 14)"""
    policy_lr_after: int = Field(0, ge=0, le=MAX_STEPS)
    """env step at which the policy's learning rate changes from policy_lr to policy_lr_final"""
    policy_lr_std_ref: float | None = Field(None, gt=0, le=10)
    """scale the policy's learning rate by min(1, σ̄ / policy_lr_std_ref), σ̄ the mean policy std
    of the learner's latest batch (None: off). The mean's KL per period is ≈ (Δμ / σ)² with Δμ
    ∝ the rate (Adam's step), so a rate ∝ σ keeps it near constant as σ falls: the schedule of
    policy_lr_final without a step to place by hand, and slower only where σ is small"""
    policy_lr_kl_adapt: bool = False
    """adapt the policy's learning rate to the M-step's mean KL, once per KL-reference period:
    ÷1.5 after a period whose mean KL exceeded ε_μ, ×1.5 (up to the scheduled rate) after one
    below ε_μ/2. Adam moves the mean about the rate per update whatever α_μ asks, so where σ is
    small the KL per period stays above ε_μ and α_μ climbs until the policy stops learning; a
    smaller step instead holds the bound (issue 14)"""
    critic_lr: float = Field(1e-4, gt=0, le=1)
    """Adam learning rate of the critic (Q heads and λ')"""
    lambda_lr: float | None = Field(None, gt=0, le=1)
    """Adam learning rate of λ''s own layers (None: critic_lr, one optimiser as Table IV). The
    multiplier of a Lagrangian should move on the slowest timescale (two-timescale descent–ascent:
    the policy adapts to a λ that is nearly fixed). At cartpole's critic_lr 1e-3, λ'(s) crosses
    [λ'_min, λ'_max] in a few hundred updates and sits at one clamp or the other (issue 14)"""
    dual_lr: float = Field(1e-2, gt=0, le=1)
    """learning rate of the MPO duals (temperature: Adam; KL duals: log-space steps)"""
    beta: float = Field(1.0, ge=0, le=1e6)
    """constraint loss scale β (Appendix A-B)"""
    epsilon: float = Field(0.1, gt=0, le=10)
    """E-step KL bound ε"""
    epsilon_mean: float = Field(1e-2, gt=0, le=10)
    """M-step KL bound on the mean ε_μ"""
    epsilon_cov: float = Field(1e-5, gt=0, le=10)
    """M-step KL bound on the covariance ε_Σ"""
    epsilon_cov_final: float | None = Field(None, gt=0, le=10)
    """ε_Σ from env step epsilon_cov_after on (None: epsilon_cov throughout). A tight bound while
    the policy is still learning what to do keeps σ for exploration; a looser one afterwards lets
    σ fall on a CPU budget (ln σ moves by ≈ √(2ε_Σ) per KL-reference period, issue 14)"""
    epsilon_cov_after: int = Field(0, ge=0, le=MAX_STEPS)
    """env step at which ε_Σ changes from epsilon_cov to epsilon_cov_final"""
    epsilon_penalty: float = Field(1e-3, gt=0, le=10)
    """E-step KL bound of the out-of-bounds action penalty (MO-MPO style; 1e-2 on cartpole)"""
    lambda_epsilon: float = Field(1e-3, gt=0, lt=0.5)
    """ε of the λ' clamp: (exp(λ'_max) + 1)⁻¹ = ε"""
    lambda_min: float = Field(-5.0, ge=-100, le=100)
    """lower clamp λ'_min of the log multiplier"""
    bound_slack: float | None = Field(None, gt=0, le=1e4)
    """state-dependent bound V̄(s) = min(V̄_r, max_a Q_r(s, a) − bound_slack) on λ' (None: the
    fixed V̄_r): where no action meets V̄_r, as in cartpole's swing-up, λ' then weighs the cost
    too instead of sitting at λ'_max (issue 14)"""
    bound_slack_after: int = Field(0, ge=0, le=MAX_STEPS)
    """env step from which bound_slack applies. Before the swing-up is learned the critic's Q_r
    is flat in the action, every state's policy lies within the slack of its best action, and
    λ' would fall to λ'_min everywhere: the policy would minimise the cost alone"""
    grad_clip: float = Field(40.0, gt=0, le=1e6)
    """gradient norm clip for critic and policy"""

    # --- data ----------------------------------------------------------------------------
    batch_size: int = Field(32, gt=0, le=4096)
    """sequences per learner batch"""
    seq_len: int = Field(4, gt=0, le=1000)
    """Retrace sequence length (targets bootstrap after this many steps)"""
    num_samples: int = Field(20, gt=0, le=1000)
    """actions sampled per state for the E-step and the Retrace expectation"""
    retrace: bool = True
    """Retrace traces (Eq. 7); off: c_k = 1, the uncorrected n-step return of each sequence"""
    retrace_lambda: float = Field(1.0, ge=0, le=1)
    """trace coefficient: c_k = retrace_lambda · min(1, π/b) (Eq. 7 has 1)"""
    cost_loss_weight: float = Field(1.0, gt=0, le=1e6)
    """weight of the cost heads' squared error in the critic loss (cartpole: 1e-2, because its
    Q_c in N reaches ~1000 against Q_r ≤ 100 and its error otherwise drives the shared torso)"""
    cost_scale: float = Field(1.0, gt=0, le=1e6)
    """the cost heads learn Q_c / cost_scale (targets of order one, as Q_r's) and their output is
    scaled back, so every reader of the critic sees Q_c in the cost's units; the cost loss is the
    error of the scaled heads (times cost_loss_weight)"""
    lambda_antiwindup: bool = False
    """add ½(λ'_raw − clip(λ'_raw))² to the λ' loss: the raw output is pulled back into
    [λ'_min, λ'_max] instead of drifting past the clamp through shared weights (issue 14)"""
    exact_immediate_cost: bool = False
    """each cost head outputs Q_c(s, a) = c(a) + f(s, a): the cost of the action itself, computed
    as the env does (clipped action, actuator gear, norm), plus the network's part, the cost
    beyond this step; a learned Q_c smooths |gear·u| near u = 0 into ≈ u², so the E-step sees
    almost no price on small forces (issue 14). Only tasks whose cost is a function of the action
    alone (control_norm: cartpole, humanoid); cost_scale scales f only"""
    replay_size: int = Field(1_000_000, gt=0, le=MAX_REPLAY)
    """replay capacity in transitions"""
    learning_starts: int = Field(1_000, ge=0, le=MAX_STEPS)
    """env steps collected before the first learner update"""
    updates_per_step: float = Field(1.0, gt=0, le=1000)
    """learner updates per env step"""
    target_update_period: int = Field(100, gt=0, le=10_000_000)
    """learner updates between target-network copies"""
    weight_sync_every: int = Field(100, gt=0, le=10_000_000)
    """learner updates between weight broadcasts to actor processes"""

    @model_validator(mode="before")
    @classmethod
    def _apply_preset(cls, data: Any) -> Any:
        """Fill hyperparameters the caller did not give from the task's preset."""
        if isinstance(data, dict):
            preset = PRESETS.get(data.get("task", "cartpole-swingup"), {})
            given = {k: v for k, v in data.items() if not (v is None and k in preset)}
            data = {**preset, **given}
        return data

    @field_validator("*", mode="before")
    @classmethod
    def _no_bool_for_numbers(cls, v: Any, info: ValidationInfo) -> Any:
        """JSON's true/false are not numbers (pydantic's lax mode read them as 1/0)."""
        annotation = cls.model_fields[info.field_name].annotation
        if isinstance(v, bool) and annotation in _NUMBER_TYPES:
            raise ValueError("must be a number, not a boolean")
        return v

    @field_validator("task", "method", "device", "compile")
    @classmethod
    def _one_of(cls, v: str, info: ValidationInfo) -> str:
        label, allowed = _CHOICES[info.field_name]
        if v not in allowed:
            raise ValueError(f"unknown {label} {v!r}; allowed: {', '.join(allowed)}")
        return v

    @field_validator("policy_hidden", "critic_hidden")
    @classmethod
    def _hidden(cls, v: tuple[int, ...]) -> tuple[int, ...]:
        if not v or any(not 0 < h <= MAX_HIDDEN for h in v):
            raise ValueError(f"needs at least one layer, every size in 1 … {MAX_HIDDEN}")
        return v

    @model_validator(mode="after")
    def _consistent(self) -> TrainConfig:
        spec = self.spec
        if self.lambda_min >= self.lambda_max:
            raise ValueError(f"lambda_min: must be below λ'_max = {self.lambda_max:.3f}")
        if self.bound_slack is not None and not self.learns_lambda:
            raise ValueError(f"bound_slack: only the constrained methods learn λ' ({self.method})")
        if self.bound_slack_after > 0 and self.bound_slack is None:
            raise ValueError("bound_slack_after: needs bound_slack (the slack to apply)")
        if self.init_std > self.max_std:
            raise ValueError("init_std: must not exceed max_std")
        if self.epsilon_cov_after > 0 and self.epsilon_cov_final is None:
            raise ValueError("epsilon_cov_after: needs epsilon_cov_final (the bound to change to)")
        if self.policy_lr_after > 0 and self.policy_lr_final is None:
            raise ValueError("policy_lr_after: needs policy_lr_final (the rate to change to)")
        if self.exact_immediate_cost and not spec.costs_from_action:
            raise ValueError(
                f"exact_immediate_cost: the cost of {self.task} ({', '.join(spec.cost_names)}) "
                "is not a function of the action alone"
            )
        if self.method in ("fixed-penalty", "clipped-penalty") and self.alpha is None:
            raise ValueError(f"alpha: method {self.method} needs a penalty weight (--alpha)")
        if spec.velocity_task:
            self._check_velocity(spec)
        else:
            for name in ("target", "target_range"):
                if getattr(self, name) is not None:
                    raise ValueError(f"{name}: task {self.task} is not a velocity task")
            if self.bound is None and self.needs_bound:
                self.bound = spec.default_bound
        if self.bound is not None:
            lo, hi = spec.reward_range
            if not lo <= self.bound <= hi:
                raise ValueError(
                    f"bound: {self.bound} lies outside the task's reward range [{lo}, {hi}]"
                )
        if self.needs_bound and self.bound is None and self.target_range is None:
            raise ValueError(f"bound: method {self.method} needs a bound (--bound)")
        return self

    def _check_velocity(self, spec: TaskSpec) -> None:
        if self.target is not None and self.target_range is not None:
            raise ValueError("target: give either --target V or --target-range LO HI, not both")
        if self.target is None and self.target_range is None:
            # for a velocity task the bound is the target speed; default: the task's
            self.target = self.bound if self.bound is not None else spec.default_bound
        lo, hi = spec.reward_range
        if self.eval_extra_targets and self.target_range is None:
            raise ValueError("eval_extra_targets: only a conditional run (--target-range) has "
                             "targets to evaluate")  # fmt: skip
        for z in self.eval_extra_targets:
            if not (math.isfinite(z) and lo <= z <= hi):
                raise ValueError(
                    f"eval_extra_targets: {z} lies outside the reward range [{lo}, {hi}]"
                )
        if self.target_range is not None:
            z_lo, z_hi = self.target_range
            if not lo <= z_lo < z_hi <= hi:
                raise ValueError(
                    f"target_range: needs lo < hi inside the reward range [{lo}, {hi}]"
                )
            self.bound = None
        else:
            if self.bound is not None and self.bound != self.target:
                raise ValueError("bound: for a velocity task the bound is the target; give one")
            self.bound = self.target

    # --- derived values ------------------------------------------------------------------
    @property
    def spec(self) -> TaskSpec:
        return get_spec(self.task)

    @property
    def learns_lambda(self) -> bool:
        return self.method in ("constrained", "constrained-global")

    @property
    def needs_bound(self) -> bool:
        return self.method in ("constrained", "constrained-global", "clipped-penalty")

    @property
    def conditional(self) -> bool:
        """True when the policy, critic and λ see a per-episode goal z (Sec. III-D)."""
        return self.target_range is not None

    @property
    def heatmap_axes(self) -> tuple[HeatmapDim, HeatmapDim] | None:
        """The two axes this run's λ(s) heatmaps sweep (TaskSpec.heatmap_axes)."""
        return self.spec.heatmap_axes(self.conditional)

    @property
    def lambda_max(self) -> float:
        """λ'_max from (exp(λ'_max) + 1)⁻¹ = ε."""
        import math

        return math.log(1.0 / self.lambda_epsilon - 1.0)

    def epsilon_cov_at(self, env_steps: int) -> float:
        """The M-step's covariance bound ε_Σ (Eq. 11) in force at ``env_steps``."""
        if self.epsilon_cov_final is not None and env_steps >= self.epsilon_cov_after:
            return self.epsilon_cov_final
        return self.epsilon_cov

    def bound_slack_at(self, env_steps: int) -> float | None:
        """The state-dependent bound's slack δ in force at ``env_steps`` (None: fixed V̄_r)."""
        return self.bound_slack if env_steps >= self.bound_slack_after else None

    def policy_lr_at(self, env_steps: int, std: float | None = None) -> float:
        """The policy's Adam learning rate in force at ``env_steps``, where the policy's mean
        std is ``std`` (None: not measured yet, no scaling)."""
        lr = self.policy_lr
        if self.policy_lr_final is not None and env_steps >= self.policy_lr_after:
            lr = self.policy_lr_final
        if self.policy_lr_std_ref is not None and std is not None:
            lr *= min(1.0, std / self.policy_lr_std_ref)
        return lr

    def value_bound(self, z: float | None = None) -> float:
        """V̄_r = r̄ / (1 − γ) for a per-step bound r̄ (Sec. III-A), or z / (1 − γ) (Sec. III-D)."""
        r_bar = z if z is not None else self.bound
        if r_bar is None:
            raise ValueError("value_bound: this config has no bound")
        return r_bar / (1.0 - self.gamma)


def field_docs() -> dict[str, str]:
    """One-line help per field, from the docstrings under the fields (for the CLI)."""
    return {name: f.description or "" for name, f in TrainConfig.model_fields.items()}


_BOUND_MESSAGES = {
    "greater_than": "must be > {gt}",
    "greater_than_equal": "must be ≥ {ge}",
    "less_than": "must be < {lt}",
    "less_than_equal": "must be ≤ {le}",
    "finite_number": "must be a finite number",
    "too_short": "needs at least {min_length} item(s)",
    "too_long": "at most {max_length} items",
}


def _number(v: Any) -> Any:
    return str(int(v)) if isinstance(v, float) and v.is_integer() else v


def error_message(err: Mapping[str, Any]) -> str:
    """One pydantic error of TrainConfig as the short message the CLI and the API show."""
    template = _BOUND_MESSAGES.get(err["type"])
    if template is not None:
        ctx = {k: _number(v) for k, v in err.get("ctx", {}).items()}
        try:
            return template.format(**ctx)
        except (KeyError, IndexError):
            pass
    return str(err["msg"]).removeprefix("Value error, ")
