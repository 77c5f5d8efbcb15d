"""Property tests: whatever comes in, the costs package answers with a cost or CostSpecError."""

from __future__ import annotations

import ast
import time
from typing import get_args

import casadi as ca
import numpy as np
import pytest
from hypothesis import HealthCheck, assume, event, example, given, settings
from hypothesis import strategies as st

from heyrobot.costs import (
    FUNCTIONS,
    TEMPLATE_NAMES,
    CompiledCost,
    CostSpec,
    ParamSpec,
    TemplateName,
    TermSpec,
    compile_cost,
    compile_expression,
    parse_source,
    weights_from_ratings,
)
from heyrobot.errors import CostSpecError

# The template names with their Literal type (TEMPLATE_NAMES is typed as plain strings).
TEMPLATES: tuple[TemplateName, ...] = get_args(TemplateName)
assert TEMPLATES == TEMPLATE_NAMES

SYMBOLS = (
    "x",
    "y",
    "theta",
    "v",
    "a",
    "omega",
    "goal_x",
    "goal_y",
    "path_x",
    "path_heading",
    "human_x_0",
    "human_active_1",
    "closest_human_dx",
    "closest_human_dist",
    "closest_human_dist_sq",
    "goal_dist",
    "contour_error",
    "k_gain",
)
SX = {name: ca.SX.sym(name) for name in SYMBOLS}

# ---------------------------------------------------------------------------------------
# Random text and random syntax trees.

TOKENS = st.sampled_from(
    [
        *SYMBOLS,
        *FUNCTIONS,
        "(",
        ")",
        ",",
        "+",
        "-",
        "*",
        "/",
        "**",
        "<",
        ">=",
        "==",
        " and ",
        " or ",
        " not ",
        ".",
        "[",
        "]",
        "'s'",
        "1",
        "0",
        "2.5",
        "1e400",
        "9",
        " if ",
        " else ",
        "lambda",
        ":",
        "__import__",
        "os",
        "\n",
        " ",
        "#",
        "*",
        "**",
        "=",
        ";",
        "nan",
        "inf",
        "é",
        "\x00",
        "{",
        "}",
        "@",
        "%",
        "~",
        "1j",
        "True",
        "...",
    ]
)


@pytest.mark.filterwarnings("error")  # the parser must not even warn
@settings(max_examples=300, deadline=None)
@given(st.one_of(st.text(max_size=200), st.lists(TOKENS, max_size=60).map("".join)))
def test_random_text_gives_an_expression_or_costspecerror(source: str) -> None:
    start = time.perf_counter()
    try:
        result = compile_expression(source, SX)
    except CostSpecError:
        pass
    else:
        assert isinstance(result, ca.SX) and result.shape == (1, 1)
    assert time.perf_counter() - start < 1.0


def _leaf() -> st.SearchStrategy[ast.expr]:
    return st.one_of(
        st.sampled_from([*SYMBOLS, "unknown", "nan", *FUNCTIONS]).map(
            lambda n: ast.Name(id=n, ctx=ast.Load())
        ),
        st.one_of(
            st.integers(-(10**12), 10**12),
            st.floats(allow_nan=True, allow_infinity=True),
            st.booleans(),
            st.none(),
            st.text(max_size=3),
            st.complex_numbers(max_magnitude=3),
        ).map(lambda value: ast.Constant(value=value)),
    )


BINOPS = [ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Pow, ast.Mod, ast.FloorDiv, ast.BitXor]
CMPOPS = [ast.Lt, ast.LtE, ast.Gt, ast.GtE, ast.Eq, ast.NotEq, ast.In, ast.Is]


def _extend(children: st.SearchStrategy[ast.expr]) -> st.SearchStrategy[ast.expr]:
    return st.one_of(
        st.builds(
            lambda op, left, right: ast.BinOp(left=left, op=op(), right=right),
            st.sampled_from(BINOPS),
            children,
            children,
        ),
        st.builds(
            lambda op, operand: ast.UnaryOp(op=op(), operand=operand),
            st.sampled_from([ast.USub, ast.UAdd, ast.Not, ast.Invert]),
            children,
        ),
        st.builds(
            lambda name, args: ast.Call(
                func=ast.Name(id=name, ctx=ast.Load()), args=args, keywords=[]
            ),
            st.sampled_from([*FUNCTIONS, "abs", "eval", "open"]),
            st.lists(children, max_size=4),
        ),
        st.builds(
            lambda ops, left, rest: ast.Compare(
                left=left, ops=[op() for op in ops], comparators=rest[: len(ops)] or [left]
            ),
            st.lists(st.sampled_from(CMPOPS), min_size=1, max_size=2),
            children,
            st.lists(children, min_size=2, max_size=2),
        ),
        st.builds(
            lambda values: ast.BoolOp(op=ast.And(), values=values),
            st.lists(children, min_size=2, max_size=3),
        ),
        st.builds(
            lambda body, test, orelse: ast.IfExp(test=test, body=body, orelse=orelse),
            children,
            children,
            children,
        ),
        st.builds(lambda value: ast.Attribute(value=value, attr="real", ctx=ast.Load()), children),
        st.builds(
            lambda value, index: ast.Subscript(value=value, slice=index, ctx=ast.Load()),
            children,
            children,
        ),
        st.builds(
            lambda elts: ast.Tuple(elts=elts, ctx=ast.Load()), st.lists(children, max_size=3)
        ),
    )


