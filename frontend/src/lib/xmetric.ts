/**
 * A metric as the x axis (Compare: "eval/sampled/penalty_full" against the reward, say): each
 * point of the y metric is paired with the x metric's value at the same step, or its last value
 * before that step (metrics logged at different intervals still pair), then sorted by x for the
 * chart. Points without an x value yet, or with a gap on either side, are left out.
 */

import type { Curve } from "./values";

export function pairByStep(y: Curve, x: Curve, logX = false): Curve {
  const out: { x: number; y: number }[] = [];
  let j = -1;
  for (let i = 0; i < y.x.length; i++) {
    const step = y.x[i];
    while (j + 1 < x.x.length && x.x[j + 1] <= step) j++;
    const xv = j >= 0 ? x.y[j] : null;
    const yv = y.y[i];
    if (xv === null || yv === null || (logX && xv <= 0)) continue;
    out.push({ x: xv, y: yv });
  }
  out.sort((a, b) => a.x - b.x);
  return { x: out.map((p) => p.x), y: out.map((p) => p.y) };
}
