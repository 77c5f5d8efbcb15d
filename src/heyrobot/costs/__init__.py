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
from heyrobot.costs._bench import benchmark_compile_cost as benchmark_compile_cost
from heyrobot.costs._compile import CompiledCost, compile_cost
from heyrobot.costs._compile import ValidationSample as ValidationSample
from heyrobot.costs._compile import normalize_spec as normalize_spec
from heyrobot.costs._expr import FUNCTIONS
from heyrobot.costs._expr import MAX_DEPTH as MAX_DEPTH
from heyrobot.costs._expr import MAX_EXPONENT as MAX_EXPONENT
from heyrobot.costs._expr import MAX_LITERAL as MAX_LITERAL
from heyrobot.costs._expr import MAX_NODES as MAX_NODES
from heyrobot.costs._expr import MAX_SOURCE_LENGTH as MAX_SOURCE_LENGTH
from heyrobot.costs._expr import canonical_expression as canonical_expression
from heyrobot.costs._expr import compile_expression as compile_expression
from heyrobot.costs._expr import expression_names as expression_names
from heyrobot.costs._limits import DEFAULT_LIMITS, CostLimits
from heyrobot.costs._limits import MAX_WORKSPACE as MAX_WORKSPACE
from heyrobot.costs._limits import Workspace as Workspace
from heyrobot.costs._reference import language_reference
from heyrobot.costs._spec import (
    TEMPLATE_NAMES,
    CostSpec,
    ParamSpec,
    TermSpec,
    parse_source,
)
from heyrobot.costs._spec import TemplateName as TemplateName
from heyrobot.costs._symbols import FOLLOWED_NAMES as FOLLOWED_NAMES
from heyrobot.costs._symbols import INPUT_NAMES as INPUT_NAMES
from heyrobot.costs._symbols import STATE_NAMES as STATE_NAMES
from heyrobot.costs._symbols import (
    ContextLayout,
    symbol_reference,
)
from heyrobot.costs._symbols import SymbolInfo as SymbolInfo
from heyrobot.costs._templates import (
    BUILTIN_PARAMS,
    MANDATORY_TEMPLATES,
    builtin_param,
    custom_term,
    follow_spec,
    library_terms,
    reference_spec,
    reference_specs,
    template_term,
)
from heyrobot.costs._templates import FOLLOW_STANDOFF_SCALE as FOLLOW_STANDOFF_SCALE
from heyrobot.costs._templates import INVERSE_DISTANCE_EPS as INVERSE_DISTANCE_EPS
from heyrobot.costs._templates import SAFE_DISTANCE_SCALE as SAFE_DISTANCE_SCALE
from heyrobot.costs._templates import LibraryTerm as LibraryTerm
from heyrobot.costs._templates import ReferenceCost as ReferenceCost
from heyrobot.costs._templates import library_term as library_term
from heyrobot.costs._weighted import BlendedCost, WeightedCost

__all__ = [
    "BUILTIN_PARAMS",
    "DEFAULT_LIMITS",
    "FUNCTIONS",
    "MANDATORY_TEMPLATES",
    "MAX_RATING",
    "MIN_MANDATORY_RATING",
    "TEMPLATE_NAMES",
    "Behavior",
    "BlendedCost",
    "CompiledCost",
    "ContextLayout",
    "CostLimits",
    "CostSpec",
    "ParamSpec",
    "TermSpec",
    "WeightedCost",
    "builtin_param",
    "compile_cost",
    "custom_term",
    "follow_spec",
    "language_reference",
    "library_terms",
    "parse_source",
    "reference_spec",
    "reference_specs",
    "symbol_reference",
    "template_term",
    "weights_from_ratings",
]
