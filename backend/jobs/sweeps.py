"""Sweeps: a base config × a grid of values, expanded into distinct, valid job configs.

A combination may set a parameter its method or task does not use — α with `constrained`, a
target velocity with cartpole, a bound with `unconstrained`. Such a parameter is dropped, and a
combination that then equals one already expanded is dropped too: `method × alpha` with
`constrained` gives one job per seed, not one per α. A combination that is wrong for another
reason (a bound outside the reward range, fixed-penalty without α) rejects the whole sweep with
a 422 naming the combination and the field.

The named presets lay out the paper's experiments (Tables I–III) on this project's tasks.
"""

from __future__ import annotations

import itertools
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from fastapi.exceptions import RequestValidationError
from pydantic import ValidationError

from backend.jobs.validation import config_errors, stored_config
from trainer.config import TrainConfig
from trainer.task_specs import TASK_SPECS

MAX_SWEEP_JOBS = 1000
ALPHA_METHODS = ("fixed-penalty", "clipped-penalty")
"""methods whose objective has a penalty weight α"""
BOUND_METHODS = ("constrained", "constrained-global", "clipped-penalty")
"""methods that use the bound r̄ (or, on velocity tasks, the target velocity z)"""
TARGET_FIELDS = ("target", "target_range")
ALPHAS = [3e-3, 1e-3, 3e-4, 1e-4]  # Tables II and III
TARGETS = [0.1, 0.2, 0.3, 0.4, 0.5]  # Table II, m/s


@dataclass(frozen=True)
class Preset:
    name: str
    description: str
    base: dict[str, Any]
    grid: dict[str, list[Any]]
    """without `seed`: the number of seeds is a parameter of the request"""


PRESETS: dict[str, Preset] = {
    p.name: p
    for p in (
        Preset(
            "table-1",
            "Table I: per-step reward ≥ 0.9 on cartpole swing-up and humanoid stand/walk; "
            "constrained vs unconstrained vs the suite's original reward",
            {"bound": 0.9},
            {
                "task": ["cartpole-swingup", "humanoid-stand", "humanoid-walk"],
                "method": ["constrained", "unconstrained", "original"],
            },
        ),
        Preset(
            "table-2",
            "Table II: fixed target velocities; clipped reward with fixed α, unbounded reward "
            "with fixed α (the ∞ row) and the constrained agent",
            {"task": "cheetah-velocity"},
            {
                "method": ["clipped-penalty", "fixed-penalty", "constrained"],
                "alpha": ALPHAS,
                "target": TARGETS,
            },
        ),
        Preset(
            "table-3",
            "Table III: one policy conditioned on the target velocity z (trained over the "
            "task's target range, evaluated across it); fixed α vs constrained",
            {
                "task": "cheetah-velocity",
                "target_range": list(TASK_SPECS["cheetah-velocity"].target_range or (0.0, 1.0)),
            },  # fmt: skip
            {"method": ["clipped-penalty", "constrained"], "alpha": ALPHAS},
        ),
    )
}


@dataclass
class Expansion:
    configs: list[TrainConfig] = field(default_factory=list)
    values: list[dict[str, Any]] = field(default_factory=list)
    """per config, the grid values it was made from (after inapplicable ones were dropped)"""
    dropped: int = 0


def _default(name: str) -> Any:
    return TrainConfig.model_fields[name].default


def applicable(combo: Mapping[str, Any]) -> dict[str, Any]:
    """`combo` without the parameters that its method and task do not use."""
    cfg = dict(combo)
    method = cfg.get("method", _default("method"))
    spec = TASK_SPECS.get(cfg.get("task", _default("task")))
    if method not in ALPHA_METHODS:
        cfg.pop("alpha", None)
    if spec is None:
        return cfg  # an unknown task: validation names it
    if not spec.velocity_task:
        for name in TARGET_FIELDS:
            cfg.pop(name, None)
    if method not in BOUND_METHODS:
        # No bound in the objective; on a velocity task the reward is the plain velocity, so
        # neither a target nor a target range changes what is learned.
        cfg.pop("bound", None)
        if spec.velocity_task:
            for name in TARGET_FIELDS:
                cfg.pop(name, None)
    return cfg


def _check_grid(grid: Mapping[str, Any]) -> None:
    errors = []
    for key, values in grid.items():
        if key not in TrainConfig.model_fields:
            allowed = ", ".join(TrainConfig.model_fields)
            errors.append(_err(["grid", key], f"unknown field; allowed: {allowed}"))
        elif not isinstance(values, list) or not values:
            errors.append(_err(["grid", key], "must be a non-empty list of values"))
    if errors:
        raise RequestValidationError(errors)


def _err(loc: list[str | int], msg: str, kind: str = "value_error") -> dict[str, Any]:
    return {"type": kind, "loc": ["body", *loc], "msg": msg}


def expand(base: Mapping[str, Any], grid: Mapping[str, Sequence[Any]]) -> Expansion:
    """Every distinct valid config of base × grid (422 on an invalid combination)."""
    _check_grid(grid)
    keys = list(grid)
    total = 1
    for key in keys:
        total *= len(grid[key])
    if total > MAX_SWEEP_JOBS * 10:
        raise RequestValidationError([_err(["grid"], f"{total} combinations; too many to expand")])
    out, seen = Expansion(), set()
    for values in itertools.product(*(grid[k] for k in keys)):
        combo = dict(zip(keys, values, strict=True))
        effective = applicable({**base, **combo})
        try:
            cfg = TrainConfig.model_validate(effective)
        except ValidationError as e:
            raise RequestValidationError(_combination_errors(e, combo)) from None
        fingerprint = json.dumps(stored_config(cfg), sort_keys=True)
        if fingerprint in seen:
            out.dropped += 1
            continue
        seen.add(fingerprint)
        out.configs.append(cfg)
        out.values.append({k: v for k, v in combo.items() if k in effective})
    if len(out.configs) > MAX_SWEEP_JOBS:
        msg = f"expands to {len(out.configs)} jobs; at most {MAX_SWEEP_JOBS} per sweep"
        raise RequestValidationError([_err(["grid"], msg)])
    return out


def _combination_errors(e: ValidationError, combo: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Errors located in the grid when the field comes from it, else in the base config."""
    details = config_errors(e, ())
    for d in details:
        name = d["loc"][0] if d["loc"] else None
        d["loc"] = ["body", "grid" if name in combo else "base", *d["loc"]]
        d["msg"] = f"combination {json.dumps(combo)}: {d['msg']}"
    return details


def preset_request(
    name: str, base: Mapping[str, Any], grid: Mapping[str, Any], seeds: int
) -> tuple[dict[str, Any], dict[str, list[Any]]]:
    """The (base, grid) a preset stands for, with the request's own values laid over it."""
    if name not in PRESETS:
        allowed = ", ".join(PRESETS)
        raise RequestValidationError([_err(["preset"], f"unknown preset {name!r}; allowed: {allowed}")])  # fmt: skip
    p = PRESETS[name]
    full_grid = {**p.grid, "seed": list(range(seeds)), **grid}
    return {**p.base, **base}, full_grid
