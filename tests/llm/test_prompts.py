"""Prompt templates: packaged loading, overrides and strict rendering."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import pytest

from heyrobot.errors import PromptError
from heyrobot.llm import PROMPTS_DIR_ENV, PromptTemplate, list_prompts, load_prompt


def test_placeholders_are_found_and_rendered_in_one_pass() -> None:
    template = PromptTemplate(name="t", text="Hi {{ user }}, cost: {{cost}}. {{user}}!")
    assert template.placeholders == frozenset({"user", "cost"})
    rendered = template.render(user="Ada", cost="{{user}}")
    assert rendered == "Hi Ada, cost: {{user}}. Ada!"


def test_json_braces_are_not_placeholders() -> None:
    template = PromptTemplate(name="t", text='Answer like {"a": {"b": 1}} for {{query}}')
    assert template.placeholders == frozenset({"query"})
    assert template.render(query="q").endswith("for q")


def test_missing_and_unknown_values_are_errors() -> None:
    template = PromptTemplate(name="route", text="{{a}} and {{b}}")
    with pytest.raises(PromptError, match="missing value.*b") as info:
        template.render(a="1")
    assert "route" in str(info.value)
    with pytest.raises(PromptError, match="unknown placeholder.*c"):
        template.render(a="1", b="2", c="3")
    with pytest.raises(PromptError, match="must be a str"):
        template.render(a="1", b=2)  # type: ignore[arg-type]


def test_packaged_prompts_load_through_importlib_resources() -> None:
    packaged = resources.files("heyrobot") / "prompts"
    readme = load_prompt("README")
    assert readme.text == (packaged / "README.md").read_text(encoding="utf-8")
    assert readme.text.startswith("# Prompts")
    names = list_prompts()
    assert "README" not in names
    for name in names:
        assert load_prompt(name).text == (packaged / f"{name}.md").read_text(encoding="utf-8")


def test_override_directory_wins_by_file_name(tmp_path: Path) -> None:
    (tmp_path / "README.md").write_text("custom {{x}}", encoding="utf-8")
    (tmp_path / "extra.md").write_text("extra", encoding="utf-8")
    template = load_prompt("README", override_dir=tmp_path)
    assert template.text == "custom {{x}}"
    assert template.source == str(tmp_path / "README.md")
    assert load_prompt("extra", override_dir=tmp_path).text == "extra"
    assert "extra" in list_prompts(override_dir=tmp_path)


def test_environment_override(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "README.md").write_text("from env", encoding="utf-8")
    monkeypatch.setenv(PROMPTS_DIR_ENV, str(tmp_path))
    assert load_prompt("README").text == "from env"
    explicit = tmp_path / "explicit"
    explicit.mkdir()
    (explicit / "README.md").write_text("explicit", encoding="utf-8")
    assert load_prompt("README", override_dir=explicit).text == "explicit"


def test_override_falls_back_to_the_packaged_prompt(tmp_path: Path) -> None:
    assert load_prompt("README", override_dir=tmp_path).text.startswith("# Prompts")


def test_missing_prompt_names_the_available_ones() -> None:
    with pytest.raises(PromptError, match="no prompt template named 'nope'"):
        load_prompt("nope")


@pytest.mark.parametrize("name", ["../README", "a/b", "", ".hidden", "x y"])
def test_names_with_paths_are_rejected(name: str) -> None:
    with pytest.raises(PromptError, match="invalid prompt name"):
        load_prompt(name)


def test_missing_override_directory_is_an_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    with pytest.raises(PromptError, match="not a directory"):
        load_prompt("README", override_dir=tmp_path / "absent")
    monkeypatch.setenv(PROMPTS_DIR_ENV, str(tmp_path / "absent"))
    with pytest.raises(PromptError, match=PROMPTS_DIR_ENV):
        load_prompt("README")
