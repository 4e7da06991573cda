"""Artifact files: one directory per run under the data dir; no path can leave it."""

from __future__ import annotations

import shutil
from pathlib import Path, PurePosixPath
from typing import BinaryIO

from storage.errors import NotFound, UnsafePath

MAX_PATH_LENGTH = 1000


class ArtifactFiles:
    """Where artifact bytes live: `<data_dir>/runs/<run_id>/<relative path>`."""

    def __init__(self, data_dir: str | Path):
        self.root = Path(data_dir).expanduser().resolve() / "runs"

    def run_dir(self, run_id: int) -> Path:
        return self.root / str(int(run_id))

    def safe_relpath(self, relpath: str) -> str:
        """Normalise a user-given relative path; UnsafePath if it is absolute or climbs out."""
        if not isinstance(relpath, str) or not relpath.strip():
            raise UnsafePath("artifact path must be a non-empty relative path")
        if "\x00" in relpath or "\\" in relpath or len(relpath) > MAX_PATH_LENGTH:
            raise UnsafePath(f"artifact path {relpath!r} is not allowed")
        p = PurePosixPath(relpath)
        if (
            p.is_absolute()
            or any(part in ("..", "") for part in p.parts)
            or ":" in relpath.split("/")[0]
        ):
            raise UnsafePath(f"artifact path {relpath!r} leaves the run's directory")
        parts = [part for part in p.parts if part != "."]
        if not parts:
            raise UnsafePath("artifact path must name a file")
        return "/".join(parts)

    def resolve(self, run_id: int, relpath: str) -> Path:
        """The file's absolute path, checked again after symlinks are resolved."""
        rel = self.safe_relpath(relpath)
        base = self.run_dir(run_id).resolve()
        full = (base / rel).resolve()
        if not full.is_relative_to(base):
            raise UnsafePath(f"artifact path {relpath!r} leaves the run's directory")
        return full

    def write(
        self, run_id: int, relpath: str, src: str | Path | bytes | BinaryIO
    ) -> tuple[str, int]:
        """Copy `src` (a file path, bytes or a readable file) to the run's directory."""
        rel = self.safe_relpath(relpath)
        dest = self.resolve(run_id, rel)
        dest.parent.mkdir(parents=True, exist_ok=True)
        tmp = dest.with_name(dest.name + ".part")
        if isinstance(src, bytes):
            tmp.write_bytes(src)
        elif isinstance(src, (str, Path)):
            if Path(src).resolve() == dest:
                return rel, dest.stat().st_size  # already in place (a trainer writing directly)
            shutil.copyfile(src, tmp)
        else:
            with open(tmp, "wb") as f:
                shutil.copyfileobj(src, f, length=1 << 20)
        tmp.replace(dest)  # atomic: a reader never sees half a file
        return rel, dest.stat().st_size

    def open_path(self, run_id: int, relpath: str) -> Path:
        full = self.resolve(run_id, relpath)
        if not full.is_file():
            raise NotFound(f"artifact {relpath!r} of run {run_id} not found")
        return full

    def delete_run(self, run_id: int) -> None:
        shutil.rmtree(self.run_dir(run_id), ignore_errors=True)
