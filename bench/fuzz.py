"""Schema-driven fuzzing of a real `anycost serve`: every operation of its /openapi.json, on SQLite
or PostgreSQL, with the API token set or unset, until a time budget is spent.

Schemathesis (its engine, as `schemathesis run` drives it) generates the requests from the schema:
its examples, its coverage phase (boundary values: 2^63, long strings, NUL, missing fields), random
valid and invalid data, and stateful sequences that reuse the ids the server hands out. These
checks decide what is a failure:
  - not_a_server_error: no 5xx, whatever the input;
  - negative_data_rejection: a request the schema says is invalid must not get a 2xx (the server
    must not accept data its own contract forbids);
  - with a token, also ignored_auth: the same request without (or with a wrong) token is refused
    wherever the schema declares the bearer scheme.
After the fuzz, GET /api/runs and /api/runs.csv must still answer 200 (a stored value that breaks
the listings breaks them for every user). One kind of schemathesis report is dropped as a false
positive (counted in `dropped_false_positives`): "invalid" values of query parameters and form
fields that take any text, which reach the server as valid text (see filter_failure).

The server under fuzz only queues jobs (ANYCOST_EXECUTOR=off: no trainer runs) and runs at most one
viewer (ANYCOST_MAX_VIEWERS=1: further POST /api/viewers get 429). It binds 127.0.0.1 and all
traffic goes there. The generation is seeded (--seed): the same seed against the same server code
draws the same requests (schemathesis also steers by the answers, and how far a time-bounded run
gets depends on the machine), and every failure is printed with the curl line(s) that reproduce it.

    uv run python bench/fuzz.py --minutes 10 --database sqlite
    ANYCOST_TEST_POSTGRES_URL=postgresql://postgres@127.0.0.1:5432/test \\
        uv run python bench/fuzz.py --minutes 10 --database postgresql --token

tests/backend/api/test_fuzz_api.py runs the same harness for about a minute per database.
The last line printed is one JSON object with the counts.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import re
import secrets
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import httpx

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:  # run as a script: bench/ is on sys.path, the repository is not
    sys.path.insert(0, str(REPO))

from harness import ServerProcess  # noqa: E402  (bench/harness.py: the tests' server harness)

SEED = 13  # fixed, so a failure in CI reproduces with the same requests
PG_ENV = "ANYCOST_TEST_POSTGRES_URL"
# The server under fuzz must not train or render: jobs only queue, and one viewer at most runs
# (the rest get 429), so thousands of requests never start thousands of processes.
SERVER_ENV = {"ANYCOST_EXECUTOR": "off", "ANYCOST_MAX_VIEWERS": "1"}
LISTINGS = ("/api/runs", "/api/runs.csv")
REQUEST_TIMEOUT_S = 30  # longer than any answer should take: a hang worth reporting
VIEWER_TIMEOUT_S = 120  # POST /api/viewers waits for the viewer's torch import (up to 90 s)
# SSE endpoints never end: read the first event (each sends `ready` at once), then hang up; a
# stream that sends nothing is cut after STREAM_TIMEOUT_S (not a failure: it only waits for data).
STREAM_EVENTS = 1
STREAM_TIMEOUT_S = 3


@dataclass
class Finding:
    """One distinct failure: an operation, the check it failed and the status it answered."""

    operation: str
    check: str
    status: int | None
    title: str  # the check's title and, for invalid data, the part of the request that was invalid
    curl: str
    count: int = 1
    operations: set[str] = field(default_factory=set)  # for a finding shared by many operations

    @property
    def shared(self) -> bool:
        """Whether the finding is about the Authorization header alone: the same on every
        operation that declares the bearer scheme, so it is reported once for all of them."""
        return "`Authorization`" in self.title and "body" not in self.title

    @property
    def key(self) -> tuple[str, str, int | None, str]:
        return ("*" if self.shared else self.operation, self.check, self.status, self.title)

    def describe(self) -> str:
        times = f" ({self.count}x)" if self.count > 1 else ""
        where = self.operation
        if len(self.operations) > 1:
            where = f"{len(self.operations)} operations, e.g. {self.operation}"
        return f"{where} -> {self.status} [{self.check}] {self.title}{times}\n    {self.curl}"


@dataclass
class FuzzReport:
    """What one fuzz run did and found."""

    database: str
    token: bool
    seed: int
    budget_s: float
    operations: int = 0
    requests: int = 0
    statuses: Counter = field(default_factory=Counter)  # "2xx", "4xx", "5xx", "error" -> count
    findings: dict[tuple[str, str, int | None, str], Finding] = field(default_factory=dict)
    listings: dict[str, int] = field(default_factory=dict)  # path -> status after the fuzz
    elapsed_s: float = 0.0
    stop_reason: str = ""
    errors: list[str] = field(default_factory=list)  # engine errors (not server answers)
    dropped: int = 0  # failures filter_failure dropped (text query values the fuzzer retyped)

    def add(self, finding: Finding) -> None:
        """Keep one finding per (operation, check, status, what was invalid): the one with the
        shortest request, the nearest to a minimal reproduction."""
        known = self.findings.setdefault(finding.key, finding)
        known.operations.add(finding.operation)
        if known is finding:
            return
        known.count += 1
        if len(finding.curl) < len(known.curl):
            known.curl = finding.curl

    @property
    def server_errors(self) -> list[Finding]:
        return [f for f in self.findings.values() if f.status is not None and f.status >= 500]

    @property
    def listings_ok(self) -> bool:
        return all(status == 200 for status in self.listings.values())

    def failures(self) -> list[str]:
        """Everything that makes the run fail, one readable entry each (empty: it passed)."""
        out = [f.describe() for f in self.findings.values()]
        out += [f"GET {p} after the fuzz -> {s}" for p, s in self.listings.items() if s != 200]
        if self.stop_reason == "server_unavailable":
            out.append("the server stopped answering during the fuzz")
        return out + [f"engine error: {e}" for e in self.errors]

    def counts(self) -> dict:
        return {
            "database": self.database,
            "token": self.token,
            "seed": self.seed,
            "budget_s": self.budget_s,
            "elapsed_s": round(self.elapsed_s, 1),
            "stop_reason": self.stop_reason,
            "operations": self.operations,
            "requests": self.requests,
            "responses": dict(sorted(self.statuses.items())),
            "findings": len(self.findings),
            "dropped_false_positives": self.dropped,
            "server_errors": len(self.server_errors),
            "listings": self.listings,
        }


def status_class(status: int | None) -> str:
    return "error" if status is None else f"{status // 100}xx"


def config_data(base_url: str, seconds: float, token: str | None, seed: int) -> dict:
    """The schemathesis configuration (as in a schemathesis.toml) of one fuzz run."""
    names = ["not_a_server_error", "negative_data_rejection"] + (["ignored_auth"] if token else [])
    checks = {"enabled": False, **{name: {"enabled": True} for name in names}}
    data = {
        "seed": seed,
        "max-time": max(1, int(seconds)),
        "base-url": base_url,
        "request-timeout": REQUEST_TIMEOUT_S,
        "max-stream-events": STREAM_EVENTS,
        "continue-on-failure": True,  # every failure of an operation, not only its first
        "operations": [
            {"include-path-regex": "/stream$", "request-timeout": STREAM_TIMEOUT_S},
            {"include-path-regex": "^/api/viewers$", "request-timeout": VIEWER_TIMEOUT_S},
        ],
        "workers": 1,  # the machine's cores are the server's; one client is load enough
        # Positive and negative data; no example database and no cache, so a run depends on its
        # seed alone (an earlier run's failures are not replayed first) and writes no files.
        "generation": {"mode": "all", "database": "none"},
        "cache": {"enabled": False},
        # Print requests as sent: the default masks values of names like `keys` or `token`, and
        # the token of a throwaway fuzz server is no secret.
        "output": {"sanitization": {"enabled": False}},
        "checks": checks,
    }
    # X-Anycost-Client: what the project's own clients send so that a multipart upload or a
    # bodyless POST is not taken for a cross-site "simple" request (issue 13's CSRF check, which
    # answers 403 without it); any value does, and a server without that check ignores it.
    data["headers"] = {"X-Anycost-Client": "fuzz"}
    if token:
        data["headers"]["Authorization"] = f"Bearer {token}"
    return data


# A query string and a multipart form carry text only: `?keys=true` or `?keys=5` is the
# one-element list ["true"] or ["5"], valid for a `list[str]` parameter, and a form field
# `metadata` sent as a list is repeated text fields, however the fuzzer typed the value before
# sending it. Schemathesis 4.32 knows this for scalar query parameters but not for arrays or form
# fields (it reports them as accepted invalid data), nor that an empty list in a form sends no
# field at all, so such failures are dropped here: only where every negated part of the request
# is one of these. Any other invalid part (a constraint such as minLength, a JSON body, a header)
# keeps the failure.
_ANY_TEXT = ({"type": "string"}, {"type": "array", "items": {"type": "string"}})
_DOCS = {"title", "description", "default", "examples"}
FORM = "multipart/form-data"


def _takes_any_text(schema: dict) -> bool:
    options = schema.get("anyOf", [schema])
    return any({k: v for k, v in o.items() if k not in _DOCS} in _ANY_TEXT for o in options)


def _valid_as_text(schema: dict, text: str) -> bool:
    """Whether `text`, as a form field carries it, meets one of the field's string schemas
    (their maxLength, pattern, enum…): a number the fuzzer typed as the "invalid" value of a
    text field arrives as text such as "-1.1e-136", which a string field within its maxLength
    takes as it is."""
    import jsonschema

    options = schema.get("anyOf", [schema])
    return any(
        o.get("type") == "string" and jsonschema.Draft202012Validator(o).is_valid(text)
        for o in options
    )


def _text_schema(case, location, name: str | None) -> dict | None:
    """The schema of the query parameter or form field `name`, or None if it is neither."""
    from schemathesis.core.parameters import ParameterLocation

    if name is None:
        return None
    if location == ParameterLocation.QUERY:
        parameter = case.operation.get_parameter_set(location).get(name)
        return parameter.definition.get("schema", {}) if parameter is not None else None
    if location == ParameterLocation.BODY and case.media_type == FORM:
        form = next((b for b in case.operation.body if b.media_type == FORM), None)
        return form.validation_schema.get("properties", {}).get(name) if form else None
    return None


def _reaches_server_as_valid(case, location, name: str | None, new_value: object) -> bool:
    """Whether a value the fuzzer made invalid is valid as sent: text for a parameter or form
    field that takes any text, or an empty list for an optional form field (a form sends nothing
    for it)."""
    from schemathesis.core.parameters import ParameterLocation

    schema = _text_schema(case, location, name)
    if schema is None:
        return False
    if _takes_any_text(schema):
        return True
    if location == ParameterLocation.BODY and new_value == []:
        form = next(b for b in case.operation.body if b.media_type == FORM)
        return name not in form.validation_schema.get("required", [])
    return False


def _sent_form_fields(response) -> dict[str, str] | None:
    """The multipart form's text fields as the server received them (None: not a form)."""
    import email
    import email.policy

    request = getattr(response, "request", None)
    media = request.headers.get("Content-Type", "") if request is not None else ""
    body = request.body if request is not None else None
    if not media.startswith(FORM) or not isinstance(body, bytes):
        return None
    message = email.message_from_bytes(
        f"Content-Type: {media}\r\n\r\n".encode() + body, policy=email.policy.HTTP
    )
    fields = {}
    for part in message.iter_parts():
        name = part.get_param("name", header="content-disposition")
        if name is not None and part.get_filename() is None:
            fields[str(name)] = part.get_payload(decode=True).decode(errors="replace")
    return fields


