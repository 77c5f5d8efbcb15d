"""A plain-text reference of the cost language, for prompts and for people."""

from __future__ import annotations

from heyrobot.costs._expr import FUNCTIONS, MAX_DEPTH, MAX_EXPONENT, MAX_NODES, MAX_SOURCE_LENGTH
from heyrobot.costs._library import library_terms
from heyrobot.costs._symbols import symbol_reference
from heyrobot.costs._templates import MANDATORY_TEMPLATES

__all__ = ["language_reference"]


def language_reference(n_humans: int = 6) -> str:
    """The cost language in a compact text form: symbols, functions, rules and templates.

    Args:
        n_humans: Number of human slots K (the slot symbols are numbered ``0 .. K-1``).

    Returns:
        Markdown-like text suitable for a prompt.
    """
    lines = ["Symbols (name [unit]: meaning):"]
    for info in symbol_reference(n_humans):
        lines.append(f"- {info.name} [{info.unit}]: {info.description} ({info.group})")
    lines.append("- any parameter you declare in 'params', by its name")
    special = {
        "if_else": "if_else(condition, value_if_true, value_if_false)",
        "sum_humans": "sum_humans(expression of human_dx, human_dy, human_dist, human_gap: "
        "summed over every tracked person)",
    }
    functions = ", ".join(
        special.get(name, f"{name}({', '.join(['arg'] * arity)})")
        for name, arity in FUNCTIONS.items()
    )
    lines += [
        "",
        "Custom expressions ('expr') are one expression in Python syntax using only:",
        "- numbers, the symbols above and declared parameters;",
        f"- + - * / and ** with a number exponent of magnitude at most {MAX_EXPONENT:g};",
        f"- the functions {functions};",
        "- comparisons (< <= > >=), and, or, not: only in the condition of if_else.",
        f"Limits: {MAX_SOURCE_LENGTH} characters, {MAX_NODES} syntax nodes, nesting depth "
        f"{MAX_DEPTH}.",
        "Every term must be >= 0 and smooth: square a quantity to minimise it, use "
        "1 / (q**2 + eps) to maximise it, if_else for conditions; never divide by something "
        "that can be 0. Use a declared parameter, not a hard-coded number, for any value a user "
        "may want to tune.",
        "",
        "Library templates ('template'), with their formulas:",
    ]
    for term in library_terms():
        lines.append(f"- {term.template}: {term.formula}  -- {term.description}")
    lines.append(
        "Always include the templates " + ", ".join(MANDATORY_TEMPLATES) + " (they are added "
        "when missing)."
    )
    lines.append(
        "Built-in parameters: v_ref [m/s] (used by velocity), d_safe [m] (used by "
        "safe_distance) and d_follow [m] (used by follow_standoff); their bounds are fixed "
        "by the robot, declare them only to set a value."
    )
    return "\n".join(lines) + "\n"
