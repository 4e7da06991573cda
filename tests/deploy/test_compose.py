"""docker-compose.yml and the Dockerfile, checked without Docker (it cannot run here): the file
is valid against the Compose Specification's JSON schema (vendored, see compose-spec.SOURCE.md),
every command run in the anycost image is a real `anycost` subcommand that parses, and the
services the deployment needs are wired as documented."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import jsonschema
import pytest
import yaml
from support.patience import patient

from backend import cli

HERE = Path(__file__).parent
REPO = HERE.parents[1]


@pytest.fixture(scope="module")
def compose() -> dict[str, Any]:
    return yaml.safe_load((REPO / "docker-compose.yml").read_text())


@pytest.fixture(scope="module")
def spec() -> jsonschema.Draft201909Validator:
    # The file says draft 2019-09 (with an old spelling of its URL that jsonschema does not map)
    schema = json.loads((HERE / "compose-spec.json").read_text())
    jsonschema.Draft201909Validator.check_schema(schema)
    return jsonschema.Draft201909Validator(schema)


def test_compose_file_is_valid_against_the_compose_spec(
    compose: dict[str, Any], spec: jsonschema.Draft201909Validator
) -> None:
    errors = sorted(spec.iter_errors(compose), key=lambda e: list(e.path))
    assert not errors, "\n".join(f"{list(e.path)}: {e.message}" for e in errors)


def test_the_schema_check_catches_a_broken_file(
    compose: dict[str, Any], spec: jsonschema.Draft201909Validator
) -> None:
    broken = {**compose, "services": {**compose["services"], "backend": {"comand": ["serve"]}}}
    assert not spec.is_valid(broken)
    unknown_top = {**compose, "servics": {}}
    assert not spec.is_valid(unknown_top)


def _anycost_services(compose: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Services that run the anycost image with its own entrypoint (`anycost`)."""
    return {
        name: svc
        for name, svc in compose["services"].items()
        if svc.get("image") == "anycost:latest" and "entrypoint" not in svc
    }


def test_every_anycost_command_is_a_real_subcommand(compose: dict[str, Any]) -> None:
    services = _anycost_services(compose)
    assert set(services) == {"backend", "worker"}
    subcommands = set(cli.build_parser()._subparsers._group_actions[0].choices)
    for name, svc in services.items():
        command = svc["command"]
        assert command[0] in subcommands, f"{name}: `anycost {command[0]}` does not exist"
        try:
            cli.build_parser().parse_args(command)
        except SystemExit as e:
            pytest.fail(f"{name}: `anycost {' '.join(command)}` does not parse (exit {e.code})")


@pytest.mark.slow  # Ray's own command line
def test_ray_services_run_real_ray_start_options(compose: dict[str, Any]) -> None:
    ray_help = subprocess.run(
        [sys.executable, "-m", "ray.scripts.scripts", "start", "--help"],
        capture_output=True, text=True, timeout=patient(120), check=True,
    ).stdout  # fmt: skip
    for name in ("ray-head", "ray-worker"):
        svc = compose["services"][name]
        assert svc["profiles"] == ["ray"] and svc["entrypoint"] == ["ray"]
        assert svc["command"][0] == "start"
        for word in svc["command"]:
            if word.startswith("--"):
                assert word in ray_help, f"{name}: `ray start` has no option {word}"


def test_deployment_wiring(compose: dict[str, Any]) -> None:
    services = compose["services"]
    backend, worker, postgres = services["backend"], services["worker"], services["postgres"]
    assert "/api/health" in " ".join(backend["healthcheck"]["test"])
    assert backend["environment"]["ANYCOST_EXECUTOR"] == "off"  # the worker runs the jobs
    assert worker["environment"]["ANYCOST_EXECUTOR"].endswith(":-local}")
    assert any(v.endswith(":/var/lib/postgresql/data") for v in postgres["volumes"])
    for name in ("backend", "worker", "ray-head", "ray-worker"):
        svc = services[name]
        assert "data:/data" in svc["volumes"], f"{name} must see the artifacts"
        assert svc["environment"]["ANYCOST_DATABASE_URL"].startswith("${ANYCOST_DATABASE_URL:-postgresql://")  # fmt: skip
    assert set(compose["volumes"]) == {"data", "pgdata"}
    assert all(p.startswith("127.0.0.1:") for p in backend["ports"])  # loopback unless asked


def test_dockerfile_defaults_to_cpu_torch_with_a_cuda_build_argument() -> None:
    text = (REPO / "Dockerfile").read_text()
    assert "ARG TORCH_VARIANT=cpu" in text
    assert "download.pytorch.org/whl/${TORCH_VARIANT}" in text
    assert 'ENTRYPOINT ["anycost"]' in text


def test_the_dashboard_stage_copies_what_the_frontend_imports_from_outside_it() -> None:
    # The image build is the one place this would break, and Docker cannot run here.
    stage = (REPO / "Dockerfile").read_text().split("FROM python")[0]
    frontend = REPO / "frontend"
    outside = set()
    for source in (frontend / "src").rglob("*.ts"):
        for spec in re.findall(r'from "(\.\.?/[^"]+)"', source.read_text()):
            target = (source.parent / spec).resolve()
            if not target.is_relative_to(frontend):
                outside.add(target.relative_to(REPO).as_posix())
    assert outside == {"results/paper.json"}
    for path in outside:
        assert f"COPY {path} ../{path}" in stage
