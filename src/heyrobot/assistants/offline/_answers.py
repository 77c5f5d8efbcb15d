"""The offline model's answers for the Capability, Cost Generation and Weight Retrieval
assistants, computed from the query's features and the roles of the current cost's terms.

- Capability: the local router's decision (:func:`heyrobot.assistants.guess_route`).
- Cost Generation: the terms the tasks need (path, goal, following, distance to humans),
  from the offered templates or as expressions when a template is not offered, plus the
  velocity, acceleration and angular velocity terms always.
- Weight Retrieval: each feature moves the ratings of the terms of one role (a faster
  request raises the velocity term...), then parameter values (``v_ref``, ``d_safe``,
  ``d_follow``) follow the explicit quantities (answered as stated, even outside the
  bounds, which the assistants then clamp and report) or the direction asked for (speed
  levels are fractions of the robot's speed limit: :func:`speed_level`).
- The one-trip answers: a new cost with its weights (:func:`answer_cost_and_weights`), the
  same two answers the separate assistants get.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from pydantic import ValidationError

from heyrobot._validate import is_number
from heyrobot.assistants import CostGenerationAnswer, QueryFeatures, interpret_query, route_query
from heyrobot.assistants._router import cost_roles
from heyrobot.costs import library_term, normalize_spec
from heyrobot.errors import CostSpecError

__all__ = [
    "answer_capability",
    "answer_cost_and_weights",
    "answer_cost_generation",
    "answer_weights",
    "draft_cost",
    "speed_level",
]


def answer_capability(context: Mapping[str, Any]) -> dict[str, Any]:
    """The Capability answer: the local router's route and reason."""
    guess = route_query(str(context.get("query") or ""), context.get("cost"))
    return {"reason": guess.reason, "route": guess.route}


# Cost generation

_DEFAULT_D_SAFE = 1.0
_DEFAULT_D_FOLLOW = 1.0
"""The stub's following standoff [m] of free space when the query names none."""
_WALKING_SPEED = 1.3


