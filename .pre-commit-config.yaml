# pre-commit install  (then ruff and mypy run on every commit; `pre-commit run -a` for all files)
repos:
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.17.7
    hooks:
      - id: ruff
        args: [--fix]
  - repo: local
    hooks:
      # mypy from the project's environment, so it sees numpy, xarray and the package itself
      - id: mypy
        name: mypy
        entry: mypy
        language: system
        types: [python]
        files: ^src/
        pass_filenames: false
        args: [src/drivetrain]
