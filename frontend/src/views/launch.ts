/**
 * Launch view: a form generated from the trainer's config schema (GET /api/jobs/schema) that
 * queues one job (POST /api/jobs) or, with several seeds or comma-separated values, a sweep
 * (POST /api/sweeps); or one of the paper's presets (GET /api/sweeps/presets, Tables I–III).
 * The API validates: its 422 is shown next to the field it names. After launching, the Runs
 * table opens with the new runs marked (the API creates each job's run when it is queued).
 */

import { ApiError, api, type SweepRequest } from "../api/client";
import type { ConfigSchema, Preset, TaskSpec } from "../api/types";
import {
  PREFILLED,
  buildLaunch,
  defaultText,
  fieldErrors,
  formFields,
  gridSummary,
  jobCount,
  usedFields,
  type FieldGroup,
  type FieldSpec,
  type LaunchRequest,
} from "../lib/launch";
import { navigate, setQuery, type RouteContext } from "../router";
import { h, mount } from "../ui/dom";

const GROUPS: { id: FieldGroup; title: string; note?: string }[] = [
  { id: "what", title: "What to train" },
  {
    id: "run",
    title: "Run",
    note: "several seeds (0-3 or 0, 1, 2) or comma-separated values of any number field launch a sweep over every combination",
  },
  { id: "eval", title: "Evaluation" },
  {
    id: "advanced",
    title: "Advanced hyperparameters",
    note: "empty fields take the task's preset (the paper's Table IV, with the CPU departures in trainer/config.py)",
  },
];
const OBJECTIVE = new Set(["bound", "alpha", "target", "target_range"]);

interface FieldUi {
  spec: FieldSpec;
  wrap: HTMLElement;
  input: HTMLInputElement | HTMLSelectElement;
  error: HTMLElement;
}

export function launchView(root: HTMLElement, { query }: RouteContext): () => void {
  const status = h("p", { class: "muted" }, "Loading the config schema…");
  mount(root, h("h1", null, "Launch"), status);
  let alive = true;
  Promise.all([
    api.jobSchema(),
    api.presets(),
    api.tasks().catch(() => ({ data: [] as TaskSpec[] })),
  ])
    .then(
      ([schema, presets, tasks]) => alive && buildForm(root, schema, presets, tasks.data, query),
    )
    .catch((e: Error) => {
      status.className = "error";
      status.textContent = `Could not load the launch form: ${e.message}`;
    });
  return () => {
    alive = false;
  };
}

