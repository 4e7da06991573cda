/** A tiny hyperscript helper: enough DOM building for the views without a framework. */

type Child = Node | string | number | null | undefined | false | Child[];
type Props = Record<string, unknown> & {
  class?: string;
  dataset?: Record<string, string>;
  style?: Partial<CSSStyleDeclaration> | string;
};

/** `h("a", {href: "/runs", onclick: fn}, "Runs")`; on* props become listeners. */
export function h<K extends keyof HTMLElementTagNameMap>(
  tag: K,
  props: Props | null = null,
  ...children: Child[]
): HTMLElementTagNameMap[K] {
  const el = document.createElement(tag);
  for (const [k, v] of Object.entries(props ?? {})) {
    if (v === undefined || v === null || v === false) continue;
    if (k === "class") el.className = String(v);
    else if (k === "dataset") Object.assign(el.dataset, v);
    else if (k === "style") {
      if (typeof v === "string") el.setAttribute("style", v);
      else Object.assign(el.style, v);
    } else if (k.startsWith("on") && typeof v === "function") {
      el.addEventListener(k.slice(2), v as EventListener);
    } else if (k in el && typeof v !== "string") {
      (el as unknown as Record<string, unknown>)[k] = v;
    } else el.setAttribute(k, v === true ? "" : String(v));
  }
  append(el, children);
  return el;
}

export function append(el: Node, children: Child[]): void {
  for (const c of children) {
    if (c === null || c === undefined || c === false) continue;
    if (Array.isArray(c)) append(el, c);
    else el.appendChild(typeof c === "object" ? c : document.createTextNode(String(c)));
  }
}

/** Replace an element's children. */
export function mount(el: Element, ...children: Child[]): void {
  el.replaceChildren();
  append(el, children);
}

/** Call `fn` at most once per `ms`, on the trailing edge. */
export function debounce<A extends unknown[]>(
  fn: (...a: A) => void,
  ms: number,
): ((...a: A) => void) & { cancel(): void } {
  let t: ReturnType<typeof setTimeout> | undefined;
  const d = (...a: A) => {
    clearTimeout(t);
    t = setTimeout(() => fn(...a), ms);
  };
  d.cancel = () => clearTimeout(t);
  return d;
}

/** Run `fn` at most every `ms`: first call soon, later ones coalesced. */
export function throttle(fn: () => void, ms: number): (() => void) & { cancel(): void } {
  let t: ReturnType<typeof setTimeout> | undefined;
  let last = 0;
  const run = () => {
    t = undefined;
    last = Date.now();
    fn();
  };
  const f = () => {
    if (t !== undefined) return;
    t = setTimeout(run, Math.max(0, last + ms - Date.now()));
  };
  f.cancel = () => {
    clearTimeout(t);
    t = undefined;
  };
  return f;
}

/** Offer `text` as a file download. */
export function download(name: string, text: string, type = "text/csv"): void {
  const url = URL.createObjectURL(new Blob([text], { type }));
  const a = h("a", { href: url, download: name });
  document.body.appendChild(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 1000);
}

/** A status pill. */
export function statusBadge(status: string): HTMLSpanElement {
  return h("span", { class: `status status-${status}`, dataset: { status } }, status);
}

/** A progress bar (fraction 0..1, or an empty track when unknown). */
export function progressBar(fraction: number | undefined, label?: string): HTMLDivElement {
  const pct = fraction === undefined ? 0 : Math.round(fraction * 100);
  return h(
    "div",
    { class: "progress", title: label ?? (fraction === undefined ? "" : `${pct}%`) },
    h("div", { class: "progress-fill", style: { width: `${pct}%` } }),
  );
}
