"""The CostSpec DSL: cost specifications, the term library, the safe expression compiler.

A cost is a weighted sum of terms. Each term is either a library template (``contour``,
``lag``, ``goal``, ``velocity``, ...) or a custom expression in a small, allowlisted subset
of Python compiled straight to CasADi. :func:`compile_cost` turns a :class:`CostSpec` into
CasADi functions the MPC evaluates at every stage, after validating it; :class:`Behavior`
holds the active spec with its importance ratings and parameter values.
"""

from heyrobot.costs._behavior import DEFAULT_RATING as DEFAULT_RATING
from heyrobot.costs._behavior import (
    MAX_RATING,
    MIN_MANDATORY_RATING,
    Behavior,
    weights_from_ratings,
)
from heyrobot.costs._compile import CompiledCost, compile_cost
from heyrobot.costs._compile import normalize_spec as normalize_spec
from heyrobot.costs._expr import FUNCTIONS
from heyrobot.costs._expr import compile_expression as compile_expression
from heyrobot.costs._library import (
    BUILTIN_PARAMS,
    PAPER_SCALES,
    TEMPLATE_NAMES,
    TemplateScaling,
    library_terms,
    template_formula,
    template_role,
)
from heyrobot.costs._library import LibraryTerm as LibraryTerm
from heyrobot.costs._library import TemplateName as TemplateName
from heyrobot.costs._library import TemplateRole as TemplateRole
from heyrobot.costs._library import library_term as library_term
from heyrobot.costs._limits import DEFAULT_LIMITS, CostLimits
from heyrobot.costs._reference import language_reference
from heyrobot.costs._spec import (
    CostSpec,
    ParamSpec,
    TermSpec,
    parse_source,
)
from heyrobot.costs._symbols import FOLLOWED_NAMES as FOLLOWED_NAMES
from heyrobot.costs._symbols import (
    ContextLayout,
    symbol_reference,
)
from heyrobot.costs._symbols import SymbolInfo as SymbolInfo
from heyrobot.costs._templates import (
    MANDATORY_TEMPLATES,
    builtin_param,
    custom_term,
    follow_spec,
    reference_spec,
    reference_specs,
    template_term,
)
from heyrobot.costs._templates import ReferenceCost as ReferenceCost
from heyrobot.costs._weighted import BlendedCost, WeightedCost

__all__ = [
    "BUILTIN_PARAMS",
    "DEFAULT_LIMITS",
    "DEFAULT_RATING",
    "FOLLOWED_NAMES",
    "FUNCTIONS",
    "MANDATORY_TEMPLATES",
    "MAX_RATING",
    "MIN_MANDATORY_RATING",
    "PAPER_SCALES",
    "TEMPLATE_NAMES",
    "Behavior",
    "BlendedCost",
    "CompiledCost",
    "ContextLayout",
    "CostLimits",
    "CostSpec",
    "LibraryTerm",
    "ParamSpec",
    "ReferenceCost",
    "SymbolInfo",
    "TemplateName",
    "TemplateRole",
    "TemplateScaling",
    "TermSpec",
    "WeightedCost",
    "builtin_param",
    "compile_cost",
    "compile_expression",
    "custom_term",
    "follow_spec",
    "language_reference",
    "library_term",
    "library_terms",
    "normalize_spec",
    "parse_source",
    "reference_spec",
    "reference_specs",
    "symbol_reference",
    "template_formula",
    "template_role",
    "template_term",
    "weights_from_ratings",
]