def answer_cost_generation(context: Mapping[str, Any]) -> dict[str, Any]:
    query = str(context.get("query") or "")
    feats = interpret_query(query)
    cost = cost_roles(context.get("cost"))
    templates = {
        str(t.get("name")) if isinstance(t, dict) else str(t) for t in context.get("templates", ())
    }
    builtin = {
        str(p.get("name")): p for p in context.get("builtin_params", ()) if isinstance(p, dict)
    }
    current_values = {str(p.get("name")): p.get("value") for p in cost.params}
    old_roles = set(cost.term_roles.values())

    tasks = set(feats.tasks)
    main = tasks & {"path", "goal", "follow", "minimize", "maximize"}
    if not main:
        # Keep the current task; the query only adds a requirement.
        for role, task in (
            ("path", "path"),
            ("goal", "goal"),
            ("attract", "follow"),
            ("repel", "maximize"),
        ):
            if role in old_roles and task not in feats.dropped:
                main.add(task)
        if not main:
            main.add("goal" if "path" in feats.dropped else "path")
    safe = "safe" in tasks or (
        (feats.distance > 0 or feats.distance_value is not None)
        and not main & {"follow", "minimize", "maximize"}
    )
    if not safe and "safe" in old_roles and not main & {"follow", "minimize", "maximize"}:
        safe = True  # an earlier request for a safe distance still counts

    terms: list[dict[str, Any]] = []
    params: list[dict[str, Any]] = []
    reasons: list[str] = []

    def template_or_expr(name: str, template: str, desc: str) -> None:
        # A template the prompt does not offer is written out: its formula from the registry.
        if not templates or template in templates:
            terms.append({"name": name, "template": template, "expr": None, "description": desc})
        else:
            formula = library_term(template).formula
            terms.append({"name": name, "template": None, "expr": formula, "description": desc})

    if "path" in main:
        template_or_expr(
            "contour",
            "contour",
            "Lateral error to the reference path.",
        )
        template_or_expr(
            "lag",
            "lag",
            "Longitudinal error along the reference path.",
        )
        reasons.append("contour and lag terms track the path")
    if "goal" in main:
        template_or_expr("goal", "goal", "Squared distance to the goal.")
        reasons.append("a goal term reaches the goal")
    if "follow" in main:
        # Following keeps a social standoff from one person (chosen once and kept), never
        # the person's centre: the minimum of the term is d_follow metres of free space.
        # A stated distance is answered as stated; the assistants clamp it and say so.
        d_follow = feats.distance_value if feats.distance_value is not None else _DEFAULT_D_FOLLOW
        bounds = builtin.get("d_follow", {})
        template_or_expr(
            "follow_human",
            "follow_standoff",
            "Keep the followed person at the standoff d_follow (free space).",
        )
        params.append(
            _param(
                "d_follow",
                d_follow,
                bounds,
                (0.3, 5.0),
                "m",
                "Free space kept to the followed person.",
            )
        )
        reasons.append("a standoff term keeps the followed person at a tunable free space")
    elif main & {"minimize"}:
        if feats.distance_value is not None:
            d_follow = feats.distance_value
            terms.append(
                {
                    "name": "follow_human",
                    "template": None,
                    "expr": "(closest_human_dist_sq - d_follow ** 2) ** 2",
                    "description": "Keep the closest human at the following distance d_follow.",
                }
            )
            params.append(
                _param(
                    "d_follow",
                    d_follow,
                    {},
                    (0.3, 5.0),
                    "m",
                    "Distance kept to the followed human.",
                )
            )
            reasons.append("a custom term keeps the closest human at a tunable distance")
        else:
            template_or_expr(
                "human_following",
                "closest_human_distance",
                "Squared distance to the closest human (minimised).",
            )
            reasons.append("a quadratic term minimises the distance to the closest human")
    if "maximize" in main:
        template_or_expr(
            "human_avoidance",
            "inverse_human_distance",
            "Inverse squared distance to the closest human (maximises distance).",
        )
        reasons.append("an inverse term maximises the distance to the closest human")
    if safe:
        current_d = current_values.get("d_safe")
        d = feats.distance_value
        if d is None:
            d = float(current_d) if isinstance(current_d, (int, float)) else _DEFAULT_D_SAFE
        template_or_expr(
            "safe_distance",
            "safe_distance",
            "Penalty when the free space to the closest human is less than d_safe.",
        )
        bounds = builtin.get("d_safe", {})
        params.append(
            _param(
                "d_safe", float(d), bounds, (0.0, 3.0), "m", "Safe distance to keep from humans."
            )
        )
        reasons.append("a safe-distance term with a tunable d_safe")
    template_or_expr("velocity", "velocity", "Tracking of the reference speed v_ref.")
    template_or_expr("acceleration", "acceleration", "Acceleration penalty.")
    template_or_expr("angular_velocity", "angular_velocity", "Angular velocity penalty.")
    v_bounds = builtin.get("v_ref", {})
    v_now = current_values.get("v_ref")
    v_ref = (
        float(v_now)
        if isinstance(v_now, (int, float))
        else float(v_bounds.get("value", 0.8 * float(v_bounds.get("max", 3.0))))
    )
    params.insert(0, _param("v_ref", v_ref, v_bounds, (0.0, 3.0), "m/s", "Reference speed."))
    reason = "; ".join(reasons) + "; velocity, acceleration and angular velocity terms always."
    return {"reason": reason[0].upper() + reason[1:], "terms": terms, "params": params}


def _param(
    name: str,
    value: float,
    bounds: Mapping[str, Any],
    default: tuple[float, float],
    unit: str,
    description: str,
) -> dict[str, Any]:
    """A parameter of a generated cost, its bounds those of the built-in one (``bounds``)
    where it has them, else ``default``."""
    return {
        "name": name,
        "value": value,
        "min": float(bounds.get("min", default[0])),
        "max": float(bounds.get("max", default[1])),
        "unit": unit,
        "description": description,
    }


def answer_cost_and_weights(context: Mapping[str, Any]) -> dict[str, Any]:
    """A new cost and its weights in one answer: the Cost Generation answer, then the Weight
    Retrieval answer for that cost, each computed as the separate answers are."""
    cost = answer_cost_generation(context)
    weights = answer_weights({**context, "cost": draft_cost(context.get("cost"), cost)})
    return {"cost": cost, "weights": weights}


def draft_cost(current: Mapping[str, Any] | None, generated: Mapping[str, Any]) -> dict[str, Any]:
    """The generated cost as weight retrieval sees it, once compiled: an expression that is
    exactly a library formula is that template; a term the current cost has with the same
    name, template and expression keeps its rating (the others are new, ``null``); a
    parameter with the same name and unit keeps its value (the others start at the generated
    value, within their bounds)."""
    old = cost_roles(current)
    old_terms = {str(t.get("name")): t for t in old.terms}
    old_params = {str(p.get("name")): p for p in old.params}
    compiled = _compiled_terms(generated)
    terms = []
    for term in generated.get("terms", ()):
        name = str(term.get("name"))
        prev = old_terms.get(name)
        template, expr = compiled.get(name, (term.get("template"), term.get("expr")))
        same = prev is not None and (prev.get("template"), prev.get("expr")) == (template, expr)
        rating = prev.get("rating") if same and prev else None
        terms.append({**term, "template": template, "expr": expr, "rating": rating})
    params = []
    for param in generated.get("params", ()):
        prev = old_params.get(str(param.get("name")))
        lo, hi = float(param.get("min", -math.inf)), float(param.get("max", math.inf))
        if prev is not None and prev.get("unit") == param.get("unit"):
            value = prev.get("value")
        else:
            value = min(hi, max(lo, float(param.get("value") or 0.0)))
        params.append({**param, "value": value})
    return {"terms": terms, "params": params}


