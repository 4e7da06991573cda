"""Shared fixtures: real databases for the storage (and backend) tests.

Every database test runs twice, against a real SQLite file in a temp dir and against PostgreSQL
when ANYCOST_TEST_POSTGRES_URL is set (CI sets it). For PostgreSQL the session creates its own
uniquely named database (so concurrent test sessions on one server never see each other's rows),
migrates it once, empties its tables before each test, and drops it at the end.
"""

from __future__ import annotations

import os
import random
import sys
import uuid
import zlib
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from sqlalchemy.engine import make_url
from support.databases import copy_sqlite
from support.patience import patient
from support.server import ServerProcess

from storage import Store
from storage.migrate import upgrade

pytest_plugins = ["support.timeline"]  # ANYCOST_TEST_TIMELINE: where the suite's time goes

PG_ENV = "ANYCOST_TEST_POSTGRES_URL"
PG_SKIP_REASON = f"PostgreSQL tests need {PG_ENV} (e.g. postgresql://postgres@127.0.0.1:5432/test)"


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """pytest-timeout's limit, from a test's `timeout` marker or the ini file, is a deadline like
    any other: SLACK times it (support/patience.py says why)."""
    given = config.getoption("timeout", None)  # --timeout, then PYTEST_TIMEOUT (0: no limit)
    if given is None:
        given = os.environ.get("PYTEST_TIMEOUT")
    default = given if given is not None else config.getini("timeout")
    for item in items:
        marker = item.get_closest_marker("timeout")
        kwargs = dict(marker.kwargs) if marker else {}
        base = marker.args[0] if marker and marker.args else kwargs.pop("timeout", default)
        if base and float(base) > 0:
            item.add_marker(pytest.mark.timeout(patient(float(base)), **kwargs), append=False)


def _admin_conninfo(url: str) -> str:
    """A psycopg conninfo for the server in `url` (its own database), without SQLAlchemy's driver."""
    u = make_url(url).set(drivername="postgresql")
    return u.render_as_string(hide_password=False)


def _database_url(url: str, name: str) -> str:
    return make_url(url).set(database=name).render_as_string(hide_password=False)


class PostgresDatabases:
    """Creates uniquely named databases on the test server and drops them all at the end."""

    def __init__(self, server_url: str):
        self.server_url = server_url
        self.created: list[str] = []

    def create(self) -> str:
        import psycopg

        name = f"anycost_test_{uuid.uuid4().hex[:12]}"
        with psycopg.connect(_admin_conninfo(self.server_url), autocommit=True) as conn:
            conn.execute(f'CREATE DATABASE "{name}"')
        self.created.append(name)
        return _database_url(self.server_url, name)

    def drop_all(self) -> None:
        import psycopg

        with psycopg.connect(_admin_conninfo(self.server_url), autocommit=True) as conn:
            for name in self.created:
                # WITH (FORCE): a pooled connection a test forgot to close must not block the drop
                conn.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')
        self.created.clear()


@pytest.fixture(autouse=True)
def _global_generators_pinned_per_test(request: pytest.FixtureRequest) -> None:
    """Seed the global generators (torch, numpy, random) from the test's own id before it runs.

    A test that draws from a global generator (nn.Linear's init, torch.randn, np.random) then sees
    the same numbers whatever ran before it: earlier tests consume a timing-dependent amount of
    those generators (training loops), which once made a tolerance fail only in the full suite.
    torch is seeded only where it is already imported, so database tests do not pay its import.
    """
    seed = zlib.crc32(request.node.nodeid.encode())
    random.seed(seed)
    if "numpy" in sys.modules:
        sys.modules["numpy"].random.seed(seed)
    if "torch" in sys.modules:
        sys.modules["torch"].manual_seed(seed)


@pytest.fixture(scope="session")
def pg_databases() -> Iterator[PostgresDatabases]:
    server = os.environ.get(PG_ENV)
    if not server:
        pytest.skip(PG_SKIP_REASON)
    dbs = PostgresDatabases(server)
    yield dbs
    dbs.drop_all()


