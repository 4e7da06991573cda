"""Live-stream memory under slow clients: the server's RSS while SSE clients never read and
metrics pour in.

Starts `anycost serve` (SQLite, a temp data dir), opens `--clients` connections to
/api/runs/{id}/stream that send their request and then read nothing (small receive buffers, so
the kernel holds little for them), and writes `--points` points over HTTP in batches of 10,000
on 3 keys. Samples the server's VmRSS throughout; then one client reads what it was sent, to show
it got `resync` events rather than the backlog.

    uv run python bench/stream_backlog.py [--clients 32] [--points 3000000] [--queue-bytes N]

The last line printed is one JSON object: peak and baseline RSS in MB, points/s, and the event
counts the reading client saw.
"""

from __future__ import annotations

import argparse
import json
import socket
import tempfile
import time
from pathlib import Path

import httpx
from harness import ServerProcess  # bench/ is on sys.path when this file runs as a script


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return 0.0


def stalled_client(port: int, run_id: int) -> socket.socket:
    s = socket.socket()
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    s.connect(("127.0.0.1", port))
    s.sendall(f"GET /api/runs/{run_id}/stream HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n".encode())
    return s


def read_events(s: socket.socket, seconds: float) -> dict[str, int]:
    s.settimeout(0.5)
    buf, deadline = b"", time.monotonic() + seconds
    while time.monotonic() < deadline:
        try:
            chunk = s.recv(1 << 20)
        except TimeoutError:
            continue
        if not chunk:
            break
        buf += chunk
    counts: dict[str, int] = {}
    for line in buf.split(b"\n"):
        if line.startswith(b"event: "):
            name = line[7:].strip().decode()
            counts[name] = counts.get(name, 0) + 1
    return counts


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--clients", type=int, default=32)
    ap.add_argument("--points", type=int, default=3_000_000)
    ap.add_argument("--queue-bytes", type=int, help="ANYCOST_STREAM_QUEUE_BYTES for the server")
    a = ap.parse_args()
    env = {"ANYCOST_EXECUTOR": "off"}
    if a.queue_bytes:
        env["ANYCOST_STREAM_QUEUE_BYTES"] = str(a.queue_bytes)
    with tempfile.TemporaryDirectory() as tmp:
        server = ServerProcess.start(Path(tmp) / "data", env=env)
        try:
            c = httpx.Client(base_url=server.url, timeout=60)
            rid = c.post("/api/runs", json={"name": "flood"}).json()["id"]
            clients = [stalled_client(server.port, rid) for _ in range(a.clients)]
            time.sleep(1)
            base = peak = rss_mb(server.process.pid)
            t0, step, sent = time.monotonic(), 0, 0
            while sent < a.points:
                n = 10_000 // 3
                steps = list(range(step, step + n))
                batch = {k: {"step": steps, "value": [0.5] * n} for k in ("a", "b", "c")}
                c.post(f"/api/runs/{rid}/metrics", json=batch).raise_for_status()
                step, sent = step + n, sent + 3 * n
                peak = max(peak, rss_mb(server.process.pid))
            rate = sent / (time.monotonic() - t0)
            for _ in range(10):  # let the poller fan out the last writes
                time.sleep(0.2)
                peak = max(peak, rss_mb(server.process.pid))
            seen = read_events(clients[0], 5) if clients else {}
            for s in clients:
                s.close()
        finally:
            server.stop()
    out = {"clients": a.clients, "points": sent, "points_per_s": round(rate)}
    out |= {"rss_baseline_mb": round(base), "rss_peak_mb": round(peak), "reader_events": seen}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
