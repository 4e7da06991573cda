"""Schema-driven fuzz of every operation of /openapi.json against a real `anycost serve`, on SQLite
and on PostgreSQL with the API token unset, on SQLite with it set (bench/fuzz.py's harness,
bounded in time).

What a user relies on: no request, however malformed, gets a 5xx; no request the schema calls
invalid is accepted with a 2xx; with a token, no operation that declares the bearer scheme answers
without it; and after the fuzz the run listings (GET /api/runs, /api/runs.csv) still answer 200.
The generation is seeded (bench/fuzz.py SEED), and a failure prints each failing request as a
curl line and the server's tracebacks. `uv run python bench/fuzz.py --minutes 10` runs it longer.

These tests are meant to fail until issue 13's server fixes are merged: they are the proof.
"""

from __future__ import annotations

import secrets
import sys
from pathlib import Path

import pytest
from support.paths import REPO

BENCH = REPO / "bench"
sys.path.insert(0, str(BENCH))

import fuzz  # noqa: E402  (bench/fuzz.py: the harness the bench script runs too)

pytestmark = pytest.mark.slow  # a real `anycost serve` per case

# Seconds of fuzzing per case: 45 s open on each database, 15 s with the token on SQLite only.
# The token only adds the auth check, which answers before any handler reads the database: the
# same check on PostgreSQL would fuzz the same code a second time (the suite has a time budget).
OPEN_S, TOKEN_S = 45, 15
CASES = [
    pytest.param("sqlite", False, OPEN_S, id="open-sqlite"),
    pytest.param("postgresql", False, OPEN_S, id="open-postgresql"),
    pytest.param("sqlite", True, TOKEN_S, id="token-sqlite"),
]


@pytest.mark.timeout(240)
@pytest.mark.parametrize(("database", "with_token", "seconds"), CASES)
def test_fuzzing_every_operation_finds_no_server_error_and_no_accepted_invalid_data(
    database: str, with_token: bool, seconds: int, tmp_path: Path, request: pytest.FixtureRequest
) -> None:
    database_url = None
    if database == "postgresql":
        # A fresh database of its own (the server migrates it), dropped at the session's end.
        database_url = request.getfixturevalue("pg_databases").create()
    token = secrets.token_urlsafe(16) if with_token else None

    with fuzz.fuzz_server(tmp_path, database_url, token) as server:
        report = fuzz.fuzz(server.url, seconds, token=token, database=database)
    fuzz.print_report(report, server.log)  # shown by pytest when the test fails

    assert report.operations >= 40, "the schema lost its operations"
    # A guard against a harness that sends next to nothing (a wrong token, a dead server), not a
    # speed check: how many requests fit in the budget depends on the machine's load (78 in 15 s
    # on a loaded 2-core CI machine, several hundred on a quiet one).
    assert report.requests >= report.operations, f"the fuzz hardly ran: {report.counts()}"
    assert not report.failures(), "\n".join(
        [f"{len(report.failures())} failures (counts: {report.counts()}):", *report.failures()]
    )


def test_only_values_that_take_any_text_count_as_false_positives() -> None:
    """The harness drops 'accepted invalid data' only for fields any text satisfies: a field with
    a constraint, a number or an enum keeps its failures (else the fuzz would go blind there)."""
    text_list = {"anyOf": [{"type": "array", "items": {"type": "string"}}, {"type": "null"}]}
    assert fuzz._takes_any_text(text_list)
    assert fuzz._takes_any_text({"anyOf": [{"type": "string"}, {"type": "null"}], "title": "Q"})
    assert not fuzz._takes_any_text({"type": "string", "minLength": 1, "default": "file"})
    assert not fuzz._takes_any_text(
        {"anyOf": [{"type": "integer", "minimum": 0}, {"type": "null"}]}
    )
    assert not fuzz._takes_any_text({"enum": ["step", "wall_time"], "type": "string"})


def test_a_failure_is_reported_as_runnable_curl_lines() -> None:
    sample = "Reproduce with:\n\n    curl -X POST http://127.0.0.1:1/api/runs\n\n⚠️  a warning"
    assert fuzz._curl_line(sample) == "curl -X POST http://127.0.0.1:1/api/runs"
    steps = "1. curl -X POST http://127.0.0.1:1/a\n2. curl -X GET  http://127.0.0.1:1/b"
    assert fuzz._curl_line(steps) == (
        "curl -X POST http://127.0.0.1:1/a && curl -X GET http://127.0.0.1:1/b"
    )


def test_form_fields_are_judged_as_the_server_received_them() -> None:
    """A multipart request's text fields are read back from the bytes sent: a field the fuzzer
    gave an object value arrives as fields of other names, i.e. absent (valid when optional)."""
    import requests

    sent = requests.Request(
        "POST",
        "http://127.0.0.1:1/api/runs/1/artifacts",
        data={"metadata": "{}", "\x06A": "x", "kind": ""},
        files={"file": ("f.bin", b"\x00\x01")},
    ).prepare()
    response = type("Response", (), {"request": sent})()
    assert fuzz._sent_form_fields(response) == {"metadata": "{}", "\x06A": "x", "kind": ""}
    json_request = requests.Request("POST", "http://127.0.0.1:1/x", json={"a": 1}).prepare()
    assert fuzz._sent_form_fields(type("Response", (), {"request": json_request})()) is None


def test_a_form_field_is_valid_when_its_text_meets_the_fields_string_schema() -> None:
    """A number the fuzzer sent as a text field's "invalid" value arrives as text: within the
    field's maxLength it is valid data, over it (or outside an enum) the failure stays."""
    from types import SimpleNamespace

    import requests

    kind = {"type": "string", "maxLength": 64, "title": "Kind"}
    assert fuzz._valid_as_text(kind, "-1.1575462828810814e-136")
    assert not fuzz._valid_as_text(kind, "x" * 65)
    assert not fuzz._valid_as_text({"enum": ["step", "wall_time"], "type": "string"}, "5")
    assert fuzz._valid_as_text({"anyOf": [{"type": "string"}, {"type": "null"}]}, "false")
    assert not fuzz._valid_as_text({"type": "integer"}, "5")  # only string schemas judge text

    form = SimpleNamespace(
        media_type=fuzz.FORM,
        validation_schema={"properties": {"kind": kind, "path": {"type": "string"}}},
    )
    case = SimpleNamespace(operation=SimpleNamespace(body=[form]))

    def judged(kind_text: str) -> bool:
        sent = requests.Request(
            "POST", "http://127.0.0.1:1/api/runs/1/artifacts",
            data={"kind": kind_text, "path": "false"}, files={"file": ("f", b"\x00")},
        ).prepare()  # fmt: skip
        failure = SimpleNamespace(
            message="violates `type` at /properties/kind, violates `anyOf` at /properties/path"
        )
        return fuzz._form_as_sent_is_valid(case, failure, SimpleNamespace(request=sent))

    assert judged("-1.1575462828810814e-136")  # what the server received is valid: dropped
    assert not judged("x" * 65)  # over maxLength as sent: a real finding, kept
