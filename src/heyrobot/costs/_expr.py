"""The expression language of custom cost terms: a tiny, allowlisted subset of Python.

A custom term is one expression in Python syntax. It is parsed with :func:`ast.parse`
(``mode="eval"``) and translated node by node into CasADi; nothing is ever evaluated by
Python. Anything outside the allowlist is rejected with a :class:`~heyrobot.errors.CostSpecError`
that names the offending piece and its position.

Allowed:

- int and float literals (not ``True``/``False``, not complex), finite, ``|c| <= 1e9``;
- names found in the symbol table;
- ``+ - * /``, unary ``-`` and ``+``;
- ``base ** e`` where ``e`` is a number literal (optionally signed) with ``|e| <= 4``;
- calls to the fixed function table :data:`FUNCTIONS` with positional arguments;
- comparisons ``< <= > >=`` (chains allowed), ``and``, ``or`` and ``not`` only inside the
  condition (first argument) of ``if_else``;
- ``sum_humans(e)``: the sum over the tracked people of ``e``, in which the per-person names
  :data:`PER_HUMAN_NAMES` (``human_gap``, ...) stand for each person in turn; it cannot be
  nested, and those names mean nothing outside it.
"""

from __future__ import annotations

import ast
import difflib
import functools
import math
import re
from collections.abc import Callable, Mapping
from typing import Any

import casadi as ca

from heyrobot._validate import is_number
from heyrobot.errors import CostSpecError

__all__ = [
    "FUNCTIONS",
    "MAX_DEPTH",
    "MAX_EXPONENT",
    "MAX_LITERAL",
    "MAX_NODES",
    "MAX_SOURCE_LENGTH",
    "PER_HUMAN_NAMES",
    "canonical_expression",
    "compile_expression",
    "expression_names",
]

MAX_SOURCE_LENGTH = 1000
"""Longest accepted expression source, in characters (checked before parsing)."""
MAX_NODES = 300
"""Largest accepted number of syntax-tree nodes."""
MAX_DEPTH = 40
"""Deepest accepted nesting of the syntax tree (and of brackets, checked before parsing)."""
MAX_EXPONENT = 4.0
"""Largest accepted magnitude of a constant exponent in ``base ** e``."""
MAX_LITERAL = 1e9
"""Largest accepted magnitude of a number literal."""

FUNCTIONS: Mapping[str, int] = {
    "sqrt": 1,
    "exp": 1,
    "log": 1,
    "tanh": 1,
    "sin": 1,
    "cos": 1,
    "atan2": 2,
    "fabs": 1,
    "fmin": 2,
    "fmax": 2,
    "if_else": 3,
    "sum_humans": 1,
}
"""The callable functions and their number of positional arguments."""

PER_HUMAN_NAMES: tuple[str, ...] = ("human_dx", "human_dy", "human_dist", "human_gap")
"""Names that stand for one person inside ``sum_humans(...)``: in the symbol table they are
``<name>_<i>`` for each human slot ``i`` (the slot's ``human_active_<i>`` decides whether it
counts)."""

_IMPLEMENTATIONS: Mapping[str, Callable[..., Any]] = {
    "sqrt": ca.sqrt,
    "exp": ca.exp,
    "log": ca.log,
    "tanh": ca.tanh,
    "sin": ca.sin,
    "cos": ca.cos,
    "atan2": ca.atan2,
    "fabs": ca.fabs,
    "fmin": ca.fmin,
    "fmax": ca.fmax,
}

_ALLOWED_HINT = (
    "write one expression using numbers, known symbols, + - * / , ** with a number exponent, "
    "and the functions " + ", ".join(FUNCTIONS)
)

