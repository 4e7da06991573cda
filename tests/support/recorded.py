"""The session's recorded training run (the ``recorded`` fixture in tests/conftest.py) and what
the Rerun tests read it with: its artifacts by kind, and a fresh Chromium page."""

from __future__ import annotations

import io
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import httpx
from chromium import CHROMIUM, CHROMIUM_ARGS

from storage.tracker import Tracker
from support.patience import patient
from trainer.config import TrainConfig
from trainer.loop import Trainer

# Small networks and short evaluation episodes (as in tests/trainer/test_smoke.py): two
# evaluations during training and one at the end, each recorded.
FAST = dict(
    steps=300, learning_starts=100, eval_every=150, eval_episodes=1, eval_max_steps=30,
    log_every=100, checkpoint_every=10_000, policy_hidden=(32, 32), critic_hidden=(32, 32),
    batch_size=8, seq_len=3, num_samples=4, record_rollouts=True,
)  # fmt: skip
HEATMAP_SHAPE = (9, 7)
"""(nx, ny) of the λ grid the recorded run is configured with"""


@dataclass
class RecordedRun:
    run_id: int
    cfg: TrainConfig
    trainer: Trainer
    artifacts: list[dict]

    def files(self, kind: str) -> list[dict]:
        return [a for a in self.artifacts if a["kind"] == kind]


def train_recorded(url: str, spill: Path, **kw) -> RecordedRun:
    """A tiny run with recording on, reporting to the server at `url`."""
    cfg = TrainConfig(**{**FAST, **kw})
    tracker = Tracker.from_uri(url, data_dir=spill)
    tracker.start_run(config=cfg.model_dump(mode="json"), task=cfg.task, method=cfg.method)
    trainer = Trainer(cfg, tracker, out=io.StringIO())
    assert trainer.recorder is not None, "record_rollouts=True must build a recorder"
    trainer.recorder.options.heatmap_shape = HEATMAP_SHAPE
    assert trainer.run() == "succeeded"
    tracker.close()
    arts = httpx.get(f"{url}/api/runs/{tracker.run_id}/artifacts").json()["data"]
    return RecordedRun(tracker.run_id, cfg, trainer, arts)


@dataclass
class BrowserPage:
    page: object
    errors: list[str]
    """console errors and uncaught page errors"""
    urls: list[str]
    """every URL the page requested"""


def in_browser(fn: Callable[[BrowserPage], None]) -> None:
    """Run `fn` on a fresh 1280×800 page of headless Chromium with its own Playwright, in a
    worker thread: another folder's session-wide sync Playwright may be running in this thread,
    and a second one cannot start beside it."""
    if not Path(CHROMIUM).exists():
        import pytest

        pytest.skip(f"no Chromium at {CHROMIUM}")

    def work() -> None:
        from playwright.sync_api import sync_playwright

        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
            try:
                page = browser.new_page(viewport={"width": 1280, "height": 800})
                page.set_default_timeout(patient(30_000))
                bp = BrowserPage(page, [], [])
                page.on(
                    "console", lambda m: bp.errors.append(m.text) if m.type == "error" else None
                )
                page.on("pageerror", lambda e: bp.errors.append(str(e)))
                page.on("request", lambda r: bp.urls.append(r.url))
                fn(bp)
            finally:
                browser.close()

    with ThreadPoolExecutor(1) as pool:
        pool.submit(work).result()
