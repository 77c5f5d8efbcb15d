"""Fixtures shared by the whole suite."""

from __future__ import annotations

import pytest

_KEY_VARIABLES = ("OPENAI_API_KEY", "OPENAI_BASE_URL", "OPENAI_ORG_ID", "OPENAI_PROJECT_ID")


@pytest.fixture(autouse=True)
def _no_api_keys(monkeypatch: pytest.MonkeyPatch) -> None:
    """Tests never see a real API key or endpoint, so none can reach the internet."""
    for name in _KEY_VARIABLES:
        monkeypatch.delenv(name, raising=False)


@pytest.fixture
def require_tool():
    """``require_tool(name, ..., hint=...)``: the path of the first of these programs on
    ``PATH``; without any, the test is skipped with the reason, except under CI (the ``CI``
    variable set, as in ``.ci/run``), where a missing tool fails the test loudly."""
    import os
    import shutil

    def need(*names: str, hint: str) -> str:
        for name in names:
            path = shutil.which(name)
            if path:
                return path
        message = f"needs {names[0]} on PATH ({hint})"
        if os.environ.get("CI"):
            pytest.fail(f"{message}; CI must provide it (.ci/run installs it)")
        pytest.skip(message)

    return need
