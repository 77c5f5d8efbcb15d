"""The strict JSON-schema transform and answer validation."""

from __future__ import annotations

import json
from enum import Enum
from typing import Annotated, Any, Literal

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import BaseModel, Field

from heyrobot.errors import ConfigError, LLMInvalidResponse
from heyrobot.llm import parse_answer, strict_json_schema


class Unit(str, Enum):
    metre = "m"
    second = "s"


class Param(BaseModel):
    """A tunable parameter."""

    name: str = Field(min_length=1, max_length=32, pattern=r"^[a-z_]+$")
    value: float = Field(ge=0.0, le=10.0)
    unit: Unit = Unit.metre
    note: str | None = None


class Term(BaseModel):
    name: str
    template: Literal["goal", "velocity"] | None = None
    weight: Annotated[int, Field(ge=0, le=10)] = 5


class Spec(BaseModel):
    """A nested cost specification."""

    terms: list[Term]
    params: list[Param] = []
    main: Term = Field(description="the dominant term")
    backup: Term | None = None
    version: Literal[1] = 1
    tags: tuple[str, ...] = ()


class Node(BaseModel):
    label: str
    children: list[Node] = []


def objects(schema: Any) -> list[dict[str, Any]]:
    """Every object schema inside ``schema``."""
    found: list[dict[str, Any]] = []
    if isinstance(schema, dict):
        if schema.get("type") == "object":
            found.append(schema)
        for value in schema.values():
            found.extend(objects(value))
    elif isinstance(schema, list):
        for value in schema:
            found.extend(objects(value))
    return found


def keys(schema: Any) -> set[str]:
    found: set[str] = set()
    if isinstance(schema, dict):
        for key, value in schema.items():
            if key != "properties":
                found.add(key)
            found |= keys(value)
    elif isinstance(schema, list):
        for value in schema:
            found |= keys(value)
    return found


def test_every_object_is_closed_and_fully_required() -> None:
    schema = strict_json_schema(Spec)
    assert schema["type"] == "object"
    found = objects(schema)
    assert len(found) >= 4  # Spec, Term (inlined and in $defs), Param
    for node in found:
        assert node["additionalProperties"] is False
        assert node["required"] == list(node["properties"])


def test_optional_fields_become_nullable_and_defaults_vanish() -> None:
    schema = strict_json_schema(Spec)
    params = schema["properties"]["params"]
    assert params["anyOf"][1] == {"type": "null"}
    assert params["anyOf"][0]["type"] == "array"
    backup = schema["properties"]["backup"]
    assert {"type": "null"} in backup["anyOf"]
    assert sum(branch == {"type": "null"} for branch in backup["anyOf"]) == 1
    term = schema["$defs"]["Term"]["properties"]
    assert term["weight"]["anyOf"] == [
        {"type": "integer", "maximum": 10, "minimum": 0},
        {"type": "null"},
    ]
    assert "default" not in keys(schema)


def test_unsupported_keywords_are_dropped_supported_ones_kept() -> None:
    param = strict_json_schema(Spec)["$defs"]["Param"]["properties"]
    assert "minLength" not in param["name"] and "maxLength" not in param["name"]
    assert param["name"]["pattern"] == "^[a-z_]+$"
    assert (param["value"]["minimum"], param["value"]["maximum"]) == (0.0, 10.0)


def test_ref_with_siblings_is_inlined_and_const_becomes_enum() -> None:
    schema = strict_json_schema(Spec)
    main = schema["properties"]["main"]
    assert "$ref" not in main
    assert main["description"] == "the dominant term"
    assert main["properties"].keys() == {"name", "template", "weight"}
    version = schema["properties"]["version"]
    assert version["anyOf"][0]["enum"] == [1]