_NODE_NAMES: Mapping[type[ast.AST], str] = {
    ast.Attribute: "attribute access",
    ast.Subscript: "indexing",
    ast.Slice: "slicing",
    ast.Lambda: "lambda",
    ast.ListComp: "comprehension",
    ast.SetComp: "comprehension",
    ast.DictComp: "comprehension",
    ast.GeneratorExp: "generator expression",
    ast.Starred: "starred argument",
    ast.IfExp: "conditional expression 'a if c else b' (write if_else(c, a, b))",
    ast.Tuple: "tuple",
    ast.List: "list",
    ast.Set: "set",
    ast.Dict: "dict",
    ast.NamedExpr: "assignment expression ':='",
    ast.JoinedStr: "f-string",
    ast.FormattedValue: "f-string",
    ast.Await: "await",
    ast.Yield: "yield",
    ast.YieldFrom: "yield",
    ast.BoolOp: "'and'/'or' outside the condition of if_else",
    ast.Compare: "comparison outside the condition (first argument) of if_else",
}

_BINOPS: Mapping[type[ast.operator], str] = {
    ast.Add: "+",
    ast.Sub: "-",
    ast.Mult: "*",
    ast.Div: "/",
    ast.Pow: "**",
    ast.Mod: "%",
    ast.FloorDiv: "//",
    ast.MatMult: "@",
    ast.BitAnd: "&",
    ast.BitOr: "|",
    ast.BitXor: "^",
    ast.LShift: "<<",
    ast.RShift: ">>",
}

_COMPARISONS: Mapping[type[ast.cmpop], Callable[[Any, Any], Any]] = {
    ast.Lt: lambda a, b: a < b,
    ast.LtE: lambda a, b: a <= b,
    ast.Gt: lambda a, b: a > b,
    ast.GtE: lambda a, b: a >= b,
}


def _position(node: ast.AST) -> str:
    line = getattr(node, "lineno", None)
    col = getattr(node, "col_offset", None)
    if line is None or col is None:
        return "in the expression"
    return f"at line {line}, column {col + 1}"


def _piece(source: str, node: ast.AST) -> str:
    try:
        segment = ast.get_source_segment(source, node)
    except Exception:  # a bad position must not mask the real rejection
        segment = None
    if not segment:  # no position to cut at: show what was written, whole
        segment = source
    segment = " ".join(segment.split())
    if len(segment) > 40:
        segment = segment[:37] + "..."
    return repr(segment)


def _reject(source: str, node: ast.AST, what: str, hint: str = _ALLOWED_HINT) -> CostSpecError:
    return CostSpecError(f"{what} {_piece(source, node)} {_position(node)} is not allowed: {hint}")


def _checked_text(source: object) -> str:
    """Type and length, checked before anything else; returns a plain ``str``."""
    if not isinstance(source, str):
        raise CostSpecError(
            f"an expression must be a string, got {type(source).__name__}: {_ALLOWED_HINT}"
        )
    text = str.__str__(source)  # a plain str, whatever subclass came in
    if len(text) > MAX_SOURCE_LENGTH:
        raise CostSpecError(
            f"the expression is {len(text)} characters long, more than the limit of "
            f"{MAX_SOURCE_LENGTH}: write a shorter expression (split it into several terms)"
        )
    return text


def _prescan(source: str) -> str:
    """Cheap checks before parsing: characters, bracket depth and number tokens."""
    if not source.strip():
        raise CostSpecError(f"the expression is empty: {_ALLOWED_HINT}")
    line, col, depth = 1, 0, 0
    for char in source:
        col += 1
        if char == "\n":
            line, col = line + 1, 0
            continue
        if not (char.isascii() and (char.isprintable() or char in "\t\r")):
            raise CostSpecError(
                f"character {char!r} at line {line}, column {col} is not allowed: "
                "use plain ASCII letters, digits, spaces and operators"
            )
        if char in "([{":
            depth += 1
            if depth > MAX_DEPTH:
                raise CostSpecError(
                    f"brackets at line {line}, column {col} are nested more than {MAX_DEPTH} "
                    "levels deep: simplify the expression"
                )
        elif char in ")]}":
            depth -= 1
            if depth < 0:
                raise CostSpecError(
                    f"the bracket {char!r} at line {line}, column {col} closes nothing: "
                    "balance the brackets"
                )
    _scan_tokens(source)
    return source


def _line_col(source: str, index: int) -> str:
    line = source.count("\n", 0, index) + 1
    col = index - (source.rfind("\n", 0, index) + 1) + 1
    return f"line {line}, column {col}"


