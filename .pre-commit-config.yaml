# pre-commit install   (once, in the project's .venv: `make all` installs pre-commit there)
# The hooks run the project's own tools from the active environment, so they need no
# network and check exactly what `make lint` and CI check.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: ruff check --fix
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format
        entry: ruff format
        language: system
        types: [python]
      - id: mypy
        name: mypy (the package)
        entry: mypy
        language: system
        pass_filenames: false
        types: [python]
