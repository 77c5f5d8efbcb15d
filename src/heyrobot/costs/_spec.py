"""The cost specification: what the Cost Generation assistant writes, as pydantic models.

The models are frozen, forbid extra fields and round-trip through JSON. Every field is
required (a null is how a language model says "not used"), and every field description is
written for the model that fills it in.
"""

from __future__ import annotations

import hashlib
import json
import math
import re

import pydantic
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from heyrobot.costs._expr import canonical_expression
from heyrobot.costs._library import (
    TEMPLATE_NAMES,
    TemplateName,
    TemplateScaling,
    template_formula,
)
from heyrobot.errors import CostSpecError

__all__ = ["CostSpec", "ParamSpec", "TermSpec", "parse_source"]

_IDENTIFIER = re.compile(r"[a-z][a-z0-9_]{0,39}\Z")
_MAX_DESCRIPTION = 300


def _identifier(value: str, what: str) -> str:
    if not _IDENTIFIER.match(value):
        raise ValueError(
            f"{what} {value!r} must be a snake_case identifier: a lowercase letter followed by "
            "up to 39 lowercase letters, digits or underscores"
        )
    return value


def _one_line(text: str) -> str:
    return " ".join(text.split())


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class ParamSpec(_Frozen):
    """A tunable parameter of the cost: a physical value that can change without a rebuild."""

    name: str = Field(
        description=(
            "snake_case identifier of the parameter, used by name inside term expressions, "
            "e.g. 'd_safe' or 'v_ref'. Must not clash with a symbol or function name."
        )
    )
    value: float = Field(description="Current value of the parameter, in its unit.")
    min: float = Field(description="Smallest sensible value (inclusive); the value is clamped.")
    max: float = Field(description="Largest sensible value (inclusive); the value is clamped.")
    unit: str = Field(description="Physical unit, e.g. 'm', 'm/s', 'rad', or '-' if none.")
    description: str = Field(description="One short sentence: what the parameter controls.")

    @field_validator("value", "min", "max", mode="before")
    @classmethod
    def _no_bool(cls, value: object) -> object:
        if isinstance(value, bool):
            raise ValueError(f"must be a number, not the boolean {value!r}")
        return value

    @field_validator("name")
    @classmethod
    def _check_name(cls, value: str) -> str:
        _identifier(value, "parameter name")
        if value.startswith("w_"):
            raise ValueError(
                f"parameter name {value!r} must not start with 'w_' (reserved for term weights)"
            )
        return value

    @field_validator("unit", "description")
    @classmethod
    def _check_text(cls, value: str) -> str:
        if len(value) > _MAX_DESCRIPTION:
            raise ValueError(f"keep it under {_MAX_DESCRIPTION} characters")
        return value

    @model_validator(mode="after")
    def _check_bounds(self) -> ParamSpec:
        if self.min > self.max:
            raise ValueError(
                f"parameter {self.name!r} has min {self.min} > max {self.max}: swap them"
            )
        return self

    def clamped(self, value: float | None = None) -> float:
        """A value clamped to ``[min, max]``.

        Args:
            value: The value to clamp (default: this parameter's value).

        Raises:
            CostSpecError: If the value is NaN.
        """
        number = self.value if value is None else float(value)
        if math.isnan(number):
            raise CostSpecError(f"parameter {self.name!r} got NaN: give a number")
        return min(max(number, self.min), self.max)


class TermSpec(_Frozen):
    """One term of the cost: either a library template or a custom expression."""

    name: str = Field(
        description=(
            "snake_case identifier of the term, unique within the cost, e.g. 'goal' or "
            "'keep_distance'. Its weight is called w_<name>."
        )
    )
    template: TemplateName | None = Field(
        description=(
            "Name of a library term to use as it is (contour, lag, goal, velocity, "
            "acceleration, angular_velocity, closest_human_distance, inverse_human_distance, "
            "safe_distance), or null when 'expr' is given instead."
        )
    )
    expr: str | None = Field(
        description=(
            "A custom term as one expression in Python syntax, or null when 'template' is "
            "given. Use only numbers, the listed symbols, declared parameters, + - * / , ** "
            "with a number exponent, and sqrt exp log tanh sin cos atan2 fabs fmin fmax "
            "if_else(condition, value_if_true, value_if_false). The value must be >= 0: "
            "square a quantity to minimise it, use 1/(q + eps) to maximise q."
        )
    )
    description: str = Field(description="One short sentence: what the term makes the robot do.")

    @model_validator(mode="before")
    @classmethod
    def _blank_expr_is_null(cls, data: object) -> object:
        # Some models write "" instead of null for the unused field.
        if isinstance(data, dict) and isinstance(data.get("expr"), str):
            if not data["expr"].strip() and data.get("template") is not None:
                return {**data, "expr": None}
        return data

    @field_validator("name")
    @classmethod
    def _check_name(cls, value: str) -> str:
        return _identifier(value, "term name")

    @field_validator("description")
    @classmethod
    def _check_description(cls, value: str) -> str:
        if len(value) > _MAX_DESCRIPTION:
            raise ValueError(f"keep the description under {_MAX_DESCRIPTION} characters")
        return value

    @model_validator(mode="after")
    def _check_kind(self) -> TermSpec:
        if self.expr is not None and not self.expr.strip():
            raise ValueError(f"term {self.name!r} has an empty 'expr': write the expression")
        if (self.template is None) == (self.expr is None):
            raise ValueError(
                f"term {self.name!r} must set exactly one of 'template' and 'expr' "
                "(the other must be null)"
            )
        return self


