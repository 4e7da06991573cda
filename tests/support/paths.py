"""Where the repository is, for tests that run its commands or read its files: one definition, so
that moving a test to another folder depth cannot point it at the wrong directory."""

from __future__ import annotations

from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
