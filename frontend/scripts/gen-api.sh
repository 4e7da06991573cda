#!/usr/bin/env bash
# Regenerate the dashboard's API types from the backend's OpenAPI schema.
#   frontend/openapi.json      <- create_app().openapi() (needs the Python env: uv)
#   frontend/src/api/schema.d.ts <- openapi-typescript openapi.json
# Both outputs are committed, so `npm run build` never needs Python. Run this after changing
# backend/api/schemas/ or a route, and commit the result.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
repo="$(cd "$here/.." && pwd)"
tmp="$(mktemp)"
# create_app needs a data dir for its Store; a throwaway one keeps ./data untouched.
data="$(mktemp -d)"
trap 'rm -f "$tmp"; rm -rf "$data"' EXIT
(cd "$repo" && ANYCOST_DATA_DIR="$data" uv run --frozen python -c \
  "import json; from backend.main import create_app; print(json.dumps(create_app().openapi(), indent=1, sort_keys=True))") >"$tmp"
mv "$tmp" "$here/openapi.json"
chmod 644 "$here/openapi.json"
# --default-non-nullable false: a request field with a default is optional to send (FastAPI marks
# response fields that always come back as required in their own output schemas).
(cd "$here" && npx --no-install openapi-typescript openapi.json --default-non-nullable false -o src/api/schema.d.ts)
