"""The stub and the pipeline never crash on arbitrary text, and the prompts are well formed."""

from __future__ import annotations

import re

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from heyrobot.assistants import Pipeline
from heyrobot.assistants.offline import StubClient, interpret_query
from heyrobot.costs import Behavior
from heyrobot.errors import ReconfigurationError
from heyrobot.llm import list_prompts, load_prompt

WORDS = (
    "go goal path follow human closest not don't too fast slow smooth 1.5m 80 cm 0.5 m/s "
    "keep distance from people maximise minimise hospital factory without empty crowded "
    "rotate more less a bit much careful adapt environment camera stick to the , . and but"
).split()

PROMPTS = ("capability", "cost_generation", "camera", "weight_retrieval")


def test_every_assistant_prompt_ships_and_ends_with_a_context_block() -> None:
    assert set(PROMPTS) <= set(list_prompts())
    for name in PROMPTS:
        template = load_prompt(name)
        assert template.placeholders == {"context"}
        assert re.search(r"```context\n\{\{context\}\}\n```\s*\Z", template.text)
        assert len(template.text) < 4000  # short prompts


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.sampled_from(WORDS), min_size=1, max_size=14))
def test_pipeline_handles_word_salad(words: list[str]) -> None:
    query = " ".join(words)
    start = Behavior.default()
    pipeline = Pipeline(StubClient(), speculative=False)
    try:
        result = pipeline.process(query, start)
    except ReconfigurationError as exc:
        # the only acceptable failure: perception without a camera
        assert "image_source" in str(exc)
        return
    assert result.behavior.weights
    assert all(0 <= z <= 10 for z in result.behavior.ratings.values())
    for param in result.behavior.spec.params:
        assert param.min <= result.behavior.params[param.name] <= param.max


@settings(max_examples=100, deadline=None)
@given(st.text(max_size=200))
def test_interpreter_accepts_any_text(text: str) -> None:
    features = interpret_query(text)
    assert -2.5 <= features.speed <= 2.5
