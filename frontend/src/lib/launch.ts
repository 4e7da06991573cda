/**
 * The launch form's logic, free of the DOM: which fields the trainer's config schema
 * (GET /api/jobs/schema) offers and in which fold, which of them a task and method use, how the
 * typed text becomes a job (POST /api/jobs) or a sweep (POST /api/sweeps: several comma-separated
 * values of a number field, or several seeds), and which field a 422 from the API points at.
 *
 * Text that does not parse as a number is sent as typed: the API's own validation then says
 * what is wrong, so the form never disagrees with the server about what is valid.
 */

import type { ConfigSchema, SchemaProp, TaskSpec } from "../api/types";

export type FieldKind = "int" | "float" | "bool" | "text" | "pair" | "list";
export type FieldGroup = "what" | "run" | "eval" | "advanced";

export interface FieldSpec {
  name: string;
  label: string;
  kind: FieldKind;
  group: FieldGroup;
  nullable: boolean;
  default: unknown;
  description: string;
  /** the values a text field accepts, when the schema names them */
  choices?: string[];
  /** a number field that takes "a, b, c" to sweep over those values */
  sweepable: boolean;
  /** the schema's bounds as text ("> 0, ≤ 10000000000"), when it has any */
  range?: string;
}

const GROUP_OF: Record<string, FieldGroup> = {
  task: "what",
  method: "what",
  bound: "what",
  alpha: "what",
  target: "what",
  target_range: "what",
  seed: "run",
  steps: "run",
  actors: "run",
  eval_every: "eval",
  eval_episodes: "eval",
  eval_max_steps: "eval",
  eval_grid: "eval",
};
const LABELS: Record<string, string> = {
  bound: "bound r̄",
  alpha: "α",
  target: "target z (m/s)",
  target_range: "target range [lo, hi]",
  seed: "seeds",
};
/** fields shown filled with their default; the rest start empty (omitted → the task's preset) */
export const PREFILLED = ["steps", "actors", "eval_every", "eval_episodes", "seed"];

/** methods whose objective has a penalty weight α (backend/jobs/sweeps.py ALPHA_METHODS) */
export const ALPHA_METHODS = ["fixed-penalty", "clipped-penalty"];
/** methods that use the bound r̄, or on velocity tasks the target (BOUND_METHODS) */
export const BOUND_METHODS = ["constrained", "constrained-global", "clipped-penalty"];

function kindOf(p: SchemaProp): { kind: FieldKind; nullable: boolean } {
  const alts = p.anyOf ?? [p];
  const nullable = alts.some((a) => a.type === "null");
  const main = alts.find((a) => a.type !== "null") ?? p;
  if (main.type === "integer") return { kind: "int", nullable };
  if (main.type === "number") return { kind: "float", nullable };
  if (main.type === "boolean") return { kind: "bool", nullable };
  if (main.type === "array")
    return { kind: main.prefixItems?.length === 2 ? "pair" : "list", nullable };
  return { kind: "text", nullable };
}

/** "a | b | c" in a description lists the allowed values (TrainConfig's method, device). */
function choicesOf(p: SchemaProp): string[] | undefined {
  if (p.enum) return p.enum.map(String);
  const d = p.description ?? "";
  if (/^[\w-]+( \| [\w-]+)+$/.test(d.trim())) return d.split("|").map((s) => s.trim());
  return undefined;
}

/** The bounds of a number field (TrainConfig's Field ranges) as "> 0, ≤ 1". */
export function rangeOf(p: SchemaProp): string | undefined {
  const main = (p.anyOf ?? [p]).find((a) => a.type !== "null") ?? p;
  const parts: string[] = [];
  if (main.exclusiveMinimum !== undefined) parts.push(`> ${main.exclusiveMinimum}`);
  if (main.minimum !== undefined) parts.push(`≥ ${main.minimum}`);
  if (main.exclusiveMaximum !== undefined) parts.push(`< ${main.exclusiveMaximum}`);
  if (main.maximum !== undefined) parts.push(`≤ ${main.maximum}`);
  return parts.length ? parts.join(", ") : undefined;
}

/** The form's fields in the schema's order. */
export function formFields(schema: ConfigSchema): FieldSpec[] {
  return Object.entries(schema.properties).map(([name, p]) => {
    const { kind, nullable } = kindOf(p);
    return {
      name,
      label: LABELS[name] ?? name.replace(/_/g, " "),
      kind,
      group: GROUP_OF[name] ?? "advanced",
      nullable,
      default: p.default,
      description: p.description ?? "",
      choices: choicesOf(p),
      sweepable: kind === "int" || kind === "float",
      range: rangeOf(p),
    };
  });
}

