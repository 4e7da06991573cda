/**
 * The paper's own numbers (Bohez et al., Tables I–III), shown beside the user's results.
 * Each entry is [reward or velocity delta, penalty].
 */

export type Pair = readonly [number, number];

/** Table I: task → window → method → [reward, penalty] (per-step averages). */
export const PAPER_TABLE1: Record<string, Record<string, Record<string, Pair>>> = {
  "cartpole-swingup": {
    full: { constrained: [0.891, 0.302], unconstrained: [0.885, 1.918], original: [0.895, 0.733] },
    last_half: {
      constrained: [0.998, 0.013],
      unconstrained: [1.0, 1.459],
      original: [0.998, 0.074],
    },
  },
  "humanoid-stand": {
    full: { constrained: [0.961, 5.608], unconstrained: [0.964, 37.19], original: [0.952, 27.52] },
    last_half: {
      constrained: [0.998, 4.538],
      unconstrained: [0.993, 37.29],
      original: [0.999, 27.01],
    },
  },
  "humanoid-walk": {
    full: { constrained: [0.869, 21.6], unconstrained: [0.953, 26.84], original: [0.957, 29.57] },
    last_half: {
      constrained: [0.903, 21.6],
      unconstrained: [0.984, 26.82],
      original: [0.99, 29.42],
    },
  },
};

const ALPHAS = ["0.003", "0.001", "0.0003", "0.0001"] as const;

function rowsOf(table: Record<string, readonly Pair[]>): Record<string, Record<string, Pair>> {
  const out: Record<string, Record<string, Pair>> = {};
  for (const [target, pairs] of Object.entries(table)) {
    out[target] = {};
    pairs.forEach(
      (p, i) => (out[target][i < ALPHAS.length ? `alpha=${ALPHAS[i]}` : "constrained"] = p),
    );
  }
  return out;
}

/** Table II: target velocity → column (alpha=… or constrained) → [overshoot m/s, penalty W]. */
export const PAPER_TABLE2 = rowsOf({
  "0.1": [
    [-0.1, 35.74],
    [-0.01, 104.2],
    [0.07, 112.35],
    [0.1, 245.49],
    [0.01, 127.14],
  ],
  "0.2": [
    [-0.2, 46.48],
    [-0.01, 210.04],
    [0.15, 207.19],
    [0.23, 399.83],
    [0.03, 106.88],
  ],
  "0.3": [
    [-0.3, 50.3],
    [0.06, 154.91],
    [0.16, 213.1],
    [0.24, 429.6],
    [0.04, 89.97],
  ],
  "0.4": [
    [-0.4, 54.05],
    [0.06, 195.98],
    [0.11, 306.1],
    [0.32, 627.66],
    [0.05, 132.97],
  ],
  "0.5": [
    [-0.5, 60.71],
    [0.13, 250.69],
    [0.13, 332.53],
    [0.26, 808.38],
    [0.05, 142.93],
  ],
  // The unbounded-reward row reports the actual velocity, not the overshoot.
  "∞": [
    [0.0, 54.63],
    [1.25, 775.08],
    [1.24, 1556.97],
    [1.24, 1656.42],
  ],
});

/** Table III: evaluated target of a conditional policy → column → [overshoot, penalty]. */
export const PAPER_TABLE3 = rowsOf({
  "0": [
    [0.0, 53.68],
    [0.01, 116.59],
    [0.17, 272.45],
    [0.37, 757.53],
    [0.0, 84.07],
  ],
  "0.1": [
    [-0.1, 54.49],
    [0.0, 158.68],
    [0.21, 324.16],
    [0.37, 619.3],
    [0.0, 141.86],
  ],
  "0.2": [
    [-0.2, 53.54],
    [0.02, 256.68],
    [0.21, 373.13],
    [0.36, 627.19],
    [0.04, 174.79],
  ],
  "0.3": [
    [-0.3, 53.6],
    [-0.02, 314.71],
    [0.16, 336.48],
    [0.42, 747.24],
    [0.02, 188.18],
  ],
  "0.4": [
    [-0.4, 54.82],
    [-0.07, 384.94],
    [0.15, 467.21],
    [0.32, 870.34],
    [0.05, 252.54],
  ],
  "0.5": [
    [-0.5, 52.37],
    [-0.1, 366.48],
    [0.01, 594.36],
    [0.27, 1026.3],
    [0.05, 361.16],
  ],
  "0.6": [
    [-0.6, 52.36],
    [-0.2, 686.36],
    [-0.07, 770.67],
    [0.02, 1632.96],
    [-0.04, 773.79],
  ],
});
