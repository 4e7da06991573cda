"""Experiments: named groups of runs (create, list)."""

from __future__ import annotations

from fastapi import APIRouter, status

from backend.api.deps import StoreDep
from backend.api.schemas.experiments import ExperimentCreate, ExperimentPublic, ExperimentsPublic

router = APIRouter(prefix="/experiments", tags=["experiments"])


@router.post("", status_code=status.HTTP_201_CREATED)
def create_experiment(body: ExperimentCreate, store: StoreDep) -> ExperimentPublic:
    """Create an experiment (422 if the name is taken)."""
    return ExperimentPublic(**store.create_experiment(body.name, body.description).to_dict())


@router.get("")
def list_experiments(store: StoreDep) -> ExperimentsPublic:
    """Every experiment, oldest first."""
    data = [ExperimentPublic(**e.to_dict()) for e in store.list_experiments()]
    return ExperimentsPublic(data=data, count=len(data))