def _scan_tokens(source: str) -> None:
    """Reject what would make the parser warn: stray backslashes, numbers glued to names."""
    n = len(source)
    i = 0
    while i < n:
        char = source[i]
        if char == "\\":
            rest = source[i + 1 : i + 3]
            if not (rest.startswith("\n") or rest == "\r\n"):
                raise CostSpecError(
                    f"the backslash at {_line_col(source, i)} is not allowed: "
                    "a backslash may only end a line"
                )
            i += 1
            continue
        starts_number = char.isdigit() or (char == "." and source[i + 1 : i + 2].isdigit())
        prev = source[i - 1] if i else " "
        if not starts_number or prev.isalnum() or prev in "_.":
            i += 1
            continue
        j = i
        if source[i : i + 2].lower() in ("0x", "0o", "0b"):
            j = i + 2
            while j < n and (source[j].isalnum() or source[j] == "_"):
                j += 1
            i = j
            continue
        while j < n and (source[j].isdigit() or source[j] == "_"):
            j += 1
        if j < n and source[j] == ".":
            j += 1
            while j < n and (source[j].isdigit() or source[j] == "_"):
                j += 1
        if j < n and source[j] in "eE":
            k = j + 1
            if k < n and source[k] in "+-":
                k += 1
            if k < n and source[k].isdigit():
                j = k
                while j < n and (source[j].isdigit() or source[j] == "_"):
                    j += 1
        if j < n and source[j] in "jJ":
            j += 1
        if j < n and (source[j].isalpha() or source[j] == "_"):
            raise CostSpecError(
                f"the number {source[i:j]!r} at {_line_col(source, i)} is directly followed by "
                f"{source[j]!r}: put a space or an operator between a number and a name"
            )
        i = j


def _parse(source: object) -> tuple[str, ast.Expression]:
    """Parse and check the size limits; returns the source and the syntax tree.

    The tree is cached per source text and must not be modified.
    """
    text = _checked_text(source)
    return text, _parse_text(text)


@functools.lru_cache(maxsize=1024)
def _parse_text(text: str) -> ast.Expression:
    _prescan(text)
    try:
        tree = _parse_lenient(text)
    except SyntaxError as exc:
        where = "in the expression"
        if exc.lineno:
            where = f"at line {exc.lineno}, column {max(exc.offset or 1, 1)}"
            lines = text.splitlines() or [""]
            line = lines[min(exc.lineno, len(lines)) - 1]
            start = max((exc.offset or 1) - 1, 0)
            near = line[start : start + 20].strip()
            if near:
                where = f"near {near!r} {where}"
        raise CostSpecError(f"syntax error {where}: {exc.msg}; {_ALLOWED_HINT}") from None
    except (ValueError, RecursionError, MemoryError, OverflowError) as exc:
        raise CostSpecError(
            f"the expression could not be parsed ({type(exc).__name__}): {_ALLOWED_HINT}"
        ) from None
    # Iterative walk: node count and depth, without recursion.
    count = 0
    stack: list[tuple[ast.AST, int]] = [(tree.body, 1)]
    while stack:
        node, depth = stack.pop()
        count += 1
        if count > MAX_NODES:
            raise CostSpecError(
                f"the expression has more than {MAX_NODES} syntax nodes (the limit is reached "
                f"{_position(node)}): write a shorter expression (split it into several terms)"
            )
        if depth > MAX_DEPTH:
            raise CostSpecError(
                f"the expression is nested more than {MAX_DEPTH} levels deep "
                f"{_position(node)} (a long chain of + or * counts as nesting): simplify it or "
                "split it into several terms"
            )
        for child in ast.iter_child_nodes(node):
            if isinstance(
                child, (ast.expr_context, ast.operator, ast.unaryop, ast.cmpop, ast.boolop)
            ):
                continue
            stack.append((child, depth + 1))
    return tree


