"""The words the local query interpreter knows, as data.

Everything here is plain tuples, dicts and frozensets; :mod:`heyrobot.assistants._query`
builds its lookup tables from them once at import and holds the grammar (tokenising,
negation, clause windows). A word list is one string of comma-separated entries; an entry is
a word or a phrase of several words, matched greedily, longest first, over the token stream.

Each entry of :data:`WORD_FEATURES` gives its words one or more *effects* ``(name,
polarity)``. A non-zero polarity moves a feature directly (``speed``, ``smooth``,
``rotation``, ``path_keep``); a zero polarity marks a *cue* that the grammar reads in context:

- nouns and verbs of a topic: ``rotation`` (turning words), ``path_noun``, ``goal_noun``,
  ``human``, ``follow_verb``, ``distance_noun``, ``perceive_word``, ``adapt_word``;
- what is asked of the topic: ``max_cue``, ``min_cue``, ``safe_cue``, ``near``, ``at_least``,
  ``emphasis``, ``drop`` (abandon a task);
- modifiers: ``more``, ``less``, ``neg`` (negation), ``too`` (complaint), ``enough``,
  ``fear`` ("don't be afraid to"), ``mild``, ``strong``, ``extreme`` (intensity).

A word in several entries collects the effects of all of them, in the order listed.
"""

from __future__ import annotations

__all__ = [
    "BARE_DISTANCE_NOUNS",
    "CLAUSE_BREAKS",
    "CONTRACTIONS",
    "FAR_WORDS",
    "FLEE_WORDS",
    "FOLLOW_CLOSELY_WORDS",
    "NAMED_DISTANCES",
    "NUMBER_WORDS",
    "ON_TRACK_PHRASES",
    "PATH_WORDS",
    "PERCEIVE_VERBS",
    "PLACES",
    "SAFE_DISTANCE_PHRASES",
    "SCENE_KINDS",
    "SPEED_NOUNS",
    "TASK_VERBS",
    "TOO_MUCH_PHRASES",
    "TOP_SPEED_PHRASES",
    "UNITS",
    "WORD_FEATURES",
    "split_words",
]

Effect = tuple[str, float]
PlaceEffect = tuple[float, float, float, float, float, float]


def split_words(words: str) -> tuple[str, ...]:
    """The entries of a comma-separated word list, in order."""
    return tuple(word.strip() for word in words.split(",") if word.strip())


CONTRACTIONS: tuple[tuple[str, str], ...] = (
    (r"\bcan't\b", "can not"),
    (r"\bwon't\b", "will not"),
    (r"\bshan't\b", "shall not"),
    (r"n't\b", " not"),
    (r"'re\b", " are"),
    (r"'s\b", ""),
    (r"'ll\b", " will"),
    (r"'m\b", " am"),
    (r"'d\b", " would"),
    (r"'ve\b", " have"),
)
"""Contractions expanded before anything else: (regular expression, replacement), in order."""

NUMBER_WORDS: dict[str, float] = {
    "zero": 0.0,
    "one": 1.0,
    "a": 1.0,
    "an": 1.0,
    "two": 2.0,
    "three": 3.0,
    "four": 4.0,
    "five": 5.0,
    "six": 6.0,
    "seven": 7.0,
    "eight": 8.0,
    "nine": 9.0,
    "ten": 10.0,
    "half": 0.5,
    "half a": 0.5,
    "half of a": 0.5,
    "a half": 0.5,
    "one and a half": 1.5,
    "two and a half": 2.5,
    "a couple of": 2.0,
    "a couple": 2.0,
    "couple of": 2.0,
}
"""Numbers written as words, for quantities such as "two meters"."""

UNITS: tuple[tuple[str, str, float], ...] = (
    (r"m\s*/\s*s|mps|meters?\s+per\s+second|metres?\s+per\s+second", "speed", 1.0),
    (r"km\s*/\s*h|kmh|kph|kilomet(?:er|re)s?\s+(?:per|an|a)\s+hour", "speed", 1.0 / 3.6),
    (r"mph|miles?\s+(?:per|an|a)\s+hour", "speed", 0.44704),
    (r"cm\s*/\s*s|(?:cm|centimet(?:er|re)s?)\s+(?:per|a)\s+second", "speed", 0.01),
    (r"cm|centimet(?:er|re)s?", "distance", 0.01),
    (r"mm|millimet(?:er|re)s?", "distance", 0.001),
    (r"m|met(?:er|re)s?", "distance", 1.0),
    (r"ft|feet|foot", "distance", 0.3048),
)
"""Units of a quantity: (regular expression of the unit, kind, factor to SI), first match wins."""

