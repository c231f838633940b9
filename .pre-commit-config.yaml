# pre-commit install   (then ruff and mypy run on every commit; `pre-commit run -a` for all files)
# Both hooks run the tools of the project's environment (`pip install -e ".[dev]"`), so they need
# no download and check with the same versions as the tests.
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff
        entry: ruff check --fix
        language: system
        types: [python]
      - id: mypy
        name: mypy (src/, configuration in pyproject.toml)
        entry: mypy
        language: system
        types: [python]
        files: ^src/
        pass_filenames: false
