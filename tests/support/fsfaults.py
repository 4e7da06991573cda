"""Real file-system faults for tests: a small tmpfs that fills up, remounted read-only on demand.

Mounting needs root (CAP_SYS_ADMIN); where `mount -t tmpfs` is refused the tests that need it are
skipped with the reason, rather than faked.
"""

from __future__ import annotations

import contextlib
import os
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest

from support.patience import patient


def _mount(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["mount", *args], capture_output=True, text=True, timeout=patient(30))


class SmallDisk:
    """A mounted tmpfs of `size` bytes at `path`."""

    def __init__(self, path: Path, size: int):
        self.path, self.size = path, size

    def fill(self) -> None:
        """Take every free byte (a filler file), so that the next write gets ENOSPC."""
        with open(self.path / ".filler", "ab", buffering=0) as f:
            for block in (1 << 16, 4096, 1):  # down to the last byte
                with contextlib.suppress(OSError):
                    while True:
                        f.write(b"\0" * block)

    def free(self) -> None:
        (self.path / ".filler").unlink(missing_ok=True)

    def read_only(self, on: bool = True) -> None:
        r = _mount("-o", f"remount,{'ro' if on else 'rw'}", str(self.path))
        assert r.returncode == 0, r.stderr


@contextlib.contextmanager
def small_disk(path: Path, size: int = 8 << 20) -> Iterator[SmallDisk]:
    path.mkdir(parents=True, exist_ok=True)
    if os.geteuid() != 0:
        pytest.skip("a small tmpfs needs root to mount")
    r = _mount("-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path))
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {r.stderr.strip()}")
    try:
        yield SmallDisk(path, size)
    finally:
        subprocess.run(["umount", "-l", str(path)], capture_output=True, timeout=patient(30))
