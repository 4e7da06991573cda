"""Artifact files: one directory per run under the data dir; no path can leave it."""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
import uuid
from pathlib import Path, PurePosixPath
from typing import BinaryIO

from storage.errors import (
    Conflict,
    FilesError,
    NotFound,
    StorageError,
    StorageFull,
    UnsafePath,
    storage_full_reason,
)

MAX_PATH_LENGTH = 1000  # models.Artifact.path
MAX_NAME_BYTES = 255
"""bytes of one path component (NAME_MAX of Linux file systems), in UTF-8"""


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
        for part in parts:
            if len(part.encode("utf-8", "surrogatepass")) > MAX_NAME_BYTES:
                raise UnsafePath(
                    f"artifact path {relpath[:80]!r}…: each component is at most "
                    f"{MAX_NAME_BYTES} bytes (the file system's limit)"
                )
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
        """Copy `src` (a file path, bytes or a readable file) to the run's directory.

        The bytes go to a temporary file beside the destination, renamed over it when complete
        (a reader never sees half a file) and removed if anything fails, so a failed upload
        leaves nothing behind. A full or read-only disk raises StorageFull.
        """
        rel = self.safe_relpath(relpath)
        dest = self.resolve(run_id, rel)
        if isinstance(src, (str, Path)) and Path(src).resolve() == dest:
            return rel, dest.stat().st_size  # already in place (a trainer writing directly)
        self._check_free(run_id, rel, dest)
        try:
            dest.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=dest.parent, prefix=".", suffix=".part")
            try:
                with os.fdopen(fd, "wb") as f:
                    if isinstance(src, bytes):
                        f.write(src)
                    elif isinstance(src, (str, Path)):
                        with open(src, "rb") as g:
                            shutil.copyfileobj(g, f, length=1 << 20)
                    else:
                        shutil.copyfileobj(src, f, length=1 << 20)
                os.chmod(tmp, 0o644)  # readable as any file open() writes (mkstemp's is 0600)
                os.replace(tmp, dest)
            except BaseException:
                with contextlib.suppress(OSError):
                    os.unlink(tmp)
                raise
        except OSError as e:
            if storage_full_reason(e) is None:
                raise
            raise _files_error(f"cannot store artifact {rel!r}", e) from e
        return rel, dest.stat().st_size

    def _check_free(self, run_id: int, rel: str, dest: Path) -> None:
        """Conflict when `rel` would need a directory where a file is, or replace a directory."""
        if dest.is_dir():
            raise Conflict(f"artifact path {rel!r} is a directory of other artifacts")
        base = self.run_dir(run_id).resolve()
        for parent in dest.parents:
            if parent == base or not parent.is_relative_to(base):
                break
            if parent.exists() and not parent.is_dir():
                inner = parent.relative_to(base).as_posix()
                raise Conflict(f"artifact path {rel!r} lies under the file {inner!r}")

    def open_path(self, run_id: int, relpath: str) -> Path:
        full = self.resolve(run_id, relpath)
        if not full.is_file():
            raise NotFound(f"artifact {relpath!r} of run {run_id} not found")
        return full

    def detach_run(self, run_id: int) -> Path | None:
        """Move the run's directory aside (one atomic rename) before its rows are deleted.

        Raises StorageFull (read-only or full disk) or FilesError, leaving the directory where it
        was, so that a run is never deleted while its files stay. None: the run had no files.
        """
        src = self.run_dir(run_id)
        if not src.exists():
            return None
        trash = self.root / f".deleting-{int(run_id)}-{uuid.uuid4().hex[:8]}"
        try:
            src.rename(trash)
        except OSError as e:
            raise _files_error(f"cannot remove the files of run {run_id}", e) from e
        return trash

    def reattach_run(self, run_id: int, trash: Path | None) -> None:
        """Undo detach_run (the rows could not be deleted)."""
        if trash is not None:
            trash.rename(self.run_dir(run_id))

    def remove(self, trash: Path | None) -> None:
        """Delete a detached directory; FilesError names what could not be removed."""
        if trash is None:
            return
        failed: list[str] = []
        # onerror (not 3.12's onexc): Python 3.11 is supported
        shutil.rmtree(trash, onerror=lambda _f, path, info: failed.append(f"{path}: {info[1]}"))
        if failed:
            raise FilesError(
                f"the run was deleted but {len(failed)} of its files could not be removed "
                f"(left in {trash}): {failed[0]}"
            )


def _files_error(what: str, e: OSError) -> StorageError:
    reason = storage_full_reason(e)
    return StorageFull(f"{what}: {reason}") if reason else FilesError(f"{what}: {e.strerror or e}")
