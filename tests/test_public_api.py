"""The top-level surface: complete, sorted, lazy, and free of side effects on import."""

from __future__ import annotations

import subprocess
import sys

import pytest

import heyrobot


def test_all_is_sorted_and_every_name_resolves() -> None:
    assert list(heyrobot.__all__) == sorted(heyrobot.__all__)
    for name in heyrobot.__all__:
        assert getattr(heyrobot, name) is not None, name


def test_unknown_attribute_is_an_attribute_error() -> None:
    with pytest.raises(AttributeError, match="no attribute 'Navigatr'"):
        heyrobot.Navigatr  # noqa: B018


def test_importing_heyrobot_does_not_load_casadi() -> None:
    code = "import sys, heyrobot; print('casadi' in sys.modules, 'httpx' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


def test_errors_derive_from_one_root() -> None:
    from heyrobot import errors

    for name in errors.__all__:
        cls = getattr(errors, name)
        assert issubclass(cls, heyrobot.HeyRobotError), name
        assert name in (errors.__doc__ or ""), f"{name} missing from the tree in the docstring"
    assert issubclass(heyrobot.CostSpecError, ValueError)
