"""The one registry of cost templates: each library term's name, formula, meaning, role and
the symbols it uses.

Every other part reads this table: the specification's allowed template names
(:class:`~heyrobot.costs.TermSpec`), ``to_source``, the compiler, the prompts' template
lists, the local router's roles (:func:`template_role`) and the reference costs. Adding a
template is one entry here (its name in :data:`TemplateName` and its :func:`_term` line)
plus a test; ``docs/extending.md`` says how. Every formula is written in the cost language
itself, so a template and a custom term compile through the same allowlisted compiler.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal, get_args

from heyrobot.costs._expr import expression_names
from heyrobot.errors import CostSpecError

__all__ = [
    "BUILTIN_PARAMS",
    "FOLLOW_STANDOFF_SCALE",
    "INVERSE_DISTANCE_EPS",
    "PAPER_SCALES",
    "SAFE_DISTANCE_SCALE",
    "TEMPLATE_NAMES",
    "LibraryTerm",
    "TemplateName",
    "TemplateRole",
    "TemplateScaling",
    "library_term",
    "library_terms",
    "template_formula",
    "template_role",
]

TemplateName = Literal[
    "contour",
    "lag",
    "goal",
    "velocity",
    "acceleration",
    "angular_velocity",
    "closest_human_distance",
    "inverse_human_distance",
    "safe_distance",
    "follow_standoff",
]
"""Names of the library terms a :class:`~heyrobot.costs.TermSpec` may use as ``template``
(the registry below checks at import that it has one entry per name, in this order)."""

TEMPLATE_NAMES: tuple[str, ...] = get_args(TemplateName)
"""The library term names, in documentation order."""

TemplateRole = Literal[
    "path", "goal", "velocity", "acceleration", "angular_velocity", "attract", "repel", "safe"
]
"""What a template makes the robot do: follow the path, reach the goal, track a speed,
smooth the speed or the turning, get close to a person, keep away from people, or keep a
safe distance."""

INVERSE_DISTANCE_EPS = 0.1
"""``eps`` [m^2] of the ``inverse_human_distance`` term ``1 / (dist^2 + eps)``."""

SAFE_DISTANCE_SCALE = 0.3
"""Length [m] in which the ``safe_distance`` shortfall is measured: a 0.3 m intrusion into the
safe distance costs as much as a 1 m/s speed error, so the term can hold its own against the
path and speed terms at ordinary ratings.

