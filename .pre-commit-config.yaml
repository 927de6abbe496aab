# The same checks as .ci/run, with the tools of the project's own environment
# (pip install -e '.[dev]'; then `pre-commit install`): nothing is downloaded.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: ruff check
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format --check
        entry: ruff format --check
        language: system
        types: [python]
      - id: mypy
        name: mypy (strict, pyproject.toml [tool.mypy])
        entry: mypy
        language: system
        pass_filenames: false
        types: [python]