class CostSpec(_Frozen):
    """A whole stage cost: the weighted sum of its terms, plus its tunable parameters."""

    terms: tuple[TermSpec, ...] = Field(
        description=(
            "The cost terms. The stage cost is the sum of w_<name> * term over all terms, "
            "evaluated at every MPC stage. Always include the templates velocity, "
            "acceleration and angular_velocity."
        )
    )
    params: tuple[ParamSpec, ...] = Field(
        description=(
            "Tunable parameters used by the terms (e.g. v_ref for the velocity template, "
            "d_safe for safe_distance, or new ones your custom terms need). Use a parameter "
            "rather than a hard-coded number for any value a user may want to change. The "
            "bounds of v_ref and d_safe are fixed by the robot's configuration."
        )
    )
    scaling: TemplateScaling = Field(
        default="library",
        description=(
            "How the library templates are scaled: 'library' as the library writes them, "
            "'paper' normalised as the authors' cost generation offered them (contour and "
            "lag / 80, goal / 400, velocity / 9, acceleration / 16, angular velocity / "
            "2.56). Set by the cost generation assistant."
        ),
    )

    @classmethod
    def from_json(cls, data: str | bytes) -> CostSpec:
        """Parse a JSON document into a spec.

        Args:
            data: The JSON text.

        Raises:
            CostSpecError: If the JSON is malformed or does not match the schema.
        """
        try:
            return cls.model_validate_json(data)
        except pydantic.ValidationError as exc:
            raise CostSpecError(f"invalid cost specification: {exc}") from None

    def term(self, name: str) -> TermSpec:
        """The term called ``name``.

        Args:
            name: The term name.

        Raises:
            CostSpecError: If there is no such term.
        """
        for term in self.terms:
            if term.name == name:
                return term
        raise CostSpecError(
            f"no term named {name!r}; the terms are {', '.join(t.name for t in self.terms)}"
        )

    def param(self, name: str) -> ParamSpec:
        """The parameter called ``name``.

        Args:
            name: The parameter name.

        Raises:
            CostSpecError: If there is no such parameter.
        """
        for param in self.params:
            if param.name == name:
                return param
        raise CostSpecError(
            f"no parameter named {name!r}; the parameters are "
            f"{', '.join(p.name for p in self.params) or '(none)'}"
        )

    def to_source(self) -> str:
        """Render the cost as readable source, one line per parameter and per term.

        The format is::

            param v_ref = 2.5  # bounds [0.0, 3.0], unit "m/s": Reference forward speed.
            term w_goal * (goal_dist_sq)  # template goal: Drive to the goal.
            term w_keep * (fmax(0, 1 - closest_human_dist)**2)  # expr: Keep away.

        Each term line shows the weight ``w_<name>`` times the term's expression; the
        expression is valid cost-language source (library templates show their formula).
        :func:`parse_source` reads the format back.
        """
        lines = [
            "# Stage cost: J = sum of w_<term> * (<term expression>), at every MPC stage.",
        ]
        if self.scaling != "library":
            lines.append(f"scaling {self.scaling}  # the templates' formulas are scaled so")
        for param in self.params:
            lines.append(
                f"param {param.name} = {param.value!r}  # bounds [{param.min!r}, {param.max!r}], "
                f"unit {json.dumps(param.unit)}: {_one_line(param.description)}"
            )
        for term in self.terms:
            if term.template is not None:
                formula = template_formula(term.template, self.scaling)
                kind = f"template {term.template}"
            else:
                expr = term.expr or ""
                try:
                    formula = canonical_expression(expr)
                except CostSpecError:
                    formula = _one_line(expr).replace("#", "")
                kind = "expr"
            lines.append(
                f"term w_{term.name} * ({formula})  # {kind}: {_one_line(term.description)}"
            )
        return "\n".join(lines) + "\n"

    def structure_key(self) -> str:
        """A key that is equal for two specs exactly when they compile to the same structure.

        The key covers the term names and their templates or (normalised) expressions, in
        order, and the parameter names in order; it ignores descriptions, values and bounds,
        which change without a rebuild. Compare keys of normalised specs
        (``CompiledCost.spec``, ``Behavior.spec``): normalising may add terms and parameters.
        """
        parts: list[object] = []
        for term in self.terms:
            if term.expr is not None:
                try:
                    body = canonical_expression(term.expr)
                except CostSpecError:
                    body = term.expr
                parts.append([term.name, "expr", body])
            else:
                parts.append([term.name, "template", term.template])
        parts.append([param.name for param in self.params])
        if self.scaling != "library":
            parts.append(["scaling", self.scaling])
        digest = hashlib.sha256(json.dumps(parts, separators=(",", ":")).encode())
        return digest.hexdigest()


