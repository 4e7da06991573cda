# The two set-up commands (README): `make run` and `make test`. Both install everything first.
# uv is bootstrapped with pip when it is missing; `python3 -m uv` works wherever pip put it.
UV := $(shell command -v uv 2>/dev/null || echo "python3 -m uv")
NPM ?= npm

.PHONY: run test test-fast setup frontend lint format bench clean

# An empty store gets the committed demo run first (results/demo/), so the dashboard opens on a
# real run (the store serve opens: .env, ANYCOST_DATABASE_URL / ANYCOST_DATA_DIR, ./data).
run: setup frontend
	-$(UV) run anycost import-demo --if-empty  # a failed import (said in one line) still serves
	$(UV) run anycost serve

# One pytest worker per core (pytest-xdist): most tests wait on a subprocess (a server, a trainer,
# Chromium) that uses one core, so two workers on this 2-core machine overlap those waits.
test: setup frontend
	$(UV) run pytest -n auto
	@if [ -f frontend/package.json ]; then cd frontend && $(NPM) test --silent; fi

# The edit–test loop: everything but the tests marked `slow` (those that train, in-process or in a
# trainer, start a server, a viewer, Ray or Chromium, or torch.compile C++), and Vitest where the
# dashboard's packages are installed. No dashboard build: no test left in this tier opens it.
test-fast: setup
	$(UV) run pytest -n auto -m "not slow"
	@if [ -d frontend/node_modules ]; then cd frontend && $(NPM) test --silent; fi

# --compile-bytecode: every trainer, server and test process imports torch, dm-control and
# SQLAlchemy. Python caches their bytecode only where it may write it (not where
# PYTHONDONTWRITEBYTECODE is set, as on this project's machines, nor in a read-only
# site-packages), else each process compiles ~1,500 source files again: 4 s of a 9 s tiny
# training job. Compiled once here (a minute of CPU in a new .venv, a second after that), and
# this repo's own packages too (a file edited since is compiled again in memory: Python checks
# each .pyc against its source).
setup:
	@command -v uv >/dev/null 2>&1 || python3 -m uv --version >/dev/null 2>&1 || python3 -m pip install --quiet uv
	$(UV) sync --frozen --compile-bytecode
	$(UV) run --no-sync python -m compileall -q anycost backend storage trainer tests/support

# Installs and builds only what is out of date (a clean clone does both; a second `make test` in
# the same checkout saves their ~10 s): npm ci when package-lock.json is newer than the install
# it made, the build when anything it reads (src/, the config, the lock, results/paper.json) is
# newer than dist/index.html.
FRONTEND_INPUTS := src index.html vite.config.ts tsconfig.json package-lock.json ../results/paper.json
frontend:
	@if [ -f frontend/package.json ]; then cd frontend && \
		{ [ node_modules/.package-lock.json -nt package-lock.json ] || \
			$(NPM) ci --no-audit --no-fund --loglevel=error; } && \
		{ [ -f dist/index.html ] && [ -z "$$(find $(FRONTEND_INPUTS) -newer dist/index.html | head -1)" ] || \
			$(NPM) run build --silent; }; \
	fi

# The frontend's checks (tsc --noEmit, prettier --check) need its node_modules: npm ci if missing.
lint: setup
	$(UV) run ruff check .
	$(UV) run ruff format --check .
	$(UV) run mypy
	@if [ -f frontend/package.json ]; then cd frontend && \
		{ [ -d node_modules ] || $(NPM) ci --no-audit --no-fund --loglevel=error; } && \
		$(NPM) run --silent lint; fi

format:
	$(UV) run ruff format .
	$(UV) run ruff check --fix .
	@if [ -f frontend/package.json ]; then cd frontend && $(NPM) run --silent format; fi

bench:
	$(UV) run python bench/ingest.py --quick
	$(UV) run python bench/learner.py --quick

clean:
	rm -rf frontend/dist frontend/node_modules .venv
