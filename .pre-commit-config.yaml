# `pre-commit install` (pre-commit is not pinned: install it where you commit) runs these
# before each commit; they are `make lint`'s checks, run with the venv's pinned tools
# (local hooks: nothing is fetched).
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: .venv/bin/ruff check --force-exclude
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format --check
        entry: .venv/bin/ruff format --check --force-exclude
        language: system
        types: [python]
      - id: mypy
        name: mypy (the packages)
        entry: make lint-types
        language: system
        pass_filenames: false
        types: [python]
