"""How long a test waits for something to happen: every deadline times SLACK.

The deadlines in the tests are sized for this 2-core machine when it is quiet. CI has run the
same suite 1.7× slower than a session's own run of it the day before, and up to 3× slower than
on a quiet day (the Ray head alone took 82 s to start in that CI run), and a deadline sized for
a quiet day then failed three tests that had nothing wrong with them. A deadline only bounds how
long a *failing* test takes to say so, so waiting longer costs a passing run nothing: every wait
for an event (a job's state, a server's health, a viewer's first frame, pytest-timeout's limit)
goes through `patient()`. Durations that are part of what a test checks (a fuzzing budget, "the
job is still pending after 5 s") are not waits and stay as written.

ANYCOST_TEST_SLACK overrides the factor, e.g. 1 to find a hang quickly on a quiet machine.
"""

from __future__ import annotations

import os
from typing import Any

import httpx

SLACK_ENV = "ANYCOST_TEST_SLACK"
SLACK = float(os.environ.get(SLACK_ENV) or 3.0)


def patient(seconds: float) -> float:
    """`seconds` of waiting, as long as this machine may need for it."""
    return seconds * SLACK


def get(url: str, **kwargs: Any) -> httpx.Response:
    """httpx.get with a patient timeout: an endpoint that builds something (a Pareto recording, a
    heatmap) can take longer than httpx's default 5 s on a loaded machine."""
    return httpx.get(url, timeout=patient(30), **kwargs)