The term sums the shortfall over every person (``sum_humans``): with only the closest person's,
two people at equal distance cancel each other's pull and the robot squeezed between them
(``paper_corridor`` row f, seed 0: 0.34 m from each of two people, at 3 m/s). Its factor
``1 + v^2`` makes rushing past no cheaper: the cost is summed over time, so passing a stretch
``L`` short of ``d_safe`` at speed ``v`` costs about ``L (1 / v + v)``, least at 1 m/s; the robot
passes people it cannot keep ``d_safe`` from at about walking pace, and at rest still moves away
from them."""

FOLLOW_STANDOFF_SCALE = 0.3
"""Length [m] in which the ``follow_standoff`` error ``e`` is measured, like the safe
distance's: the term is ``2 (sqrt(1 + (e / 0.3)^2) - 1)`` (pseudo-Huber), about ``(e / 0.3)^2``
near the standoff (0.3 m off costs as much as a 1 m/s speed error) and ``2 |e| / 0.3`` far
from it, so a person far ahead pulls with a bounded force instead of one growing with the
square of the distance."""

BuiltinParam = Literal["v_ref", "d_safe", "d_follow"]
BUILTIN_PARAMS: tuple[str, ...] = get_args(BuiltinParam)
"""Parameters whose bounds come from :class:`CostLimits`, never from a specification."""


@dataclass(frozen=True, kw_only=True)
class LibraryTerm:
    """A term of the library: its name, formula in the cost language, meaning and role."""

    template: TemplateName
    """The template name used in :attr:`TermSpec.template`."""
    formula: str
    """The term in the cost language (what ``to_source`` shows)."""
    description: str
    """One sentence for people and language models."""
    role: TemplateRole
    """What the term makes the robot do, for the local router (:data:`TemplateRole`)."""
    symbols: tuple[str, ...]
    """The symbols, functions and parameters the formula uses, in order of appearance."""
    params: tuple[str, ...]
    """Built-in parameters the formula uses (declared automatically when missing)."""


def _term(
    template: TemplateName, role: TemplateRole, formula: str, description: str
) -> LibraryTerm:
    names = tuple(expression_names(formula))
    params = tuple(name for name in names if name in BUILTIN_PARAMS)
    return LibraryTerm(
        template=template,
        formula=formula,
        description=description,
        role=role,
        symbols=names,
        params=params,
    )


_LIBRARY: Mapping[str, LibraryTerm] = {
    term.template: term
    for term in (
        _term(
            "contour",
            "path",
            "(sin(path_heading) * (x - path_x) - cos(path_heading) * (y - path_y))**2",
            "Squared contour error: lateral distance to the reference path (stay on the path).",
        ),
        _term(
            "lag",
            "path",
            "(cos(path_heading) * (x - path_x) + sin(path_heading) * (y - path_y))**2",
            "Squared lag error: distance along the path to the reference point (keep up).",
        ),
        _term(
            "goal",
            "goal",
            "(goal_x - x)**2 + (goal_y - y)**2",
            "Squared distance to the goal position (drive to the goal).",
        ),
        _term(
            "velocity",
            "velocity",
            "(v - v_ref)**2",
            "Squared deviation of the speed from the reference speed v_ref.",
        ),
        _term(
            "acceleration",
            "acceleration",
            "a**2",
            "Squared linear acceleration (smooth speed changes).",
        ),
        _term(
            "angular_velocity",
            "angular_velocity",
            "omega**2",
            "Squared angular speed (smooth turning).",
        ),
        _term(
            "closest_human_distance",
            "attract",
            "closest_human_dx**2 + closest_human_dy**2",
            "Squared distance to the closest human (follow the closest human).",
        ),
        _term(
            "inverse_human_distance",
            "repel",
            f"1 / (closest_human_dx**2 + closest_human_dy**2 + {INVERSE_DISTANCE_EPS!r})",
            "Inverse squared distance to the closest human (keep as far as possible).",
        ),
        _term(
            "safe_distance",
            "safe",
            "(1 + v**2) * sum_humans(if_else(human_gap < d_safe, ((d_safe - human_gap) / "
            f"{SAFE_DISTANCE_SCALE!r})**2, 0))",
            "Squared shortfall, in units of 0.3 m, of the free space to each person closer "
            "than d_safe, summed over the people and weighted by 1 + v^2 (keep a safe distance "
            "from everyone; where it cannot, pass at about walking pace).",
        ),
        _term(
            "follow_standoff",
            "attract",
            "followed_active * 2 * (sqrt(1 + ((followed_gap - d_follow) / "
            f"{FOLLOW_STANDOFF_SCALE!r})**2) - 1)",
            "Error of the free space to the followed person from the standoff d_follow, in "
            "units of 0.3 m: squared near the standoff, growing linearly far from it (follow a "
            "person at a social distance; the person is chosen once and kept).",
        ),
    )
}

if tuple(_LIBRARY) != TEMPLATE_NAMES:  # pragma: no cover - a developer error, caught by tests
    raise RuntimeError("the template registry and TemplateName disagree")


def library_terms() -> tuple[LibraryTerm, ...]:
    """All library terms, in documentation order."""
    return tuple(_LIBRARY.values())


def library_term(template: str) -> LibraryTerm:
    """The library term called ``template``.

    Args:
        template: A template name (see ``TEMPLATE_NAMES``).

    Raises:
        CostSpecError: If there is no such template.
    """
    try:
        return _LIBRARY[template]
    except (KeyError, TypeError):
        raise CostSpecError(
            f"unknown template {template!r}: use one of {', '.join(TEMPLATE_NAMES)} or write "
            "a custom 'expr'"
        ) from None


def template_role(template: str) -> TemplateRole | None:
    """The role of a library term (what it makes the robot do), for the local router.

    Args:
        template: A template name (see ``TEMPLATE_NAMES``).

    Returns:
        Its :data:`TemplateRole`, or ``None`` if there is no such template.
    """
    term = _LIBRARY.get(template) if isinstance(template, str) else None
    return None if term is None else term.role


TemplateScaling = Literal["library", "paper"]
"""How a cost's library terms are scaled (:attr:`~heyrobot.costs.CostSpec.scaling`): as the
library writes them, or normalised as the authors' cost generation offered them
(:data:`PAPER_SCALES`)."""

PAPER_SCALES: Mapping[str, float] = {
    "contour": 1.0 / 80.0,
    "lag": 1.0 / 80.0,
    "goal": 1.0 / 400.0,
    "velocity": 1.0 / 9.0,
    "acceleration": 1.0 / 16.0,
    "angular_velocity": 1.0 / 2.56,
}
"""The factor each library term gets under the ``"paper"`` scaling (1 for the others): the
authors' cost generation offers normalised blocks (``dmartinezbaselga/hey-robot``,
``assistants/code_generation_assistant.py`` 13-58): contour and lag ``w / 5 * (e / 4)**2``,
the goal ``(d / 20)**2``, the velocity ``((v - v_ref) / 3)**2``. Acceleration and angular
velocity go through their solver model's ``get_cost`` ("a quadratic weight and
normalization", line 125), which is not published; the factors here assume it divides by the
input's range, as the velocity's 3 is the speed's (``tud-amr/mpc_planner``,
``solver_generator/solver_model.py`` 204-205: ``a`` in [-2, 2], ``w`` in [-0.8, 0.8], ``v`` in
[-0.01, 3]) and as the public ``mpc_planner_modules/scripts/mpc_base.py`` 55 reads the range
in a line left commented out: ``(a / 4)**2`` and ``(omega / 1.6)**2``."""


def template_formula(template: str, scaling: TemplateScaling = "library") -> str:
    """The formula of a library term under ``scaling``: the library's, times its
    :data:`PAPER_SCALES` factor for ``"paper"`` (``"0.0125 * (...)"``).

    Args:
        template: A template name (see ``TEMPLATE_NAMES``).
        scaling: ``"library"`` or ``"paper"``.

    Raises:
        CostSpecError: For an unknown template.
    """
    formula = library_term(template).formula
    scale = PAPER_SCALES.get(template, 1.0) if scaling == "paper" else 1.0
    return formula if scale == 1.0 else f"{scale!r} * ({formula})"
