"""Fixtures for the dashboard's browser tests: a real `anycost serve` over a tmp data dir with
the built dashboard, seeded through the API, and headless Debian Chromium driven by Playwright.

A page that logs a console error fails its test; a failed test leaves a screenshot of the page
in test-artifacts/ (git-ignored).
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

# tests/ has no __init__.py: pytest puts this folder on sys.path (rootdir-relative imports).
from dashboard_seed import seed_all
from dashhelpers import ARTIFACTS, CHROMIUM, CHROMIUM_ARGS, Dashboard, serve  # noqa: F401
from support.patience import patient
from support.server import CLIENT_HEADERS


@pytest.fixture(scope="session")
def dashboard(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Dashboard]:
    """One server for the module's tests, seeded once; tests compute expectations from the API."""
    if not Path(CHROMIUM).exists():
        pytest.skip(f"no Chromium at {CHROMIUM} (apt-get install chromium)")
    with serve(tmp_path_factory.mktemp("dashboard") / "data") as url:
        runs = seed_all(url)
        with httpx.Client(base_url=url, headers=CLIENT_HEADERS, timeout=patient(10)) as api:
            yield Dashboard(url, api, runs)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo) -> object:
    rep = yield
    setattr(item, f"rep_{rep.when}", rep)
    return rep


@pytest.fixture
def page(browser, dashboard: Dashboard, request: pytest.FixtureRequest) -> Iterator[object]:
    """A 1280×800 page; console errors fail the test; a failure saves a screenshot."""
    context = browser.new_context(viewport={"width": 1280, "height": 800}, color_scheme="light")
    context.set_default_timeout(patient(30_000))
    pg = context.new_page()
    errors: list[str] = []
    pg.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    pg.on("pageerror", lambda e: errors.append(str(e)))
    yield pg
    rep = getattr(request.node, "rep_call", None)
    if rep is not None and rep.failed:
        ARTIFACTS.mkdir(exist_ok=True)
        pg.screenshot(path=str(ARTIFACTS / f"{request.node.name}.png"), full_page=True)
    context.close()
    # A test that provokes an error response on purpose names the console line it expects.
    allowed = [m.args[0] for m in request.node.iter_markers("allow_console")]
    errors = [e for e in errors if not any(a in e for a in allowed)]
    assert not errors, f"browser console errors: {errors}"
