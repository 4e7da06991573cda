// Vite builds the dashboard into dist/, which the backend serves at "/" (SPA fallback for
// client routes). `npm run dev` proxies the API to a server on :8000.
import { defineConfig } from "vitest/config";

export default defineConfig({
  build: { outDir: "dist", emptyOutDir: true, chunkSizeWarningLimit: 200 },
  server: { proxy: { "/api": "http://127.0.0.1:8000" } },
  test: { include: ["src/**/*.test.ts"], environment: "node" },
});
