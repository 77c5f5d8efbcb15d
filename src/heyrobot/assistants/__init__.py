"""The four assistants of the paper and the pipeline that chains them.

- :class:`CapabilityAssistant` routes a query: ``"new_cost"``, ``"perceive"`` or ``"update"``.
- :class:`CostGenerationAssistant` writes a new :class:`~heyrobot.costs.CostSpec`.
- :class:`CameraAssistant` describes the camera image for driving.
- :class:`WeightRetrievalAssistant` rates each term 0-10 and sets the tunable parameters.
- :class:`Pipeline` chains them and returns a :class:`Reconfiguration`. By default every
  request is live after one round trip to the model: the likely routes run beside the
  capability decision, and a new cost or a camera description comes with its ratings and
  parameter values in the same answer (:class:`CostAndWeightsAnswer`,
  :class:`SceneAndWeightsAnswer`). A value asked for outside its bounds is clamped and
  reported (:class:`ClampedParam`).
- :func:`guess_route` is the cheap local router the pipeline speculates with: the route a
  query probably takes, from :func:`interpret_query` (a small rule-based reading of the
  request, :class:`QueryFeatures`) and the roles of the current cost's terms, with no
  language model. The offline model (:mod:`heyrobot.assistants.offline`, the ``"stub"``
  backend; :func:`offline_client`) answers with the same rules.

Each assistant owns its prompt (``prompts/<name>.md``), its response model and its
validation; invalid answers are retried with the problem fed back to the model.
"""

from __future__ import annotations

import typing
from typing import Any

from heyrobot.assistants._camera import CameraAssistant
from heyrobot.assistants._capability import CapabilityAssistant
from heyrobot.assistants._cost_generation import (
    PAPER_TEMPLATES,
    CostGenerationAssistant,
    GeneratedCost,
    TemplateSet,
)
from heyrobot.assistants._models import (
    CameraAnswer,
    CapabilityAnswer,
    CostAndWeightsAnswer,
    CostGenerationAnswer,
    ParamValue,
    Rating,
    Route,
    SceneAndWeightsAnswer,
    WeightAnswer,
)
from heyrobot.assistants._offline_default import offline_client
from heyrobot.assistants._pipeline import (
    MAX_QUERY_CHARS,
    Pipeline,
    Reconfiguration,
    summarize_change,
)
from heyrobot.assistants._query import QueryFeatures, interpret_query
from heyrobot.assistants._router import RouteGuess, guess_route, route_query
from heyrobot.assistants._weight_retrieval import (
    ClampedParam,
    RetrievedWeights,
    WeightRetrievalAssistant,
)

if typing.TYPE_CHECKING:  # loaded lazily, by __getattr__ below
    from heyrobot.assistants.offline import StubClient

__all__ = [
    "MAX_QUERY_CHARS",
    "PAPER_TEMPLATES",
    "CameraAnswer",
    "CameraAssistant",
    "CapabilityAnswer",
    "CapabilityAssistant",
    "ClampedParam",
    "CostAndWeightsAnswer",
    "CostGenerationAnswer",
    "CostGenerationAssistant",
    "GeneratedCost",
    "ParamValue",
    "Pipeline",
    "QueryFeatures",
    "Rating",
    "Reconfiguration",
    "RetrievedWeights",
    "Route",
    "RouteGuess",
    "SceneAndWeightsAnswer",
    "StubClient",
    "TemplateSet",
    "WeightAnswer",
    "WeightRetrievalAssistant",
    "guess_route",
    "interpret_query",
    "offline_client",
    "route_query",
    "summarize_change",
]


def __getattr__(name: str) -> Any:
    # The offline model is loaded on first use (it is built on the modules above).
    if name == "StubClient":
        from heyrobot.assistants.offline import StubClient

        globals()["StubClient"] = StubClient
        return StubClient
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
