"""compile_cost: normalisation, semantic validation, vectors and the context layout."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from heyrobot.costs import (
    ContextLayout,
    CostLimits,
    CostSpec,
    ParamSpec,
    TermSpec,
    compile_cost,
    custom_term,
    normalize_spec,
    reference_spec,
    template_term,
)
from heyrobot.dynamics import UnicycleLimits
from heyrobot.errors import ConfigError, CostSpecError


def _spec(*terms: TermSpec, params: tuple[ParamSpec, ...] = ()) -> CostSpec:
    return CostSpec(terms=terms, params=params)


def _expr(name: str, expr: str) -> TermSpec:
    return TermSpec(name=name, template=None, expr=expr, description=f"{name} term")


def test_mandatory_terms_are_added_and_v_ref_declared() -> None:
    compiled = compile_cost(_spec(template_term("goal")))
    assert compiled.term_names == ("goal", "velocity", "acceleration", "angular_velocity")
    assert compiled.param_names == ("v_ref",)
    assert compiled.spec.param("v_ref").value == 2.5
    assert compiled.param_bounds == ((0.0, 3.0),)


def test_a_term_named_like_a_mandatory_template_must_use_it() -> None:
    with pytest.raises(CostSpecError, match="term 'velocity' must use the template 'velocity'"):
        compile_cost(_spec(template_term("goal"), _expr("velocity", "v**2")))
    # ... unless its expression is exactly the library formula
    compiled = compile_cost(_spec(_expr("velocity", "(v - v_ref) ** 2")))
    assert compiled.spec.term("velocity").template == "velocity"


def test_builtin_param_bounds_come_from_limits_not_from_the_spec() -> None:
    greedy = ParamSpec(name="v_ref", value=50.0, min=0, max=100, unit="m/s", description="fast")
    limits = CostLimits(v_ref=(0.0, 1.2))
    compiled = compile_cost(_spec(template_term("goal"), params=(greedy,)), limits=limits)
    assert compiled.param_bounds == ((0.0, 1.2),)
    assert compiled.spec.param("v_ref").value == 1.2
    assert np.array_equal(compiled.param_vector({"v_ref": 7.0}), [1.2])
    assert np.array_equal(compiled.param_vector({"v_ref": -1.0}), [0.0])


def test_custom_params_are_clamped_and_ordered() -> None:
    params = (
        ParamSpec(name="gain", value=9.0, min=0.0, max=2.0, unit="-", description="g"),
        ParamSpec(name="huge", value=1e9, min=-1e12, max=1e12, unit="-", description="h"),
    )
    spec = _spec(_expr("shaped", "gain * v**2 + 0 * huge * a**2"), params=params)
    compiled = compile_cost(spec)
    assert compiled.param_names == ("gain", "huge", "v_ref")
    assert compiled.spec.param("gain").value == 2.0
    assert compiled.param_bounds[1] == (-1e4, 1e4)
    assert np.array_equal(compiled.param_vector({"gain": 1.5}), [1.5, 1e4, 2.5])
    with pytest.raises(CostSpecError, match="unknown parameter"):
        compiled.param_vector({"gian": 1.0})


def test_rejections_name_the_term_and_the_reason() -> None:
    cases = [
        (_spec(template_term("goal"), template_term("goal")), "term names must be unique"),
        (_spec(_expr("t", "v * speed_gain")), "term 't': unknown name 'speed_gain'"),
        (_spec(_expr("t", "1 / (x - goal_x)")), "term 't' is not finite"),
        (_spec(_expr("t", "sqrt(goal_dx**2 + goal_dy**2)")), "gradient of term 't'"),
        (_spec(_expr("t", "-closest_human_dist_sq")), "term 't' is negative"),
        (_spec(_expr("t", "goal_x**2")), "does not depend on the robot state or inputs"),
        (_spec(_expr("t", "exp(30 * v)")), "term 't' reaches"),
        (_spec(_expr("t", "log(v)")), "term 't' is not finite"),
        (_spec(_expr("t", "v**0.5")), "gradient of term 't'"),
        (_spec(_expr("t", "v**2 * exp(human_x_0)")), "term 't' is not finite"),
    ]
    for spec, message in cases:
        with pytest.raises(CostSpecError, match=message):
            compile_cost(spec)


def test_param_names_may_not_shadow_symbols() -> None:
    for name in ("x", "goal_x", "closest_human_dist", "human_x_9", "sqrt", "contour_error"):
        param = ParamSpec(name=name, value=1, min=0, max=2, unit="-", description="")
        with pytest.raises(CostSpecError, match=f"parameter name '{name}' is"):
            compile_cost(_spec(template_term("goal"), params=(param,)))
    twice = ParamSpec(name="k", value=1, min=0, max=2, unit="-", description="")
    with pytest.raises(CostSpecError, match="declared twice"):
        compile_cost(_spec(template_term("goal"), params=(twice, twice)))


def test_too_many_terms() -> None:
    terms = tuple(_expr(f"t{i}", f"{i + 1} * v**2") for i in range(20))
    with pytest.raises(CostSpecError, match="more than the limit"):
        compile_cost(_spec(*terms))


def test_weight_vector_is_ordered_and_complete() -> None:
    compiled = compile_cost(reference_spec("goal"))
    weights = {"angular_velocity": 4.0, "goal": 1.0, "velocity": 2.0, "acceleration": 3.0}
    assert np.array_equal(compiled.weight_vector(weights), [1.0, 2.0, 3.0, 4.0])
    with pytest.raises(CostSpecError, match="missing: angular_velocity"):
        compiled.weight_vector({"goal": 1.0, "velocity": 2.0, "acceleration": 3.0})
    with pytest.raises(CostSpecError, match="non-negative"):
        compiled.weight_vector({**weights, "goal": -1.0})


def test_stage_cost_accepts_mx_symbols_as_in_opti() -> None:
    compiled = compile_cost(reference_spec("sd"))
    opti = ca.Opti()
    x = opti.variable(4)
    u = opti.variable(2)
    ctx = opti.parameter(compiled.layout.size)
    w = opti.parameter(len(compiled.term_names))
    p = opti.parameter(len(compiled.param_names))
    cost = compiled.stage_cost(x, u, ctx, w, p)
    assert cost.shape == (1, 1)
    assert isinstance(cost, ca.MX)


def test_context_layout_pack() -> None:
    layout = ContextLayout(n_humans=3)
    assert layout.names[:5] == ("path_x", "path_y", "path_heading", "goal_x", "goal_y")
    assert layout.size == 5 + 3 * 3 + 3  # + the followed person
    assert layout.names[-3:] == ("followed_x", "followed_y", "followed_active")
    ctx = layout.pack(path_point=(1, 2, 0.5), goal=(3, 4), humans=np.array([[5.0, 6.0]]))
    assert ctx[layout.index("followed_active")] == 0.0
    followed = layout.pack(humans=np.array([[5.0, 6.0]]), followed=(5.0, 6.0))
    assert followed[layout.index("followed_x")] == 5.0
    assert followed[layout.index("followed_active")] == 1.0
    assert ctx[layout.index("path_heading")] == 0.5
    assert ctx[layout.index("goal_y")] == 4.0
    assert ctx[layout.index("human_x_0")] == 5.0
    assert ctx[layout.index("human_active_0")] == 1.0
    assert ctx[layout.index("human_active_1")] == 0.0
    assert ctx[layout.index("human_x_2")] == layout.parked_position
    with pytest.raises(CostSpecError, match="pass the closest ones only"):
        layout.pack(humans=np.zeros((4, 2)))
    with pytest.raises(CostSpecError, match="shape"):
        layout.pack(humans=np.zeros((2, 3)))
    with pytest.raises(CostSpecError, match="no context entry"):
        layout.index("human_x_3")
    assert layout.pack(humans=[]).shape == (layout.size,)


def test_n_humans_changes_the_layout() -> None:
    compiled = compile_cost(reference_spec("hf"), n_humans=2)
    assert compiled.layout.size == 5 + 3 * 2 + 3  # path, goal, 2 slots, followed person
    compiled0 = compile_cost(reference_spec("hf"), n_humans=0)
    value = compiled0.term_breakdown([0, 0, 0, 0], [0, 0], compiled0.layout.pack())
    assert value["closest_human_distance"] == pytest.approx(400.0)


def test_cost_limits_from_unicycle() -> None:
    limits = CostLimits.from_unicycle(UnicycleLimits(v_max=1.5, omega_max=1.0))
    assert limits.v_ref == (0.0, 1.5)
    assert limits.angular_velocity == (-1.0, 1.0)
    with pytest.raises(ConfigError, match="unknown CostLimits field"):
        CostLimits.from_unicycle(UnicycleLimits(), colour="red")
    with pytest.raises(ConfigError, match="n_samples"):
        CostLimits(n_samples=10)


def test_normalize_is_idempotent() -> None:
    spec = _spec(custom_term("hug", "closest_human_dist_sq", "Stay close to the closest human."))
    once = normalize_spec(spec)
    assert normalize_spec(once) == once
    assert compile_cost(once).spec == once


def test_path_reference_derivatives_are_checked() -> None:
    # The MPC computes path_x/path_y/path_heading from its progress variable, so the cost must
    # be differentiable in them too.
    with pytest.raises(CostSpecError, match="gradient of term 't'.*path reference"):
        compile_cost(_spec(_expr("t", "v**2 * (1 + sqrt(fabs(path_heading)))")))


def test_a_spec_built_without_validation_is_revalidated() -> None:
    broken = CostSpec.model_construct(
        terms=(TermSpec.model_construct(name="Bad", template="goal", expr="x", description=3),),
        params=(),
    )
    with pytest.raises(CostSpecError, match="invalid cost specification"):
        compile_cost(broken)
    with pytest.raises(CostSpecError, match="expected a CostSpec"):
        compile_cost({"terms": [], "params": []})  # type: ignore[arg-type]
    with pytest.raises(CostSpecError, match="limits must be a CostLimits"):
        compile_cost(reference_spec("goal"), limits={"v_ref": (0, 1)})  # type: ignore[arg-type]
    with pytest.raises(CostSpecError, match="n_humans"):
        compile_cost(reference_spec("goal"), n_humans=-1)


def test_error_messages_point_at_the_sample() -> None:
    with pytest.raises(CostSpecError, match="robot exactly at the goal"):
        compile_cost(_spec(_expr("t", "1 / goal_dist_sq")))
    with pytest.raises(CostSpecError, match=r"parameters .*k=") as info:
        params = (ParamSpec(name="k", value=1, min=-50, max=50, unit="-", description=""),)
        compile_cost(_spec(_expr("t", "exp(k * v)"), params=params))
    assert "term 't'" in str(info.value)


def test_sum_humans_sums_an_expression_over_the_tracked_people() -> None:
    # keep_away: (2 - human_dist)^2 for each person within 2 m (centre to centre), summed.
    # People at 1 m and 1.5 m count (1 + 0.25), one at 3 m adds 0, an inactive one nothing.
    term = _expr("keep_away", "sum_humans(fmax(2 - human_dist, 0)**2)")
    compiled = compile_cost(_spec(term))
    layout = compiled.layout
    ctx = layout.pack(goal=(0.0, 0.0), humans=[[1.0, 0.0], [0.0, -1.5], [3.0, 0.0], [0.5, 0.0]])
    ctx[layout.index("human_active_3")] = 0.0
    value = compiled.term_breakdown([0, 0, 0, 0], [0, 0], ctx)["keep_away"]
    assert value == pytest.approx(1.0 + 0.25, abs=1e-5)
    # human_dx, human_dy and human_gap are each person's too (gap: minus both radii, 0.6 m).
    term = _expr("side", "sum_humans(human_dx**2 + human_dy**2 + 0 * human_gap)")
    compiled = compile_cost(_spec(term), n_humans=2)
    ctx = compiled.layout.pack(goal=(0.0, 0.0), humans=[[1.0, 2.0], [-3.0, 0.0]])
    value = compiled.term_breakdown([0, 0, 0, 0], [0, 0], ctx)["side"]
    assert value == pytest.approx(5.0 + 9.0)
    gap = compile_cost(_spec(_expr("gap", "sum_humans(human_gap**2)")), n_humans=1)
    ctx = gap.layout.pack(goal=(0, 0), humans=[[1.6, 0.0]])
    assert gap.term_breakdown([0, 0, 0, 0], [0, 0], ctx)["gap"] == pytest.approx(1.0, abs=1e-5)


def test_per_person_names_only_mean_something_inside_sum_humans() -> None:
    with pytest.raises(CostSpecError, match="human_gap stands for each person in turn"):
        compile_cost(_spec(_expr("near", "human_gap**2")))
    with pytest.raises(CostSpecError, match="cannot contain another sum_humans"):
        compile_cost(_spec(_expr("twice", "sum_humans(sum_humans(human_dist))")))
    with pytest.raises(CostSpecError, match="sum_humans takes exactly 1 argument"):
        compile_cost(_spec(_expr("pair", "sum_humans(human_dist, 1)")))
    # A parameter may not take a per-person name, nor one of a slot.
    for name in ("human_gap", "human_dist_0"):
        param = ParamSpec(name=name, value=1.0, min=0, max=2, unit="m", description="d")
        with pytest.raises(CostSpecError, match="choose another name"):
            compile_cost(_spec(_expr("t", "(v - 1)**2"), params=(param,)))