def test_tuples_and_free_mappings_are_rejected_with_advice() -> None:
    with pytest.raises(ConfigError, match="prefixItems|strict"):

        class Pair(BaseModel):
            point: tuple[float, float]

        strict_json_schema(Pair)

    class Ratings(BaseModel):
        ratings: dict[str, int]

    with pytest.raises(ConfigError, match="free-form mapping"):
        strict_json_schema(Ratings)

    class Loose(BaseModel):
        anything: Any

    with pytest.raises(ConfigError, match="any type"):
        strict_json_schema(Loose)


def test_variadic_tuples_are_arrays() -> None:
    class Tags(BaseModel):
        tags: tuple[str, ...]

    assert strict_json_schema(Tags)["properties"]["tags"]["type"] == "array"


def test_recursive_models_keep_references() -> None:
    schema = strict_json_schema(Node)
    assert schema["type"] == "object"
    assert schema["properties"]["label"] == {"title": "Label", "type": "string"}
    children = schema["properties"]["children"]["anyOf"][0]
    assert children == {"items": {"$ref": "#/$defs/Node"}, "type": "array"}
    assert schema["$defs"]["Node"]["additionalProperties"] is False


def test_the_transform_does_not_touch_the_model() -> None:
    before = json.dumps(Spec.model_json_schema(), sort_keys=True)
    strict_json_schema(Spec)
    assert json.dumps(Spec.model_json_schema(), sort_keys=True) == before


def test_not_a_model_is_a_config_error() -> None:
    with pytest.raises(ConfigError):
        strict_json_schema(dict)  # type: ignore[arg-type]


def test_nulls_of_optional_fields_mean_the_default_at_every_depth() -> None:
    answer = {
        "terms": [{"name": "goal", "template": None, "weight": None}],
        "params": None,
        "main": {"name": "velocity", "template": "velocity", "weight": 9},
        "backup": None,
        "version": None,
        "tags": None,
    }
    spec = parse_answer(json.dumps(answer), Spec)
    assert spec.terms == [Term(name="goal", template=None, weight=5)]
    assert (spec.params, spec.backup, spec.version, spec.tags) == ([], None, 1, ())
    assert spec.main.weight == 9


def test_required_fields_stay_required() -> None:
    with pytest.raises(LLMInvalidResponse) as info:
        parse_answer('{"terms": null, "main": {"name": "x"}}', Spec)
    assert info.value.validation_error.startswith("terms:")


@pytest.mark.parametrize(
    "text",
    [
        '```json\n{"label": "a"}\n```',
        '```\n{"label": "a"}\n```',
        'Here you go: {"label": "a"} -- done',
        '  {"label": "a"}\n',
        '<think>\nThe user wants {label}. So {"label": "b"}? No.\n</think>\n\n{"label": "a"}',
        '<think>{}</think>```json\n{"label": "a"}\n```',
    ],
)
def test_answers_wrapped_in_fences_or_prose_are_accepted(text: str) -> None:
    assert parse_answer(text, Node) == Node(label="a")


@pytest.mark.parametrize(
    ("text", "problem"),
    [
        ("", "empty answer"),
        ("[1, 2]", "expected a JSON object"),
        ("label: a", "not valid JSON"),
        ('{"label": 3}', "label: Input should be a valid string"),
    ],
)
def test_bad_answers_say_what_is_wrong(text: str, problem: str) -> None:
    with pytest.raises(LLMInvalidResponse) as info:
        parse_answer(text, Node)
    assert problem in info.value.validation_error
    assert info.value.raw_text == text


@settings(max_examples=60, deadline=None)
@given(
    name=st.text(alphabet="abc_", min_size=1, max_size=8),
    value=st.floats(min_value=0.0, max_value=10.0),
    note=st.one_of(st.none(), st.text(max_size=10)),
    unit=st.sampled_from(list(Unit)),
)
def test_dumped_instances_round_trip(name: str, value: float, note: str | None, unit: Unit) -> None:
    param = Param(name=name, value=value, unit=unit, note=note)
    assert parse_answer(param.model_dump_json(), Param) == param
