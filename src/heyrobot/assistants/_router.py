"""The cheap local router: which route a query takes, without a language model.

:func:`guess_route` reads the query with the local interpreter
(:func:`~heyrobot.assistants.interpret_query`) and the current cost with the role of each of
its terms (:func:`cost_roles`), and decides whether the cost already has the terms the query
needs (``"update"``), needs new ones (``"new_cost"``) or whether the query only asks to look
around (``"perceive"``). The :class:`~heyrobot.assistants.Pipeline` uses it for speculation;
the offline model answers the Capability assistant with the same decision.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from heyrobot.assistants._models import Route
from heyrobot.assistants._query import QueryFeatures, interpret_query
from heyrobot.costs import template_role

__all__ = ["CostRoles", "RouteGuess", "cost_roles", "guess_route", "route_query"]


@dataclass(frozen=True, kw_only=True)
class RouteGuess:
    """The route the local router picked, and why."""

    route: Route
    """``"new_cost"``, ``"perceive"`` or ``"update"``."""
    reason: str
    """One sentence, in the words of a Capability answer."""


def _term_role(term: Mapping[str, Any], param_roles: Mapping[str, str]) -> str:
    template = term.get("template")
    role = template_role(template) if isinstance(template, str) else None
    if role is not None:
        return role
    expr = str(term.get("expr") or "")
    name = str(term.get("name") or "").lower()
    idents = set(re.findall(r"[A-Za-z_][A-Za-z0-9_]*", expr))
    if any(param_roles.get(p) == "safe" for p in idents) or "safe" in name:
        return "safe"
    human = any(s.startswith("closest_human") or s.startswith("human_") for s in idents)
    if human:
        compact = expr.replace(" ", "")
        if (
            re.search(r"(^|[^*])/\(?[^/]*closest_human", compact)
            or "**-" in compact
            or any(w in name for w in ("max", "avoid", "repel", "away", "inverse"))
        ):
            return "repel"
        return "attract"
    if {"path_x", "path_y", "path_heading"} & idents:
        return "path"
    if {"goal_x", "goal_y"} & idents:
        return "goal"
    if idents == {"a"} or name in {"acceleration", "accel"}:
        return "acceleration"
    if idents == {"omega"} or name in {"angular_velocity", "rotation"}:
        return "angular_velocity"
    if "v" in idents and "v_ref" in idents:
        return "velocity"
    return "other"


def _param_role(param: Mapping[str, Any]) -> str:
    name = str(param.get("name") or "").lower()
    unit = str(param.get("unit") or "").lower().replace(" ", "")
    desc = str(param.get("description") or "").lower()
    if name == "v_ref" or unit in {"m/s", "ms^-1", "m*s^-1"}:
        return "speed"
    if "follow" in name or "standoff" in name or "follow" in desc:
        return "follow"
    if "safe" in name or "clear" in name or (unit == "m" and "human" in desc):
        return "safe"
    if unit == "m":
        return "safe"
    return "other"


@dataclass(frozen=True, kw_only=True)
class CostRoles:
    """A cost (as in an assistant's context block) with the role of each term and parameter.

    Roles of terms: ``path``, ``goal``, ``velocity``, ``acceleration``,
    ``angular_velocity``, ``attract`` (towards a human), ``repel`` (away from humans),
    ``safe`` (a safe distance), ``other``. Roles of parameters: ``speed``, ``follow``,
    ``safe``, ``other``. Read from template names, and for custom expressions from the
    identifiers they use, so a cost written by a model is understood too.
    """

    terms: list[dict[str, Any]]
    """The cost's terms (``name``, ``template``, ``expr``, optionally ``rating``)."""
    params: list[dict[str, Any]]
    """The cost's parameters (``name``, ``unit``, ``value``, ``min``, ``max``...)."""
    term_roles: dict[str, str]
    """Term name -> role."""
    param_roles: dict[str, str]
    """Parameter name -> role."""

    @property
    def capabilities(self) -> set[str]:
        """What the cost can do: its term roles, plus ``safe`` or ``follow_distance`` when a
        parameter sets that distance."""
        caps = set(self.term_roles.values())
        if "safe" in self.param_roles.values():
            caps.add("safe")
        if "follow" in self.param_roles.values():
            caps.add("follow_distance")
        return caps


def cost_roles(cost: Mapping[str, Any] | None) -> CostRoles:
    """Read the roles of a cost's terms and parameters.

    Args:
        cost: The cost as in a context block (``terms`` and ``params``, lists of objects);
            entries that are not objects are skipped. ``None`` or empty is a cost without
            terms.

    Returns:
        The cost with its roles.
    """
    cost = cost or {}
    terms = [t for t in cost.get("terms", ()) if isinstance(t, dict)]
    params = [p for p in cost.get("params", ()) if isinstance(p, dict)]
    param_roles = {str(p.get("name")): _param_role(p) for p in params}
    term_roles = {str(t.get("name")): _term_role(t, param_roles) for t in terms}
    return CostRoles(terms=terms, params=params, term_roles=term_roles, param_roles=param_roles)


_TASK_NEEDS = {
    "path": "path",
    "goal": "goal",
    "follow": "attract",
    "minimize": "attract",
    "maximize": "repel",
    "safe": "safe",
}
_TASK_WORDS = {
    "path": "follow the reference path",
    "goal": "reach the goal",
    "attract": "stay close to the closest human",
    "repel": "maximise the distance to the closest human",
    "safe": "keep a tunable safe distance from humans",
}


def _needs(feats: QueryFeatures, cost: CostRoles) -> set[str]:
    needs = {_TASK_NEEDS[t] for t in feats.tasks}
    caps = cost.capabilities
    if "follow" in feats.tasks and feats.distance_value is not None:
        needs.discard("safe")
        if "follow_distance" not in caps:
            needs.add("follow_distance")
    elif (feats.distance > 0 or feats.distance_value is not None) and not (
        caps & {"safe", "repel", "follow_distance"}
    ):
        needs.add("safe")
    return needs


def route_query(query: str, cost: Mapping[str, Any] | None) -> RouteGuess:
    """The route a query takes on top of a cost, and why, computed locally.

    The route is ``"perceive"`` when the query asks to sense the surroundings without saying
    anything concrete, ``"new_cost"`` when it needs a task the cost has no term for (or drops
    one it has), else ``"update"``.

    Args:
        query: The user's request.
        cost: The current cost as in a context block (``terms`` with ``name``,
            ``template``, ``expr``; ``params`` with ``name`` and ``unit``).

    Returns:
        The route and a one-sentence reason.
    """
    feats = interpret_query(query)
    cost_of = cost_roles(cost)
    if feats.perceive and not feats.concrete:
        return RouteGuess(
            route="perceive",
            reason="The query asks to sense the surroundings and adapt, without saying how.",
        )
    needs = _needs(feats, cost_of)
    missing = sorted(needs - cost_of.capabilities)
    unwanted = sorted({_TASK_NEEDS[t] for t in feats.dropped} & cost_of.capabilities)
    if unwanted and not missing:
        words = ", ".join(_TASK_WORDS.get(m, m) for m in unwanted)
        return RouteGuess(
            route="new_cost",
            reason=f"The query drops the task to {words}, so the cost must change.",
        )
    if missing:
        words = ", ".join(
            _TASK_WORDS.get(m, "keep a set distance from the followed human") for m in missing
        )
        return RouteGuess(
            route="new_cost",
            reason=f"The query needs to {words}, which the current cost has no term for.",
        )
    return RouteGuess(
        route="update",
        reason="The current cost already has the terms the query needs; re-weighting and "
        "setting its parameters is enough.",
    )


def guess_route(query: str, cost: Mapping[str, Any] | None) -> Route:
    """The route a query takes on top of a cost, computed locally (no language model).

    The :class:`~heyrobot.assistants.Pipeline` uses it to start, while the Capability
    assistant is still deciding, the assistants the route will probably need; the offline
    model (the offline stub backend) answers the Capability assistant with it.

    Args:
        query: The user's request.
        cost: The current cost as in a context block (``terms`` with ``name``,
            ``template``, ``expr``; ``params`` with ``name`` and ``unit``).

    Returns:
        ``"new_cost"``, ``"perceive"`` or ``"update"``.

    Example:
        >>> guess_route("Follow the closest human.", {"terms": [{"name": "contour",
        ...     "template": "contour"}]})
        'new_cost'
    """
    return route_query(query, cost).route
