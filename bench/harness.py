"""The test suite's server harness (tests/support/server.py), for benchmarks run as scripts.

`python bench/<name>.py` puts bench/ on sys.path but not tests/, where the harness lives; this
module adds it once, so a benchmark starts the same `anycost serve` child the tests do.
"""

from __future__ import annotations

import sys
from pathlib import Path

TESTS = Path(__file__).resolve().parents[1] / "tests"
if str(TESTS) not in sys.path:
    sys.path.insert(0, str(TESTS))

from support.server import CLIENT_HEADERS, ServerProcess, free_port, wait_healthy  # noqa: E402

__all__ = ["CLIENT_HEADERS", "ServerProcess", "free_port", "wait_healthy"]
