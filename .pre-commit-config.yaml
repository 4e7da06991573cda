# The checks of `make lint`, before each commit: `uv run pre-commit install` once per clone.
# Every hook is local and runs the tools this repo already pins (uv.lock, frontend/package-lock.json),
# so pre-commit fetches nothing and agrees with `make lint` on every version.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: uv run --frozen ruff check --force-exclude
        language: system
        types_or: [python, pyi]
      - id: ruff-format
        name: ruff format
        entry: uv run --frozen ruff format --force-exclude
        language: system
        types_or: [python, pyi]
      # mypy reads its file list from pyproject.toml: checking only the staged files would miss
      # what they break in the modules that import them
      - id: mypy
        name: mypy (storage/, backend/)
        entry: uv run --frozen mypy
        language: system
        files: ^(storage|backend)/.*\.py$
        pass_filenames: false
      - id: tsc
        name: tsc --noEmit (frontend/)
        entry: npm --prefix frontend run --silent typecheck
        language: system
        files: ^frontend/
        pass_filenames: false
      - id: prettier
        name: prettier --check (frontend/)
        entry: npm --prefix frontend run --silent format:check
        language: system
        files: ^frontend/
        pass_filenames: false
