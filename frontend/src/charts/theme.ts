/** Chart colours, read from the page's CSS variables so charts follow light and dark mode. */

/** Categorical colours that stay readable on both light and dark backgrounds. */
export const PALETTE = [
  "#3b82f6",
  "#ef4444",
  "#10b981",
  "#f59e0b",
  "#8b5cf6",
  "#ec4899",
  "#14b8a6",
  "#84cc16",
  "#f97316",
  "#6366f1",
  "#06b6d4",
  "#a855f7",
];

export function color(i: number): string {
  return PALETTE[((i % PALETTE.length) + PALETTE.length) % PALETTE.length];
}

/** `#rrggbb` with an alpha, as rgba(). */
export function withAlpha(hex: string, a: number): string {
  const n = parseInt(hex.slice(1), 16);
  return `rgba(${(n >> 16) & 255}, ${(n >> 8) & 255}, ${n & 255}, ${a})`;
}

export function cssVar(name: string, fallback: string): string {
  const v = getComputedStyle(document.documentElement).getPropertyValue(name).trim();
  return v || fallback;
}

export interface ChartTheme {
  axis: string;
  grid: string;
  bound: string;
  font: string;
}

export function chartTheme(): ChartTheme {
  return {
    axis: cssVar("--muted", "#666"),
    grid: cssVar("--grid", "rgba(128,128,128,0.15)"),
    bound: cssVar("--bound", "#dc2626"),
    font: `11px ${cssVar("--font", "system-ui, sans-serif")}`,
  };
}
