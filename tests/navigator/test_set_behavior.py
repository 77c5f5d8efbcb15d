"""Behaviours set by hand (Navigator.set_behavior) take the query path; a request that changes
nothing keeps the behaviour version."""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest

from heyrobot import mpc as mpc_module
from heyrobot import scenarios
from heyrobot.costs import Behavior, CostSpec, ParamSpec, custom_term, template_term
from heyrobot.errors import ConfigError, ReconfigurationError
from heyrobot.navigator import FixedLatency, Navigator, NavigatorConfig


def corridor(**kwargs: object) -> Navigator:
    return Navigator(scenarios.make("corridor", seed=0), seed=0, **kwargs)  # type: ignore[arg-type]


def _speeds(nav: Navigator, start: float, end: float) -> np.ndarray:
    return np.array([t.state.v for t in nav.episode().ticks if start <= t.time < end])


def test_a_behaviour_set_by_hand_takes_effect_at_its_time_and_is_recorded() -> None:
    with corridor() as baseline:
        baseline.run(max_time=3.0)
        free_speed = _speeds(baseline, 2.0, 3.0)
    with corridor() as nav:
        slow = nav.behavior.with_params({"v_ref": 0.8})
        future = nav.set_behavior(slow, at=1.0)
        episode = nav.run(max_time=3.0)
        rec = future.result(timeout=10)
        assert str(rec.route) == "manual" and rec.round_trips == 0 and rec.llm_calls == 0
        assert not rec.structure_changed
        assert nav.version == 1 and nav.behavior.params["v_ref"] == pytest.approx(0.8)
        versions = [(t.time, t.behavior_version) for t in episode.ticks]
        assert {v for _, v in versions} == {0, 1}
        assert min(t for t, v in versions if v == 1) == pytest.approx(1.0)
        (query,) = nav.history
        assert query.status == "applied" and query.version == 1
        assert query.applied_at == pytest.approx(1.0) and query.issued_at == pytest.approx(1.0)
        assert query.text.startswith("set by hand: ")
        assert query.to_dict()["route"] == "manual"
        assert "v_ref 2.5 -> 0.8" in rec.summary
        # It drives: the same run without it is faster once the slower speed has blended in.
        assert float(_speeds(nav, 2.0, 3.0).mean()) < float(free_speed.mean()) - 0.2


