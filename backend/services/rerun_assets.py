"""The Rerun web viewer that ships inside the installed rerun-sdk wheel, served by the backend.

The viewer must be the SDK's own version (a 0.33 npm viewer cannot read 0.41 recordings), and
the wheel embeds it in its binaries rather than as files. So, once per rerun version, the
assets are taken out and cached under ``<data_dir>/rerun-web/<version>/``:

- from ``rerun/web_viewer.zip`` when the wheel ships one, or else
- by starting the wheel's ``rerun`` CLI as a web-viewer server bound to 127.0.0.1 on free
  ports, downloading its few files over loopback and stopping it again.

``index.html`` is patched so that the viewer makes no calls home from a lab server, which may
have no internet (each failed request is a console error) and whose users did not opt in:
its Google-Fonts links are dropped (the viewer draws its own fonts), its update check is
switched off, and fetches to rerun's telemetry, its examples manifest (welcome screen) and
GitHub's release API are answered locally with an empty JSON object. The backend serves the files from its own origin, so recordings
under /api need no CORS to open.
"""

from __future__ import annotations

import importlib.metadata
import importlib.util
import re
import shutil
import socket
import subprocess
import threading
import time
import zipfile
from functools import lru_cache
from pathlib import Path

import httpx

ASSETS = {
    "index.html": "text/html; charset=utf-8",
    "re_viewer.js": "text/javascript",
    "re_viewer_bg.wasm": "application/wasm",
    "favicon.ico": "image/x-icon",
    "apple-touch-icon.png": "image/png",
}
"""the files the viewer page loads, and their content types"""

_FONT_LINKS = re.compile(r"<link\b[^>]*fonts\.(?:googleapis|gstatic)\.com[^>]*>", re.S)
_NO_CALLS_HOME = """<script>
      // anycost: answer the viewer's telemetry, examples and update requests locally
      (function () {
        const blocked = ["tel.rerun.io", "api.github.com", "app.rerun.io"];
        const realFetch = window.fetch.bind(window);
        window.fetch = function (input, init) {
          const url = new URL(input instanceof Request ? input.url : String(input), location.href);
          if (blocked.includes(url.hostname)) {
            return Promise.resolve(new Response("{}", { status: 200 }));
          }
          return realFetch(input, init);
        };
      })();
    </script>
    <script src="re_viewer.js"></script>"""


def patch_index(html: str) -> str:
    """The viewer page without calls home (see the module docstring)."""
    html = _FONT_LINKS.sub("", html)
    if '<script src="re_viewer.js"></script>' not in html:
        raise ViewerUnavailable("unexpected index.html in rerun-sdk: no re_viewer.js script tag")
    html = html.replace('<script src="re_viewer.js"></script>', _NO_CALLS_HOME, 1)
    return html.replace(
        "enable_history: true,",
        "enable_history: true,\n          check_for_updates_on_startup: false,",
        1,
    )


class ViewerUnavailable(RuntimeError):
    """The viewer's assets could not be obtained from the installed rerun-sdk."""


def rerun_version() -> str:
    return importlib.metadata.version("rerun-sdk")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _rerun_cli() -> Path:
    spec = importlib.util.find_spec("rerun_cli")
    if spec is None or spec.origin is None:
        raise ViewerUnavailable("the rerun CLI (package rerun_cli, part of rerun-sdk) is missing")
    return Path(spec.origin).parent / "rerun"


def _packaged_zip() -> Path | None:
    spec = importlib.util.find_spec("rerun")
    if spec is None or spec.origin is None:
        return None
    path = Path(spec.origin).parent / "web_viewer.zip"
    return path if path.is_file() else None


def _from_cli(dest: Path, timeout_s: float = 60.0) -> None:
    """Download the assets from a short-lived loopback-only ``rerun --serve-web``."""
    web = _free_port()
    cmd = [
        str(_rerun_cli()), "--serve-web", "--bind", "127.0.0.1", "--port", str(_free_port()),
        "--web-viewer-port", str(web),
    ]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        base, deadline = f"http://127.0.0.1:{web}/", time.monotonic() + timeout_s
        with httpx.Client(timeout=timeout_s) as client:
            while True:
                try:
                    client.get(base).raise_for_status()
                    break
                except httpx.HTTPError:
                    if proc.poll() is not None or time.monotonic() > deadline:
                        raise ViewerUnavailable(
                            "the rerun web-viewer server did not start"
                        ) from None
                    time.sleep(0.2)
            for name in ASSETS:
                r = client.get(base + name)
                r.raise_for_status()
                (dest / name).write_bytes(r.content)
    finally:
        proc.terminate()
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _from_zip(zip_path: Path, dest: Path) -> None:
    with zipfile.ZipFile(zip_path) as z:
        names = {Path(n).name: n for n in z.namelist()}
        for name in ASSETS:
            if name in names:
                (dest / name).write_bytes(z.read(names[name]))


class RerunViewer:
    """The cached viewer assets of one rerun version; extracted on first use, thread-safe."""

    def __init__(self, cache_root: Path) -> None:
        self.version = rerun_version()
        self.dir = cache_root / self.version
        self._lock = threading.Lock()

    def ready(self) -> bool:
        return all(
            (self.dir / name).is_file()
            for name in ("index.html", "re_viewer.js", "re_viewer_bg.wasm")
        )

    def ensure(self) -> Path:
        """The asset directory, extracting it first if needed (takes a few seconds once)."""
        with self._lock:
            if self.ready():
                return self.dir
            tmp = self.dir.with_name(self.dir.name + ".partial")
            shutil.rmtree(tmp, ignore_errors=True)
            tmp.mkdir(parents=True)
            zip_path = _packaged_zip()
            try:
                if zip_path is not None:
                    _from_zip(zip_path, tmp)
                else:
                    _from_cli(tmp)
                index = tmp / "index.html"
                index.write_text(patch_index(index.read_text(encoding="utf-8")), "utf-8")
            except (OSError, httpx.HTTPError, zipfile.BadZipFile, ViewerUnavailable) as e:
                shutil.rmtree(tmp, ignore_errors=True)
                raise ViewerUnavailable(f"could not extract the rerun web viewer: {e}") from e
            shutil.rmtree(self.dir, ignore_errors=True)
            tmp.rename(self.dir)
            return self.dir

    def asset(self, name: str) -> tuple[Path, str]:
        """(path, content type) of one viewer file; KeyError for a name the viewer lacks."""
        if name not in ASSETS:
            raise KeyError(name)
        path = self.ensure() / name
        if not path.is_file():
            raise KeyError(name)
        return path, ASSETS[name]


@lru_cache(maxsize=8)
def viewer_for(cache_root: Path) -> RerunViewer:
    """One RerunViewer per cache directory (per server), shared by all requests."""
    return RerunViewer(cache_root)
