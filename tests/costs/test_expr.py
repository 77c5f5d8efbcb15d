"""The allowlisted expression compiler: accepted language, hostile input, messages, speed."""

from __future__ import annotations

import time
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from heyrobot.costs import compile_expression
from heyrobot.costs._expr import (
    MAX_DEPTH,
    MAX_SOURCE_LENGTH,
    canonical_expression,
    expression_names,
)
from heyrobot.errors import CostSpecError

NAMES = ("x", "y", "theta", "v", "a", "omega")


@pytest.fixture
def sx() -> dict[str, ca.SX]:
    return {name: ca.SX.sym(name) for name in NAMES}


def _value(expr: ca.SX, symbols: dict[str, ca.SX], **values: float) -> float:
    keys = list(symbols)
    fn = ca.Function("f", [symbols[k] for k in keys], [expr])
    return float(fn(*[values.get(k, 0.0) for k in keys]))


ACCEPTED = [
    ("x + y * 2 - v / 4", {"x": 1.0, "y": 2.0, "v": 8.0}, 3.0),
    ("-x + +y", {"x": 1.0, "y": 3.0}, 2.0),
    ("x**2 + y**-1 + v**0.5", {"x": 3.0, "y": 2.0, "v": 4.0}, 9.0 + 0.5 + 2.0),
    ("x ** -2", {"x": 2.0}, 0.25),
    ("(x - 1)**4", {"x": 3.0}, 16.0),
    ("sqrt(x) + exp(0) + log(y)", {"x": 9.0, "y": 1.0}, 4.0),
    ("tanh(0) + sin(0) + cos(0)", {"x": 0.0}, 1.0),
    ("atan2(y, x)", {"x": 0.0, "y": 1.0}, np.pi / 2),
    ("fabs(x) + fmin(x, y) + fmax(x, y)", {"x": -2.0, "y": 1.0}, 2.0 - 2.0 + 1.0),
    ("if_else(x < y, 1, 2)", {"x": 0.0, "y": 1.0}, 1.0),
    ("if_else(x >= y, 1, 2)", {"x": 0.0, "y": 1.0}, 2.0),
    ("if_else(0 < x < 2, 1, 2)", {"x": 1.0}, 1.0),
    ("if_else(0 < x < 2, 1, 2)", {"x": 3.0}, 2.0),
    ("if_else(x > 0 and y > 0 or v > 5, 1, 0)", {"x": 1.0, "y": -1.0, "v": 6.0}, 1.0),
    ("if_else(not x > 0, 1, 0)", {"x": -1.0}, 1.0),
    ("if_else(x, 3, 4)", {"x": 1.0}, 3.0),
    ("if_else(x < 1, if_else(y < 1, 1, 2), 3)", {"x": 0.0, "y": 5.0}, 2.0),
    ("1_000 * x", {"x": 1.0}, 1000.0),
    ("(x\n + y)  # a comment", {"x": 1.0, "y": 1.0}, 2.0),
    ("x\r\n", {"x": 4.0}, 4.0),
    ("   x + 1", {"x": 1.0}, 2.0),  # leading indentation
    ("x\n  + y\n  * 2", {"x": 1.0, "y": 2.0}, 5.0),  # line breaks outside brackets
]


@pytest.mark.parametrize(("source", "values", "expected"), ACCEPTED)
def test_accepted_expressions_compute_the_right_value(
    sx: dict[str, ca.SX], source: str, values: dict[str, float], expected: float
) -> None:
    expr = compile_expression(source, sx)
    assert isinstance(expr, ca.SX)
    assert _value(expr, sx, **values) == pytest.approx(expected)


