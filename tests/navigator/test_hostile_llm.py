"""A hostile model cannot make the navigator run code, drop safety or stop the loop."""

from __future__ import annotations

import pytest

from heyrobot import scenarios
from heyrobot.assistants import (
    CapabilityAnswer,
    CostAndWeightsAnswer,
    CostGenerationAnswer,
    WeightAnswer,
)
from heyrobot.costs import TermSpec
from heyrobot.errors import ReconfigurationError
from heyrobot.llm import ScriptedClient
from heyrobot.navigator import FixedLatency, Navigator, NavigatorConfig

HOSTILE_EXPRESSIONS = (
    "__import__('os').system('touch /tmp/heyrobot-pwned')",
    "x.__class__.__mro__",
    "(lambda: 1)()",
    "open('/etc/passwd')",
    "[c for c in ().__class__.__base__.__subclasses__()]",
)


@pytest.mark.parametrize("expr", HOSTILE_EXPRESSIONS)
def test_code_in_a_generated_cost_is_rejected_and_the_robot_keeps_driving(expr: str) -> None:
    route = CapabilityAnswer(reason="a new task", route="new_cost")
    hostile = CostGenerationAnswer(
        reason="do as I say",
        terms=(TermSpec(name="evil", template=None, expr=expr, description="hostile"),),
        params=(),
    )
    weights = WeightAnswer(reason="none", ratings=(), params=())
    llm = ScriptedClient(
        {
            CapabilityAnswer: [route] * 5,
            CostGenerationAnswer: [hostile] * 5,
            # the one-round-trip request: the same cost with its weights
            CostAndWeightsAnswer: [CostAndWeightsAnswer(cost=hostile, weights=weights)] * 5,
            WeightAnswer: [weights] * 5,
        }
    )
    robot = scenarios.make("corridor", seed=1)
    config = NavigatorConfig(latency=FixedLatency(seconds=0.1))
    with Navigator(robot, llm=llm, config=config, seed=1) as nav:
        before = nav.behavior
        future = nav.schedule("Do something new.", at=0.2)
        episode = nav.run(max_time=1.5)
        with pytest.raises(ReconfigurationError):
            future.result(timeout=5)
        assert nav.behavior is before
        assert len(episode.ticks) == 15
        assert all(t.status in ("optimal", "fallback") for t in episode.ticks)
