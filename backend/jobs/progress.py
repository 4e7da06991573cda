"""A job's progress, read from its run's metrics: steps done of total, steps/s and the ETA.

The trainer logs every metric at the env step it belongs to and `env/steps_per_s` at each log
point, so the latest step over all keys is the steps done, and the ETA is what is left over the
current rate.
"""

from __future__ import annotations

from typing import Any

RATE_KEY = "env/steps_per_s"


def progress(
    config: dict[str, Any], state: str, summary: dict[str, dict[str, Any]]
) -> dict[str, Any]:
    total = int(config.get("steps") or 0)
    done = max((int(s.get("step") or 0) for s in summary.values()), default=0)
    rate = summary.get(RATE_KEY, {}).get("latest")
    rate = float(rate) if isinstance(rate, int | float) and rate > 0 else None
    eta = None
    if state in ("running", "cancelling") and rate and total > done:
        eta = (total - done) / rate
    return {
        "steps_done": done,
        "steps_total": total,
        "fraction": min(done / total, 1.0) if total else None,
        "steps_per_s": rate,
        "eta_s": eta,
    }