def _parse_lenient(text: str) -> ast.Expression:
    """``ast.parse`` in eval mode that also accepts leading indentation and line breaks.

    Language models often indent an expression or break it over lines. When the plain parse
    fails, the text is parsed again inside one pair of parentheses (brackets are known to
    be balanced), and the columns of line 1 are shifted back, so positions still refer to the
    original text. If that fails too, the original error is raised.
    """
    try:
        return ast.parse(text, mode="eval")
    except SyntaxError as first:
        try:
            tree = ast.parse("(" + text + "\n)", mode="eval")
        except SyntaxError:
            raise first from None
    lines = text.split("\n")
    for node in ast.walk(tree):
        if getattr(node, "lineno", None) == 1:
            node.col_offset -= 1  # type: ignore[attr-defined]
        if getattr(node, "end_lineno", None) == 1:
            node.end_col_offset -= 1  # type: ignore[attr-defined]
        if getattr(node, "col_offset", 0) < 0:
            # A node that took in the added brackets (an unbracketed tuple such as "x, y"):
            # it starts at the text's first character and ends at its last one.
            start = next((i for i, line in enumerate(lines) if line.strip()), 0)
            node.lineno = start + 1  # type: ignore[attr-defined]
            node.col_offset = len(lines[start]) - len(lines[start].lstrip())  # type: ignore[attr-defined]
            end = max((i for i, line in enumerate(lines) if line.strip()), default=0)
            node.end_lineno = end + 1  # type: ignore[attr-defined]
            node.end_col_offset = len(lines[end].rstrip())  # type: ignore[attr-defined]
    return tree


def _literal_value(source: str, node: ast.AST) -> float | None:
    """The value of a (signed) number literal, or ``None`` when ``node`` is not one."""
    sign = 1.0
    while isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        if isinstance(node.op, ast.USub):
            sign = -sign
        node = node.operand
    if isinstance(node, ast.Constant) and type(node.value) in (int, float):
        return sign * _number(source, node)
    return None


def _number(source: str, node: ast.Constant) -> float:
    value = node.value
    if not is_number(value):
        raise _reject(source, node, "the constant", "only int and float numbers are allowed")
    try:
        number = float(value)
    except OverflowError:
        number = math.inf
    if not math.isfinite(number) or abs(number) > MAX_LITERAL:
        raise _reject(
            source,
            node,
            "the number",
            f"number literals must be finite with magnitude at most {MAX_LITERAL:g}",
        )
    return number


