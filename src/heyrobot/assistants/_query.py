"""The local query interpreter: what a spoken request asks for, without a language model.

:func:`interpret_query` reads a request as a small semantic parser does:

- the query is tokenised (contractions expanded, quantities such as ``1.5m``, ``80 cm``,
  ``0.5 m/s`` and ``two meters`` extracted first);
- a lexicon (:mod:`heyrobot.assistants._lexicon`, data only) maps words and short phrases to
  *features* (speed, smoothness, rotation, path adherence, distance to humans, tasks, places,
  crowding, perception), each with a polarity;
- negation (``don't``, ``never``, ``without``, ``stop``...), complaints (``too fast``) and
  intensity (``a bit``, ``much``, ``as ... as possible``) modify the polarity and strength.

The result, :class:`QueryFeatures`, is what the router
(:func:`~heyrobot.assistants.guess_route`) and the offline model's answers are computed from.
It reads at most :data:`MAX_INTERPRETED_CHARS` characters, in time linear in the query.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

from heyrobot.assistants._lexicon import (
    BARE_DISTANCE_NOUNS,
    CLAUSE_BREAKS,
    CONTRACTIONS,
    FAR_WORDS,
    FLEE_WORDS,
    FOLLOW_CLOSELY_WORDS,
    NAMED_DISTANCES,
    NUMBER_WORDS,
    ON_TRACK_PHRASES,
    PATH_WORDS,
    PERCEIVE_VERBS,
    PLACES,
    SAFE_DISTANCE_PHRASES,
    SCENE_KINDS,
    SPEED_NOUNS,
    TASK_VERBS,
    TOO_MUCH_PHRASES,
    TOP_SPEED_PHRASES,
    UNITS,
    WORD_FEATURES,
    Effect,
    PlaceEffect,
    split_words,
)

__all__ = ["MAX_INTERPRETED_CHARS", "QueryFeatures", "interpret_query"]

MAX_INTERPRETED_CHARS = 4000
"""The interpreter reads at most this many characters of a query (a spoken request is far
shorter)."""


@dataclass
class QueryFeatures:
    """What a query asks for, as signed strengths (positive = more of it).

    Built by :func:`interpret_query`; the fields are plain values so that the answers and
    the router can read them directly.
    """

    speed: float = 0.0
    """Faster (> 0) or slower (< 0)."""
    smooth: float = 0.0
    """Smoother, gentler inputs (> 0) or more aggressive ones (< 0)."""
    rotation: float = 0.0
    """More freedom to turn (> 0) or less turning (< 0)."""
    path: float = 0.0
    """Stick closer to the reference path (> 0) or allow deviating from it (< 0)."""
    goal: float = 0.0
    """More emphasis on reaching the goal."""
    distance: float = 0.0
    """More distance to humans (> 0) or less (< 0), asked for explicitly."""
    soft_distance: float = 0.0
    """More distance to humans implied by the place (tunes existing terms only)."""
    attract: float = 0.0
    """Stay closer to the followed human (> 0)."""
    speed_value: float | None = None
    """An explicit speed in m/s."""
    distance_value: float | None = None
    """An explicit distance in m."""
    tasks: set[str] = field(default_factory=set)
    """Tasks named: ``path``, ``goal``, ``follow``, ``minimize``, ``maximize``, ``safe``."""
    places: list[str] = field(default_factory=list)
    """Kinds of place recognised (``hospital``, ``factory``...)."""
    crowd: float = 0.0
    """Crowded (> 0) or empty of people (< 0)."""
    space: float = 0.0
    """Narrow, confined (> 0) or open, wide (< 0)."""
    perceive: bool = False
    """The query asks to sense the surroundings and adapt."""
    dropped: set[str] = field(default_factory=set)
    """Tasks the query abandons ("forget the path")."""
    mentions: set[str] = field(default_factory=set)
    """Topics named without a direction (e.g. ``speed`` in "adapt your speed")."""

    @property
    def concrete(self) -> bool:
        """Whether the query says anything concrete beyond "perceive and adapt"."""
        return bool(
            self.speed
            or self.smooth
            or self.rotation
            or self.path
            or self.goal
            or self.distance
            or self.attract
            or self.speed_value is not None
            or self.distance_value is not None
            or self.tasks
            or self.places
            or self.crowd
            or self.space
        )


def _word_table() -> dict[str, tuple[Effect, ...]]:
    table: dict[str, tuple[Effect, ...]] = {}
    for words, effects in WORD_FEATURES:
        for word in split_words(words):
            table[word] = table.get(word, ()) + effects
    return table


def _place_table() -> dict[str, tuple[str, PlaceEffect]]:
    table: dict[str, tuple[str, PlaceEffect]] = {}
    for kind, words, effect in PLACES:
        for word in split_words(words):
            table[word] = (kind, effect)
    return table


_WORDS = _word_table()
"""Word or phrase -> effects."""
_PLACES = _place_table()
"""Word or phrase -> (place kind, effect)."""
_MAX_PHRASE = max(len(p.split()) for p in {*_WORDS, *_PLACES})
_CONTRACTIONS = tuple((re.compile(pattern), repl) for pattern, repl in CONTRACTIONS)

_NUMBER = (
    r"(\d+(?:[.,]\d+)?|"
    + "|".join(re.escape(w) for w in sorted(NUMBER_WORDS, key=len, reverse=True))
    + r")"
)
_MINUS = re.compile(r"(?<![\w.])-(?=\d)")
"""A minus sign: right before a digit, not inside a word (the "- " of a bullet point is not)."""
# A negative quantity ("-1 m", "minus one metre") must reach the assistants as asked, to be
# clamped there and reported, not silently read as its absolute value.
_QUANTITY = re.compile(
    r"(?<![\w.])(minus\s+)?"
    + _NUMBER
    + r"\s*(?:-\s*)?("
    + "|".join(u for u, _, _ in UNITS)
    + r")\b"
    r"(?:\s+and\s+a\s+half\b)?"
)
_UNIT_RES = tuple((re.compile(r"(?:" + u + r")\Z"), kind, f) for u, kind, f in UNITS)
_BARE_DISTANCE = re.compile(
    r"\bdistance\s+of\s+(?:at\s+least\s+)?(minus\s+)?(\d+(?:[.,]\d+)?)\b(?!\s*%)"
)
# The look-behind starts a match only at the first digit of a run: without it, a long run of
# digits is scanned once from every digit (quadratic).
_PERCENT = re.compile(r"(?<!\d)(\d+(?:[.,]\d+)?)\s*(?:%|percent|per\s+cent)")


def _parse_quantities(text: str) -> tuple[str, list[tuple[str, float]]]:
    """Replace quantities by ``qtyN`` tokens; return the text and (kind, SI value) pairs."""
    found: list[tuple[str, float]] = []

    def replace(match: re.Match[str]) -> str:
        sign, number, unit = match.group(1), match.group(2), match.group(3)
        value = NUMBER_WORDS.get(number)
        if value is None:
            value = float(number.replace(",", "."))
        if match.group(0).rstrip().endswith("half") and "and a half" in match.group(0):
            value += 0.5
        if sign:
            value = -value
        unit_norm = re.sub(r"\s+", " ", unit)
        for pattern, kind, factor in _UNIT_RES:
            if pattern.match(unit_norm):
                found.append((kind, value * factor))
                return f" qty{kind} "
        return match.group(0)

    text = _QUANTITY.sub(replace, text)
    for match in _BARE_DISTANCE.finditer(text):
        value = float(match.group(2).replace(",", "."))
        found.append(("distance", -value if match.group(1) else value))
    return text, found


_STOP = re.compile(
    r"\s*(?:please\s*,?\s*)?(?:stop|halt|freeze|stand still|stay still|stay put|"
    r"wait here|wait)(?:\s+(?:now|here|right now|immediately|moving|driving))*"
    r"\s*,?\s*(?:please)?[\s.!]*\Z"
)
_AVOID_HUMANS = re.compile(
    r"\b(?:avoid|evade|dodge|steer clear of|stay clear of|keep clear of)\s+(?:the\s+|any\s+|"
    r"all\s+|other\s+)?(?:closest\s+|nearest\s+)?(?:humans?|people|persons?|pedestrians?|"
    r"crowds?)\b"
)
_AS_FAR_AS_POSSIBLE = re.compile(
    r"\bas (?:much|far|far away|distant) as (?:possible|you can)\b|\bat all costs\b"
)
_HUMAN_PRESENCE_NEG = re.compile(
    r"\b(?:without|no|free of|devoid of|not any|zero|never any)\s+(?:any\s+|other\s+)?"
    r"(?:humans?|people|persons?|pedestrians?|one|body|workers?|crowds?|visitors?|staff)\b"
)
_HUMAN_PRESENCE_POS = re.compile(
    r"\b(?:with|full of|lots of|many|plenty of|several|some|few|crowds? of)\s+"
    r"(?:other\s+)?(?:humans|people|persons|pedestrians|workers|visitors|customers|kids|"
    r"children|patients|shoppers|passengers|travellers|travelers|students)\b"
)


@dataclass
class _Token:
    text: str
    features: tuple[Effect, ...]
    place: tuple[str, PlaceEffect] | None = None


def _tokenise(text: str) -> list[_Token]:
    words = re.findall(r"qty(?:speed|distance)|[a-z]+|[,.;:!?]", text)
    out: list[_Token] = []
    i = 0
    while i < len(words):
        matched = False
        for n in range(min(_MAX_PHRASE, len(words) - i), 0, -1):
            phrase = " ".join(words[i : i + n])
            if phrase in _WORDS or phrase in _PLACES:
                out.append(_Token(phrase, _WORDS.get(phrase, ()), _PLACES.get(phrase)))
                i += n
                matched = True
                break
        if not matched:
            out.append(_Token(words[i], ()))
            i += 1
    return out


def _clause_window(tokens: Sequence[_Token], i: int, before: int, after: int) -> list[_Token]:
    """Tokens around ``i`` within ``before``/``after`` steps, not crossing a clause break."""
    left: list[_Token] = []
    j = i - 1
    while j >= 0 and len(left) < before and tokens[j].text not in CLAUSE_BREAKS:
        left.append(tokens[j])
        j -= 1
    right: list[_Token] = []
    j = i + 1
    while j < len(tokens) and len(right) < after and tokens[j].text not in CLAUSE_BREAKS:
        right.append(tokens[j])
        j += 1
    return left + right


def _has(tokens: Iterable[_Token], feature: str) -> bool:
    return any(f == feature for t in tokens for f, _ in t.features)


def _modifiers(tokens: Sequence[_Token], i: int) -> tuple[float, float]:
    """Sign (-1 under negation / complaint) and intensity of the word at ``i``."""
    left = _clause_window(tokens, i, 6, 0)
    right = _clause_window(tokens, i, 0, 3)
    sign = 1.0
    if _has(left, "too"):
        sign = -1.0
    elif _has(left, "neg"):
        sign = -1.0
    if _has(left, "less") and not _has(left, "neg"):
        sign = -sign
    if _has(left, "fear"):
        sign = -sign  # "don't be afraid to speed up"
    if _has(right[:2], "enough") and _has(left, "neg"):
        sign = 1.0  # "not fast enough" asks for more
    strength = 1.0
    around = left + right
    if _has(left, "mild") or _has(right[:2], "mild"):
        strength = 0.5
    if _has(left, "strong") or _has(right[:2], "strong"):
        strength = 1.6
    if _has(around, "extreme") or (any(t.text == "as" for t in left) and _has(right, "extreme")):
        strength = 2.2
    text = tokens[i].text
    if text.endswith("est") or text in TOP_SPEED_PHRASES:
        strength = max(strength, 2.0)
    return sign, strength


def interpret_query(query: str) -> QueryFeatures:
    """Turn a user query (or a camera description) into :class:`QueryFeatures`.

    Args:
        query: Free text.

    Returns:
        The features the query expresses.

    Example:
        >>> interpret_query("Don't go so fast.").speed < 0
        True
    """
    text = query[:MAX_INTERPRETED_CHARS].lower().replace("\u2019", "'").replace("\u2018", "'")
    for pattern, repl in _CONTRACTIONS:
        text = pattern.sub(repl, text)
    # Hyphens join words ("left-hand"); a minus right before a digit is a sign ("-1 m").
    text = _MINUS.sub("minus ", text).replace("-", " ")
    text, quantities = _parse_quantities(text)
    feats = QueryFeatures()
    no_humans = bool(_HUMAN_PRESENCE_NEG.search(text))
    with_humans = bool(_HUMAN_PRESENCE_POS.search(text))
    tokens = _tokenise(text)
    has_human = any(f == "human" for t in tokens for f, _ in t.features)
    has_human_ref = has_human and not no_humans

    for i, tok in enumerate(tokens):
        if tok.place is not None:
            kind, (ds, dm, dd, dc, dp, dsp) = tok.place
            sign, strength = _modifiers(tokens, i)
            if kind in SCENE_KINDS and sign < 0:
                ds, dm, dd, dc, dp, dsp = (-ds * 0.5, -dm * 0.5, -dd, -dc, -dp, -dsp)
            if kind in feats.places:
                continue  # "narrow, confined corridor" is one narrow place
            feats.places.append(kind)
            k = min(strength, 1.6)
            feats.speed += ds * k
            feats.smooth += dm * k
            feats.soft_distance += dd * k
            feats.crowd += dc * k
            feats.path += dp * k
            feats.space += dsp * k
        for name, polarity in tok.features:
            window = _clause_window(tokens, i, 4, 4)
            if name in {"speed", "smooth"}:
                sign, strength = _modifiers(tokens, i)
                setattr(feats, name, getattr(feats, name) + polarity * sign * strength)
            elif name == "rotation":
                _rotation(feats, tokens, i, polarity)
            elif name == "path_keep":
                sign, strength = _modifiers(tokens, i)
                path_here = _has(window, "path_noun") or bool(PATH_WORDS & set(tok.text.split()))
                if polarity > 0 and tok.text in ON_TRACK_PHRASES:
                    feats.path += sign * strength
                    continue
                if polarity > 0 and not path_here:
                    # "follow the human closely" is about the human, not the path.
                    if _has(window, "human") and tok.text in FOLLOW_CLOSELY_WORDS:
                        feats.attract += strength
                    continue
                feats.path += polarity * sign * strength
                if polarity * sign > 0:
                    feats.tasks.add("path")
            elif name == "path_noun":
                if _has([tok], "follow_verb") and _has(_clause_window(tokens, i, 0, 4), "human"):
                    continue
                if (
                    _has(window, "human")
                    and _has(window, "follow_verb")
                    and not _has([tokens[j] for j in range(max(0, i - 3), i)], "follow_verb")
                ):
                    continue
                if _dropped(tokens, i):
                    feats.dropped.add("path")
                    continue
                feats.tasks.add("path")
            elif name == "goal_noun":
                if _dropped(tokens, i):
                    feats.dropped.add("goal")
                    continue
                feats.tasks.add("goal")
                sign, strength = _modifiers(tokens, i)
                if _has(window, "emphasis"):
                    feats.goal += 1.0
                if _has(window, "speed") and sign > 0:
                    feats.goal += 0.5
            elif name == "follow_verb":
                right = _clause_window(tokens, i, 0, 6)
                if _has(right, "human") and not _has(right[:2], "path_noun"):
                    if _has(_clause_window(tokens, i, 3, 0), "neg") or _has(
                        _clause_window(tokens, i, 3, 0), "drop"
                    ):
                        feats.dropped.add("follow")
                    else:
                        feats.tasks.add("follow")
            elif name == "max_cue" and has_human_ref:
                # "maximise the distance to people" or "as far as possible"; not "maximum comfort"
                if (
                    " " in tok.text
                    or _has(window, "distance_noun")
                    or (tok.text in FLEE_WORDS and _has(window, "human"))
                ):
                    feats.tasks.add("maximize")
            elif name == "min_cue" and has_human_ref:
                if _has(window, "human") or _has(window, "distance_noun"):
                    feats.tasks.add("minimize")
            elif name == "distance_noun" and (
                has_human_ref
                or _has([tok], "safe_cue")
                or (not has_human and tok.text in BARE_DISTANCE_NOUNS)
            ):
                _distance(feats, tokens, i, anywhere=not has_human or _mentions(tokens, "between"))
            elif name == "near" and has_human_ref:
                sign, strength = _modifiers(tokens, i)
                if _has(_clause_window(tokens, i, 3, 4), "human") or _has(
                    _clause_window(tokens, i, 2, 0), "too"
                ):
                    if _has(_clause_window(tokens, i, 3, 0), "too") or sign < 0:
                        feats.distance += strength
                    else:
                        feats.distance -= strength
                        feats.attract += strength
            elif name in {"perceive_word", "adapt_word"}:
                feats.mentions.add(name)
        if tok.text in SPEED_NOUNS:
            _speed_word(feats, tokens, i)

    if no_humans:
        if "empty" not in feats.places:
            feats.places.append("empty")
            feats.speed += 1.0
            feats.crowd -= 1.0
    elif with_humans and "crowded" not in feats.places:
        feats.crowd += 0.5
        feats.speed -= 0.5
        feats.smooth += 0.5

    for kind, value in quantities:
        if kind == "speed":
            feats.speed_value = value
        elif has_human_ref or "follow" in feats.tasks or "distance" in text:
            feats.distance_value = value
    for match in _PERCENT.finditer(text):
        pct = float(match.group(1).replace(",", ".")) / 100.0
        if feats.speed > 0:
            feats.speed = pct * 4.0
        elif feats.speed < 0:
            feats.speed = -pct * 3.3
    if "walking pace" in text or "walking speed" in text:
        feats.speed_value = 1.3
    # Whitespace runs collapsed: the pattern's neighbouring \s* would backtrack cubically.
    if _STOP.match(" ".join(text.split())):
        feats.speed_value = 0.0
    if feats.distance_value is not None and has_human_ref:
        if not feats.tasks & {"follow", "minimize", "maximize"}:
            feats.tasks.add("safe")
    if (
        feats.distance > 0
        and not feats.tasks & {"follow", "minimize", "maximize"}
        and (_has(tokens, "safe_cue") or _has(tokens, "at_least"))
    ):
        feats.tasks.add("safe")
    if (
        has_human_ref
        and _AS_FAR_AS_POSSIBLE.search(text)
        and (feats.distance > 0 or "avoid" in text.split())
        and not feats.tasks & {"follow", "minimize"}
    ):
        feats.tasks.add("maximize")
        feats.tasks.discard("safe")
    if ("minimize" in feats.tasks or "follow" in feats.tasks) and "maximize" in feats.tasks:
        feats.tasks.discard("minimize")
    if "follow" in feats.tasks and "path" in feats.tasks and not _path_after_follow(tokens):
        feats.tasks.discard("path")
    feats.speed = max(-2.5, min(2.5, feats.speed))
    feats.smooth = max(-2.5, min(2.5, feats.smooth))
    if _AVOID_HUMANS.search(text) and not feats.tasks & {"maximize", "follow", "minimize"}:
        feats.distance += 1.0
        feats.tasks.add("safe")
    feats.tasks -= feats.dropped
    feats.perceive = "adapt_word" in feats.mentions or (
        "perceive_word" in feats.mentions and _perceive_verb(tokens)
    )
    return feats


def _dropped(tokens: Sequence[_Token], i: int) -> bool:
    """Whether the task word at ``i`` is being abandoned ("forget the path", "instead of
    the goal", "don't follow the path", "stop going to the goal")."""
    left = _clause_window(tokens, i, 4, 0)
    if _has(left, "drop"):
        return True
    if _has(left, "neg") and (_has(left, "follow_verb") or any(t.text in TASK_VERBS for t in left)):
        return True
    return any(t.text == "anymore" for t in _clause_window(tokens, i, 0, 3))


def _path_after_follow(tokens: Sequence[_Token]) -> bool:
    for i, tok in enumerate(tokens):
        if _has([tok], "follow_verb"):
            right = _clause_window(tokens, i, 0, 3)
            if _has(right, "path_noun"):
                return True
    return False


def _perceive_verb(tokens: Sequence[_Token]) -> bool:
    return any(t.text in PERCEIVE_VERBS for t in tokens) or any(t.text == "check" for t in tokens)


def _speed_word(feats: QueryFeatures, tokens: Sequence[_Token], i: int) -> None:
    window = _clause_window(tokens, i, 3, 2)
    sign, strength = _modifiers(tokens, i)
    right = [t.text for t in _clause_window(tokens, i, 0, 3)]
    if "up" in right and not _has(window, "neg"):
        feats.speed += strength
    elif "down" in right and not _has(window, "neg"):
        feats.speed -= strength
    elif _has(window, "more") and not _has(window, "neg"):
        feats.speed += strength
    elif _has(window, "less") or (_has(window, "more") and _has(window, "neg")):
        feats.speed -= strength
    else:
        feats.mentions.add("speed")


def _rotation(feats: QueryFeatures, tokens: Sequence[_Token], i: int, polarity: float) -> None:
    tok = tokens[i]
    window = _clause_window(tokens, i, 4, 3)
    left = _clause_window(tokens, i, 4, 0)
    sign, strength = _modifiers(tokens, i)
    if polarity != 0.0:
        feats.rotation += polarity * sign * strength
        if polarity < 0:
            feats.smooth += 0.3 * strength
        return
    if tok.text in {"heading"}:
        return
    more = _has(window, "more")
    less = _has(window, "less")
    neg = _has(left, "neg")
    too = _has(left, "too")
    if _has(left, "fear"):
        more, neg = neg or more, not neg  # "don't be afraid to turn" = turn more
    right = _clause_window(tokens, i, 0, 3)
    if _has(right, "enough") and neg:
        more, neg = True, False  # "doesn't turn enough"
    if _has(right, "too") or any(t.text in TOO_MUCH_PHRASES for t in right):
        too = True  # "it turns too much"
    if _has(window, "smooth") or _has(window, "mild") and not more:
        return
    if too:
        feats.rotation -= strength
        feats.smooth += 0.3
    elif less and not neg:
        feats.rotation -= strength
        feats.smooth += 0.3
    elif more and not neg:
        feats.rotation += strength
    elif neg and more:
        feats.rotation -= strength
    elif neg:
        feats.rotation -= strength
        feats.smooth += 0.3
    elif _has(window, "speed"):
        # "turn faster"/"rotate quickly": faster turning, not faster driving.
        feats.rotation += strength
    else:
        feats.mentions.add("rotation")


def _mentions(tokens: Sequence[_Token], word: str) -> bool:
    return any(t.text == word for t in tokens)


def _distance(
    feats: QueryFeatures, tokens: Sequence[_Token], i: int, *, anywhere: bool = False
) -> None:
    window = _clause_window(tokens, i, 5, 5)
    left = _clause_window(tokens, i, 5, 0)
    sign, strength = _modifiers(tokens, i)
    text = tokens[i].text
    if anywhere:
        # "more distance." / "more space between you and people": the object is implied or
        # lies across a conjunction
        if not (
            _has(window, "more")
            or _has(window, "less")
            or _has(tokens, "human")
            or _has([tokens[i]], "safe_cue")
        ):
            return
    elif (
        not _has(window, "human")
        and not _has([tokens[i]], "safe_cue")
        and text not in NAMED_DISTANCES
    ):
        return
    if _has(window, "max_cue") or _has(window, "min_cue"):
        return
    if _has(window, "less") and not _has(left, "neg"):
        feats.distance -= strength
        return
    if _has(left, "neg") and _has(window, "more"):
        feats.distance -= strength
        return
    if _has(left, "too") and text in FAR_WORDS:
        feats.distance -= strength
        return
    if (
        _has(left, "neg")
        and (text in FAR_WORDS or text == "distance")
        and not (_has(window, "near"))
    ):
        # "don't go far from the human" -> less distance; "don't get close" handled by near.
        if not _has(window, "at_least"):
            feats.distance -= strength
            return
    feats.distance += strength
    if text in SAFE_DISTANCE_PHRASES or _has(window, "at_least"):
        feats.tasks.add("safe")