TREES = st.recursive(_leaf(), _extend, max_leaves=25)


@pytest.mark.filterwarnings("error")
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(TREES)
def test_random_syntax_trees_give_an_expression_or_costspecerror(tree: ast.expr) -> None:
    try:
        source = ast.unparse(ast.fix_missing_locations(ast.Expression(body=tree)))
    except Exception:  # some random trees cannot be rendered: not an input we can receive
        assume(False)
    before = dict(SX)
    start = time.perf_counter()
    try:
        result = compile_expression(source, SX)
    except CostSpecError as exc:
        assert str(exc)
        event("rejected")
    else:
        event("compiled")
        assert isinstance(result, ca.SX) and result.shape == (1, 1)
    assert time.perf_counter() - start < 1.0
    assert SX == before


# ---------------------------------------------------------------------------------------
# Random specifications made of library terms and allowlisted expressions.

SPEC_SYMBOLS = [name for name in SYMBOLS if name != "k_gain"]


def _expressions() -> st.SearchStrategy[str]:
    leaf = st.one_of(
        st.sampled_from([*SPEC_SYMBOLS, "k_gain"]),
        st.sampled_from(["0", "1", "0.5", "2", "3.0", "0.1"]),
    )

    def extend(child: st.SearchStrategy[str]) -> st.SearchStrategy[str]:
        return st.one_of(
            st.tuples(child, st.sampled_from(["+", "-", "*", "/"]), child).map(
                lambda t: f"({t[0]} {t[1]} {t[2]})"
            ),
            st.tuples(child, st.sampled_from(["2", "3", "4", "-1", "0.5"])).map(
                lambda t: f"({t[0]})**{t[1]}"
            ),
            st.tuples(
                st.sampled_from(["sqrt", "exp", "log", "tanh", "sin", "cos", "fabs"]), child
            ).map(lambda t: f"{t[0]}({t[1]})"),
            st.tuples(st.sampled_from(["atan2", "fmin", "fmax"]), child, child).map(
                lambda t: f"{t[0]}({t[1]}, {t[2]})"
            ),
            st.tuples(child, st.sampled_from(["<", ">="]), child, child, child).map(
                lambda t: f"if_else({t[0]} {t[1]} {t[2]}, {t[3]}, {t[4]})"
            ),
        )

    return st.recursive(leaf, extend, max_leaves=8)


@st.composite
def specs(draw: st.DrawFn) -> CostSpec:
    templates = draw(st.lists(st.sampled_from(TEMPLATES), max_size=4, unique=True))
    terms = [
        TermSpec(name=t, template=t, expr=None, description=f"the {t} template") for t in templates
    ]
    for i, expr in enumerate(draw(st.lists(_expressions(), max_size=3))):
        if draw(st.booleans()):
            expr = f"({expr})**2 + a**2"  # depends on the input and is non-negative
        terms.append(TermSpec(name=f"custom_{i}", template=None, expr=expr, description="random"))
    params = []
    if draw(st.booleans()):
        low = draw(st.floats(-5, 5))
        params.append(
            ParamSpec(
                name="k_gain",
                value=draw(st.floats(-10, 10)),
                min=low,
                max=low + draw(st.floats(0, 5)),
                unit="-",
                description="a gain",
            )
        )
    return CostSpec(terms=tuple(terms), params=tuple(params))


def _check_finite_at_samples(compiled: CompiledCost) -> None:
    sample = compiled.validation_sample()
    n = sample.x.shape[1]
    x = ca.SX.sym("x", 4)
    u = ca.SX.sym("u", 2)
    ctx = ca.SX.sym("ctx", compiled.layout.size)
    w = ca.SX.sym("w", len(compiled.term_names))
    p = ca.SX.sym("p", len(compiled.param_names))
    cost = compiled.stage_cost(x, u, ctx, w, p)
    z = ca.vertcat(x, u)
    hess, grad = ca.hessian(cost, z)
    fn = ca.Function("f", [x, u, ctx, w, p], [cost, grad, ca.vec(hess)]).map(n)
    weights = np.random.default_rng(1).uniform(0, 2, (len(compiled.term_names), n))
    for out in fn(sample.x, sample.u, sample.ctx, weights, sample.p):
        assert np.all(np.isfinite(np.asarray(out)))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(specs())