WORD_FEATURES: tuple[tuple[str, tuple[Effect, ...]], ...] = (
    (
        "fast, faster, fastest, quick, quicker, quickly, quickest, rapid, rapidly, swift, swiftly, "
        "speedy, speedier, hurry, hurried, rush, rushing, brisk, briskly, zoom, zippy, hasten, "
        "hastily, haste, speeding, sprint, race, racing, asap, energetic, energetically, dynamic, "
        "dynamically, productive, efficient, efficiently, promptly, snappy, snappier",
        (("speed", 1.0),),
    ),
    (
        "speed up, pick up the pace, pick up speed, step on it, get a move on, move it, "
        "full speed, top speed, max speed, maximum speed, full throttle, in a hurry, "
        "no time to lose, time is short, running late, we are late, high speed, higher speed, "
        "faster pace, with haste",
        (("speed", 1.0),),
    ),
    (
        "slow, slower, slowly, slowest, slowed, leisurely, unhurried, sluggish, crawl, crawling, "
        "stroll, strolling, decelerate, leisure",
        (("speed", -1.0),),
    ),
    (
        "slow down, take it easy, take your time, ease off, easy does it, low speed, lower speed, "
        "reduced speed, walking pace, walking speed, snail pace, half speed, half the speed, "
        "half your speed, halve the speed, halve your speed, no rush, no hurry, not in a hurry",
        (("speed", -1.0),),
    ),
    (
        "careful, carefully, cautious, cautiously, safely, prudent, prudently, attentive, "
        "attentively, considerate, considerately, mindful, mindfully, delicately, delicate, "
        "defensive, defensively, conservative, conservatively, polite, politely, courteous, "
        "courteously, respectful, respectfully, wary, warily",
        (("speed", -1.5), ("smooth", 1.0)),
    ),
    (
        "with care, with caution, play it safe, be safe, drive safe",
        (("speed", -1.5), ("smooth", 1.0)),
    ),
    (
        "smooth, smoother, smoothly, smoothest, fluid, fluidly, fluent, fluently, gentle, gentler, "
        "gently, soft, softly, softer, comfortable, comfortably, calm, calmly, calmer, steady, "
        "steadily, steadier, graceful, gracefully, relaxed, stable, stably, seamless, seamlessly",
        (("smooth", 1.0),),
    ),
    (
        "less jerky, no jerks, without jerks, fewer jerks",
        (("smooth", 1.0),),
    ),
    (
        "accelerate harder, accelerate faster, accelerate quicker, brake harder, "
        "stronger acceleration, harder acceleration",
        (("smooth", -1.0),),
    ),
    (
        "jerky, jerk, jerks, jerking, abrupt, abruptly, sudden, suddenly, harsh, harshly, erratic, "
        "erratically, twitchy, shaky, bumpy, choppy, aggressive, aggressively, sharp, sharply, "
        "wild, wildly, reckless, recklessly, rough, roughly",
        (("smooth", -1.0),),
    ),
    (
        "rotate, rotates, rotating, rotation, rotations, rotational, turn, turns, turning, spin, "
        "spinning, spins, steer, steering, swerve, swerving, pivot, pivoting, yaw, maneuver, "
        "manoeuvre, maneuvers, manoeuvres, maneuvering, manoeuvring, maneuverability, "
        "manoeuvrability, cornering, corners, heading",
        (("rotation", 0.0),),
    ),
    (
        "agile, agility, nimble, nimbler, nimbly",
        (("rotation", 1.0),),
    ),
    (
        "sharp turns, sharper turns, tight turns, tighter turns, turn sharply, turn sharper, "
        "turn faster, turn quicker, turn quickly, rotate faster, rotate quicker, rotate quickly, "
        "spin faster, quick turns, faster turns",
        (("rotation", 1.0),),
    ),
    (
        "wide turns, wider turns, gentle turns, smooth turns, smoother turns, softer turns, "
        "gradual turns, turn gently, turn smoothly, turn slowly, rotate slowly, slower turns, "
        "fewer turns, less turning, less rotation, less rotating, less spinning",
        (("rotation", -1.0), ("smooth", 0.3)),
    ),
    (
        "path, route, track, trajectory, lane, reference, centerline, centreline, line, course",
        (("path_noun", 0.0),),
    ),
    (
        "deviate, deviating, deviates, deviation, deviations, stray, straying, wander, wandering, "
        "drift, drifting, shortcut, shortcuts, detour, detours",
        (("path_keep", -1.0),),
    ),
    (
        "cut corners, cut the corners, leave the path, leave the route, off the path, "
        "off the route, off track, off course, away from the path, go off",
        (("path_keep", -1.0),),
    ),
    (
        "stick, sticking, adhere, adhering, hug, hugging, closely, tightly, precisely, exactly, "
        "accurately, strictly, faithfully, rigorously",
        (("path_keep", 1.0),),
    ),
    (
        "stay close to the path, keep close to the path, stay close to the route, "
        "keep close to the route, stay near the path, stay close to the reference, on track, "
        "on the path, on course, on the route, on the line, keep to, stay on, keep on, remain on, "
        "close to the path, closer to the path, near the path, to the path, to the route",
        (("path_keep", 1.0),),
    ),
    (
        "goal, target, destination, endpoint, waypoint, objective, finish",
        (("goal_noun", 0.0),),
    ),
    (
        "end point, finish line, final position, goal position, target position, the exit",
        (("goal_noun", 0.0),),
    ),
    (
        "human, humans, person, persons, people, pedestrian, pedestrians, someone, somebody, "
        "individual, individuals, walker, walkers, passerby, passersby, bystander, bystanders, "
        "man, woman, men, women, guy, guys, user, him, her, them, crowd, crowds, worker, workers, "
        "visitor, visitors, patient, patients, child, children, kid, kids, others, everyone, "
        "anyone, customer, customers, shopper, shoppers, staff, employee, employees, me, us",
        (("human", 0.0),),
    ),
    (
        "follow, following, follows, accompany, accompanying, escort, escorting, shadow, track, "
        "tracking, shadowing, tail, tailing, chase, chasing, pursue, pursuing, trail, trailing",
        (("follow_verb", 0.0),),
    ),
    (
        "go after, come after, stay with, walk with, keep up with, stick with, come with, go with, "
        "move with, walk behind, stay behind",
        (("follow_verb", 0.0),),
    ),
    (
        "maximise, maximize, maximising, maximizing, maximum, maximal, max, furthest, farthest, "
        "flee, escape",
        (("max_cue", 0.0),),
    ),
    (
        "as far as possible, as far away as possible, as much distance as possible, as far from, "
        "as much space as possible, most distance, greatest distance, largest distance, "
        "biggest distance, get away from, run away from, keep as far",
        (("max_cue", 0.0),),
    ),
    (
        "stay away from, keep away from, keep clear of, stay clear of, keep off, steer clear of, "
        "keep your distance",
        (("distance_noun", 0.0),),
    ),
    (
        "minimise, minimize, minimising, minimizing, approach, approaching",
        (("min_cue", 0.0),),
    ),
    (
        "as close as possible, as near as possible, as close as you can, as near as you can, "
        "get close to, stay close to, stay near, keep close to, come close to, move close to, "
        "go near, close in on, smallest distance, least distance",
        (("min_cue", 0.0),),
    ),
    (
        "distance, distances, space, clearance, margin, gap, buffer, room, berth, separation, "
        "away, apart, far, further, farther",
        (("distance_noun", 0.0),),
    ),
    (
        "personal space, safe distance, safety distance, safety margin, wide berth, safe gap, "
        "more room, give way",
        (("distance_noun", 0.0), ("safe_cue", 0.0)),
    ),
    (
        "close, closer, near, nearer, tightly",
        (("near", 0.0),),
    ),
    (
        "minimum distance, minimal distance, minimum clearance, minimum gap, minimum separation",
        (("distance_noun", 0.0), ("at_least", 0.0)),
    ),
    (
        "at least, no closer than, not closer than, minimum of, a minimum of, never closer than, "
        "no less than",
        (("at_least", 0.0),),
    ),
    (
        "perceive, perceiving, sense, sensing, look, looking, observe, observing, see, seeing, "
        "scan, scanning, examine, inspect, assess, analyse, analyze, camera, cameras, "
        "surroundings, environment, environments, scene, scenario, scenery, situation, conditions, "
        "context, setting, vision, sight, eyes, view, picture, photo, image, around, visible",
        (("perceive_word", 0.0),),
    ),
    (
        "adapt, adapting, adjust, adjusting, react, reacting, tune, tailor, accordingly, suit, "
        "appropriate, appropriately, fit, match",
        (("adapt_word", 0.0),),
    ),
    (
        "where you are, what you see, what is around, what's around, take a look, look around, "
        "figure out, find out, check out",
        (("perceive_word", 0.0),),
    ),
    (
        "afraid, hesitate, hesitant, scared, shy, reluctant",
        (("fear", 0.0),),
    ),
    (
        "prioritise, prioritize, priority, focus on, concentrate on, emphasise, emphasize, "
        "emphasis, important, most important, care about, matters",
        (("path_keep", 1.0), ("emphasis", 0.0)),
    ),
    (
        "okay, ok, fine, acceptable, alright, more, increase, increased, increasing, raise, "
        "raising, higher, boost, boosting, extra, bigger, larger, greater, add, enhance, improve, "
        "allow, allowed, let, free, freely, feel, can, may, permitted, permit, enable, unlock",
        (("more", 0.0),),
    ),
    (
        "less, fewer, decrease, decreased, decreasing, reduce, reduced, reducing, lower, lowering, "
        "smaller, limit, limited, limiting, restrict, restricted, restricting, minimise, minimize, "
        "minimising, minimizing, cut, drop",
        (("less", 0.0),),
    ),
    (
        "not, no, never, without, stop, avoid, dont, neither, nor, nothing, none, refrain, quit, "
        "cease, prevent",
        (("neg", 0.0),),
    ),
    (
        "do not, does not, must not, should not, will not, can not, cannot, no more, no longer, "
        "free of, devoid of",
        (("neg", 0.0),),
    ),
    (
        "too, overly, excessively, so much, keeps, keeps on",
        (("too", 0.0),),
    ),
    (
        "enough, sufficiently",
        (("enough", 0.0),),
    ),
    (
        "efficiency, productivity, throughput, as soon as possible, in no time, no time to waste, "
        "time matters, time is money",
        (("speed", 1.0),),
    ),
    (
        "comfort, smoothness, gentleness, passenger comfort, fragile",
        (("smooth", 1.0),),
    ),
    (
        "safety, safe, safer, safest, wheelchair, wheelchairs, blind, disabled, wet floor, "
        "slippery",
        (("speed", -1.0), ("smooth", 0.8)),
    ),
    (
        "leaving the path, leaves the path, leaving the route, leaves the route, leaving the track",
        (("path_keep", -1.0),),
    ),
    (
        "forget, forget about, abandon, ignore, instead of, rather than, no longer, give up, "
        "leave behind, quit, cancel",
        (("drop", 0.0),),
    ),
    (
        "bit, little, slightly, somewhat, tad, marginally, mildly, moderately, touch, lightly",
        (("mild", 0.0),),
    ),
    (
        "a bit, a little, a little bit, a tad, a touch, kind of, sort of, a little more, "
        "a bit more",
        (("mild", 0.0),),
    ),
    (
        "much, lot, very, really, way, significantly, considerably, substantially, greatly, "
        "extremely, super, highly, seriously, massively, hugely, drastically, dramatically, "
        "tremendously, incredibly, especially, extra, quite",
        (("strong", 0.0),),
    ),
    (
        "a lot, a great deal, by far, far more, way more, much more, lots more",
        (("strong", 0.0),),
    ),
    (
        "as possible, as you can, at all times, at all costs, maximally, totally, completely, "
        "absolutely, utmost",
        (("extreme", 0.0),),
    ),
)
"""Words and phrases with their effects (see the module docstring)."""

