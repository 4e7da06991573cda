"""Where the suite's wall time goes: with ANYCOST_TEST_TIMELINE=path set, every test appends one
JSON line (xdist worker, node id, start and end on the wall clock) to that file; run this module
on the file for each worker's busy time, its idle tail, and the longest tests in order of start.

    ANYCOST_TEST_TIMELINE=/tmp/timeline.jsonl uv run pytest -n auto
    uv run python tests/support/timeline.py /tmp/timeline.jsonl

(The `--durations` table gives each test's own time; only the start times show a worker left
idle at the end while the other finished a long test it started last.)
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections import defaultdict
from collections.abc import Iterator
from pathlib import Path

import pytest

ENV = "ANYCOST_TEST_TIMELINE"


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item: pytest.Item, nextitem: pytest.Item | None) -> Iterator[None]:
    path = os.environ.get(ENV)
    start = time.time()
    yield
    if path:
        line = {"worker": os.environ.get("PYTEST_XDIST_WORKER", "main"), "test": item.nodeid,
                "start": start, "end": time.time()}  # fmt: skip
        with open(path, "a") as f:  # one short write per test: lines of two workers never mix
            f.write(json.dumps(line) + "\n")


def summary(path: Path, top: int = 15) -> str:
    rows = [json.loads(ln) for ln in path.read_text().splitlines() if ln.strip()]
    if not rows:
        return f"{path}: no tests recorded"
    t0, t1 = min(r["start"] for r in rows), max(r["end"] for r in rows)
    by_worker: dict[str, list[dict]] = defaultdict(list)
    for r in rows:
        by_worker[r["worker"]].append(r)
    out = [f"{len(rows)} tests, {t1 - t0:.0f} s from the first start to the last end"]
    for w, rs in sorted(by_worker.items()):
        busy = sum(r["end"] - r["start"] for r in rs)
        last = max(r["end"] for r in rs)
        out.append(f"{w}: {len(rs)} tests, busy {busy:.0f} s, idle at the end {t1 - last:.0f} s")
    out.append(f"longest {top} (start after the first, seconds, worker):")
    for r in sorted(rows, key=lambda r: r["start"] - r["end"])[:top]:
        out.append(f"  {r['end'] - r['start']:6.1f} s  from {r['start'] - t0:5.0f}  "
                   f"{r['worker']}  {r['test']}")  # fmt: skip
    return "\n".join(out)


if __name__ == "__main__":
    if len(sys.argv) != 2 or not Path(sys.argv[1]).is_file():
        print("usage: timeline.py TIMELINE.jsonl (written by a run with ANYCOST_TEST_TIMELINE)",
              file=sys.stderr)  # fmt: skip
        sys.exit(2)
    print(summary(Path(sys.argv[1])))