class _Compiler:
    """Translate a checked syntax tree to CasADi; names are looked up in ``symbols``."""

    def __init__(self, source: str, symbols: Mapping[str, Any] | None, kind: Any) -> None:
        self.source = source
        self.symbols = symbols
        self.kind = kind
        self.names: list[str] = []
        self.slot: int | None = None  # the person slot inside sum_humans(...), -1: none

    def reject(self, node: ast.AST, what: str, hint: str = _ALLOWED_HINT) -> CostSpecError:
        return _reject(self.source, node, what, hint)

    def const(self, value: float) -> Any:
        return None if self.kind is None else self.kind(value)

    # -- numeric expressions ----------------------------------------------------------
    def expr(self, node: ast.AST) -> Any:
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or node.value is None:
                raise self.reject(node, "the constant", "True, False and None are not numbers")
            if isinstance(node.value, (str, bytes)):
                raise self.reject(node, "the string", "strings are not allowed; use numbers")
            return self.const(_number(self.source, node))
        if isinstance(node, ast.Name):
            return self.name(node)
        if isinstance(node, ast.BinOp):
            return self.binop(node)
        if isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.USub):
                operand = self.expr(node.operand)
                return None if operand is None else -operand
            if isinstance(node.op, ast.UAdd):
                return self.expr(node.operand)
            if isinstance(node.op, ast.Not):
                raise self.reject(
                    node, "'not'", "'not' is only allowed in the condition of if_else"
                )
            raise self.reject(node, "the operator '~'", "bitwise operators are not allowed")
        if isinstance(node, ast.Call):
            return self.call(node)
        what = _NODE_NAMES.get(type(node), "expression")
        if isinstance(node, (ast.Compare, ast.BoolOp)):
            raise self.reject(
                node,
                "the " + what,
                "comparisons, 'and', 'or' and 'not' may only form the first argument of "
                "if_else(condition, value_if_true, value_if_false)",
            )
        raise self.reject(node, "the " + what)

    def name(self, node: ast.Name) -> Any:
        ident = node.id
        if ident in FUNCTIONS:
            raise self.reject(
                node, "the function name", f"call it with arguments, e.g. {ident}(...)"
            )
        if ident in PER_HUMAN_NAMES:
            return self.per_human(node)
        if self.symbols is None:
            self.names.append(ident)
            return None
        if ident not in self.symbols:
            known = _known_names(self.symbols)
            close = difflib.get_close_matches(ident, list(self.symbols), n=1, cutoff=0.75)
            guess = f" (did you mean {close[0]!r}?)" if close else ""
            raise CostSpecError(
                f"unknown name {ident!r} {_position(node)}{guess}: use one of the known symbols "
                f"({known}), or declare a new tunable parameter in 'params'"
            )
        self.names.append(ident)
        return self.symbols[ident]

    def per_human(self, node: ast.Name) -> Any:
        ident = node.id
        if self.slot is None:
            raise self.reject(
                node,
                "the name",
                f"{ident} stands for each person in turn and is only defined inside "
                f"sum_humans(...), e.g. sum_humans(fmax(1.0 - human_gap, 0)**2); for the "
                f"closest person use closest_{ident}",
            )
        self.names.append(ident)
        if self.symbols is None:
            return None
        if self.slot < 0:  # no human slots: a stand-in, only to check the argument
            return self.kind.sym(ident)
        name = f"{ident}_{self.slot}"
        if name not in self.symbols:
            raise CostSpecError(f"the symbol table has no {name!r} for {ident!r} in sum_humans")
        return self.symbols[name]

    def sum_humans(self, node: ast.Call) -> Any:
        """``sum_humans(e)``: ``e`` for each tracked person, summed (inactive slots add 0)."""
        if self.slot is not None:
            raise self.reject(
                node, "the nested call", "sum_humans(...) cannot contain another sum_humans"
            )
        arg, symbols, slots = node.args[0], self.symbols, 0
        while symbols is not None and f"human_active_{slots}" in symbols:
            slots += 1
        try:
            if symbols is None or not slots:  # names only, or a sum over nobody (0)
                self.slot = -1
                self.expr(arg)  # the argument is checked either way
                return None if symbols is None else self.const(0.0)
            total = self.const(0.0)
            for i in range(slots):
                self.slot = i
                value = self.expr(arg)
                total = total + ca.if_else(symbols[f"human_active_{i}"] > 0.5, value, 0.0)
            return total
        finally:
            self.slot = None

    def binop(self, node: ast.BinOp) -> Any:
        op = type(node.op)
        if op is ast.Pow:
            base = self.expr(node.left)
            exponent = _literal_value(self.source, node.right)
            if exponent is None:
                raise self.reject(
                    node.right,
                    "the exponent",
                    f"an exponent must be a number literal with magnitude at most "
                    f"{MAX_EXPONENT:g}, e.g. x**2; use exp() and log() for other powers",
                )
            if abs(exponent) > MAX_EXPONENT:
                raise self.reject(
                    node.right,
                    "the exponent",
                    f"exponents must have magnitude at most {MAX_EXPONENT:g}",
                )
            if base is None:
                return None
            if exponent == int(exponent):
                return ca.constpow(base, self.const(exponent))
            return base**exponent
        if op not in (ast.Add, ast.Sub, ast.Mult, ast.Div):
            symbol = _BINOPS.get(op, type(node.op).__name__)
            raise self.reject(
                node,
                f"the operator '{symbol}' in",
                "only + - * / and ** (with a number exponent) are allowed",
            )
        left = self.expr(node.left)
        right = self.expr(node.right)
        if left is None or right is None:
            return None
        if op is ast.Add:
            return left + right
        if op is ast.Sub:
            return left - right
        if op is ast.Mult:
            return left * right
        if _is_zero(right):
            if _is_zero(left):
                raise self.reject(
                    node,
                    "the division",
                    "it is 0/0, which is not a number; divide by a quantity that is never 0 "
                    "(add a small epsilon)",
                )
            raise self.reject(
                node,
                "the division",
                f"its divisor {_piece(self.source, node.right)} is always 0, so the result is "
                "infinite; divide by a quantity that is never 0 (add a small epsilon)",
            )
        return left / right

    def call(self, node: ast.Call) -> Any:
        if not isinstance(node.func, ast.Name):
            raise self.reject(
                node.func,
                "calling",
                "only the functions " + ", ".join(FUNCTIONS) + " may be called, by plain name",
            )
        fname = node.func.id
        if fname not in FUNCTIONS:
            hint = (
                "use fabs(...)"
                if fname == "abs"
                else (
                    "use exp(k * log(x)) or x**2"
                    if fname == "pow"
                    else "only the functions " + ", ".join(FUNCTIONS) + " may be called"
                )
            )
            raise self.reject(node.func, "the function", hint)
        if node.keywords:
            raise self.reject(
                node.keywords[0].value if node.keywords[0].arg is None else node,
                "keyword arguments in",
                f"pass the arguments of {fname} by position",
            )
        for arg in node.args:
            if isinstance(arg, ast.Starred):
                raise self.reject(arg, "the starred argument", "pass arguments one by one")
        arity = FUNCTIONS[fname]
        if len(node.args) != arity:
            raise self.reject(
                node,
                "the call",
                f"{fname} takes exactly {arity} argument(s), got {len(node.args)}",
            )
        if fname == "sum_humans":
            return self.sum_humans(node)
        if fname == "if_else":
            cond = self.cond(node.args[0])
            yes = self.expr(node.args[1])
            no = self.expr(node.args[2])
            if cond is None or yes is None or no is None:
                return None
            return ca.if_else(cond, yes, no)
        args = [self.expr(arg) for arg in node.args]
        if any(arg is None for arg in args):
            return None
        return _IMPLEMENTATIONS[fname](*args)

    # -- conditions (first argument of if_else) -----------------------------------------
    def cond(self, node: ast.AST) -> Any:
        if isinstance(node, ast.Compare):
            terms = [self.expr(node.left)]
            result = None
            for op, comparator in zip(node.ops, node.comparators, strict=True):
                fn = _COMPARISONS.get(type(op))
                if fn is None:
                    raise self.reject(
                        node,
                        "the comparison",
                        "only < <= > >= are allowed; equality of real numbers is fragile",
                    )
                terms.append(self.expr(comparator))
                if terms[-2] is None or terms[-1] is None:
                    continue
                part = fn(terms[-2], terms[-1])
                result = part if result is None else ca.logic_and(result, part)
            return result
        if isinstance(node, ast.BoolOp):
            parts = [self.cond(value) for value in node.values]
            if any(part is None for part in parts):
                return None
            combine = ca.logic_and if isinstance(node.op, ast.And) else ca.logic_or
            result = parts[0]
            for part in parts[1:]:
                result = combine(result, part)
            return result
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.Not):
            inner = self.cond(node.operand)
            return None if inner is None else ca.logic_not(inner)
        return self.expr(node)


