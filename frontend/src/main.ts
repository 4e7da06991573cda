/**
 * The dashboard's entry point: registers the views with the router, draws the nav, and shows
 * whether the live stream is connected. Views are plain functions that mount into <main>.
 */

import "./styles.css";
import { SIGNED_OUT_EVENT, api } from "./api/client";
import { onStreamState } from "./api/stream";
import { currentRoute, navigate, onRoute, rerender, route, startRouter } from "./router";
import { h, mount } from "./ui/dom";
import { getSelection } from "./ui/selection";
import { compareView } from "./views/compare";
import { launchView } from "./views/launch";
import { WAS_SIGNED_IN, loginView } from "./views/login";
import { paretoView } from "./views/pareto";
import { runView } from "./views/run";
import { runsView } from "./views/runs";
import { tablesView } from "./views/tables";

route("runs", "/runs", runsView);
route("run", "/runs/:id", runView);
route("compare", "/compare", compareView);
route("pareto", "/pareto", paretoView);
route("tables", "/tables", tablesView);
route("launch", "/launch", launchView);
route("login", "/login", loginView);

// Sign-in (views/login.ts): a 401 anywhere leads to the sign-in page, which comes back here.
let session = { required: false, signed_in: true };
const readSession = () =>
  api
    .session()
    .then((s) => (session = s))
    .catch(() => undefined)
    .finally(drawNav);
window.addEventListener(SIGNED_OUT_EVENT, () => {
  session = { required: true, signed_in: false };
  if (currentRoute() === "login") return;
  const here = location.pathname + location.search;
  const ended = sessionStorage.getItem(WAS_SIGNED_IN) !== null; // else a first visit
  sessionStorage.removeItem(WAS_SIGNED_IN);
  navigate(`/login?${ended ? "signed_out=1&" : ""}next=${encodeURIComponent(here)}`, true);
});
window.addEventListener("anycost:signed-in", () => void readSession());

const nav = document.getElementById("nav")!;
const drawNav = () => {
  const ids = getSelection();
  const link = (name: string, href: string, label: string) =>
    h(
      "a",
      {
        href,
        class:
          currentRoute() === name || (name === "runs" && currentRoute() === "run") ? "active" : "",
      },
      label,
    );
  mount(
    nav,
    link("runs", "/runs", "Runs"),
    link("compare", ids.length ? `/compare?ids=${ids.join(",")}` : "/compare", "Compare"),
    link("pareto", "/pareto", "Pareto"),
    link("tables", "/tables", "Tables"),
    link("launch", "/launch", "Launch"),
    session.required && session.signed_in
      ? h(
          "button",
          {
            type: "button",
            name: "sign-out",
            class: "button nav-sign-out",
            onclick: () =>
              void api
                .signOut()
                .then(() => window.dispatchEvent(new CustomEvent(SIGNED_OUT_EVENT))),
          },
          "Sign out",
        )
      : null,
  );
};
onRoute(drawNav);
window.addEventListener("anycost:selection", drawNav);

const live = document.getElementById("live")!;
onStreamState((s) => {
  live.className = `live live-${s}`;
  live.title =
    s === "live"
      ? "live: connected to the stream"
      : s === "connecting"
        ? "live: reconnecting…"
        : "live stream off";
  live.textContent = s === "live" ? "live" : s === "connecting" ? "reconnecting" : "";
});

// Charts read their colours from CSS when drawn: redraw when the system theme flips.
matchMedia("(prefers-color-scheme: dark)").addEventListener("change", () => rerender());

startRouter(document.getElementById("app")!);
void readSession();
