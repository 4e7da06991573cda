/** Number, time and CSV formatting shared by the views. */

/** A metric value with 3 significant decimals where it matters; "–" when missing. */
export function fmtNum(v: number | undefined | null, digits = 3): string {
  if (v === undefined || v === null || Number.isNaN(v)) return "–";
  if (!Number.isFinite(v)) return v > 0 ? "∞" : "−∞";
  const a = Math.abs(v);
  if (a !== 0 && (a >= 1e5 || a < 1e-3)) return v.toExponential(2);
  return v.toFixed(a >= 100 ? Math.max(digits - 2, 1) : digits);
}

/** "1 run", "3 runs": a count with its noun, singular for one. */
export function count(n: number, noun: string): string {
  return `${n} ${noun}${n === 1 ? "" : "s"}`;
}

/** Seconds as "1h 02m", "3m 05s" or "42s". */
export function fmtDuration(s: number | undefined): string {
  if (s === undefined || !Number.isFinite(s)) return "–";
  const t = Math.round(s);
  const h = Math.floor(t / 3600);
  const m = Math.floor((t % 3600) / 60);
  const sec = t % 60;
  if (h) return `${h}h ${String(m).padStart(2, "0")}m`;
  if (m) return `${m}m ${String(sec).padStart(2, "0")}s`;
  return `${sec}s`;
}

/** Env steps as "12.5k", "1.2M". */
export function fmtSteps(n: number | undefined): string {
  if (n === undefined) return "–";
  if (n >= 1e6) return `${(n / 1e6).toFixed(n >= 1e7 ? 0 : 1)}M`;
  if (n >= 1e3) return `${(n / 1e3).toFixed(n >= 1e4 ? 0 : 1)}k`;
  return String(n);
}

/** One CSV document from rows of cells (RFC 4180 quoting). */
export function toCsv(rows: readonly (readonly unknown[])[]): string {
  const cell = (v: unknown) => {
    const s = v === null || v === undefined ? "" : String(v);
    return /[",\n\r]/.test(s) ? `"${s.replace(/"/g, '""')}"` : s;
  };
  return rows.map((r) => r.map(cell).join(",")).join("\n") + "\n";
}

/**
 * Axis tick labels with the fewest decimals that still show every tick exactly (ticks are round
 * numbers, so this is short); large values scaled to k / M (env steps), tiny ones as exponents.
 */
export function fmtTicks(vals: readonly (number | null)[]): string[] {
  const finite = vals.filter((v): v is number => v !== null && Number.isFinite(v));
  const top = Math.max(0, ...finite.map(Math.abs));
  const [div, suffix] = top >= 1e6 ? [1e6, "M"] : top >= 1e4 ? [1e3, "k"] : [1, ""];
  if (top !== 0 && top < 1e-3) return vals.map((v) => (v === null ? "" : v.toExponential(1)));
  const scaled = finite.map((v) => v / div);
  let d = 0;
  while (
    d < 6 &&
    scaled.some((v) => Math.abs(Number(v.toFixed(d)) - v) > 1e-9 * Math.max(Math.abs(v), 1e-3))
  )
    d++;
  return vals.map((v) => {
    if (v === null) return "";
    const t = (v / div).toFixed(d);
    return Number(t) === 0 ? "0" : `${t}${suffix}`;
  });
}

/** Elapsed-time tick labels: "0s", "30s", "1m 30s", "1h 05m". */
export function fmtElapsedTicks(vals: readonly (number | null)[]): string[] {
  return vals.map((v) => (v === null ? "" : fmtDuration(v)));
}
