/**
 * Exponential moving average for noisy RL curves, as TensorBoard smooths them: debiased, so
 * the first points are not dragged towards zero, and gaps (null) stay gaps without resetting
 * the average.
 */

/** Smoothed copy of `y`; `weight` in [0, 1): 0 returns the raw values, 0.99 is very smooth. */
export function ema(y: readonly (number | null)[], weight: number): (number | null)[] {
  if (!(weight > 0)) return y.slice();
  const w = Math.min(weight, 0.999);
  const out: (number | null)[] = new Array(y.length);
  let acc = 0;
  let n = 0;
  for (let i = 0; i < y.length; i++) {
    const v = y[i];
    if (v === null || !Number.isFinite(v)) {
      out[i] = null;
      continue;
    }
    acc = acc * w + (1 - w) * v;
    n++;
    // Divide out the weight still owed to the zero start: 1 - w^n.
    out[i] = acc / (1 - Math.pow(w, n));
  }
  return out;
}
