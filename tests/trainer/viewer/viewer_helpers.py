"""Helpers for the viewer tests: the viewer's command line; reading a viser page's three.js scene from Playwright (viser exposes it for e2e tests as
``window.__viserMutable``), and the expected poses of a model's geoms."""

from __future__ import annotations

import sys

import mujoco
import numpy as np
from support.patience import patient

SCENE_NODES_JS = """() => {
  const m = window.__viserMutable;
  if (!m) return null;
  const out = {};
  for (const [name, obj] of Object.entries(m.nodeRefFromName)) {
    if (obj && name.startsWith('/mj/g') && !name.includes('/grid'))
      out[name] = [obj.position.x, obj.position.y, obj.position.z];
  }
  return out;
}"""


def scene_nodes(page) -> dict[str, list[float]]:
    """Geom node name → position, as the browser's three.js scene holds them."""
    return page.evaluate(SCENE_NODES_JS) or {}


def open_viewer(page, url: str, n_nodes: int) -> dict[str, list[float]]:
    page.goto(url)
    page.wait_for_function(
        f"() => {{ const f = ({SCENE_NODES_JS}); const n = f(); "
        f"return n && Object.keys(n).length >= {n_nodes}; }}",
        timeout=patient(60_000),
    )
    return scene_nodes(page)


def geom_positions(model, data, qpos: np.ndarray) -> np.ndarray:
    """geom_xpos for ``qpos``, computed here with MuJoCo (what the browser should show)."""
    data.qpos[:] = qpos
    mujoco.mj_forward(model, data)
    return np.array(data.geom_xpos)


def viewer_command(db_url: str, data_dir, *args: str) -> list[str]:
    """``python -m trainer.viewer`` over one store, on a free port."""
    return [
        sys.executable, "-m", "trainer.viewer", "--tracking-uri", db_url,
        "--data-dir", str(data_dir), "--port", "0", *args,
    ]  # fmt: skip