@pytest.fixture(scope="session")
def pg_url(pg_databases: PostgresDatabases) -> str:
    """One migrated PostgreSQL database for the whole session."""
    url = pg_databases.create()
    upgrade(url)
    return url


def _truncate(url: str) -> None:
    """Empty every table but alembic's (found in the database, so new tables are included) and
    restart their id sequences, as TRUNCATE … RESTART IDENTITY would. DELETE, not TRUNCATE: on a
    database of a few rows DELETE takes ~4 ms where TRUNCATE makes new files for every table
    and index (~0.2–0.4 s), and some 250 tests start this way. Foreign keys are not checked while
    it runs (session_replication_role, a superuser's setting: the test server's role is one);
    where the role may not, TRUNCATE does it."""
    import psycopg

    with psycopg.connect(_admin_conninfo(url), autocommit=True) as conn:
        tables = [
            f'"{name}"'
            for (name,) in conn.execute(
                "SELECT tablename FROM pg_tables"
                " WHERE schemaname = 'public' AND tablename <> 'alembic_version'"
            )
        ]
        sequences = [
            name
            for (name,) in conn.execute(
                "SELECT sequencename FROM pg_sequences WHERE schemaname = 'public'"
            )
        ]
        if not tables:
            return
        try:
            with conn.transaction():
                conn.execute("SET LOCAL session_replication_role = replica")
                for table in tables:
                    conn.execute(f"DELETE FROM {table}")
                for sequence in sequences:
                    conn.execute("SELECT setval(%s, 1, false)", (f'"{sequence}"',))
        except psycopg.errors.InsufficientPrivilege:
            conn.execute(f"TRUNCATE {', '.join(tables)} RESTART IDENTITY CASCADE")


