/**
 * The non-dominated (Pareto) frontier of reward–penalty points: lower penalty (x) is better;
 * higher reward (y) is better, or lower when y is an error such as |velocity overshoot|.
 */

export interface XY {
  x: number;
  y: number;
}

/**
 * Indices of the points no other point dominates, ordered by x. A point dominates another when
 * it is at least as good on both axes and better on one. Of exact duplicates only the first is
 * returned (one frontier vertex per location). Non-finite points are ignored.
 */
export function paretoFrontier(points: readonly XY[], lowerYIsBetter = false): number[] {
  const sign = lowerYIsBetter ? -1 : 1;
  const order = points
    .map((_, i) => i)
    .filter((i) => Number.isFinite(points[i].x) && Number.isFinite(points[i].y))
    .sort((a, b) => points[a].x - points[b].x || sign * (points[b].y - points[a].y));
  const out: number[] = [];
  let best = -Infinity;
  for (const i of order) {
    const y = sign * points[i].y;
    // Sorted by x, best y first within equal x: a point is on the frontier iff it beats every
    // point with smaller (or equal) x.
    if (y > best) {
      out.push(i);
      best = y;
    }
  }
  return out;
}
