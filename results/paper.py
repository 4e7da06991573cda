"""The paper's own numbers, Tables I–III, from results/paper.json: the one copy, which the
dashboard (frontend/src/lib/paper.ts) shows beside the user's runs too."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

TABLES: dict[str, Any] = json.loads(Path(__file__).with_name("paper.json").read_text("utf-8"))


def table1(task: str) -> dict[str, dict[str, tuple[float, float]]]:
    """Table I's rows of `task` as method → window ("full", "last_half") → (reward, penalty)."""
    out: dict[str, dict[str, tuple[float, float]]] = {}
    for window, methods in TABLES["table1"]["rows"][task].items():
        for method, (reward, penalty) in methods.items():
            out.setdefault(method, {})[window] = (reward, penalty)
    return out