/** Which of the objective's fields the task and method use (the others are hidden, not sent). */
export function usedFields(
  task: TaskSpec | undefined,
  method: string,
  conditional: boolean,
): Set<string> {
  const used = new Set<string>();
  if (ALPHA_METHODS.includes(method)) used.add("alpha");
  if (!BOUND_METHODS.includes(method)) return used;
  if (task?.velocity_task) used.add(conditional ? "target_range" : "target");
  else used.add("bound");
  return used;
}

/** "0-3" or "0, 1, 5" → seeds. Anything else is passed on as typed for the API to reject. */
export function parseSeeds(text: string): unknown[] {
  const t = text.trim();
  const range = /^(\d+)\s*(?:-|–|\.\.)\s*(\d+)$/.exec(t);
  if (range) {
    const [lo, hi] = [Number(range[1]), Number(range[2])];
    if (hi >= lo && hi - lo < 1000) return Array.from({ length: hi - lo + 1 }, (_, i) => lo + i);
  }
  return splitList(t).map(numberOrText);
}

function splitList(t: string): string[] {
  return t
    .split(/[,\s]+/)
    .map((s) => s.trim())
    .filter(Boolean);
}

function numberOrText(s: string): unknown {
  const n = Number(s);
  return s !== "" && Number.isFinite(n) ? n : s;
}

/** One field's typed text → its values (several for a sweep), or nothing to send. */
export function parseField(spec: FieldSpec, text: string): unknown[] | undefined {
  const t = text.trim();
  if (t === "") return undefined; // left empty: the task's preset (or the config default) applies
  if (spec.kind === "bool") return [t === "true"];
  if (spec.name === "seed") return parseSeeds(t);
  if (spec.kind === "pair" || spec.kind === "list") {
    const parts = splitList(t.replace(/^\[|\]$/g, "")).map(numberOrText);
    return [parts];
  }
  if (spec.sweepable) return splitList(t).map(numberOrText);
  return [t];
}

export interface LaunchRequest {
  /** a single job: POST /api/jobs {config} */
  config?: Record<string, unknown>;
  /** several: POST /api/sweeps {base, grid} */
  base?: Record<string, unknown>;
  grid?: Record<string, unknown[]>;
}

/** Build what to POST from the fields' text; `sent` limits it to the fields shown. */
export function buildLaunch(
  specs: readonly FieldSpec[],
  text: Record<string, string>,
  sent: (name: string) => boolean,
): LaunchRequest {
  const base: Record<string, unknown> = {};
  const grid: Record<string, unknown[]> = {};
  for (const spec of specs) {
    if (!sent(spec.name) || text[spec.name] === undefined) continue;
    const values = parseField(spec, text[spec.name]);
    if (!values || !values.length) continue;
    if (values.length > 1) grid[spec.name] = [...new Set(values)];
    else base[spec.name] = values[0];
  }
  return Object.keys(grid).length ? { base, grid } : { config: base };
}

/** Jobs a request expands to at most (before the server drops inapplicable repeats). */
export function jobCount(req: LaunchRequest): number {
  return Object.values(req.grid ?? {}).reduce((n, v) => n * v.length, 1);
}

interface ErrorDetail {
  loc?: (string | number)[];
  msg?: string;
}

/**
 * A 422's detail → message per form field ("" holds what names no field). The field is the
 * first loc entry after body/config, body/base or body/grid; `seeds` is the preset's seed count.
 */
export function fieldErrors(detail: unknown, fields: ReadonlySet<string>): Record<string, string> {
  const out: Record<string, string> = {};
  const add = (k: string, msg: string) => (out[k] = out[k] ? `${out[k]}; ${msg}` : msg);
  if (!Array.isArray(detail)) {
    add("", typeof detail === "string" ? detail : JSON.stringify(detail));
    return out;
  }
  for (const d of detail as ErrorDetail[]) {
    const loc = (d.loc ?? []).map(String);
    const msg = d.msg ?? "invalid";
    const rest =
      loc[0] === "body" ? loc.slice(["config", "base", "grid"].includes(loc[1]) ? 2 : 1) : loc;
    const name = rest[0];
    if (name && fields.has(name)) add(name, msg);
    else add("", rest.length ? `${rest.join(".")}: ${msg}` : msg);
  }
  return out;
}

/** "task × method × seed" with the values, for a preset's card. */
export function gridSummary(grid: Record<string, readonly unknown[]>): string {
  return Object.entries(grid)
    .map(
      ([k, v]) =>
        `${k} ∈ {${v.map((x) => (Array.isArray(x) ? `[${x.join(", ")}]` : String(x))).join(", ")}}`,
    )
    .join(" × ");
}

/** Text shown in an input for a default value. */
export function defaultText(v: unknown): string {
  if (v === null || v === undefined) return "";
  if (Array.isArray(v)) return v.join(", ");
  return String(v);
}