def _is_zero(value: Any) -> bool:
    """Whether a compiled operand is the constant 0 (CasADi has simplified it to that)."""
    try:
        return bool(value.is_constant()) and float(ca.evalf(value)) == 0.0
    except Exception:  # MX that cannot be evaluated here, a non-scalar: not known to be 0
        return False


def describe_non_finite(value: float) -> str:
    """A non-finite number in words, for messages: NaN is not called infinite."""
    if math.isnan(value):
        return "NaN (not a number, as 0/0 is)"
    return "+infinity" if value > 0 else "-infinity"


def _known_names(symbols: Mapping[str, Any]) -> str:
    """Sorted symbol names, with numbered families shortened to ``human_x_0..5``."""
    families: dict[str, list[int]] = {}
    plain: list[str] = []
    for name in symbols:
        match = _NUMBERED.match(name)
        if match:
            families.setdefault(match.group(1), []).append(int(match.group(2)))
        else:
            plain.append(name)
    for stem, numbers in families.items():
        numbers.sort()
        if len(numbers) > 2 and numbers == list(range(numbers[0], numbers[-1] + 1)):
            plain.append(f"{stem}_{numbers[0]}..{numbers[-1]}")
        else:
            plain.extend(f"{stem}_{n}" for n in numbers)
    text = ", ".join(sorted(plain))
    return text if len(text) <= 800 else text[:800] + ", ..."