def _form_as_sent_is_valid(case, failure, response) -> bool:
    """Whether every form field the failure names is valid as the server received it: absent
    or empty (and optional: an object value is serialised as fields of other names, and an empty
    field is "not given" in a form, as FastAPI reads it) or text that meets the field's string
    schema as it is."""
    sent = _sent_form_fields(response)
    named = re.findall(r"at /properties/(\w+)", getattr(failure, "message", "") or "")
    if sent is None or not named:
        return False
    form = next((b for b in case.operation.body if b.media_type == FORM), None)
    if form is None:
        return False
    required = set(form.validation_schema.get("required", []))
    properties = form.validation_schema.get("properties", {})
    for name in named:
        if name not in sent or sent[name] == "":
            if name in required:
                return False
        elif not _valid_as_text(properties.get(name, {}), sent[name]):
            return False
    return True


def filter_failure(context, failure, case, response) -> bool:  # schemathesis hook
    """Keep every failure but an `accepted invalid data` one whose invalid values all reach the
    server as valid text (see _reaches_server_as_valid and _form_as_sent_is_valid)."""
    from schemathesis.core.failures import AcceptedNegativeData

    meta = case.meta
    if not isinstance(failure, AcceptedNegativeData) or meta is None:
        return True
    if _form_as_sent_is_valid(case, failure, response):
        return False
    data = meta.phase.data
    negated = [(m.parameter_location, m.parameter, m.new_value) for m in data.mutations]
    if data.parameter is not None and not data.mutations:
        negated.append((data.parameter_location, data.parameter, None))
    negative = {loc for loc, c in meta.components.items() if c.mode.is_negative}
    if not negated or negative - {loc for loc, _, _ in negated}:
        return True  # something else in the request is invalid too, or we cannot tell what
    return not all(_reaches_server_as_valid(case, *n) for n in negated)


