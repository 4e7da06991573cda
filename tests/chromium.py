"""Debian's Chromium for the browser tests: where it is and the flags it needs on this machine
(no sandbox as root, no GPU, no background calls to a network that is not there)."""

from __future__ import annotations

import os

CHROMIUM = os.environ.get("ANYCOST_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--no-first-run",
    "--disable-sync",
]
