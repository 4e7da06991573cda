import { describe, expect, it } from "vitest";
import type { ConfigSchema, TaskSpec } from "../api/types";
import { buildLaunch, fieldErrors, formFields, jobCount, parseSeeds, usedFields } from "./launch";

// The shape pydantic gives TrainConfig.model_json_schema() (a few of its fields).
const schema: ConfigSchema = {
  properties: {
    task: { type: "string", default: "cartpole-swingup", description: "task name" },
    method: {
      type: "string",
      default: "constrained",
      description: "constrained | fixed-penalty | clipped-penalty | unconstrained",
    },
    alpha: {
      anyOf: [{ type: "number", minimum: 0, maximum: 1000000 }, { type: "null" }],
      default: null,
    },
    target_range: {
      anyOf: [
        { type: "array", prefixItems: [{ type: "number" }, { type: "number" }] },
        { type: "null" },
      ],
      default: null,
    },
    steps: { type: "integer", default: 200000, exclusiveMinimum: 0, maximum: 10000000000 },
    seed: { type: "integer", default: 0 },
    policy_hidden: { type: "array", items: { type: "integer" }, default: [100, 100] },
    record_rollouts: { type: "boolean", default: false },
  },
};
const specs = formFields(schema);
const all = () => true;

describe("formFields", () => {
  it("types, folds and choices come from the schema", () => {
    const by = Object.fromEntries(specs.map((s) => [s.name, s]));
    expect(by.method.choices).toEqual([
      "constrained",
      "fixed-penalty",
      "clipped-penalty",
      "unconstrained",
    ]);
    expect(by.task.choices).toBeUndefined();
    expect([by.alpha.kind, by.alpha.nullable, by.alpha.group]).toEqual(["float", true, "what"]);
    expect(by.target_range.kind).toBe("pair");
    expect([by.policy_hidden.kind, by.policy_hidden.group]).toEqual(["list", "advanced"]);
    expect(by.steps.group).toBe("run");
  });

  it("shows the schema's bounds of a number field", () => {
    const by = Object.fromEntries(specs.map((s) => [s.name, s]));
    expect(by.steps.range).toBe("> 0, ≤ 10000000000");
    expect(by.alpha.range).toBe("≥ 0, ≤ 1000000");
    expect(by.seed.range).toBeUndefined();
  });
});

describe("buildLaunch", () => {
  it("one value per field is a single job; empty fields are left to the task preset", () => {
    const req = buildLaunch(
      specs,
      { task: "cartpole-swingup", steps: "300", seed: "2", policy_hidden: "32, 32", alpha: "" },
      all,
    );
    expect(req).toEqual({
      config: { task: "cartpole-swingup", steps: 300, seed: 2, policy_hidden: [32, 32] },
    });
  });
  it("a boolean left unset is not sent (the task preset decides); set, it is", () => {
    expect(buildLaunch(specs, { steps: "300", record_rollouts: "" }, all)).toEqual({
      config: { steps: 300 },
    });
    expect(buildLaunch(specs, { record_rollouts: "false" }, all)).toEqual({
      config: { record_rollouts: false },
    });
    expect(buildLaunch(specs, { record_rollouts: "true" }, all)).toEqual({
      config: { record_rollouts: true },
    });
  });
  it("several seeds or α values make a sweep over their product", () => {
    const req = buildLaunch(
      specs,
      { method: "fixed-penalty", alpha: "0.001, 0.0003", seed: "0-3", target_range: "0.1, 0.5" },
      all,
    );
    expect(req.base).toEqual({ method: "fixed-penalty", target_range: [0.1, 0.5] });
    expect(req.grid).toEqual({ alpha: [0.001, 0.0003], seed: [0, 1, 2, 3] });
    expect(jobCount(req)).toBe(8);
  });
  it("text that is not a number goes to the API as typed, and hidden fields are not sent", () => {
    const req = buildLaunch(specs, { steps: "lots", alpha: "0.1" }, (n) => n !== "alpha");
    expect(req).toEqual({ config: { steps: "lots" } });
  });
});

describe("parseSeeds", () => {
  it("reads ranges and lists", () => {
    expect(parseSeeds("0-2")).toEqual([0, 1, 2]);
    expect(parseSeeds("4, 7 9")).toEqual([4, 7, 9]);
    expect(parseSeeds("x")).toEqual(["x"]);
  });
});

describe("usedFields", () => {
  const cart = { name: "cartpole-swingup", velocity_task: false } as TaskSpec;
  const cheetah = { name: "cheetah-velocity", velocity_task: true } as TaskSpec;
  it("follows the method's objective and the task's kind", () => {
    expect([...usedFields(cart, "constrained", false)]).toEqual(["bound"]);
    expect([...usedFields(cart, "fixed-penalty", false)]).toEqual(["alpha"]);
    expect([...usedFields(cheetah, "clipped-penalty", false)].sort()).toEqual(["alpha", "target"]);
    expect([...usedFields(cheetah, "constrained", true)]).toEqual(["target_range"]);
    expect([...usedFields(cheetah, "unconstrained", false)]).toEqual([]);
  });
});

describe("fieldErrors", () => {
  const fields = new Set(["steps", "bound", "alpha", "seeds"]);
  it("puts each 422 entry on its field, from jobs and from sweeps", () => {
    const got = fieldErrors(
      [
        { loc: ["body", "config", "steps"], msg: "must be > 0" },
        { loc: ["body", "grid", "alpha"], msg: "combination {...}: must be >= 0" },
        { loc: ["body", "seeds"], msg: "too many" },
        { loc: ["body", "config"], msg: "odd" },
      ],
      fields,
    );
    expect(got).toEqual({
      steps: "must be > 0",
      alpha: "combination {...}: must be >= 0",
      seeds: "too many",
      "": "odd",
    });
  });
  it("keeps a plain-text detail", () => {
    expect(fieldErrors("job 3 has ended", fields)).toEqual({ "": "job 3 has ended" });
  });
});
