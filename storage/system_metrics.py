"""System metrics of a run's process: `sys/cpu_percent` (of one core, over the interval since the
last sample), `sys/rss_mb` (resident memory now) and, where NVIDIA's NVML is installed
(`pip install nvidia-ml-py`), `sys/gpu_util` and `sys/gpu_mem_mb` of the first GPU.

The trainer samples at each of its log intervals and logs them at its env step (so a resumed run
stores no step twice); a script's run (storage/client.py) samples every `interval_s` seconds on a
thread, at step = whole seconds since the run started. No psutil: /proc and os.times are enough.
"""

from __future__ import annotations

import os
import resource
import threading
import time
from collections.abc import Callable
from typing import Any


class ProcessUsage:
    """Samples this process's CPU share since the previous sample, its memory and the GPU's."""

    def __init__(self) -> None:
        self._last = (time.monotonic(), _cpu_seconds())
        self._gpu = _nvml_handle()

    def sample(self) -> dict[str, float]:
        now, cpu = time.monotonic(), _cpu_seconds()
        wall = now - self._last[0]
        out = {"sys/rss_mb": _rss_bytes() / 2**20}
        if wall > 0:
            out["sys/cpu_percent"] = 100.0 * (cpu - self._last[1]) / wall
        self._last = (now, cpu)
        if self._gpu is not None:
            out.update(_gpu_metrics(self._gpu))
        return out


class SystemSampler:
    """A daemon thread that hands `ProcessUsage` samples to `log(metrics, step)` every
    `interval_s` seconds, at step = whole seconds since `start()`."""

    def __init__(self, log: Callable[[dict[str, float], int], None], interval_s: float = 10.0):
        if interval_s <= 0:
            raise ValueError(f"system metrics interval must be > 0 s, got {interval_s}")
        self.log, self.interval_s = log, interval_s
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        usage, t0 = ProcessUsage(), time.monotonic()

        def run() -> None:
            while not self._stop.wait(self.interval_s):
                try:
                    self.log(usage.sample(), int(time.monotonic() - t0))
                except RuntimeError:  # the tracker was closed under us: nothing left to do
                    return

        self._thread = threading.Thread(target=run, name="anycost-system-metrics", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)


def _cpu_seconds() -> float:
    t = os.times()
    return t.user + t.system


def _rss_bytes() -> float:
    try:  # Linux: resident pages now (field 2 of /proc/self/statm)
        with open("/proc/self/statm") as f:
            return float(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return float(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss) * 1024  # peak, in KiB


def _nvml_handle() -> Any:
    try:
        import pynvml  # type: ignore[import-not-found]

        pynvml.nvmlInit()
        return pynvml.nvmlDeviceGetHandleByIndex(0)
    except Exception:  # not installed, no driver, no GPU: no GPU metrics
        return None


def _gpu_metrics(handle: Any) -> dict[str, float]:
    import pynvml

    try:
        util = pynvml.nvmlDeviceGetUtilizationRates(handle)
        mem = pynvml.nvmlDeviceGetMemoryInfo(handle)
    except Exception:
        return {}
    return {"sys/gpu_util": float(util.gpu), "sys/gpu_mem_mb": float(mem.used) / 2**20}