PLACES: tuple[tuple[str, str, PlaceEffect], ...] = (
    (
        "hospital",
        "hospital, hospitals, clinic, clinics, icu, ward, wards, infirmary, emergency room, "
        "medical center, medical centre, health center, patients, health centre, surgery, pharmacy",
        (-1.5, 1.5, 0.5, 0.3, 0.0, 0.0),
    ),
    (
        "care home",
        "care home, nursing home, retirement home, elderly, old people, senior, seniors, "
        "old folks, assisted living, hospice, care facility",
        (-1.5, 1.5, 0.5, 0.3, 0.0, 0.0),
    ),
    (
        "school",
        "school, schools, kindergarten, nursery, playground, daycare, classroom, children, kids, "
        "toddlers, preschool",
        (-1.4, 1.2, 0.5, 0.5, 0.0, 0.0),
    ),
    (
        "library",
        "library, museum, gallery, church, temple, theatre, theater",
        (-0.8, 1.0, 0.3, 0.0, 0.0, 0.0),
    ),
    (
        "office",
        "office, offices, workplace, coworking, bank, hotel, lobby, reception, restaurant, cafe, "
        "cafeteria, canteen, home, house, apartment, lab, laboratory",
        (-0.6, 0.6, 0.2, 0.2, 0.0, 0.0),
    ),
    (
        "mall",
        "mall, malls, shopping, shop, shops, store, stores, supermarket, market, airport, station, "
        "train station, terminal, concert, festival, stadium, fair, event, sidewalk, pavement, "
        "street, downtown, city, plaza, square, campus, university",
        (-1.0, 0.8, 0.3, 0.7, 0.0, 0.0),
    ),
    (
        "factory",
        "factory, factories, warehouse, warehouses, plant, depot, industrial, logistics, storage, "
        "workshop, hangar, loading dock, parking lot, parking, garage, production, assembly line, "
        "distribution center, distribution centre, mine, construction site",
        (0.6, 0.0, 0.0, 0.0, 0.0, 0.0),
    ),
    (
        "crowded",
        "busy, crowded, packed, congested, populated, bustling, crowd, crowds, rush hour, "
        "lots of people, many people, a lot of people, full of people, people everywhere, "
        "many pedestrians, many humans, dense, densely, heavy traffic, peak hours, many",
        (-1.0, 1.0, 0.3, 1.0, 0.0, 0.0),
    ),
    (
        "empty",
        "empty, deserted, vacant, unoccupied, abandoned, nobody, no one, noone, alone, closed, "
        "quiet, after hours, at night",
        (1.0, 0.0, 0.0, -1.0, 0.0, 0.0),
    ),
    (
        "narrow",
        "narrow, confined, cramped, tight space, tight spaces, corridor, corridors, hallway, "
        "hallways, aisle, aisles, passage, passageway, tunnel, doorway, bottleneck, small room, "
        "alley",
        (-0.3, 0.3, 0.0, 0.0, 0.8, 1.0),
    ),
    (
        "open",
        "open, wide, spacious, open space, open area, large hall, field, outdoors, outside, park, "
        "roomy",
        (0.3, 0.0, 0.0, 0.0, -0.3, -1.0),
    ),
)
"""Kinds of place and crowding: (kind, words, effect). The effect adds, in this order, to the
speed, the smoothness, the implied distance to humans, the crowding, the path adherence and
the narrowness of the space. A word listed under two kinds belongs to the later one."""