@pytest.fixture(scope="session")
def migrated_sqlite(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One SQLite file migrated to the current schema, for `db_url` to copy: a copy takes a
    millisecond where running every migration takes a fifth of a second, and some 180 tests ask
    for a fresh database. (tests/storage/test_migrations.py runs the migrations themselves.)"""
    path = tmp_path_factory.mktemp("schema") / "anycost.db"
    upgrade(f"sqlite:///{path}")
    return path


@pytest.fixture(params=["sqlite", "postgresql"])
def db_url(request: pytest.FixtureRequest, tmp_path: Path) -> str:
    """A migrated, empty database: a fresh SQLite file, or the session's PostgreSQL database."""
    if request.param == "sqlite":
        return copy_sqlite(request.getfixturevalue("migrated_sqlite"), tmp_path / "anycost.db")
    url = request.getfixturevalue("pg_url")
    _truncate(url)
    return url


DB_PASSWORD = "pw-7f3a-must-not-leak"
"""the password in `pg_url_with_password` (the test server's trust auth accepts any)"""


@pytest.fixture(scope="session")
def _pg_url_for_secrets(pg_databases: PostgresDatabases) -> str:
    url = make_url(pg_databases.create()).set(password=DB_PASSWORD)
    url = url.render_as_string(hide_password=False)
    upgrade(url)
    return url


@pytest.fixture
def pg_url_with_password(_pg_url_for_secrets: str) -> str:
    """A migrated, empty PostgreSQL database whose URL carries DB_PASSWORD: one per session (not
    pg_url, so the tests that hand it to trainers and viewers share it only with each other),
    emptied before each test. Not one per test: PostgreSQL's DROP DATABASE of a database that
    was written waits for a checkpoint (~1 s each here), which the session's end paid in a row."""
    _truncate(_pg_url_for_secrets)
    return _pg_url_for_secrets


def cmdlines_showing(secret: str) -> dict[int, str]:
    """pid → command line of every process of this machine whose /proc/PID/cmdline (readable by
    any user) contains `secret`."""
    found = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmd = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:  # gone meanwhile
            continue
        if secret in cmd:
            found[int(entry.name)] = cmd
    return found


@pytest.fixture
def secret_in_cmdlines() -> Callable[[str], dict[int, str]]:
    """`cmdlines_showing`, for tests in other folders (conftest modules are not imported by name)."""
    return cmdlines_showing


@pytest.fixture(scope="session")
def _pg_scratch_url(pg_databases: PostgresDatabases) -> str:
    return pg_databases.create()


def _drop_schema(url: str) -> bool:
    """Empty `url` down to a bare `public` schema (tables, types, sequences and alembic's version
    table gone, as in a new database); False when a connection left open holds a lock on it."""
    import psycopg

    try:
        with psycopg.connect(_admin_conninfo(url), autocommit=True) as conn:
            conn.execute("SET lock_timeout = '5s'")
            conn.execute("DROP SCHEMA public CASCADE")
            conn.execute("CREATE SCHEMA public")
    except psycopg.errors.LockNotAvailable:
        return False
    return True


@pytest.fixture(params=["sqlite", "postgresql"])
def empty_db_url(request: pytest.FixtureRequest, tmp_path: Path) -> str:
    """A database with no schema at all (for migration tests). For PostgreSQL one database per
    session, its schema dropped before each test (a new database only when that is blocked):
    see `pg_url_with_password` for what a database per test cost."""
    if request.param == "sqlite":
        return f"sqlite:///{tmp_path / 'empty.db'}"
    url = request.getfixturevalue("_pg_scratch_url")
    return url if _drop_schema(url) else request.getfixturevalue("pg_databases").create()


@pytest.fixture
def data_dir(tmp_path: Path) -> Path:
    d = tmp_path / "data"
    d.mkdir()
    return d


@pytest.fixture
def store(db_url: str, data_dir: Path) -> Iterator[Store]:
    s = Store(db_url, data_dir)
    yield s
    s.close()


@pytest.fixture
def make_run(store: Store) -> Callable[..., int]:
    """A factory: `make_run(task=..., config=...)` → the id of a new run in `store`."""

    def make(**fields) -> int:
        return store.create_run(**fields).id

    return make


# ---- a real `anycost serve` in a subprocess ------------------------------------------------------


@pytest.fixture
def start_server(tmp_path: Path) -> Iterator[Callable[..., ServerProcess]]:
    """Factory: `start_server(port=None, data_dir=None)` launches `anycost serve` and waits for
    /api/health; the same port and data dir start it again after a kill. All are stopped at the end."""
    started: list[ServerProcess] = []

    def start(port: int | None = None, data_dir: Path | None = None) -> ServerProcess:
        server = ServerProcess.start(
            data_dir or tmp_path / "server-data", port=port, log=tmp_path / "server.log"
        )
        started.append(server)
        return server

    yield start
    for server in started:
        server.stop()


@pytest.fixture
def live_server(tmp_path: Path) -> Iterator[ServerProcess]:
    """A fresh `anycost serve` subprocess over its own tmp data dir, on a free port."""
    server = ServerProcess.start(tmp_path / "data", timeout=30)
    yield server
    server.stop()


# ---- one recorded training run per session (the Rerun recording and viewer tests) -------------


@pytest.fixture(scope="session")
def recording_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServerProcess]:
    """The `anycost serve` the session's recorded run reports to over HTTP."""
    server = ServerProcess.start(tmp_path_factory.mktemp("rerun") / "data", timeout=30)
    yield server
    server.stop()


@pytest.fixture(scope="session")
def recorded(recording_server: ServerProcess, tmp_path_factory: pytest.TempPathFactory):
    """A tiny cartpole run with ``record_rollouts`` (support/recorded.py), trained once per
    session and read by tests/trainer/recording and tests/backend/services."""
    from support.recorded import train_recorded

    return train_recorded(recording_server.url, tmp_path_factory.mktemp("spill"))


# ---- headless Chromium, one per session ---------------------------------------------------------


@pytest.fixture(scope="session")
def browser() -> Iterator[object]:
    """Playwright's Chromium, shared by every browser test (its sync API allows one instance per
    thread, so folders must not each start their own)."""
    from chromium import CHROMIUM, CHROMIUM_ARGS
    from playwright.sync_api import sync_playwright

    if not Path(CHROMIUM).exists():
        pytest.skip(f"no Chromium at {CHROMIUM} (apt-get install chromium)")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield b
        b.close()