_NUMBERED = re.compile(r"(.+)_(\d+)\Z")


def _symbol_kind(symbols: Mapping[str, Any]) -> Any:
    kinds: set[Any] = set()
    for name, value in symbols.items():
        if not isinstance(name, str):
            raise CostSpecError(f"symbol names must be strings, got {name!r}")
        if isinstance(value, ca.SX):
            kinds.add(ca.SX)
        elif isinstance(value, ca.MX):
            kinds.add(ca.MX)
        else:
            raise CostSpecError(
                f"symbol {name!r} must be a casadi SX or MX expression, got {type(value).__name__}"
            )
    if len(kinds) > 1:
        raise CostSpecError("the symbols must be all casadi SX or all casadi MX, not a mix")
    return kinds.pop() if kinds else ca.SX


def _compile(source: object, symbols: Mapping[str, Any]) -> tuple[Any, tuple[str, ...]]:
    """Compile and also return the names the expression referenced, in order of appearance."""
    try:
        kind = _symbol_kind(symbols)
        text, tree = _parse(source)
        compiler = _Compiler(text, symbols, kind)
        result = compiler.expr(tree.body)
        if result.shape != (1, 1):
            raise CostSpecError(
                f"the expression evaluates to shape {result.shape}, not a scalar: "
                "use scalar symbols"
            )
        if result.is_constant():
            value = float(ca.evalf(result))
            if not math.isfinite(value):
                raise CostSpecError(
                    f"the expression's value is always {describe_non_finite(value)}: a "
                    "division by zero, or log or sqrt of a quantity that is 0 or negative?"
                )
    except CostSpecError:
        raise
    except Exception as exc:  # translate every foreign error at the boundary
        raise CostSpecError(
            f"the expression could not be compiled ({type(exc).__name__}: "
            f"{' '.join(str(exc).split())[:200]}): {_ALLOWED_HINT}"
        ) from None
    return result, tuple(dict.fromkeys(compiler.names))


def compile_expression(source: str, symbols: Mapping[str, Any]) -> Any:
    """Compile one custom-term expression to a CasADi expression, through an allowlist.

    Args:
        source: The expression, in Python syntax (see the module docstring for what is allowed).
        symbols: The names the expression may use, each a scalar ``casadi.SX`` or ``casadi.MX``
            (all of one kind). The result has the same kind.

    Returns:
        The scalar CasADi expression.

    Raises:
        CostSpecError: For anything outside the allowlist, unknown names, limits exceeded,
            a non-scalar result or a non-finite constant result. The message names the piece
            and its position. No other exception escapes.
    """
    result, _ = _compile(source, symbols)
    return result


def expression_names(source: str) -> tuple[str, ...]:
    """The symbol names an expression refers to, in order of first appearance.

    The expression is checked against the allowlist (but not against a symbol table).

    Args:
        source: The expression.

    Raises:
        CostSpecError: If the expression is not valid in the cost language.
    """
    try:
        text, tree = _parse(source)
        compiler = _Compiler(text, None, None)
        compiler.expr(tree.body)
    except CostSpecError:
        raise
    except Exception as exc:
        raise CostSpecError(
            f"the expression could not be checked ({type(exc).__name__}): {_ALLOWED_HINT}"
        ) from None
    return tuple(dict.fromkeys(compiler.names))


def canonical_expression(source: str) -> str:
    """A one-line, normalised rendering of a valid expression (comments and layout removed).

    Args:
        source: The expression.

    Raises:
        CostSpecError: If the expression is not valid in the cost language.
    """
    expression_names(source)
    _, tree = _parse(source)
    try:
        return ast.unparse(tree)
    except Exception as exc:
        raise CostSpecError(
            f"the expression could not be rendered ({type(exc).__name__})"
        ) from None