def _record(report: FuzzReport, recorder) -> None:
    """Count a finished scenario's requests and keep its failures."""
    report.dropped += sum(recorder.filtered_failures.values())
    for interaction in recorder.interactions.values():
        report.requests += 1
        response = interaction.response
        report.statuses[status_class(response.status_code if response else None)] += 1
    for case_id, checks in recorder.checks.items():
        for check in checks:
            info = check.failure_info
            if info is None:
                continue
            interaction = recorder.interactions.get(case_id)
            response = interaction.response if interaction else None
            case = recorder.cases[case_id].value if case_id in recorder.cases else None
            operation = case.operation.label if case is not None else recorder.label
            report.add(
                Finding(
                    operation=operation,
                    check=check.name,
                    status=response.status_code if response is not None else None,
                    title=_title(info.failure),
                    curl=_curl_line(info.code_sample),
                )
            )


def _title(failure) -> str:
    """The failure's title, plus which part of the request was invalid when schemathesis says so
    (it names fields, not values: `priority: 3.5` and `priority: -1.0` are one finding)."""
    message = getattr(failure, "message", "") or ""
    _, found, component = message.partition("Invalid component:")
    if not found:
        return failure.title
    component = re.sub(r"\s+", " ", component).strip()
    return f"{failure.title}: {component}"


