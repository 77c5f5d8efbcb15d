"""Fixtures shared by the whole suite."""

from __future__ import annotations

import pytest

_KEY_VARIABLES = ("OPENAI_API_KEY", "OPENAI_BASE_URL", "OPENAI_ORG_ID", "OPENAI_PROJECT_ID")


@pytest.fixture(autouse=True)
def _no_api_keys(monkeypatch: pytest.MonkeyPatch) -> None:
    """Tests never see a real API key or endpoint, so none can reach the internet."""
    for name in _KEY_VARIABLES:
        monkeypatch.delenv(name, raising=False)
