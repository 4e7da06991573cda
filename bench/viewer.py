"""Viewer frame rate for a humanoid-sized model with one headless Chromium connected.

Runs dm_control's humanoid (20 geoms, 17 bodies) under random actions in this process, posing
the viser scene (trainer/viewer/scene.py) after every control step as fast as the server loop
goes (paced at 60 Hz, the rate viser flushes to clients), while headless Chromium renders it.
In the page, a requestAnimationFrame loop counts the frames in which the torso's pose changed,
i.e. the pose updates the browser actually drew.

    uv run python bench/viewer.py [--seconds 10]

Last line, JSON: {"fps": browser frames/s with a new pose, "server_fps": scene updates/s, ...};
the target is fps ≥ 30.
"""

from __future__ import annotations

import argparse
import json
import socket
import threading
import time

import numpy as np
import viser

from trainer.tasks import make_env
from trainer.viewer.scene import MujocoScene

CHROMIUM_ARGS = [
    "--no-sandbox", "--disable-gpu", "--disable-background-networking",
    "--disable-component-update", "--no-first-run", "--disable-sync",
]  # fmt: skip
COUNT_JS = """(name) => new Promise((resolve) => {
  const node = window.__viserMutable.nodeRefFromName[name];
  window.__benchFrames = 0;
  let last = null;
  const loop = () => {
    const p = node.position, key = p.x + ',' + p.y + ',' + p.z;
    if (key !== last) { window.__benchFrames++; last = key; }
    requestAnimationFrame(loop);
  };
  requestAnimationFrame(loop);
  resolve(true);
})"""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--chromium", default="/usr/bin/chromium")
    ap.add_argument("--size", type=int, nargs=2, default=(1280, 800), metavar=("W", "H"))
    ap.add_argument("--env-map", action="store_true", help="with viser's image-based lighting")
    ap.add_argument("--no-grid", action="store_true", help="without the floor's grid")
    ap.add_argument("--no-floor", action="store_true", help="without the floor")
    ap.add_argument("--dpr", type=float, help="viser's ?fixedDpr= (render resolution factor)")
    args = ap.parse_args()

    env = make_env("humanoid-walk", seed=0)
    env.reset()
    physics = env.physics
    model, data = physics.model.ptr, physics.data.ptr
    server = viser.ViserServer(host="127.0.0.1", port=_free_port(), verbose=False)
    scene = MujocoScene(server, model, data)
    if args.env_map:
        server.scene.configure_environment_map(hdri="city")
    if args.no_grid:
        for name in scene.names:
            server.scene.remove_by_name(f"{name}/grid") if "floor" in name else None
    if args.no_floor:
        for name in scene.names:
            server.scene.remove_by_name(name) if "floor" in name else None
    torso = next(n for n in scene.names if "torso" in n)
    rng = np.random.default_rng(0)
    stop = threading.Event()
    updates = [0]

    def serve() -> None:  # the viewer's loop: step, pose, at most 60 times a second
        while not stop.is_set():
            t = time.perf_counter()
            step = env.step(rng.uniform(env.action_low, env.action_high))
            if step.last:
                env.reset()
            scene.update(data)
            updates[0] += 1
            time.sleep(max(0.0, 1 / 60 - (time.perf_counter() - t)))

    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=args.chromium, args=CHROMIUM_ARGS)
        page = browser.new_page(viewport={"width": args.size[0], "height": args.size[1]})
        query = f"?fixedDpr={args.dpr}" if args.dpr else ""
        page.goto(f"http://127.0.0.1:{server.get_port()}/{query}")
        page.wait_for_function(
            f"() => window.__viserMutable && window.__viserMutable.nodeRefFromName[{torso!r}]",
            timeout=60_000,
        )
        thread = threading.Thread(target=serve, daemon=True)
        thread.start()
        time.sleep(1.0)  # let the first frames settle
        page.evaluate(COUNT_JS, torso)
        u0, t0 = updates[0], time.perf_counter()
        time.sleep(args.seconds)
        frames = page.evaluate("() => window.__benchFrames")
        dt = time.perf_counter() - t0
        server_fps = (updates[0] - u0) / dt
        stop.set()
        thread.join()
        browser.close()
    server.stop()
    result = {
        "fps": round(frames / dt, 1),
        "server_fps": round(server_fps, 1),
        "geoms": len(scene.names),
        "bodies": int(model.nbody),
        "seconds": round(dt, 1),
    }
    print(f"browser drew {frames} new poses in {dt:.1f} s; server posed {server_fps:.0f}/s")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