@example(  # a custom term that is exactly the acceleration formula: the template, renamed
    CostSpec(
        terms=(TermSpec(name="custom_0", template=None, expr="(a)**2", description="random"),),
        params=(),
    )
)
def test_random_specs_compile_to_finite_differentiable_costs_or_are_rejected(
    spec: CostSpec,
) -> None:
    try:
        compiled = compile_cost(spec, n_humans=3)
    except CostSpecError as exc:
        assert str(exc)
        event("rejected: " + str(exc).split(":")[0][:40])
        return
    event("compiled")
    # The mandatory templates are always there (a custom term that is exactly one of their
    # formulas, "(a)**2" say, becomes that template under its own name).
    templates = {term.template for term in compiled.spec.terms}
    assert templates >= {"velocity", "acceleration", "angular_velocity"}
    _check_finite_at_samples(compiled)
    # Rendering and reading back gives the same values.
    back = compile_cost(parse_source(compiled.spec.to_source(), keep_templates=False), n_humans=3)
    assert back.term_names == compiled.term_names
    assert back.spec.structure_key() == compiled.spec.structure_key()
    sample = compiled.validation_sample()
    ones = np.ones(len(compiled.term_names))
    for k in range(0, sample.x.shape[1], 7):
        args = (sample.x[:, k], sample.u[:, k], sample.ctx[:, k], ones, sample.p[:, k])
        a = np.asarray(compiled.term_values(*args))
        b = np.asarray(back.term_values(*args))
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9)


# ---------------------------------------------------------------------------------------
# Weight normalisation.

RATINGS = st.dictionaries(
    st.from_regex(r"[a-z]{1,8}", fullmatch=True), st.integers(0, 10), min_size=1, max_size=8
)


@settings(max_examples=200, deadline=None)
@given(RATINGS)
def test_weights_average_to_one_and_keep_proportions(ratings: dict[str, int]) -> None:
    if not any(ratings.values()):
        try:
            weights_from_ratings(ratings)
        except CostSpecError:
            return
        raise AssertionError("all-zero ratings must be rejected")
    weights = weights_from_ratings(ratings)
    assert set(weights) == set(ratings)
    assert (
        np.mean(list(weights.values())) == np.float64(1.0)
        or abs(np.mean(list(weights.values())) - 1.0) < 1e-12
    )
    for a in ratings:
        assert (weights[a] == 0.0) == (ratings[a] == 0)
        for b in ratings:
            if ratings[a] > ratings[b]:
                assert weights[a] > weights[b]
            if ratings[b]:
                assert abs(weights[a] / weights[b] - ratings[a] / ratings[b]) < 1e-12


@settings(max_examples=100, deadline=None)
@given(RATINGS, st.integers(2, 5))
def test_weights_do_not_change_when_all_ratings_scale(ratings: dict[str, int], k: int) -> None:
    small = {name: value % 3 for name, value in ratings.items()}
    assume(any(small.values()))
    scaled = {name: value * k for name, value in small.items()}
    a, b = weights_from_ratings(small), weights_from_ratings(scaled)
    assert all(abs(a[name] - b[name]) < 1e-12 for name in a)


@settings(max_examples=100, deadline=None)
@given(
    st.dictionaries(
        st.text(max_size=5),
        st.one_of(st.integers(), st.floats(), st.text(), st.booleans(), st.none()),
    )
)
def test_weights_from_arbitrary_input_raise_only_costspecerror(ratings: dict[str, object]) -> None:
    try:
        weights = weights_from_ratings(ratings)  # type: ignore[arg-type]
    except CostSpecError:
        return
    assert abs(np.mean(list(weights.values())) - 1.0) < 1e-12


@st.composite
def hostile_specs(draw: st.DrawFn) -> CostSpec:
    names = st.sampled_from(
        ["velocity", "goal", "t", "x", "sqrt", "w_t", "d_safe", "v_ref", "k_gain", "human_x_3"]
    )
    terms = []
    for _ in range(draw(st.integers(0, 5))):
        if draw(st.booleans()):
            terms.append(
                TermSpec(
                    name=draw(names).replace("w_", "w"),
                    template=draw(st.sampled_from(TEMPLATES)),
                    expr=None,
                    description="",
                )
            )
        else:
            expr = draw(
                st.one_of(st.lists(TOKENS, min_size=1, max_size=30).map("".join), _expressions())
            )
            if not expr.strip():
                expr = "x"
            terms.append(
                TermSpec(
                    name=draw(names).replace("w_", "w"), template=None, expr=expr, description=""
                )
            )
    params = []
    for _ in range(draw(st.integers(0, 3))):
        low = draw(st.floats(-1e12, 1e12))
        params.append(
            ParamSpec(
                name=draw(names).replace("w_", "w"),
                value=draw(st.floats(-1e12, 1e12)),
                min=low,
                max=low + draw(st.floats(0, 1e12)),
                unit="",
                description="",
            )
        )
    return CostSpec(terms=tuple(terms), params=tuple(params))


@pytest.mark.filterwarnings("error")
@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(hostile_specs(), st.integers(0, 7))
def test_hostile_specs_compile_or_raise_costspecerror(spec: CostSpec, n_humans: int) -> None:
    start = time.perf_counter()
    try:
        compiled = compile_cost(spec, n_humans=n_humans)
    except CostSpecError as exc:
        event("rejected")
        assert str(exc)
    else:
        event("compiled")
        _check_finite_at_samples(compiled)
        for low, high in compiled.param_bounds:
            assert -1e4 <= low <= high <= 1e4
    assert time.perf_counter() - start < 5.0  # a hang guard (a CasADi build), not a benchmark
