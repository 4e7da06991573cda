import { describe, expect, it } from "vitest";
import { pathOf, runFilterQuery, withQuery } from "./client";

describe("typed request paths and queries", () => {
  it("fills a route's path parameters, each path segment quoted", () => {
    expect(pathOf("/api/runs/{run_id}", { run_id: 3 })).toBe("/api/runs/3");
    expect(pathOf("/api/runs/{run_id}/files/{path}", { run_id: 3, path: "a b/c#1.npz" })).toBe(
      "/api/runs/3/files/a%20b/c%231.npz",
    );
  });

  it("sends the runs filters as the API names them", () => {
    const q = runFilterQuery({
      filter: " tags.paper ",
      archived: "exclude",
      params: { alpha: "0.1" },
    });
    expect(withQuery("/api/runs", q)).toBe("/api/runs?filter=tags.paper&param.alpha=0.1");
    expect(withQuery("/api/runs", runFilterQuery({ archived: "only", run_ids: [1, 2] }))).toBe(
      "/api/runs?run_ids=1%2C2&archived=only",
    );
  });
});
