"""The offline backend: a deterministic interpreter of the assistants' prompts.

:class:`StubClient` answers the same structured requests a real model gets, with no network
and no key. It reads only the machine-readable context block that every assistant prompt
ends with (a fenced block opened by three backticks and the word ``context``, holding one
JSON object) and the images attached to the messages; it decides which assistant asks from
the requested response model's fields.

Its reading of a request is the project's local one,
:func:`heyrobot.assistants.interpret_query` (the lexicon is data, in
``heyrobot.assistants._lexicon``), and its Capability answer is the local router's,
:func:`heyrobot.assistants.guess_route`. The package itself has three modules:

- ``_client``: :class:`StubClient` (finds the context block, picks the answer, records
  :attr:`StubClient.calls`);
- ``_answers``: the Capability, Cost Generation and Weight Retrieval answers (features ->
  route, terms, ratings and parameter values), and a new cost with its weights in one answer
  (the two answers computed as for the separate requests);
- ``_scene``: the camera answer from the pixels alone (walls at the image sides,
  pedestrian-coloured blobs), decoding the PNG with :func:`heyrobot.images.decode_png`
  (``_client`` adds the weights for its description in the one-trip request).

``interpret_query``, ``guess_route`` and ``Features`` (the same class as
:class:`heyrobot.assistants.QueryFeatures`) are importable from here too.
"""

from __future__ import annotations

from heyrobot.assistants import QueryFeatures, guess_route, interpret_query
from heyrobot.assistants.offline._client import StubClient
from heyrobot.assistants.offline._scene import SceneStats, analyse_image, decode_png, describe_scene

Features = QueryFeatures
"""The features a query expresses (:class:`heyrobot.assistants.QueryFeatures`)."""

__all__ = [
    "Features",
    "SceneStats",
    "StubClient",
    "analyse_image",
    "decode_png",
    "describe_scene",
    "guess_route",
    "interpret_query",
]