function buildForm(
  root: HTMLElement,
  schema: ConfigSchema,
  presets: Preset[],
  tasks: TaskSpec[],
  query: URLSearchParams,
): void {
  const specs = formFields(schema);
  const fields = new Map<string, FieldUi>();
  const taskByName = new Map(tasks.map((t) => [t.name, t]));
  let preset: Preset | undefined = presets.find((p) => p.name === query.get("preset"));

  const formError = h("div", { class: "error", hidden: true, role: "alert" });
  const summary = h("span", { class: "muted" });
  const submit = h("button", { type: "submit", class: "button primary", name: "launch" }, "Launch");
  const conditional = h("input", {
    type: "checkbox",
    name: "conditional",
    onchange: () => refresh(),
  });
  const conditionalRow = h(
    "label",
    {
      class: "check field-wide",
      title: "train one policy conditioned on the target z ~ U[lo, hi] (Sec. III-D)",
    },
    conditional,
    "conditional policy over a target range",
  );
  const gridLine = h("p", { class: "mono small" });
  const seedsInput = h("input", {
    type: "number",
    name: "seeds",
    min: "1",
    value: "4",
    oninput: () => showGrid(),
  });
  const showGrid = () => {
    seedsError.hidden = true;
    if (preset)
      gridLine.textContent = gridSummary({
        ...preset.grid,
        seed: [`0…${Math.max(Number(seedsInput.value) - 1, 0)}`],
      });
  };
  const seedsError = h("div", {
    class: "field-error",
    hidden: true,
    dataset: { errorFor: "seeds" },
  });
  const presetCard = h("section", { class: "card preset-card", hidden: true });

  const fieldUi = (spec: FieldSpec): FieldUi => {
    const id = `f-${spec.name}`;
    const choices = spec.name === "task" && tasks.length ? tasks.map((t) => t.name) : spec.choices;
    const initial = PREFILLED.includes(spec.name) || choices ? defaultText(spec.default) : "";
    let input: HTMLInputElement | HTMLSelectElement;
    if (choices) {
      input = h(
        "select",
        { id, name: spec.name },
        choices.map((c) => h("option", { value: c, selected: c === initial }, c)),
      );
    } else if (spec.kind === "bool") {
      // Unset by default, like an empty text field: the task's preset decides (a checkbox
      // always sent its schema default, so a cartpole job from here ran with Retrace on).
      const options: [string, string][] = [
        ["", "task preset"],
        ["true", "on"],
        ["false", "off"],
      ];
      input = h(
        "select",
        { id, name: spec.name },
        options.map(([v, label]) => h("option", { value: v }, label)),
      );
    } else {
      const base =
        spec.kind === "pair"
          ? "lo, hi"
          : spec.default === null
            ? ""
            : `default ${defaultText(spec.default)}`;
      input = h("input", {
        id,
        name: spec.name,
        type: "text",
        value: initial,
        autocomplete: "off",
        spellcheck: false,
        placeholder: base,
        dataset: { base }, // what the placeholder says where the task's preset is silent
      });
    }
    input.addEventListener("input", () => {
      clearError(spec.name);
      refresh();
    });
    const error = h("div", {
      class: "field-error",
      hidden: true,
      dataset: { errorFor: spec.name },
    });
    const wrap = h(
      "div",
      { class: "field", dataset: { field: spec.name } },
      h("label", { for: id, title: spec.name }, spec.label),
      input,
      // A select's description (the list of choices, the registry it comes from) says nothing
      // the select does not.
      spec.description && !choices
        ? h("div", { class: "muted small field-help" }, spec.description)
        : null,
      spec.range ? h("div", { class: "muted small field-range" }, `range ${spec.range}`) : null,
      error,
    );
    const ui = { spec, wrap, input, error };
    fields.set(spec.name, ui);
    return ui;
  };

  const textOf = (ui: FieldUi) => ui.input.value;
  const value = (name: string) => (fields.get(name) ? textOf(fields.get(name)!) : "");

  const groupEls = GROUPS.map((g) => {
    const grid = h(
      "div",
      { class: "field-grid" },
      specs.filter((s) => s.group === g.id).map((s) => fieldUi(s).wrap),
    );
    if (g.id === "what") grid.append(conditionalRow);
    const body = [g.note ? h("p", { class: "muted small" }, g.note) : null, grid];
    return g.id === "advanced"
      ? h(
          "details",
          { class: "card form-section", dataset: { group: g.id } },
          h("summary", null, h("h2", null, g.title)),
          body,
        )
      : h(
          "section",
          { class: "card form-section", dataset: { group: g.id } },
          h("h2", null, g.title),
          body,
        );
  });
  const whatSection = groupEls[0];

  const presetSelect = h(
    "select",
    {
      name: "preset",
      "aria-label": "preset",
      onchange: (e: Event) => {
        const name = (e.target as HTMLSelectElement).value;
        preset = presets.find((p) => p.name === name);
        const q = new URLSearchParams(location.search);
        preset ? q.set("preset", preset.name) : q.delete("preset");
        setQuery(q);
        clearErrors();
        refresh();
      },
    },
    h("option", { value: "" }, "custom run or sweep"),
    presets.map((p) =>
      h(
        "option",
        { value: p.name, selected: preset?.name === p.name },
        `${p.name}: ${p.description.split(":")[0]}`,
      ),
    ),
  );

  /** Fields the request carries: shown, used by the task and method, not set by a preset. */
  const sent = (name: string): boolean => {
    const ui = fields.get(name);
    if (!ui) return false;
    if (preset) return ui.spec.group !== "what" && name !== "seed";
    return !ui.wrap.hidden;
  };

  const request = (): LaunchRequest =>
    buildLaunch(specs, Object.fromEntries([...fields].map(([n, ui]) => [n, textOf(ui)])), sent);

  const refresh = () => {
    const task = taskByName.get(value("task"));
    const method = value("method");
    conditionalRow.hidden =
      !task?.velocity_task ||
      !["constrained", "constrained-global", "clipped-penalty"].includes(method);
    const used = usedFields(task, method, conditional.checked && !conditionalRow.hidden);
    for (const name of OBJECTIVE) {
      const ui = fields.get(name);
      if (ui) ui.wrap.hidden = !used.has(name);
    }
    placeholders(task);
    whatSection.hidden = Boolean(preset);
    fields.get("seed")!.wrap.hidden = Boolean(preset);
    presetCard.hidden = !preset;
    if (preset) {
      if (presetCard.dataset.preset !== preset.name) renderPreset(preset);
      summary.textContent = `sweep ${preset.name}`;
      return;
    }
    const n = jobCount(request());
    summary.textContent =
      n > 1 ? `${n} jobs (a sweep over ${Object.keys(request().grid ?? {}).join(" × ")})` : "1 job";
  };

  const renderPreset = (p: Preset) => {
    presetCard.dataset.preset = p.name;
    mount(
      presetCard,
      h("h2", null, `Preset ${p.name}`),
      h("p", null, p.description),
      gridLine,
      Object.keys(p.base).length
        ? h("p", { class: "muted small" }, "base: ", JSON.stringify(p.base))
        : null,
      h(
        "div",
        { class: "field", dataset: { field: "seeds" } },
        h("label", null, "seeds per setting ", seedsInput),
        seedsError,
      ),
      h(
        "p",
        { class: "muted small" },
        "Settings a method does not use (α for constrained, a target on cartpole) are dropped, so each distinct job runs once. The fields below apply to every job.",
      ),
    );
    showGrid();
  };

  const placeholders = (task: TaskSpec | undefined) => {
    if (!task) return;
    const set = (name: string, text: string) => {
      const el = fields.get(name)?.input;
      if (el instanceof HTMLInputElement) el.placeholder = text;
    };
    // An empty field trains with the task's preset where it sets the field (cartpole's policy
    // lr is 3e-4, not the config's 1e-5): the placeholder says that value.
    for (const [name, ui] of fields) {
      const el = ui.input;
      if (!(el instanceof HTMLInputElement) || el.dataset.base === undefined) continue;
      const value = task.preset?.[name];
      el.placeholder = value === undefined ? el.dataset.base : `task default ${defaultText(value)}`;
    }
    set(
      "bound",
      `task default ${task.default_bound} (reward range [${task.reward_range.join(", ")}])`,
    );
    set("target", `task default ${task.default_bound} m/s`);
    if (task.target_range) set("target_range", `${task.target_range.join(", ")}`);
  };

  const clearError = (name: string) => {
    const ui = fields.get(name);
    if (ui) {
      ui.error.hidden = true;
      ui.input.classList.remove("invalid");
    }
  };
  const clearErrors = () => {
    for (const name of fields.keys()) clearError(name);
    seedsError.hidden = true;
    formError.hidden = true;
  };

  const showErrors = (detail: unknown) => {
    const byField = fieldErrors(detail, new Set([...fields.keys(), "seeds"]));
    for (const [name, msg] of Object.entries(byField)) {
      const ui = fields.get(name);
      const box = name === "seeds" ? seedsError : ui?.error;
      // An error on a field that is hidden from view still has to be seen.
      if (!box || (ui && ui.wrap.hidden)) {
        formError.hidden = false;
        formError.textContent = `${name ? `${name}: ` : ""}${msg}`;
        continue;
      }
      box.hidden = false;
      box.textContent = msg;
      ui?.input.classList.add("invalid");
      const fold = box.closest("details");
      if (fold) fold.open = true;
    }
    const first = root.querySelector<HTMLElement>(".field-error:not([hidden])");
    first?.scrollIntoView({ block: "center" });
  };

  const launch = async (e: Event) => {
    e.preventDefault();
    clearErrors();
    submit.disabled = true;
    try {
      let runIds: (number | null)[];
      if (preset) {
        const req = request();
        const seeds = Number(seedsInput.value);
        // A seed count that is not a whole number goes as typed: the API's 422 names `seeds`.
        const body: SweepRequest = {
          preset: preset.name,
          base: req.config ?? req.base,
          grid: req.grid,
          seeds:
            Number.isInteger(seeds) && seedsInput.value !== ""
              ? seeds
              : (seedsInput.value as unknown as number),
        };
        runIds = (await api.createSweep(body)).jobs.map((j) => j.run_id);
      } else {
        const req = request();
        runIds = req.config
          ? [(await api.submitJob({ config: req.config })).run_id]
          : (await api.createSweep({ base: req.base, grid: req.grid })).jobs.map((j) => j.run_id);
      }
      navigate(`/runs?new=${runIds.filter((i) => i !== null).join(",")}`);
    } catch (err) {
      if (err instanceof ApiError && err.status === 422) showErrors(err.detail);
      else {
        formError.hidden = false;
        formError.textContent = `Could not launch: ${(err as Error).message}`;
      }
    } finally {
      submit.disabled = false;
    }
  };

  mount(
    root,
    h("h1", null, "Launch"),
    h("div", { class: "toolbar" }, h("label", null, "preset ", presetSelect)),
    h(
      "form",
      { class: "launch-form", novalidate: true, onsubmit: launch },
      presetCard,
      groupEls,
      formError,
      h("div", { class: "toolbar launch-bar" }, submit, summary),
    ),
  );
  refresh();
}