SCENE_KINDS = frozenset({"crowded", "empty", "narrow", "open"})
"""Place kinds that describe the scene rather than its use; a negation turns them around."""
BARE_DISTANCE_NOUNS = frozenset(
    split_words("distance, distances, space, clearance, margin, gap, buffer, room, separation")
)
"""Distance nouns that ask for distance even when no human is named ("more space")."""
PATH_WORDS = frozenset(
    split_words(
        "path, route, track, trajectory, lane, reference, centerline, centreline, line, course"
    )
)
"""Words that name the reference path."""
CLAUSE_BREAKS = frozenset(
    split_words("but, while, and, then, because, although, though, however, yet")
    + (",", ".", ";", "!", "?", ":")
)
"""Tokens that end a clause: modifiers do not reach across them."""
TOP_SPEED_PHRASES = frozenset(
    split_words("full speed, top speed, max speed, maximum speed, full throttle")
)
"""Phrases as strong as a superlative."""
SPEED_NOUNS = frozenset(split_words("speed, velocity, pace, tempo"))
"""Nouns of speed whose direction comes from the words around them."""
TASK_VERBS = frozenset(split_words("go, going, reach, reaching, head, heading, drive, driving"))
"""Verbs of a task that a negation abandons ("stop going to the goal")."""
PERCEIVE_VERBS = frozenset(
    split_words(
        "perceive, sense, look, observe, see, scan, examine, inspect, assess, analyse, analyze, "
        "look around, take a look, figure out, find out, check out, camera, vision, eyes, "
        "where you are, what you see"
    )
)
"""Words that make a perception word a request to look (with "check")."""
ON_TRACK_PHRASES = frozenset(split_words("on track, on course"))
"""Path-keeping phrases that need no path noun nearby."""
FOLLOW_CLOSELY_WORDS = frozenset(split_words("closely, tightly"))
"""Adverbs that, next to a human, mean staying close to that human."""
FLEE_WORDS = frozenset(split_words("flee, escape"))
"""Verbs that, next to a human, mean maximising the distance."""
FAR_WORDS = frozenset(split_words("far, further, farther, away"))
"""Distance words a complaint ("too far") or negation ("don't go far") turns around."""
NAMED_DISTANCES = frozenset(
    split_words("personal space, safe distance, safety distance, wide berth")
)
"""Distance phrases that are about humans even when none is named."""
SAFE_DISTANCE_PHRASES = frozenset(
    split_words(
        "personal space, safe distance, safety distance, safety margin, wide berth, safe gap"
    )
)
"""Distance phrases that ask for a tunable safe distance."""
TOO_MUCH_PHRASES = frozenset(split_words("too much, a lot, so much"))
"""Phrases after a turning word that complain about it ("it turns too much")."""
