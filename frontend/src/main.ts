/**
 * The dashboard's entry point: registers the views with the router, draws the nav, and shows
 * whether the live stream is connected. Views are plain functions that mount into <main>.
 */

import "./styles.css";
import { onStreamState } from "./api/stream";
import { currentRoute, onRoute, rerender, route, startRouter } from "./router";
import { h, mount } from "./ui/dom";
import { getSelection } from "./ui/selection";
import { compareView } from "./views/compare";
import { launchView } from "./views/launch";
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
