# The checks CI runs (.ci/run), before each commit. Every hook is local and runs the tools of
# the active virtual environment, so pre-commit downloads nothing:
#
#   pip install -e ".[test,dev]"    # ruff, mypy and pre-commit itself
#   pre-commit install              # once per clone
#   pre-commit run --all-files      # the whole tree, as CI checks it
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check
        entry: ruff check --force-exclude
        language: system
        types_or: [python, pyi]
        files: ^(src|tests|examples)/
      - id: ruff-format
        name: ruff format
        entry: ruff format --force-exclude
        language: system
        types_or: [python, pyi]
        files: ^(src|tests|examples)/
      - id: mypy-src
        name: mypy --strict src/heyrobot
        entry: mypy --strict src/heyrobot
        language: system
        pass_filenames: false
        files: ^(src/|pyproject\.toml$)
      - id: mypy-tests
        name: mypy tests
        entry: mypy tests
        language: system
        pass_filenames: false
        files: ^(src/|tests/|pyproject\.toml$)
