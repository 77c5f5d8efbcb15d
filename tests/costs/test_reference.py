"""The language reference text and the compile benchmark."""

from __future__ import annotations

from heyrobot.costs import FUNCTIONS, language_reference, library_terms, symbol_reference
from heyrobot.costs._bench import benchmark_compile_cost


def test_language_reference_lists_everything() -> None:
    text = language_reference(n_humans=4)
    for info in symbol_reference(4):
        assert f"- {info.name} [" in text
    for term in library_terms():
        assert f"- {term.template}: {term.formula}" in text
    for name in FUNCTIONS:
        assert f"{name}(" in text
    assert "i = 0..3" in text


def test_benchmark_reports_every_spec() -> None:
    report = benchmark_compile_cost(repeats=1)
    assert "J_path" in report and "6 terms" in report
    assert len(report.splitlines()) == 2 + 6
