"""No prompt template may contain the evaluation battery, verbatim or nearly so.

The battery is read from the code (the assistants battery C1-C5, G1-G6, W1-W6 and the camera
query, the six navigation instructions and their full queries, the two task queries), never
from a copy. Both texts are lower-cased, stripped of punctuation and crudely stemmed
("faster" -> "fast", "keeping" -> "keep"), then:

- no word 5-gram of a battery prompt may appear in a template;
- a battery prompt shorter than five words may not appear in a template as a whole;
- every line of a template, and every quoted example, must have a word 3-gram Jaccard
  similarity below 0.2 with every battery prompt, and every quoted example a word (1-gram)
  Jaccard similarity below 0.5.
"""

from __future__ import annotations

import re
from importlib import resources

import pytest

from heyrobot.experiments import INSTRUCTIONS, TASKS, battery
from heyrobot.experiments._navigation import BASE_QUERY

_SUFFIXES = ("ingly", "ing", "edly", "ly", "ed", "est", "er", "es", "s")


def _stem(word: str) -> str:
    for suffix in _SUFFIXES:
        if word.endswith(suffix) and len(word) - len(suffix) >= 3:
            return word[: -len(suffix)]
    return word


def words(text: str) -> list[str]:
    """Lower-cased, punctuation-free, stemmed words (backticked names split at ``_``)."""
    return [_stem(w) for w in re.findall(r"[a-z0-9]+", text.lower().replace("_", " "))]


def grams(tokens: list[str], n: int) -> set[tuple[str, ...]]:
    return {tuple(tokens[i : i + n]) for i in range(len(tokens) - n + 1)}


def jaccard(a: set[tuple[str, ...]], b: set[tuple[str, ...]]) -> float:
    return len(a & b) / len(a | b) if a and b else 0.0


def contains(haystack: list[str], needle: list[str]) -> bool:
    n = len(needle)
    return any(haystack[i : i + n] == needle for i in range(len(haystack) - n + 1))


def battery_prompts() -> list[str]:
    texts = {case.prompt for case in battery()}
    texts |= {item.text for item in INSTRUCTIONS if item.text}
    texts |= {item.query for item in INSTRUCTIONS}
    texts |= {task.query for task in TASKS}
    texts.add(BASE_QUERY)
    return sorted(texts)


def prompt_files() -> dict[str, str]:
    folder = resources.files("heyrobot") / "prompts"
    return {
        entry.name: entry.read_text(encoding="utf-8")
        for entry in folder.iterdir()
        if entry.name.endswith(".md") and entry.name != "README.md"
    }


def leaks(template: str, prompts: list[str]) -> list[str]:
    """Every way ``template`` overlaps the battery (empty when it does not)."""
    found = []
    tokens = words(template)
    lines = [line for line in template.splitlines() if line.strip()]
    quoted = re.findall(r'"([^"\n]{3,})"', template)
    for prompt in prompts:
        target = words(prompt)
        if len(target) >= 5:
            shared = grams(tokens, 5) & grams(target, 5)
            if shared:
                found.append(f"5-gram {' '.join(sorted(shared)[0])!r} of {prompt!r}")
        elif len(target) >= 2 and contains(tokens, target):
            found.append(f"the whole of {prompt!r}")
        for piece in [*lines, *quoted]:
            score = jaccard(grams(words(piece), 3), grams(target, 3))
            if score >= 0.2:
                found.append(f"line {piece.strip()!r} ~ {prompt!r} (3-gram Jaccard {score:.2f})")
        for example in quoted:
            score = jaccard(grams(words(example), 1), grams(target, 1))
            if score >= 0.5:
                found.append(f"example {example!r} ~ {prompt!r} (word Jaccard {score:.2f})")
    return found


def test_the_battery_is_read_from_the_code() -> None:
    prompts = battery_prompts()
    assert "Be faster." in prompts and "Follow the closest human." in prompts
    assert "Try to keep a distance of at least 1.5m from pedestrians." in prompts
    assert f"{BASE_QUERY} Drive quickly." in prompts
    assert len(prompts) >= 25


def test_the_check_catches_verbatim_and_near_copies() -> None:
    prompts = battery_prompts()
    assert leaks('Examples: "be faster", "be smoother".', prompts)
    assert leaks("e.g. when the user asks you to keep following the path", prompts)
    assert leaks("Keep a distance of at least 2 m from pedestrians at all times.", prompts)
    assert leaks('e.g. "maximise the distance to the nearest human"', prompts)
    assert not leaks('e.g. "the floor is wet here", "park beside the dock"', prompts)


@pytest.mark.parametrize("name", sorted(prompt_files()))
def test_no_prompt_contains_the_battery(name: str) -> None:
    assert leaks(prompt_files()[name], battery_prompts()) == []


def test_every_assistant_has_a_checked_prompt() -> None:
    assert set(prompt_files()) == {
        "camera.md",
        "camera_and_weights.md",
        "capability.md",
        "cost_and_weights.md",
        "cost_generation.md",
        "weight_retrieval.md",
    }


_QUANTITY = re.compile(r"\d+(?:\.\d+)?\s*(?:m/s|m\b|km/h|s\b|rad|%|metres?|meters?)")


@pytest.mark.parametrize("name", sorted(prompt_files()))
def test_no_prompt_states_a_physical_quantity(name: str) -> None:
    # Bounds and current values reach a model in the context block, from the robot's
    # limits; a number in the instructions (such as a walking speed) nudges every answer.
    assert _QUANTITY.findall(prompt_files()[name]) == []


def test_the_quantity_check_catches_a_speed_hint() -> None:
    assert _QUANTITY.findall("a walking person moves at about 1.3 m/s")
    assert not _QUANTITY.findall("an integer from 0 to 10, at most 4, 2 to 5 bullet points")