def _compiled_terms(generated: Mapping[str, Any]) -> dict[str, tuple[object, object]]:
    """Each generated term's (template, expression) as the cost compiler normalises it (an
    expression that is exactly a library formula becomes that template)."""
    try:
        spec = normalize_spec(CostGenerationAnswer.model_validate(generated).to_spec())
    except (CostSpecError, ValidationError):
        return {}
    return {t.name: (t.template, t.expr) for t in spec.terms}


# Weight retrieval

_NEW_TERM_RATING = {
    "path": 7,
    "goal": 7,
    "attract": 7,
    "repel": 7,
    "safe": 7,
    "velocity": 5,
    "acceleration": 5,
    "angular_velocity": 5,
    "other": 5,
}


def answer_weights(context: Mapping[str, Any]) -> dict[str, Any]:
    query = str(context.get("query") or "")
    feats = interpret_query(query)
    cost = cost_roles(context.get("cost"))
    ratings: dict[str, int] = {}
    start: dict[str, int] = {}
    for term in cost.terms:
        name = str(term.get("name"))
        current = term.get("rating")
        role = cost.term_roles[name]
        if is_number(current):
            start[name] = int(round(float(current)))
        else:
            start[name] = _NEW_TERM_RATING.get(role, 5)
    delta: dict[str, float] = {name: 0.0 for name in start}

    def bump(role: str, amount: float) -> None:
        for name, r in cost.term_roles.items():
            if r == role:
                delta[name] += amount

    speed = feats.speed
    if feats.speed_value is not None:
        speed = 0.0
    bump("velocity", 1.5 * speed if speed > 0 else 0.8 * speed)
    bump("acceleration", 2.0 * feats.smooth)
    bump("angular_velocity", 2.0 * feats.smooth - 2.5 * feats.rotation)
    bump("path", 3.0 * feats.path)
    bump("goal", 2.5 * feats.goal)
    bump("safe", 2.0 * (feats.distance + feats.soft_distance))
    bump("repel", 2.0 * (feats.distance + feats.soft_distance))
    bump("attract", 2.0 * feats.attract - (1.0 * feats.distance if feats.distance > 0 else 0.0))
    for name in start:
        ratings[name] = int(min(10, max(1, round(start[name] + delta[name]))))

    _enforce_directions(start, ratings, delta)

    params_out = []
    for param in cost.params:
        name = str(param.get("name"))
        role = cost.param_roles[name]
        value = float(param.get("value") or 0.0)
        lo = float(param.get("min", -math.inf))
        hi = float(param.get("max", math.inf))
        asked: float | None = None  # a quantity the query states, answered as stated
        if role == "speed":
            if feats.speed_value is not None:
                asked = feats.speed_value
            else:
                value = speed_level(value, speed, lo, hi)
            if (
                feats.speed_value is None
                and speed <= 0
                and set(feats.tasks)
                & {
                    "follow",
                    "minimize",
                }
            ):
                # A person walks at about 1.3 m/s: following faster only makes the robot circle.
                value = min(value, _WALKING_SPEED)
        elif role == "safe":
            if feats.distance_value is not None and "follow" not in feats.tasks:
                asked = feats.distance_value
            elif feats.distance or feats.soft_distance:
                value = max(0.0, value + 0.5 * (feats.distance + feats.soft_distance))
        elif role == "follow":
            if feats.distance_value is not None:
                asked = feats.distance_value
            elif feats.distance or feats.attract:
                value = max(0.0, value + 0.5 * feats.distance - 0.3 * feats.attract)
        # A stated quantity outside the bounds is answered as stated: the assistants clamp it
        # and say so, as for any model. A nudge of the stub's own stays within the bounds.
        value = asked if asked is not None else min(hi, max(lo, value))
        params_out.append({"name": name, "value": value})

    reason = _weights_reason(feats)
    return {
        "reason": reason,
        "ratings": [{"term": name, "rating": ratings[name]} for name in start],
        "params": params_out,
    }