def _curl_line(code_sample: str) -> str:
    """The curl commands of a schemathesis code sample on one line, without its warnings (a
    stateful sample lists the steps that led to the failing request, which comes last)."""
    curls = [re.sub(r"\s+", " ", m.group(0)) for m in re.finditer(r"curl .*", code_sample)]
    return " && ".join(curls) if curls else re.sub(r"\s+", " ", code_sample.strip())


def fuzz(
    base_url: str,
    seconds: float,
    *,
    token: str | None = None,
    seed: int = SEED,
    database: str = "",
) -> FuzzReport:
    """Fuzz the server at `base_url` for about `seconds`; the report holds counts and findings."""
    import schemathesis
    from schemathesis.engine import events, from_schema

    report = FuzzReport(database=database, token=bool(token), seed=seed, budget_s=seconds)
    config = schemathesis.Config.from_dict(config_data(base_url, seconds, token, seed))
    schema = schemathesis.openapi.from_url(f"{base_url}/openapi.json", config=config)
    schema.hook(filter_failure)
    report.operations = sum(1 for _ in schema.get_all_operations())
    started = time.monotonic()
    for event in from_schema(schema).execute():
        if isinstance(event, events.ScenarioFinished | events.FuzzScenarioFinished):
            _record(report, event.recorder)
        elif isinstance(event, events.NonFatalError | events.FatalError):
            report.errors.append(_engine_error(event))
        elif isinstance(event, events.EngineFinished):
            report.stop_reason = str(event.stop_reason)
    report.elapsed_s = time.monotonic() - started
    report.listings = check_listings(base_url, token)
    return report


