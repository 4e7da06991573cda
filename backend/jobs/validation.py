"""Job configs are validated by the trainer's own TrainConfig (torch-free) before anything runs.

A failure becomes a 422 in FastAPI's shape whose `loc` ends with the offending field and whose
message says what is allowed ("unknown task 'x'; allowed: …", "must be > 0", "lies outside the
task's reward range [0.0, 1.0]"). TrainConfig's cross-field checks raise messages that start
with the field's name ("bound: …"); those are moved into `loc` too.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from fastapi.exceptions import RequestValidationError
from pydantic import ValidationError

from trainer.config import TrainConfig, error_message


def config_errors(e: ValidationError, prefix: Sequence[str | int]) -> list[dict[str, Any]]:
    """TrainConfig's errors as FastAPI 422 details under `prefix` (e.g. body.config)."""
    out = []
    for err in e.errors():
        msg = error_message(err)
        loc = list(err["loc"])
        if not loc:
            field, sep, rest = msg.partition(": ")
            if sep and field in TrainConfig.model_fields:
                loc, msg = [field], rest
        if err["type"] == "extra_forbidden":
            msg = f"unknown field; allowed: {', '.join(TrainConfig.model_fields)}"
        out.append({"type": err["type"], "loc": [*prefix, *loc], "msg": msg})
    return out


def validate_config(
    raw: Mapping[str, Any], prefix: Sequence[str | int] = ("body", "config")
) -> TrainConfig:
    """A TrainConfig, or RequestValidationError (422) naming the field."""
    try:
        return TrainConfig.model_validate(dict(raw))
    except ValidationError as e:
        raise RequestValidationError(config_errors(e, prefix)) from None


def stored_config(cfg: TrainConfig) -> dict[str, Any]:
    """What a job stores and runs: the full config with preset values filled in (reproducible)."""
    return cfg.model_dump(mode="json")