FAST_LEVEL = 0.7
"""Share of the speed range a fast speed word of intensity 1 ("quickly") asks for at least;
each further unit of intensity adds 0.1, up to 0.9."""
SLOW_LEVEL = 1.0
"""A slow speed word of intensity ``s`` >= 1 asks for at most the speed limit divided by
``1 + SLOW_LEVEL * s``: "slowly" (1) half the limit, "carefully" (1.5) the limit / 2.5."""


def speed_level(value: float, speed: float, lo: float, hi: float) -> float:
    """The offline model's new reference speed for a speed feature ``speed``.

    The rule, in fractions of the parameter's range ``[lo, hi]`` (``hi`` is the robot's speed
    limit, :class:`~heyrobot.costs.CostLimits` ``v_ref``), never in absolute speeds:

    - a nudge (``|speed| < 1``, "a bit faster") scales the current value: ``1 + 0.25 speed``
      faster (and at least ``0.3 speed`` m/s more), or ``1 - 0.3 |speed|`` slower;
    - a fast level (``speed >= 1``, "drive quickly") is at least ``lo + (hi - lo) *
      min(0.9, FAST_LEVEL + 0.1 (speed - 1))``, and the nudge if that is faster;
    - a slow level (``speed <= -1``, "drive slowly", "carefully") is at most ``lo + (hi - lo) /
      (1 + SLOW_LEVEL |speed|)``, or the current value if that is slower already.

    The result may exceed ``hi``; the caller clamps it. So every answer scales with the robot's
    limits: the same words on a robot with half the speed limit give half the speed.
    """
    finite = math.isfinite(lo) and math.isfinite(hi)
    if speed > 0:
        grown = value * (1.0 + 0.25 * speed)
        value = max(grown, value + 0.3 * speed) if finite else grown
        if speed >= 1.0 and finite:
            # "Drive quickly" means a fast speed, not just a bit faster than now.
            share = min(0.9, FAST_LEVEL + 0.1 * (speed - 1.0))
            value = max(value, lo + (hi - lo) * share)
    elif speed < 0:
        if speed <= -1.0 and finite:
            # ... and "drive slowly" a slow one, whatever the speed was.
            value = min(value, lo + (hi - lo) / (1.0 + SLOW_LEVEL * abs(speed)))
        else:
            value = value * max(0.2, 1.0 - 0.3 * abs(speed))
    return value


def _weights(ratings: Mapping[str, int]) -> dict[str, float]:
    mean = sum(ratings.values()) / max(1, len(ratings))
    if mean <= 0:
        return {k: 1.0 for k in ratings}
    return {k: v / mean for k, v in ratings.items()}


def _enforce_directions(
    start: Mapping[str, int], ratings: dict[str, int], delta: Mapping[str, float]
) -> None:
    """Adjust untouched terms so each targeted weight moves the intended way after
    normalisation (a raised rating capped at 10 still wins by lowering the others)."""
    up = {n for n, d in delta.items() if round(d) > 0}
    down = {n for n, d in delta.items() if round(d) < 0}
    others = [n for n in ratings if n not in up and n not in down]
    for _ in range(12):
        before, after = _weights(start), _weights(ratings)
        bad_up = [n for n in up if after[n] <= before[n] + 1e-9]
        bad_down = [n for n in down if after[n] >= before[n] - 1e-9]
        if not bad_up and not bad_down:
            return
        changed = False
        if bad_up:
            for n in others + sorted(down):
                if ratings[n] > 1:
                    ratings[n] -= 1
                    changed = True
        elif bad_down:
            for n in others + sorted(up):
                if ratings[n] < 10:
                    ratings[n] += 1
                    changed = True
        if not changed:
            return


def _weights_reason(feats: QueryFeatures) -> str:
    parts = []
    if feats.speed_value is not None:
        parts.append(f"drive at {feats.speed_value:.2f} m/s")
    elif feats.speed > 0:
        parts.append("drive faster")
    elif feats.speed < 0:
        parts.append("drive slower")
    if feats.smooth > 0:
        parts.append("move more smoothly")
    elif feats.smooth < 0:
        parts.append("allow sharper inputs")
    if feats.rotation > 0:
        parts.append("turn more freely")
    elif feats.rotation < 0:
        parts.append("turn less")
    if feats.path > 0:
        parts.append("track the path closely")
    elif feats.path < 0:
        parts.append("allow deviating from the path")
    if feats.distance_value is not None:
        parts.append(f"keep {feats.distance_value:.2f} m from humans")
    elif feats.distance > 0:
        parts.append("keep more distance to humans")
    elif feats.distance < 0:
        parts.append("allow getting closer to humans")
    if feats.places:
        parts.append("suit the place (" + ", ".join(feats.places) + ")")
    if not parts:
        return "The query asks for no change of emphasis; the ratings stay balanced."
    return "The query asks to " + ", ".join(parts) + "."