_TERM_LINE = re.compile(r"term w_([a-z][a-z0-9_]*) \* \((?P<expr>[^#]*)\)  # (?P<kind>[^:]*): ?")
_PARAM_LINE = re.compile(
    r"param ([a-z][a-z0-9_]*) = (?P<value>\S+)  # bounds \[(?P<min>[^,]+), (?P<max>[^\]]+)\], "
    r"unit "
)


def _float(text: str, line_no: int) -> float:
    try:
        value = float(text)
    except ValueError:
        raise CostSpecError(f"line {line_no}: {text!r} is not a number") from None
    return value


def parse_source(source: str, *, keep_templates: bool = True) -> CostSpec:
    """Read back the output of :meth:`CostSpec.to_source`.

    Args:
        source: Text in the ``to_source`` format. Lines starting with ``#`` and blank lines
            are ignored.
        keep_templates: When true, a line marked ``template <name>`` becomes that library
            term again; when false, every term becomes a custom ``expr`` with the rendered
            formula (which compiles to the same values).

    Raises:
        CostSpecError: If a line is not in the format.
    """
    if not isinstance(source, str):
        raise CostSpecError("the source must be a string")
    terms: list[TermSpec] = []
    params: list[ParamSpec] = []
    scaling: TemplateScaling = "library"
    try:
        for line_no, raw in enumerate(source.splitlines(), start=1):
            line = raw.strip()
            if not line or line.startswith("#"):
                continue
            if line.startswith("scaling "):
                value = line.removeprefix("scaling ").split("#", 1)[0].strip()
                if value not in ("library", "paper"):
                    raise CostSpecError(f"line {line_no}: unknown scaling {value!r}")
                # Rendered as expressions, the formulas carry their scale already.
                scaling = "paper" if value == "paper" and keep_templates else "library"
            elif line.startswith("param "):
                match = _PARAM_LINE.match(line)
                if match is None:
                    raise CostSpecError(f"line {line_no}: not a valid 'param' line: {line[:80]!r}")
                unit, end = json.JSONDecoder().raw_decode(line, match.end())
                if not isinstance(unit, str) or line[end : end + 1] != ":":
                    raise CostSpecError(f"line {line_no}: expected a quoted unit then ':'")
                params.append(
                    ParamSpec(
                        name=match.group(1),
                        value=_float(match.group("value"), line_no),
                        min=_float(match.group("min"), line_no),
                        max=_float(match.group("max"), line_no),
                        unit=unit,
                        description=line[end + 1 :].strip(),
                    )
                )
            elif line.startswith("term "):
                match = _TERM_LINE.match(line)
                if match is None:
                    raise CostSpecError(f"line {line_no}: not a valid 'term' line: {line[:80]!r}")
                kind = match.group("kind").strip()
                description = line[match.end() :].strip()
                if keep_templates and kind.startswith("template "):
                    template = kind.removeprefix("template ").strip()
                    if template not in TEMPLATE_NAMES:
                        raise CostSpecError(f"line {line_no}: unknown template {template!r}")
                    terms.append(
                        TermSpec.model_validate(
                            {
                                "name": match.group(1),
                                "template": template,
                                "expr": None,
                                "description": description,
                            }
                        )
                    )
                else:
                    terms.append(
                        TermSpec(
                            name=match.group(1),
                            template=None,
                            expr=match.group("expr").strip(),
                            description=description,
                        )
                    )
            else:
                raise CostSpecError(
                    f"line {line_no}: expected a line starting with 'param ' or 'term ', got "
                    f"{line[:80]!r}"
                )
        return CostSpec(terms=tuple(terms), params=tuple(params), scaling=scaling)
    except pydantic.ValidationError as exc:
        raise CostSpecError(f"the source describes an invalid cost: {exc}") from None
    except json.JSONDecodeError as exc:
        raise CostSpecError(f"bad quoted unit in the source: {exc}") from None