def test_a_new_cost_set_by_hand_is_built_on_the_worker_and_later_queries_build_on_it(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    builders: list[str] = []
    original = mpc_module.MPCSolver.__init__

    def recording_init(self: object, *args: object, **kwargs: object) -> None:
        builders.append(threading.current_thread().name)
        original(self, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(mpc_module.MPCSolver, "__init__", recording_init)
    spec = CostSpec(
        terms=(template_term("contour"), template_term("lag"), template_term("safe_distance")),
        params=(),
    )
    with corridor(config=NavigatorConfig(latency=FixedLatency(seconds=0.1))) as nav:
        manual = nav.set_behavior(spec, at=0.5, label="keep away file")
        query = nav.schedule("Drive at 1 m/s.", at=1.0)
        nav.run(max_time=1.5)
        rec, asked = manual.result(timeout=10), query.result(timeout=10)
        assert rec.structure_changed and str(rec.route) == "manual"
        assert len(builders) == 2 and builders[1].startswith("heyrobot-reconf")
        # The spec's defaults: rating 5 everywhere, built-in parameters from the robot.
        assert set(rec.behavior.ratings.values()) == {5}
        assert rec.behavior.params["d_safe"] == pytest.approx(nav.cost_limits.d_safe_default)
        first, second = nav.history
        assert first.text == "set by hand: keep away file"
        # The latency model counts for a change by hand too (here 0.1 s for everything).
        assert first.applied_at == pytest.approx(0.6) and first.version == 1
        assert asked.previous is rec.behavior
        assert second.version == 2 and second.applied_at == pytest.approx(1.1)
        assert "safe_distance" in nav.behavior.ratings
        assert nav.behavior.params["v_ref"] == pytest.approx(1.0)


@pytest.mark.parametrize(
    ("expr", "why"),
    [
        ("speed * v**2", "unknown name 'speed'"),  # refused by the compiler
        ("sqrt(x)", "not finite"),  # undefined over the scene's workspace (x < 0)
    ],
)
def test_a_cost_that_fails_checking_leaves_the_last_good_behaviour(expr: str, why: str) -> None:
    bad = CostSpec(terms=(custom_term("bad", expr, "Refused."),), params=())
    with corridor() as nav:
        before = nav.behavior
        future = nav.set_behavior(bad, at=0.5)
        episode = nav.run(max_time=1.5)
        with pytest.raises(ReconfigurationError, match="behaviour is unchanged"):
            future.result(timeout=10)
        assert nav.behavior is before and nav.version == 0
        assert all(t.behavior_version == 0 for t in episode.ticks)
        assert all(t.status in ("optimal", "fallback") for t in episode.ticks)
        (query,) = nav.history
        assert query.status == "failed" and why in (query.error or "")


def test_setting_the_behaviour_in_effect_changes_nothing() -> None:
    config = NavigatorConfig(blend_time_s=1.0)
    with corridor(config=config) as nav:
        before = nav.behavior
        future = nav.set_behavior(before, at=0.5)
        again = nav.set_behavior(before.spec, at=1.0)  # the same cost, ratings 5: the same
        episode = nav.run(max_time=2.0)
        assert future.result(timeout=10).summary.startswith("Changed nothing")
        again.result(timeout=10)
        assert nav.version == 0 and nav.behavior is before
        assert not any(t.blending for t in episode.ticks)
        assert all(t.behavior_version == 0 for t in episode.ticks)
        assert [(q.status, q.version) for q in nav.history] == [("applied", 0), ("applied", 0)]
        assert all(
            (q.reconfiguration is not None and "Changed nothing" in q.reconfiguration.summary)
            for q in nav.history
        )


def test_a_language_query_that_changes_nothing_keeps_the_version() -> None:
    config = NavigatorConfig(latency=FixedLatency(seconds=0.1), blend_time_s=0.5)
    with corridor(config=config) as nav:
        first = nav.schedule("Drive at 1 m/s.", at=0.2)
        second = nav.schedule("Drive at 1 m/s.", at=1.0)
        episode = nav.run(max_time=2.0)
        changed, same = first.result(timeout=10), second.result(timeout=10)
        assert changed.behavior.params["v_ref"] == pytest.approx(1.0)
        assert same.summary.startswith("Changed nothing")
        assert nav.version == 1 and nav.behavior is changed.behavior
        assert [q.version for q in nav.history] == [1, 1]
        assert [q.status for q in nav.history] == ["applied", "applied"]
        blending = [t.time for t in episode.ticks if t.blending]
        assert blending and max(blending) < 1.0  # only the first change blended


def test_set_behavior_refuses_bad_arguments() -> None:
    nav = corridor()
    with nav:
        with pytest.raises(ConfigError, match="Behavior or a CostSpec"):
            nav.set_behavior("drive slowly")  # type: ignore[arg-type]
        with pytest.raises(ConfigError, match="finite time"):
            nav.set_behavior(nav.behavior, at=math.nan)
        with pytest.raises(ConfigError, match="label"):
            nav.set_behavior(nav.behavior, label="  ")
        assert nav.history == ()
        pending = nav.set_behavior(nav.behavior.with_params({"v_ref": 1.0}), at=5.0)
    assert pending.cancelled()
    with pytest.raises(ConfigError, match="closed"):
        nav.set_behavior(nav.behavior)


def test_wider_parameter_bounds_on_the_same_structure_are_checked_again() -> None:
    def spec(low: float) -> CostSpec:
        return CostSpec(
            terms=(
                template_term("contour"),
                template_term("lag"),
                custom_term("damped", "sqrt(k) * v**2", "Speed penalty scaled by sqrt(k)."),
            ),
            params=(ParamSpec(name="k", value=1.0, min=low, max=4.0, unit="-", description="k"),),
        )

    start = Behavior.from_spec(spec(0.0))
    with corridor(behavior=start) as nav:
        widened = nav.set_behavior(spec(-4.0), at=0.3)  # sqrt(k) undefined for k < 0
        narrowed = nav.set_behavior(spec(0.5), at=0.6)
        nav.run(max_time=1.0)
        with pytest.raises(ReconfigurationError, match="not finite"):
            widened.result(timeout=10)
        rec = narrowed.result(timeout=10)
        assert not rec.structure_changed
        assert [q.status for q in nav.history] == ["failed", "applied"]
        (k,) = [p for p in nav.behavior.spec.params if p.name == "k"]
        assert nav.version == 1 and k.min == pytest.approx(0.5)