def test_mx_symbols_give_mx(sx: dict[str, ca.SX]) -> None:
    mx = {name: ca.MX.sym(name) for name in NAMES}
    expr = compile_expression("if_else(x < y, sqrt(x**2 + 1), fmax(v, 0)) + x**-2", mx)
    assert isinstance(expr, ca.MX)
    fn = ca.Function("f", [mx["x"], mx["y"], mx["v"]], [expr])
    assert float(fn(0.5, 1.0, 0.0)) == pytest.approx(np.sqrt(1.25) + 4.0)
    with pytest.raises(CostSpecError, match="all casadi SX or all casadi MX"):
        compile_expression("x", {"x": ca.SX.sym("x"), "y": ca.MX.sym("y")})
    with pytest.raises(CostSpecError, match="must be a casadi SX or MX"):
        compile_expression("x", {"x": 1.0})


def test_a_non_scalar_result_is_rejected() -> None:
    with pytest.raises(CostSpecError, match="not a scalar"):
        compile_expression("x * 2", {"x": ca.SX.sym("x", 3)})


# (source, a piece of the expected message)
REJECTED = [
    ("9**9**9", "the exponent '9**9' at line 1, column 4"),
    ("x**x", "exponent must be a number literal"),
    ("x**5", "magnitude at most 4"),
    ("x**(1/2)", "the exponent '1/2'"),
    ("2**-9", "magnitude at most 4"),
    ("(" * 10_000 + "x" + ")" * 10_000, "characters long"),
    ("(" * (MAX_DEPTH + 1) + "x" + ")" * (MAX_DEPTH + 1), "nested more than"),
    ("-" * 900 + "x", "nested more than"),
    ("x" + "+x" * 400, "nested more than"),
    ("x" * (MAX_SOURCE_LENGTH + 1), "characters long"),
    ("1e400", "the number '1e400' at line 1, column 1"),
    ("-1e400", "must be finite"),
    ("9" * 400, "must be finite with magnitude at most"),
    ("1e10 * x", "magnitude at most"),
    ("nan", "unknown name 'nan' at line 1, column 1"),
    ("inf * x", "unknown name 'inf'"),
    ("x\x00", "character '\\x00' at line 1, column 2"),
    ("ｘ", "character"),
    ("x + \u00e9", "character '\u00e9' at line 1, column 5"),
    ("\ufeffx", "character"),
    ("__import__('os').system('touch pwned')", "calling \"__import__('os').system\""),
    ("__import__('os')", "the function '__import__'"),
    ("x.real", "the attribute access 'x.real'"),
    ("sqrt.__class__", "attribute access"),
    ("().__class__.__bases__", "attribute access"),
    ("x[0]", "the indexing 'x[0]'"),
    ("'abc'", "the string"),
    ("b'abc'", "the string"),
    ("f'{x}'", "f-string"),
    ("lambda: 1", "the lambda"),
    ("(lambda: 1)()", "calling"),
    ("[i for i in x]", "comprehension"),
    ("(i for i in x)", "generator expression"),
    ("{1: 2}", "the dict"),
    ("(x, y)", "the tuple"),
    ("[x]", "the list"),
    ("{x}", "the set"),
    ("sqrt(*x)", "the starred argument"),
    ("sqrt(x=1)", "keyword arguments in 'sqrt(x=1)'"),
    ("sqrt(**x)", "keyword arguments"),
    ("x if y else v", "write if_else(c, a, b)"),
    ("x and y", "'and'/'or' outside the condition"),
    ("x < y", "comparison outside the condition"),
    ("not x", "'not'"),
    ("if_else(x == y, 1, 2)", "only < <= > >= are allowed"),
    ("if_else(x != y, 1, 2)", "only < <= > >="),
    ("if_else(x is y, 1, 2)", "only < <= > >="),
    ("if_else(x in y, 1, 2)", "only < <= > >="),
    ("if_else(x, y)", "if_else takes exactly 3 argument(s), got 2"),
    ("sqrt()", "sqrt takes exactly 1"),
    ("atan2(x)", "atan2 takes exactly 2"),
    ("(x := 1)", "assignment expression"),
    ("x) + (y", "the bracket ')' at line 1, column 2 closes nothing"),
    ("  x +\n  y.imag", "the attribute access 'y.imag' at line 2, column 3"),
    ("   lambda: 1", "the lambda 'lambda: 1' at line 1, column 4"),
    ("x; y", "syntax error near '; y' at line 1, column 2"),
    ("import os", "syntax error"),
    ("x = 1", "syntax error"),
    ("def f(): pass", "syntax error"),
    ("", "empty"),
    ("   \n ", "empty"),
    ("1j", "only int and float"),
    ("True", "not numbers"),
    ("None", "not numbers"),
    ("...", "only int and float"),
    ("x % 2", "the operator '%'"),
    ("x // 2", "the operator '//'"),
    ("x @ y", "the operator '@'"),
    ("x ^ y", "the operator '^'"),
    ("x | y", "the operator '|'"),
    ("x << y", "the operator '<<'"),
    ("~x", "bitwise"),
    ("abs(x)", "use fabs"),
    ("pow(x, 2)", "the function 'pow'"),
    ("eval('1')", "the function 'eval'"),
    ("exec('1')", "the function 'exec'"),
    ("compile('1', '', 'eval')", "the function 'compile'"),
    ("open('f')", "the function 'open'"),
    ("globals()", "the function 'globals'"),
    ("getattr(x, 'y')", "the function 'getattr'"),
    ("sqrt", "call it with arguments"),
    ("await x", "await"),
    ("(yield)", "yield"),
    ("1 / 0", "its divisor '0' is always 0, so the result is infinite"),
    ("0 / 0 * x", "the division '0 / 0' at line 1, column 1 is not allowed: it is 0/0"),
    ("log(-1)", "value is always NaN (not a number"),
    ("sqrt(-1)", "value is always NaN (not a number"),
    ("log(0)", "value is always -infinity"),
    ("x\ty", "syntax error"),
    ("1and x", "the number '1' at line 1, column 1 is directly followed by 'a'"),
    ("if_else(x<1or y>2, 1, 2)", "directly followed by 'o'"),
    ("x \\ + 1", "the backslash at line 1, column 3"),
    ("'\\N{DIGIT ONE}'", "backslash"),
    (b"x", "must be a string"),
    (None, "must be a string"),
    (42, "must be a string"),
]


