/**
 * History-API router: every view and run has a real URL (/runs/3, /compare?ids=1,2), which the
 * backend's SPA fallback serves. A view mounts into the main element and returns its cleanup
 * (closing streams, disconnecting observers) for when the user navigates away.
 */

export interface RouteContext {
  params: Record<string, string>;
  query: URLSearchParams;
}
export type View = (root: HTMLElement, ctx: RouteContext) => (() => void) | void;

interface Route {
  name: string;
  pattern: RegExp;
  keys: string[];
  view: View;
}

const routes: Route[] = [];
let root: HTMLElement;
let cleanup: (() => void) | void;
let current = "";
const routeListeners: ((name: string) => void)[] = [];

/** Register `path` like "/runs/:id". */
export function route(name: string, path: string, view: View): void {
  const keys: string[] = [];
  const re = path.replace(/:(\w+)/g, (_, k) => {
    keys.push(k);
    return "([^/]+)";
  });
  routes.push({ name, pattern: new RegExp(`^${re}/?$`), keys, view });
}

export function onRoute(fn: (name: string) => void): void {
  routeListeners.push(fn);
}

function render(): void {
  const path = location.pathname;
  const query = new URLSearchParams(location.search);
  cleanup?.();
  cleanup = undefined;
  root.replaceChildren();
  for (const r of routes) {
    const m = r.pattern.exec(path);
    if (!m) continue;
    const params = Object.fromEntries(r.keys.map((k, i) => [k, decodeURIComponent(m[i + 1])]));
    current = r.name;
    routeListeners.forEach((l) => l(r.name));
    cleanup = r.view(root, { params, query });
    return;
  }
  current = "";
  routeListeners.forEach((l) => l(""));
  root.textContent = `No page at ${path}.`;
}

/** Go to an in-app URL (a new history entry unless `replace`). */
export function navigate(url: string, replace = false): void {
  if (replace) history.replaceState(null, "", url);
  else history.pushState(null, "", url);
  render();
}

/** Rewrite the current URL's query without re-rendering (view state: filters, sort, zoom …). */
export function setQuery(query: URLSearchParams): void {
  const s = query.toString();
  history.replaceState(null, "", location.pathname + (s ? `?${s}` : ""));
}

/** Re-render the current view (e.g. after the colour scheme changed). */
export function rerender(): void {
  render();
}

export function currentRoute(): string {
  return current;
}

export function startRouter(el: HTMLElement): void {
  root = el;
  window.addEventListener("popstate", render);
  // In-app links navigate without a page load; modified clicks keep their browser meaning.
  document.addEventListener("click", (e) => {
    const a = (e.target as Element).closest?.("a");
    if (
      !a ||
      e.defaultPrevented ||
      e.button !== 0 ||
      e.metaKey ||
      e.ctrlKey ||
      e.shiftKey ||
      e.altKey
    )
      return;
    const href = a.getAttribute("href");
    if (
      !href ||
      !href.startsWith("/") ||
      href.startsWith("/api/") ||
      a.hasAttribute("download") ||
      a.target
    )
      return;
    e.preventDefault();
    navigate(href);
  });
  if (location.pathname === "/" || location.pathname === "/index.html")
    history.replaceState(null, "", "/runs");
  render();
}
