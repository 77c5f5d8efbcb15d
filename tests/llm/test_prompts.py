"""Prompt templates: packaged loading, overrides and strict rendering."""

from __future__ import annotations

import tracemalloc
from importlib import resources
from pathlib import Path

import pytest

from heyrobot.errors import PromptError
from heyrobot.llm import PROMPTS_DIR_ENV, PromptTemplate, list_prompts, load_prompt
from heyrobot.llm._prompts import MAX_PROMPT_BYTES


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
    names = list_prompts()
    assert {"capability", "cost_generation", "weight_retrieval", "camera"} <= set(names)
    assert "README" not in names
    for name in names:
        assert load_prompt(name).text == (packaged / f"{name}.md").read_text(encoding="utf-8")


@pytest.mark.parametrize("name", ["README", "readme", "ReadMe"])
def test_the_readme_is_not_a_prompt(tmp_path: Path, name: str) -> None:
    # README.md describes the prompt folder; it used to load as a prompt.
    (tmp_path / "README.md").write_text("notes", encoding="utf-8")
    with pytest.raises(PromptError, match="not a prompt template"):
        load_prompt(name)
    with pytest.raises(PromptError, match="not a prompt template"):
        load_prompt(name, override_dir=tmp_path)
    assert "README" not in list_prompts(override_dir=tmp_path)


def test_override_directory_wins_by_file_name(tmp_path: Path) -> None:
    (tmp_path / "capability.md").write_text("custom {{x}}", encoding="utf-8")
    (tmp_path / "extra.md").write_text("extra", encoding="utf-8")
    (tmp_path / "not.a.prompt.md").write_text("dotted", encoding="utf-8")
    template = load_prompt("capability", override_dir=tmp_path)
    assert template.text == "custom {{x}}"
    assert template.source == str(tmp_path / "capability.md")
    assert load_prompt("extra", override_dir=tmp_path).text == "extra"
    names = list_prompts(override_dir=tmp_path)
    assert "extra" in names and "not.a.prompt" not in names


def test_environment_override(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "capability.md").write_text("from env", encoding="utf-8")
    monkeypatch.setenv(PROMPTS_DIR_ENV, str(tmp_path))
    assert load_prompt("capability").text == "from env"
    explicit = tmp_path / "explicit"
    explicit.mkdir()
    (explicit / "capability.md").write_text("explicit", encoding="utf-8")
    assert load_prompt("capability", override_dir=explicit).text == "explicit"


def test_override_falls_back_to_the_packaged_prompt(tmp_path: Path) -> None:
    packaged = resources.files("heyrobot") / "prompts" / "capability.md"
    text = packaged.read_text(encoding="utf-8")
    assert load_prompt("capability", override_dir=tmp_path).text == text


def test_missing_prompt_names_the_available_ones() -> None:
    with pytest.raises(PromptError, match="no prompt template named 'nope'"):
        load_prompt("nope")


@pytest.mark.parametrize("name", ["../README", "a/b", "", ".hidden", "x y", "a.b", "a\x00b"])
def test_names_with_paths_are_rejected(name: str) -> None:
    with pytest.raises(PromptError, match="invalid prompt name"):
        load_prompt(name)


@pytest.mark.parametrize("length", [65, 300, 5000])
def test_a_very_long_name_is_a_prompt_error(tmp_path: Path, length: int) -> None:
    # 300 characters raised a raw OSError (file name too long).
    with pytest.raises(PromptError, match="at most 64"):
        load_prompt("x" * length)
    with pytest.raises(PromptError, match="at most 64"):
        load_prompt("x" * length, override_dir=tmp_path)


def test_an_empty_folder_name_is_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # An empty override_dir meant the current folder.
    (tmp_path / "capability.md").write_text("from the current folder", encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    for empty in ("", "  "):
        with pytest.raises(PromptError, match="override_dir is empty"):
            load_prompt("capability", override_dir=empty)
        with pytest.raises(PromptError, match="override_dir is empty"):
            list_prompts(override_dir=empty)
    monkeypatch.setenv(PROMPTS_DIR_ENV, "")  # an empty variable is the same as none
    assert load_prompt("capability").text != "from the current folder"


def test_a_folder_name_too_long_is_a_prompt_error() -> None:
    with pytest.raises(PromptError, match="cannot be used"):
        load_prompt("capability", override_dir="d" * 5000)
    with pytest.raises(PromptError, match="must be a path"):
        load_prompt("capability", override_dir=5)  # type: ignore[arg-type]


def test_unreadable_prompt_files_are_prompt_errors(tmp_path: Path) -> None:
    (tmp_path / "binary.md").write_bytes(b"\xff\xfe\x00")
    with pytest.raises(PromptError, match="not UTF-8"):
        load_prompt("binary", override_dir=tmp_path)
    (tmp_path / "huge.md").write_bytes(b"x" * (1024 * 1024 + 1))
    with pytest.raises(PromptError, match="larger than"):
        load_prompt("huge", override_dir=tmp_path)
    (tmp_path / "folder.md").mkdir()
    with pytest.raises(PromptError, match="no prompt template named 'folder'"):
        load_prompt("folder", override_dir=tmp_path)


def test_missing_override_directory_is_an_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    with pytest.raises(PromptError, match="not a directory"):
        load_prompt("capability", override_dir=tmp_path / "absent")
    monkeypatch.setenv(PROMPTS_DIR_ENV, str(tmp_path / "absent"))
    with pytest.raises(PromptError, match=PROMPTS_DIR_ENV):
        load_prompt("capability")


def test_an_oversized_override_is_refused_without_being_read_whole(tmp_path: Path) -> None:
    huge = tmp_path / "cost_generation.md"
    with huge.open("wb") as handle:  # sparse: 256 MiB on paper, nothing on disk
        handle.truncate(256 * 1024 * 1024)
    tracemalloc.start()
    try:
        with pytest.raises(PromptError, match="larger than"):
            load_prompt("cost_generation", override_dir=tmp_path)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 4 * MAX_PROMPT_BYTES, f"{peak} bytes held to refuse the file"
