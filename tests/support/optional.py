"""Optional packages some tests write their input with, imported when such a test runs.

Not at a test module's top: every xdist worker imports every test module when it collects the
suite, and torch's TensorBoard writer and MLflow took ~2 s of each worker's start that way. A
test calling these is skipped, saying why, where the package is not installed."""

from __future__ import annotations

from types import ModuleType

import pytest


def tensorboard() -> ModuleType:
    """torch.utils.tensorboard (SummaryWriter)."""
    return pytest.importorskip("torch.utils.tensorboard")


def mlflow() -> ModuleType:
    """MLflow's client library."""
    return pytest.importorskip("mlflow")