def _engine_error(event) -> str:
    label = getattr(event, "label", "") or ""
    value = getattr(event, "value", None) or getattr(event, "exception", None)
    return f"{label}: {type(value).__name__}: {value}".strip(": ")


def check_listings(base_url: str, token: str | None) -> dict[str, int]:
    """The status of each run listing, as a user with the token (when there is one) gets it;
    0 where the server does not answer at all (it died under the fuzz)."""
    headers = {"Authorization": f"Bearer {token}"} if token else {}
    statuses = {}
    with httpx.Client(base_url=base_url, headers=headers, timeout=60) as client:
        for path in LISTINGS:
            try:
                statuses[path] = client.get(path).status_code
            except httpx.TransportError:
                statuses[path] = 0
    return statuses


@contextlib.contextmanager
def fuzz_server(
    work: Path, database_url: str | None = None, token: str | None = None
) -> Iterator[ServerProcess]:
    """A real `anycost serve` for fuzzing over `work` (SQLite there unless `database_url`)."""
    env = dict(SERVER_ENV)
    if database_url:
        env["ANYCOST_DATABASE_URL"] = database_url  # by environment: no secret on a command line
    if token:
        env["ANYCOST_API_TOKEN"] = token
    server = ServerProcess.start(work / "data", log=work / "server.log", env=env, timeout=60)
    try:
        yield server
    finally:
        server.stop()


def server_tracebacks(log: Path, limit: int = 20) -> list[str]:
    """The last line of each distinct traceback in the server's log (the cause of its 5xx)."""
    try:
        text = log.read_text(errors="replace")
    except OSError:
        return []
    causes: dict[str, None] = {}
    for block in text.split("Traceback (most recent call last):")[1:]:
        lines = [ln for ln in block.splitlines() if ln and not ln.startswith((" ", "\t"))]
        if lines:
            causes.setdefault(lines[0][:300], None)
    return list(causes)[:limit]


def print_report(report: FuzzReport, log: Path | None = None) -> None:
    c = report.counts()
    print(
        f"{c['database']} token={'set' if c['token'] else 'unset'} seed={c['seed']}: "
        f"{c['operations']} operations, {c['requests']} requests in {c['elapsed_s']} s "
        f"({c['stop_reason']}); responses {c['responses']}; "
        f"{c['findings']} distinct failures, {c['server_errors']} of them server errors"
    )
    for line in report.failures():
        print("  " + line)
    if log is not None:
        for cause in server_tracebacks(log):
            print(f"  server log: {cause}")


@contextlib.contextmanager
def postgres_database(server_url: str) -> Iterator[str]:
    """A fresh, empty database on the PostgreSQL server at `server_url`, dropped afterwards."""
    sys.path.insert(0, str(REPO / "tests"))
    from conftest import PostgresDatabases  # the test suite's helper: one way to make databases

    dbs = PostgresDatabases(server_url)
    try:
        yield dbs.create()
    finally:
        dbs.drop_all()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--minutes", type=float, default=1.0, help="time budget (default 1)")
    parser.add_argument("--database", choices=("sqlite", "postgresql"), default="sqlite")
    parser.add_argument("--token", action="store_true", help="run the server with a token")
    parser.add_argument("--seed", type=int, default=SEED)
    args = parser.parse_args(argv)

    token = secrets.token_urlsafe(16) if args.token else None
    with contextlib.ExitStack() as stack:
        work = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="anycost-fuzz-")))
        database_url = None
        if args.database == "postgresql":
            if not os.environ.get(PG_ENV):
                parser.error(
                    f"--database postgresql needs {PG_ENV} (a server to make a database on)"
                )
            database_url = stack.enter_context(postgres_database(os.environ[PG_ENV]))
        server = stack.enter_context(fuzz_server(work, database_url, token))
        report = fuzz(
            server.url,
            args.minutes * 60,
            token=token,
            seed=args.seed,
            database=args.database,
        )
        print_report(report, server.log)
    print(json.dumps(report.counts()))
    return 0 if not report.failures() else 1


if __name__ == "__main__":
    sys.exit(main())
