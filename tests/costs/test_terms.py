"""Library terms against the paper's formulas, on hand-computed values."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from heyrobot.costs import (
    TEMPLATE_NAMES,
    Behavior,
    CostLimits,
    CostSpec,
    compile_cost,
    library_term,
    library_terms,
    reference_spec,
    reference_specs,
    template_term,
)
from heyrobot.costs._library import INVERSE_DISTANCE_EPS
from heyrobot.errors import CostSpecError


def _all_terms_spec() -> CostSpec:
    return CostSpec(
        terms=tuple(template_term(term.template) for term in library_terms()),
        params=(),
    )


def test_library_lists_every_template_in_order() -> None:
    assert tuple(term.template for term in library_terms()) == TEMPLATE_NAMES
    assert library_term("velocity").params == ("v_ref",)
    assert library_term("safe_distance").params == ("d_safe",)
    with pytest.raises(CostSpecError, match="unknown template 'speed'"):
        library_term("speed")


def test_every_template_matches_hand_computed_values(point) -> None:
    compiled = compile_cost(_all_terms_spec())
    ctx = compiled.layout.pack(path_point=point.path_point, goal=point.goal, humans=point.humans)
    values = compiled.term_breakdown(point.x, point.u, ctx, {"v_ref": 2.5, "d_safe": 1.5})
    # contour: sin(pi/4)(1-2) - cos(pi/4)(2-1) = -sqrt(2)  -> 2
    assert values["contour"] == pytest.approx(2.0, abs=1e-12)
    # lag: cos(pi/4)(1-2) + sin(pi/4)(2-1) = 0
    assert values["lag"] == pytest.approx(0.0, abs=1e-12)
    assert values["goal"] == pytest.approx(25.0)  # 3^2 + 4^2
    assert values["velocity"] == pytest.approx(1.0)  # (1.5 - 2.5)^2
    assert values["acceleration"] == pytest.approx(0.16)
    assert values["angular_velocity"] == pytest.approx(0.04)
    assert values["closest_human_distance"] == pytest.approx(1.0)  # human (2, 2)
    assert values["inverse_human_distance"] == pytest.approx(1.0 / (1.0 + INVERSE_DISTANCE_EPS))
    # safe distance 1.5 m of free space; closest human 1 m centre to centre, so the gap is
    # 1 - 0.6 = 0.4 m: ((1.5 - 0.4) / 0.3)^2 (distance smoothed by 1e-6 m^2); the other is 3 m
    # away (gap 2.4 m, no shortfall); times 1 + v^2 at v = 1.5 m/s
    assert values["safe_distance"] == pytest.approx((1 + 1.5**2) * (1.1 / 0.3) ** 2, abs=1e-4)
    far = compiled.term_breakdown(point.x, point.u, ctx, {"d_safe": 0.4})
    assert far["safe_distance"] == 0.0


def test_safe_distance_penalises_only_when_closer_than_d_safe() -> None:
    compiled = compile_cost(reference_spec("sd"))
    # d_safe is free space: centre distance minus robot and human radii (0.6 m).
    for distance, gap_short in [(1.1, 0.5), (1.5, 0.1), (1.6, 0.0), (1.8, 0.0), (5.0, 0.0)]:
        ctx = compiled.layout.pack(goal=(0.0, 0.0), humans=[[distance, 0.0]])
        value = compiled.term_breakdown([0, 0, 0, 0], [0, 0], ctx, {"d_safe": 1.0})
        expected = (gap_short / 0.3) ** 2
        assert value["safe_distance"] == pytest.approx(expected, abs=1e-4), distance


def test_safe_distance_counts_every_person_closer_than_d_safe() -> None:
    # Two people 1.2 m from the robot (gap 0.6 m), one on each side, and a third at 1.4 m
    # (gap 0.8 m): each shortfall of d_safe = 1.0 m counts, ((1 - 0.6) / 0.3)^2 twice and
    # ((1 - 0.8) / 0.3)^2 once; the closest person's alone would give the first only. A
    # parked (inactive) slot and a person beyond d_safe add nothing.
    compiled = compile_cost(reference_spec("sd"))
    layout = compiled.layout
    people = [[0.0, 1.2], [0.0, -1.2], [1.4, 0.0], [0.0, 0.3], [9.0, 0.0]]
    ctx = layout.pack(goal=(0.0, 0.0), humans=people)
    ctx[layout.index("human_active_3")] = 0.0
    expected = 2 * (0.4 / 0.3) ** 2 + (0.2 / 0.3) ** 2
    value = compiled.term_breakdown([0, 0, 0, 0], [0, 0], ctx, {"d_safe": 1.0})
    assert value["safe_distance"] == pytest.approx(expected, abs=1e-4)
    # At 2 m/s the same shortfalls cost 1 + 2^2 = 5 times as much.
    fast = compiled.term_breakdown([0, 0, 0, 2.0], [0, 0], ctx, {"d_safe": 1.0})
    assert fast["safe_distance"] == pytest.approx(5 * expected, abs=1e-4)


def test_closest_human_picks_the_nearest_active_slot(point) -> None:
    compiled = compile_cost(reference_spec("hf"))
    layout = compiled.layout
    # A farther human first, nearer second, and a parked (inactive) slot that is "closer".
    ctx = layout.pack(humans=[[1.0, 5.0], [2.0, 2.0]])
    assert compiled.term_breakdown(point.x, point.u, ctx)["closest_human_distance"] == (
        pytest.approx(1.0)
    )
    ctx[layout.index("human_active_1")] = 0.0
    assert compiled.term_breakdown(point.x, point.u, ctx)["closest_human_distance"] == (
        pytest.approx(9.0)
    )


def test_no_active_human_gives_a_constant_without_pull() -> None:
    limits = CostLimits()
    compiled = compile_cost(reference_spec("hf"), limits=limits)
    ctx = compiled.layout.pack()
    x = ca.SX.sym("x", 4)
    u = ca.SX.sym("u", 2)
    w = np.ones(len(compiled.term_names))
    p = compiled.param_vector()
    values = compiled.term_values(x, u, ctx, w, p)
    grad = ca.Function("g", [x, u], [ca.gradient(values[0], ca.vertcat(x, u))])
    assert np.allclose(np.asarray(grad([3, -4, 0, 1], [0, 0])), 0.0)
    value = compiled.term_breakdown([3, -4, 0, 1], [0, 0], ctx)["closest_human_distance"]
    assert value == pytest.approx(limits.absent_human_distance**2)


def test_inverse_human_distance_is_the_papers_j_hmax() -> None:
    compiled = compile_cost(reference_spec("hmax"))
    for d in (0.5, 1.0, 3.0):
        ctx = compiled.layout.pack(humans=[[0.0, d]])
        value = compiled.term_breakdown([0, 0, 0, 0], [0, 0], ctx)["inverse_human_distance"]
        assert value == pytest.approx(1.0 / (d * d + INVERSE_DISTANCE_EPS))


def test_contour_and_lag_split_the_error_along_the_path() -> None:
    compiled = compile_cost(reference_spec("path"))
    # Path along +x through the origin: a robot at (3, -2) is 2 m beside and 3 m ahead.
    ctx = compiled.layout.pack(path_point=(0.0, 0.0, 0.0))
    values = compiled.term_breakdown([3, -2, 0, 0], [0, 0], ctx)
    assert values["contour"] == pytest.approx(4.0)
    assert values["lag"] == pytest.approx(9.0)
    # Rotating the path by 90 degrees swaps the roles.
    ctx = compiled.layout.pack(path_point=(0.0, 0.0, math.pi / 2))
    values = compiled.term_breakdown([3, -2, 0, 0], [0, 0], ctx)
    assert values["contour"] == pytest.approx(9.0)
    assert values["lag"] == pytest.approx(4.0)


def test_stage_cost_is_the_rating_weighted_sum(point) -> None:
    behavior = Behavior.default("path").with_ratings({"contour": 10, "lag": 0})
    # ratings 10, 0, 5, 5, 5: mean 5 -> weights 2, 0, 1, 1, 1
    assert behavior.weights == {
        "contour": 2.0,
        "lag": 0.0,
        "velocity": 1.0,
        "acceleration": 1.0,
        "angular_velocity": 1.0,
    }
    compiled = compile_cost(behavior.spec)
    ctx = compiled.layout.pack(path_point=point.path_point)
    cost = compiled.evaluate(point.x, point.u, ctx, behavior.weights, behavior.params)
    # contour 2.0, lag 0.0, velocity 1.0, acceleration 0.4**2, angular velocity 0.2**2
    assert cost == pytest.approx(2 * 2.0 + 0.0 + 1.0 + 0.16 + 0.04)


def test_reference_specs_are_the_papers_costs() -> None:
    specs = reference_specs()
    assert set(specs) == {"path", "goal", "hf", "hmax", "sd"}
    expected = {
        "path": ("contour", "lag", "velocity", "acceleration", "angular_velocity"),
        "goal": ("goal", "velocity", "acceleration", "angular_velocity"),
        "hf": ("closest_human_distance", "velocity", "acceleration", "angular_velocity"),
        "hmax": ("inverse_human_distance", "velocity", "acceleration", "angular_velocity"),
        "sd": ("safe_distance", "goal", "velocity", "acceleration", "angular_velocity"),
    }
    for name, spec in specs.items():
        compiled = compile_cost(spec)
        assert compiled.term_names == expected[name]
    assert compile_cost(specs["sd"]).param_names == ("v_ref", "d_safe")
    assert reference_spec("sd", d_safe=2.0).param("d_safe").value == 2.0
    assert reference_spec("sd", d_safe=99.0).param("d_safe").value == 3.0  # clamped
    with pytest.raises(CostSpecError, match="unknown reference cost"):
        reference_spec("dance")


def _gradient(compiled, x, u, ctx, params=None):
    xs = ca.SX.sym("x", 4)
    us = ca.SX.sym("u", 2)
    values = compiled.term_values(
        xs, us, ctx, np.ones(len(compiled.term_names)), compiled.param_vector(params)
    )
    jac = ca.Function("j", [xs, us], [ca.jacobian(values, ca.vertcat(xs, us))])
    rows = np.asarray(jac(x, u))
    return {name: rows[i] for i, name in enumerate(compiled.term_names)}


def test_gradients_match_the_analytic_derivatives(point) -> None:
    compiled = compile_cost(_all_terms_spec())
    ctx = compiled.layout.pack(path_point=point.path_point, goal=point.goal, humans=point.humans)
    grads = _gradient(compiled, point.x, point.u, ctx, {"v_ref": 2.5, "d_safe": 1.5})
    px, py, h = point.path_point
    x, y, _, v = point.x
    a, omega = point.u
    e_c = np.sin(h) * (x - px) - np.cos(h) * (y - py)
    np.testing.assert_allclose(
        grads["contour"], [2 * e_c * np.sin(h), -2 * e_c * np.cos(h), 0, 0, 0, 0], atol=1e-12
    )
    gx, gy = point.goal
    np.testing.assert_allclose(grads["goal"], [-2 * (gx - x), -2 * (gy - y), 0, 0, 0, 0])
    np.testing.assert_allclose(grads["velocity"], [0, 0, 0, 2 * (v - 2.5), 0, 0])
    np.testing.assert_allclose(grads["acceleration"], [0, 0, 0, 0, 2 * a, 0])
    np.testing.assert_allclose(grads["angular_velocity"], [0, 0, 0, 0, 0, 2 * omega])
    hx, hy = point.humans[0]  # the closest human, 1 m away along +x
    np.testing.assert_allclose(
        grads["closest_human_distance"], [-2 * (hx - x), -2 * (hy - y), 0, 0, 0, 0]
    )
    d2 = (hx - x) ** 2 + (hy - y) ** 2
    factor = 1.0 / (d2 + INVERSE_DISTANCE_EPS) ** 2
    np.testing.assert_allclose(
        grads["inverse_human_distance"], [2 * (hx - x) * factor, 2 * (hy - y) * factor, 0, 0, 0, 0]
    )
    # safe distance: gap g = d - 0.6; d/dx ((d_safe - g) / s)^2 = -2 (d_safe - g) / s^2 dd/dx
    d = np.sqrt(d2)
    gap, s2 = d - 0.6, 0.3**2
    # times 1 + v^2, plus d/dv: 2 v ((d_safe - g) / s)^2
    short = (1.5 - gap) ** 2 / s2
    expected = (
        (1 + v**2) * (-2 * (1.5 - gap) / s2) * np.array([(x - hx) / d, (y - hy) / d, 0, 0, 0, 0])
    )
    expected[3] = 2 * v * short
    np.testing.assert_allclose(grads["safe_distance"], expected, rtol=1e-5, atol=1e-5)


@settings(max_examples=40, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(-20, 20), st.floats(-20, 20), st.booleans()), min_size=6, max_size=6
    ),
    st.floats(-10, 10),
    st.floats(-10, 10),
)
def test_closest_human_is_the_nearest_active_one(
    slots: list[tuple[float, float, bool]], rx: float, ry: float
) -> None:
    compiled = _HF
    layout = compiled.layout
    ctx = layout.pack()
    for i, (hx, hy, active) in enumerate(slots):
        ctx[layout.index(f"human_x_{i}")] = hx
        ctx[layout.index(f"human_y_{i}")] = hy
        ctx[layout.index(f"human_active_{i}")] = float(active)
    value = compiled.term_breakdown([rx, ry, 0, 0], [0, 0], ctx)["closest_human_distance"]
    d2 = [(hx - rx) ** 2 + (hy - ry) ** 2 for hx, hy, active in slots if active]
    expected = min(d2) if d2 else CostLimits().absent_human_distance ** 2
    assert value == pytest.approx(expected, rel=1e-12, abs=1e-12)


_HF = compile_cost(reference_spec("hf"))


def test_the_registry_is_the_one_source_of_each_template() -> None:
    # Each template carries its formula, role and the symbols it uses; the router reads the
    # role from here, the compiler and to_source the formula.
    from heyrobot.assistants import guess_route  # noqa: F401 - the router imports the registry
    from heyrobot.costs import template_role

    for term in library_terms():
        assert template_role(term.template) == term.role
        assert term.symbols and set(term.params) <= set(term.symbols)
        assert library_term(term.template).formula == term.formula
    assert template_role("no_such_template") is None
    assert library_term("safe_distance").role == "safe"
    assert "d_safe" in library_term("safe_distance").symbols


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-4, 4), st.floats(-4, 4), st.booleans()), min_size=6, max_size=6),
    st.floats(-0.5, 3.0),
    st.floats(0.0, 3.0),
    st.permutations(range(6)),
)
def test_safe_distance_is_the_sum_over_active_people_in_any_slot_order(
    slots: list[tuple[float, float, bool]], v: float, d_safe: float, order: list[int]
) -> None:
    # Robot at the origin; each active person closer than d_safe (free space: centre
    # distance minus 0.6 m) adds ((d_safe - gap) / 0.3)^2, the sum times 1 + v^2, whatever
    # slot a person is in.
    compiled = compile_cost(reference_spec("sd"))
    layout = compiled.layout

    def value(slot_order: list[int]) -> float:
        people = [slots[i] for i in slot_order]
        ctx = layout.pack(goal=(0.0, 0.0), humans=[[px, py] for px, py, _ in people])
        for i, (_, _, active) in enumerate(people):
            ctx[layout.index(f"human_active_{i}")] = 1.0 if active else 0.0
        breakdown = compiled.term_breakdown([0, 0, 0, v], [0, 0], ctx, {"d_safe": d_safe})
        return float(breakdown["safe_distance"])

    expected = 0.0
    for px, py, active in slots:
        gap = float(np.sqrt(px * px + py * py + 1e-6)) - 0.6
        if active and gap < d_safe:
            expected += ((d_safe - gap) / 0.3) ** 2
    expected *= 1 + v * v
    assert value(list(range(6))) == pytest.approx(expected, rel=1e-9, abs=1e-9)
    assert value(order) == pytest.approx(expected, rel=1e-9, abs=1e-9)
