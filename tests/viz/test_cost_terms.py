"""Cost-term timelines: a navigator run recorded to .rrd, each term's value read back with
Rerun's own reader and checked against an evaluation of the term on the tick's plan."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

rerun = pytest.importorskip("rerun", reason="the viz tests need rerun-sdk (extra viz)")
from rerun.chunk import RrdReader  # noqa: E402

from heyrobot.viz import RerunRecorder  # noqa: E402
from heyrobot.viz._terms import PlanTermEvaluator  # noqa: E402


def read_rrd(path: Path) -> dict[str, list]:
    chunks: dict[str, list] = {}
    for chunk in RrdReader(path).stream().collect().stream():
        chunks.setdefault(chunk.entity_path, []).append(chunk)
    return chunks


def rows(chunks: list, name: str) -> list:
    values: list = []
    for chunk in chunks:
        batch = chunk.to_record_batch()
        if name in batch.schema.names:
            values.extend(batch.column(name).to_pylist())
    return values


def series(chunks: dict[str, list], name: str) -> dict[int, float]:
    """One named series of ``/timeseries/cost`` (its instance found by the static series
    names), by tick; ticks where it is NaN (absent) left out."""
    entity = chunks["/timeseries/cost"]
    names = [n for n in rows(entity, "SeriesLines:names") if n][0]
    index = names.index(name)
    out: dict[int, float] = {}
    for tick, values in zip(rows(entity, "tick"), rows(entity, "Scalars:scalars"), strict=False):
        if tick is not None and values is not None and index < len(values):
            if math.isfinite(values[index]):
                out[tick] = values[index]
    return out


class Tee:
    """Forwards to the Rerun recorder and keeps every frame (for the checks)."""

    def __init__(self, inner: RerunRecorder) -> None:
        self.inner = inner
        self.frames: list = []

    def start(self, scene) -> None:
        self.inner.start(scene)

    def tick(self, frame) -> None:
        self.frames.append(frame)
        self.inner.tick(frame)

    def query(self, time_s, record, event) -> None:
        self.inner.query(time_s, record, event)

    def image(self, time_s, png) -> None:
        self.inner.image(time_s, png)

    def close(self) -> None:
        self.inner.close()


def terms_by_hand(frame) -> dict[str, float]:
    """Each term of the frame's behaviour summed over the plan's stages 0..N (u_N = 0), one
    stage at a time through ``CompiledCost.term_breakdown`` and ``ContextLayout.pack``."""
    from heyrobot.costs import compile_cost
    from heyrobot.mpc import Polyline

    behavior, context, plan = frame.behavior, frame.context, frame.plan
    cost = compile_cost(behavior.spec, n_humans=6, limits=behavior.limits)
    assert context.path is not None and context.followed is None  # the corridor's case
    line = Polyline.from_points(context.path)
    s = np.asarray(plan.progress)
    points = line.point_at(s)
    headings = line.stage_segments(s)[:, 4]
    goal = context.goal if context.goal is not None else tuple(line.points[-1])
    n = len(plan.inputs)
    totals = dict.fromkeys(cost.term_names, 0.0)
    for k in range(n + 1):
        ctx = cost.layout.pack(
            path_point=(points[k, 0], points[k, 1], headings[k]),
            goal=goal,
            humans=context.humans[k],
        )
        u = plan.inputs[k] if k < n else np.zeros(2)
        for name, value in cost.term_breakdown(plan.states[k], u, ctx, behavior.params).items():
            totals[name] += value
    return totals


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory):
    from heyrobot import Navigator, scenarios

    path = tmp_path_factory.mktemp("terms") / "run.rrd"
    tee = Tee(RerunRecorder(save=path))
    robot = scenarios.make("corridor", seed=2, length=14.0, path_length=10.0, humans=3)
    with Navigator(robot, seed=2, recorder=tee) as nav:
        nav.schedule("Drive carefully.", at=0.5)  # re-weights: the weights blend
        episode = nav.run(max_time=3.0)
    return episode, tee.frames, path, tee.inner


def test_every_term_has_one_finite_value_per_planned_tick(recorded) -> None:
    episode, frames, path, recorder = recorded
    chunks = read_rrd(path)
    assert recorder.errors == 0 and recorder.dropped == 0
    names = set(frames[0].behavior.weights)
    assert {"contour", "velocity"} <= names
    assert all(set(f.behavior.weights) == names for f in frames)  # one structure throughout
    planned = [f.record.index for f in frames if f.context is not None]
    assert len(planned) == len(episode.ticks) > 20
    assert "/timeseries/cost" in chunks
    for name in names:
        for kind in ("value", "weighted", "weight"):
            logged = series(chunks, f"{name} {kind}")
            assert sorted(logged) == planned, (name, kind)
            assert all(math.isfinite(v) for v in logged.values()), (name, kind)


def test_term_values_equal_an_evaluation_on_the_plan_and_sum_to_the_objective(recorded) -> None:
    _, frames, path, _ = recorded
    chunks = read_rrd(path)

    names = frames[0].behavior.weights
    values = {name: series(chunks, f"{name} value") for name in names}
    weighted = {name: series(chunks, f"{name} weighted") for name in names}
    weights = {name: series(chunks, f"{name} weight") for name in names}
    blended = [f for f in frames if f.record.blending]
    assert blended, "the query's weights should blend"
    checked = [frames[0], blended[len(blended) // 2], frames[-1]]
    for frame in checked:
        seq = frame.record.index  # the recorder's tick sequence (no reset in this run)
        expected = terms_by_hand(frame)
        for name in names:
            assert values[name][seq] == pytest.approx(expected[name], rel=1e-6, abs=1e-9)
            w = frame.weights[name]
            assert weights[name][seq] == pytest.approx(w)
            assert weighted[name][seq] == pytest.approx(w * expected[name], rel=1e-6, abs=1e-9)
    optimal = [f for f in frames if f.plan.status == "optimal"]
    assert len(optimal) > len(frames) // 2
    for frame in optimal:
        seq = frame.record.index
        total = sum(weighted[name][seq] for name in names)
        assert total == pytest.approx(frame.plan.cost, rel=1e-6)  # the solver's objective


def test_a_brake_without_a_state_logs_no_terms_and_no_error(recorded, tmp_path: Path) -> None:
    _, frames, _, _ = recorded
    good = frames[5]
    states = np.array(good.plan.states, dtype=float)
    states[:, :3] = np.nan  # what a brake from an unknown pose plans
    brake = dataclasses.replace(
        good,
        plan=dataclasses.replace(
            good.plan, states=states, status="brake", progress=np.full(len(states), np.nan)
        ),
    )
    evaluator = PlanTermEvaluator()
    assert evaluator.evaluate(brake.plan, brake.behavior, brake.context) is None
    assert evaluator.evaluate(good.plan, good.behavior, None) is None  # did not plan
    assert evaluator.evaluate(good.plan, good.behavior, good.context) is not None
    target = tmp_path / "brake.rrd"
    recorder = RerunRecorder(save=target)
    for frame in (good, brake, frames[6]):
        recorder.tick(frame)
    recorder.close()
    assert recorder.errors == 0 and recorder.logged_ticks == 3
    chunks = read_rrd(target)
    assert sorted(series(chunks, "contour value")) == [0, 2]  # NaN on the brake
    assert sorted(series(chunks, "contour weight")) == [0, 1, 2]
    assert sorted(rows(chunks["/timeseries/robot"], "tick")) == [0, 1, 2]


def test_the_compiled_cost_is_built_once_per_structure(recorded) -> None:
    _, frames, _, _ = recorded
    evaluator = PlanTermEvaluator()
    first = evaluator.compiled(frames[0].behavior)
    assert first is not None
    for frame in frames:
        assert evaluator.evaluate(frame.plan, frame.behavior, frame.context) is not None
        assert evaluator.compiled(frame.behavior) is first  # blended behaviours included