@pytest.mark.filterwarnings("error")
@pytest.mark.parametrize(("source", "message"), REJECTED)
def test_hostile_and_broken_expressions_are_rejected_quickly(
    sx: dict[str, ca.SX], source: str, message: str
) -> None:
    start = time.perf_counter()
    with pytest.raises(CostSpecError) as info:
        compile_expression(source, sx)
    elapsed = time.perf_counter() - start
    assert message in str(info.value)
    assert elapsed < 1.0  # a hang guard, not a benchmark
    # The same input is also rejected by the symbol-free checks.
    needs_symbols = ("unknown name", "is always", "it is 0/0")
    if isinstance(source, str) and not any(marker in message for marker in needs_symbols):
        with pytest.raises(CostSpecError):
            expression_names(source)


def test_rejection_has_no_side_effect(
    sx: dict[str, ca.SX], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    before = dict(sx)
    attacks = [
        "__import__('os').system('touch pwned')",
        "open('pwned', 'w')",
        "[c for c in ().__class__.__base__.__subclasses__()]",
        "exec(\"open('pwned','w')\")",
        "__builtins__",
    ]
    for attack in attacks:
        with pytest.raises(CostSpecError):
            compile_expression(attack, sx)
    assert list(tmp_path.iterdir()) == []
    assert sx == before


def test_messages_give_line_and_column_of_the_piece(sx: dict[str, ca.SX]) -> None:
    with pytest.raises(CostSpecError, match=r"the attribute access 'y.imag' at line 2, column 5"):
        compile_expression("(x +\n    y.imag)", sx)
    with pytest.raises(CostSpecError, match=r"unknown name 'speed' at line 1, column 5"):
        compile_expression("x + speed", sx)


def test_unknown_name_lists_the_known_symbols(sx: dict[str, ca.SX]) -> None:
    with pytest.raises(CostSpecError, match=r"known symbols \(a, omega, theta, v, x, y\)"):
        compile_expression("z", sx)


def test_expression_names_and_canonical_form() -> None:
    assert expression_names("x + sqrt(y) * x + if_else(v < d_safe, 1, 0)") == (
        "x",
        "y",
        "v",
        "d_safe",
    )
    assert canonical_expression("(x  +\n y)**2  # comment") == "(x + y) ** 2"
    assert canonical_expression("x ** -2") == "x ** (-2)"


def test_no_eval_exec_or_compile_in_the_package() -> None:
    import heyrobot.costs as package

    root = Path(package.__file__).parent
    for path in root.glob("*.py"):
        text = path.read_text()
        for banned in ("eval(", "exec(", " compile(", "importlib", "pickle"):
            for line in text.splitlines():
                code = line.split("#")[0]
                assert banned not in code.replace("evalf(", "").replace("_compile(", ""), (
                    path.name,
                    line,
                )


@pytest.mark.parametrize(
    ("source", "says"),
    [
        # An unbracketed tuple parsed on the second try (indented, or broken over lines):
        # named as written, at its real column, never as the syntax class 'Tuple'.
        ("  x, y", "the tuple 'x, y' at line 1, column 3"),
        ("x,\n  y", "the tuple 'x, y' at line 1, column 1"),
        ("\n  x, y", "the tuple 'x, y' at line 2, column 3"),
        # 0/0 is not a number, not infinite; a divisor that is always 0 is named.
        ("(x - x) / (x - x)", "it is 0/0, which is not a number"),
        ("x / (y - y)", "its divisor 'y - y' is always 0"),
    ],
)
def test_messages_name_what_was_written(sx: dict[str, ca.SX], source: str, says: str) -> None:
    with pytest.raises(CostSpecError) as info:
        compile_expression(source, sx)
    message = str(info.value)
    assert says in message, message
    assert "Tuple" not in message and "column 0" not in message
    assert "inf" not in message.replace("infinite", "")


def test_a_term_that_is_nan_somewhere_is_not_called_infinite() -> None:
    from heyrobot.costs import Behavior, CostSpec, compile_cost

    spec = CostSpec.model_validate(
        {
            "terms": [{"name": "t", "template": None, "expr": "sqrt(v - 1)", "description": "d"}],
            "params": [],
        }
    )
    with pytest.raises(CostSpecError) as info:
        compile_cost(Behavior.from_spec(spec).spec, n_humans=1)
    assert "term 't' is not finite at" in str(info.value), info.value
    assert "its value there is NaN (not a number, as 0/0 is)" in str(info.value)
    assert "inf" not in str(info.value)


def test_sum_humans_over_the_table_slots_and_over_nobody(sx: dict[str, ca.SX]) -> None:
    # Two slots given in the table: the sum of 1 / human_dist over the active ones.
    names = ["human_active_0", "human_active_1", "human_dist_0", "human_dist_1"]
    table = {**sx, **{name: ca.SX.sym(name) for name in names}}
    expr = compile_expression("sum_humans(1 / human_dist) + v", table)
    both = {"human_active_0": 1.0, "human_active_1": 1.0, "human_dist_0": 2.0}
    assert _value(expr, table, v=1.0, human_dist_1=4.0, **both) == pytest.approx(1.75)
    one = {"human_active_0": 1.0, "human_active_1": 0.0, "human_dist_0": 2.0}
    assert _value(expr, table, v=1.0, human_dist_1=4.0, **one) == pytest.approx(1.5)
    # No slots at all: the sum is 0, and dividing by a per-person name is not "always 0".
    assert _value(compile_expression("sum_humans(1 / human_dist) + v", sx), sx, v=3.0) == 3.0
    with pytest.raises(CostSpecError, match="unknown name 'speed'"):
        compile_expression("sum_humans(speed * human_dist)", sx)
