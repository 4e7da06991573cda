// Vite builds the dashboard into dist/, which the backend serves at "/" (SPA fallback for
// client routes). `npm run dev` proxies the API to a server on :8000.
import { defineConfig } from "vitest/config";

export default defineConfig({
  build: { outDir: "dist", emptyOutDir: true, chunkSizeWarningLimit: 200 },
  server: {
    proxy: { "/api": "http://127.0.0.1:8000" },
    // src/lib/paper.ts imports results/paper.json from outside this folder, and the dev server
    // serves only what fs.allow names (paths relative to this folder)
    fs: { allow: [".", "../results/paper.json"] },
  },
  test: { include: ["src/**/*.test.ts"], environment: "node" },
});
