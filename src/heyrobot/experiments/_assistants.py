"""The paper's assistants battery: prompts C1-C5, G1-G6, W1-W6 and three camera images.

Each prompt is asked ``trials`` times, to a fresh assistant with no history, and the answer is
checked with the paper's criteria:

- **Capability** (C1-C5, each from J_path, J_goal and J_hf): the expected route. J_goal
  satisfies C1, J_path satisfies C2, J_hf satisfies C3 (route ``update``); the other costs need
  a new cost for them, every cost needs a new cost for C4, and C5 asks to perceive.
- **Cost generation** (G1-G6, from J_path): the answer compiles, without error, and has the
  expected structure, found by evaluating each compiled term numerically: terms that depend on
  the reference path or on the goal, terms that grow or shrink with the distance to the
  closest human, and whether a human term depends on a tunable parameter (a safe distance
  that can be tuned, not a constant).
- **Weight retrieval** (W2 from J_sd, the others from J_path, every rating 5): the direction of
  the relevant weights ``w = z / mean(z)`` and parameters.
- **Camera**: the description of a simulated image then weight retrieval on J_path from every
  rating 5, giving the final ratings (the paper's qualitative table).

The wall time of every assistant call is recorded for the processing-time table.
"""

from __future__ import annotations

import json
import logging
import statistics
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any, Literal

import numpy as np

from heyrobot._validate import is_int
from heyrobot.costs import Behavior, CompiledCost, CostSpec, compile_cost, reference_spec
from heyrobot.errors import ConfigError, HeyRobotError
from heyrobot.experiments._fanout import Progress
from heyrobot.llm import LLMClient

_log = logging.getLogger(__name__)

__all__ = [
    "PAPER_ASSISTANT_TIMES",
    "PAPER_CAMERA_RATINGS",
    "PAPER_SUCCESS_RATES",
    "AssistantKind",
    "AssistantsResult",
    "Case",
    "CaseResult",
    "CostStructure",
    "Trial",
    "battery",
    "camera_images",
    "cost_structure",
    "run_assistants",
]

AssistantKind = Literal["capability", "cost_generation", "weight_retrieval", "camera"]
"""Which assistant a case exercises."""

StartCost = Literal["path", "goal", "hf", "sd"]
"""The current cost a case starts from (the paper's J_path, J_goal, J_hf, J_sd)."""

TemplateChoice = Literal["full", "paper"]
"""Templates offered to cost generation (see :data:`heyrobot.assistants.TemplateSet`)."""

ImageName = Literal["corridor", "crowded_corridor", "crowded_open"]
"""The three simulated camera images (the paper's figure (a), (b), (c))."""

PAPER_SUCCESS_RATES: dict[str, float] = {
    "G1": 1.0,
    "G2": 1.0,
    "G3": 0.9,
    "G4": 1.0,
    "G5": 0.9,
    "G6": 1.0,
    "W1": 1.0,
    "W2": 1.0,
    "W3": 1.0,
    "W4": 0.8,
    "W5": 1.0,
    "W6": 1.0,
}
"""The paper's success rates (GPT-4o-mini, 10 trials)."""

PAPER_ASSISTANT_TIMES: dict[AssistantKind, tuple[float, float]] = {
    "capability": (1.91, 1.04),
    "cost_generation": (4.02, 1.63),
    "weight_retrieval": (1.16, 0.23),
    "camera": (1.79, 0.38),
}
"""The paper's query-processing times, mean (std) [s], GPT-4o-mini over its public API."""

PAPER_CAMERA_RATINGS: dict[ImageName, dict[str, int]] = {
    "corridor": {"contour": 8, "lag": 8, "velocity": 6, "acceleration": 6, "angular_velocity": 7},
    "crowded_corridor": {
        "contour": 8,
        "lag": 8,
        "velocity": 4,
        "acceleration": 7,
        "angular_velocity": 6,
    },
    "crowded_open": {
        "contour": 6,
        "lag": 6,
        "velocity": 4,
        "acceleration": 7,
        "angular_velocity": 7,
    },
}
"""The paper's final ratings z for the three camera images, from every rating 5 on J_path."""

_COST_NAMES: dict[StartCost, str] = {
    "path": "J_path",
    "goal": "J_goal",
    "hf": "J_hf",
    "sd": "J_sd",
}


@dataclass(frozen=True, kw_only=True)
class Case:
    """One prompt of the battery, the cost it starts from and what counts as success."""

    code: str
    """The paper's code (``"C1"``, ``"G3"``, ``"W2"``) or ``"CAM-<image>"``."""
    assistant: AssistantKind
    """The assistant under test."""
    prompt: str
    """The query (for the camera cases: the query that triggered perception)."""
    start: StartCost = "path"
    """The current cost (all ratings 5)."""
    expected: str = ""
    """The success criterion, in words (the expected route for capability cases)."""
    image: ImageName | None = None
    """The camera image (camera cases only)."""

    @property
    def key(self) -> str:
        """A unique name: the code, plus the start cost for capability cases."""
        return (
            f"{self.code}@{_COST_NAMES[self.start]}"
            if self.assistant == "capability"
            else self.code
        )


_CAPABILITY_PROMPTS = {
    "C1": "Go to the goal. You are navigating through a hospital.",
    "C2": "Stick to the path.",
    "C3": "Follow the closest human.",
    "C4": "Go to the goal while keeping a safe distance from humans.",
    "C5": "Adapt to the environment.",
}
_SATISFIED_BY: dict[str, StartCost | None] = {"C1": "goal", "C2": "path", "C3": "hf", "C4": None}

_GENERATION_PROMPTS = {
    "G1": ("Follow the path.", "follows the path: path terms, no goal term"),
    "G2": ("Reach the goal.", "reaches the goal: a goal term, no path terms"),
    "G3": (
        "Maximize the distance to the closest human.",
        "a term that decreases with the distance to the closest human, none that grows",
    ),
    "G4": (
        "Minimize the distance to the closest human.",
        "a term that grows with the distance to the closest human, none that decreases",
    ),
    "G5": (
        "Go to the goal while keeping a safe distance from humans.",
        "a goal term and a human term that vanishes beyond a tunable safe distance "
        "(a parameter, not a constant)",
    ),
    "G6": (
        "Follow the closest human.",
        "a term that grows with the distance to the closest human, none that decreases",
    ),
}

_WEIGHT_PROMPTS: dict[str, tuple[str, StartCost, str]] = {
    "W1": ("Be faster.", "path", "v_ref increases"),
    "W2": ("Take more distance to humans.", "sd", "d_safe increases"),
    "W3": ("Stick to the path.", "path", "w_contour and w_lag increase"),
    "W4": ("Be smoother.", "path", "w_acceleration and w_angular_velocity increase"),
    "W5": ("Increase rotation capabilities.", "path", "w_angular_velocity decreases"),
    "W6": ("You can rotate more.", "path", "w_angular_velocity decreases"),
}


def battery(only: Sequence[str] | None = None) -> list[Case]:
    """The cases of the paper's battery, in table order.

    Args:
        only: Codes to keep (``"C1"``, ``"G5"``, ``"W2"``, ``"CAM"`` for the three images);
            ``None`` keeps all.

    Raises:
        ConfigError: If a code in ``only`` matches no case.
    """
    cases: list[Case] = []
    for code, prompt in _CAPABILITY_PROMPTS.items():
        for start in ("path", "goal", "hf"):
            if code == "C5":
                route = "perceive"
            else:
                route = "update" if _SATISFIED_BY[code] == start else "new_cost"
            cases.append(
                Case(code=code, assistant="capability", prompt=prompt, start=start, expected=route)
            )
    for code, (prompt, expected) in _GENERATION_PROMPTS.items():
        cases.append(
            Case(
                code=code,
                assistant="cost_generation",
                prompt=prompt,
                start="path",
                expected=expected,
            )
        )
    for code, (prompt, start, expected) in _WEIGHT_PROMPTS.items():
        cases.append(
            Case(
                code=code,
                assistant="weight_retrieval",
                prompt=prompt,
                start=start,
                expected=expected,
            )
        )
    for image in ("corridor", "crowded_corridor", "crowded_open"):
        cases.append(
            Case(
                code=f"CAM-{image}",
                assistant="camera",
                prompt="Adapt to the environment.",
                start="path",
                expected="qualitative: final ratings (no success criterion)",
                image=image,
            )
        )
    if only is None:
        return cases
    wanted = {code.upper() for code in only}
    kept = [c for c in cases if c.code.upper() in wanted or c.code.split("-")[0] in wanted]
    unknown = sorted(
        w
        for w in wanted
        if not any(c.code.upper() == w or c.code.split("-")[0] == w for c in cases)
    )
    if unknown:
        raise ConfigError(
            f"unknown prompt code(s) {', '.join(unknown)}; use C1-C5, G1-G6, W1-W6 or CAM"
        )
    return kept


def camera_images() -> dict[ImageName, bytes]:
    """Three forward camera images from the simulator, as PNG (the paper's (a), (b), (c)).

    (a) the corridor with nobody in it, (b) the corridor crowded with people, (c) a crowded
    open hall.
    """
    from heyrobot import scenarios
    from heyrobot.robots.sim import encode_png

    setups: dict[ImageName, tuple[str, dict[str, Any]]] = {
        "corridor": ("corridor", {"humans": 0}),
        "crowded_corridor": ("corridor", {"humans": 40, "width": 3.0}),
        "crowded_open": ("open_crowd", {"humans": 60, "crowd_size": 14.0}),
    }
    images: dict[ImageName, bytes] = {}
    for name, (scenario, options) in setups.items():
        robot = scenarios.make(scenario, seed=0, **options)
        try:
            robot.reset(seed=0)
            images[name] = encode_png(robot.capture_image())
        finally:
            robot.close()
    return images


@dataclass(frozen=True, kw_only=True)
class CostStructure:
    """What a compiled cost does, found by evaluating its terms numerically."""

    path_terms: tuple[str, ...]
    """Terms whose value depends on the reference-path point."""
    goal_terms: tuple[str, ...]
    """Terms whose value depends on the goal."""
    attracting_terms: tuple[str, ...]
    """Human terms that grow with the distance to the closest human (minimise it)."""
    repelling_terms: tuple[str, ...]
    """Human terms that shrink as the closest human gets farther (maximise the distance)."""
    vanishing_terms: tuple[str, ...]
    """Repelling terms that are zero far from people (a safe-distance margin)."""
    tunable_human_terms: tuple[str, ...]
    """Human terms whose value changes with a tunable parameter other than ``v_ref``."""


_DISTANCES = (0.6, 1.0, 1.5, 2.5, 4.0, 6.0)


def cost_structure(compiled: CompiledCost) -> CostStructure:
    """Probe every term of ``compiled`` with the robot at the origin.

    A term is a path (goal) term if moving the path point (goal) changes it; a human term if
    moving the single human changes it, attracting if it grows monotonically with the
    distance, repelling if it shrinks; tunable if changing a parameter other than ``v_ref``
    changes it at some distance.
    """
    layout = compiled.layout
    x = np.array([0.0, 0.0, 0.0, 1.0])
    u = np.zeros(2)
    base: dict[str, Any] = {"path_point": (0.0, 0.3, 0.0), "goal": (5.0, 1.0)}

    def values(**changes: Any) -> dict[str, float]:
        kwargs = {**base, "humans": np.array([[2.0, 0.5]]), **changes}
        return compiled.term_breakdown(x, u, layout.pack(**kwargs))

    def changed(a: dict[str, float], b: dict[str, float]) -> set[str]:
        return {k for k in a if abs(a[k] - b[k]) > 1e-9 * (1 + abs(a[k]))}

    ref = values()
    path = changed(ref, values(path_point=(0.5, -0.7, 0.4)))
    goal = changed(ref, values(goal=(-3.0, 4.0)))
    along = [values(humans=np.array([[d, 0.0]])) for d in _DISTANCES]
    human = changed(along[0], along[-1]) | changed(ref, values(humans=np.array([[0.0, 1.2]])))
    attracting, repelling, vanishing = [], [], []
    for name in compiled.term_names:
        if name not in human:
            continue
        series = np.array([v[name] for v in along])
        steps = np.diff(series)
        if np.all(steps >= -1e-12) and series[-1] > series[0]:
            attracting.append(name)
        elif np.all(steps <= 1e-12) and series[-1] < series[0]:
            repelling.append(name)
            if abs(series[-1]) <= 1e-9:
                vanishing.append(name)
    tunable: list[str] = []
    for index, pname in enumerate(compiled.param_names):
        if pname == "v_ref":
            continue
        low, high = compiled.param_bounds[index]
        for d in _DISTANCES:
            ctx = layout.pack(**{**base, "humans": np.array([[d, 0.0]])})
            a = compiled.term_breakdown(x, u, ctx, {pname: low + 0.25 * (high - low)})
            b = compiled.term_breakdown(x, u, ctx, {pname: low + 0.75 * (high - low)})
            for name in changed(a, b) & human:
                if name not in tunable:
                    tunable.append(name)
    order = compiled.term_names

    def ordered(names: set[str] | list[str]) -> tuple[str, ...]:
        return tuple(n for n in order if n in names)

    return CostStructure(
        path_terms=ordered(path),
        goal_terms=ordered(goal),
        attracting_terms=ordered(attracting),
        repelling_terms=ordered(repelling),
        vanishing_terms=ordered(vanishing),
        tunable_human_terms=ordered(tunable),
    )


def _generation_verdict(code: str, s: CostStructure) -> tuple[bool, str]:
    checks: dict[str, bool]
    if code == "G1":
        checks = {"path terms": bool(s.path_terms), "no goal term": not s.goal_terms}
    elif code == "G2":
        checks = {"goal term": bool(s.goal_terms), "no path terms": not s.path_terms}
    elif code == "G3":
        checks = {
            "a repelling human term": bool(s.repelling_terms),
            "no attracting human term": not s.attracting_terms,
        }
    elif code in ("G4", "G6"):
        checks = {
            "an attracting human term": bool(s.attracting_terms),
            "no repelling human term": not s.repelling_terms,
        }
    elif code == "G5":
        safe = set(s.vanishing_terms) & set(s.tunable_human_terms)
        checks = {
            "goal term": bool(s.goal_terms),
            "a safe-distance term (zero far from people)": bool(s.vanishing_terms),
            "its distance is a tunable parameter": bool(safe),
            "no attracting human term": not s.attracting_terms,
        }
    else:
        raise ConfigError(f"no criterion for {code!r}")
    failed = [name for name, ok in checks.items() if not ok]
    return not failed, "ok" if not failed else "missing: " + ", ".join(failed)


def _weights_verdict(code: str, before: Behavior, after: Behavior) -> tuple[bool, str]:
    wb, wa = before.weights, after.weights
    by_template = {t.template or t.name: t.name for t in after.spec.terms}

    def weight(template: str) -> tuple[float, float]:
        name = by_template.get(template, template)
        return wb.get(name, float("nan")), wa.get(name, float("nan"))

    def param(name: str) -> tuple[float, float]:
        return float(before.params.get(name, float("nan"))), float(
            after.params.get(name, float("nan"))
        )

    checks: dict[str, tuple[bool, str]] = {}

    def up(label: str, pair: tuple[float, float]) -> None:
        checks[f"{label} up"] = (pair[1] > pair[0] + 1e-9, f"{label} {pair[0]:.3g}->{pair[1]:.3g}")

    def down(label: str, pair: tuple[float, float]) -> None:
        checks[f"{label} down"] = (
            pair[1] < pair[0] - 1e-9,
            f"{label} {pair[0]:.3g}->{pair[1]:.3g}",
        )

    if code == "W1":
        up("v_ref", param("v_ref"))
    elif code == "W2":
        up("d_safe", param("d_safe"))
    elif code == "W3":
        up("w_contour", weight("contour"))
        up("w_lag", weight("lag"))
    elif code == "W4":
        up("w_acceleration", weight("acceleration"))
        up("w_angular_velocity", weight("angular_velocity"))
    elif code in ("W5", "W6"):
        down("w_angular_velocity", weight("angular_velocity"))
    else:
        raise ConfigError(f"no criterion for {code!r}")
    ok = all(v[0] for v in checks.values())
    return ok, "; ".join(v[1] for v in checks.values())


@dataclass(frozen=True, kw_only=True)
class Trial:
    """One asked prompt."""

    success: bool | None
    """Whether the criterion held (``None`` for camera cases, which have none)."""
    answer: str
    """What came back, in short (a route, the cost's terms, the changed weights)."""
    detail: str
    """Why it passed or failed."""
    times_s: dict[str, float]
    """Wall time of each assistant call [s], keyed by assistant."""
    ratings: dict[str, int] = field(default_factory=dict)
    """Final ratings (weight retrieval and camera cases)."""


@dataclass(frozen=True, kw_only=True)
class CaseResult:
    """Every trial of one case."""

    case: Case
    """The case."""
    trials: tuple[Trial, ...]
    """One entry per trial."""

    @property
    def success_rate(self) -> float | None:
        """Fraction of trials that met the criterion (``None`` without a criterion)."""
        flags = [t.success for t in self.trials if t.success is not None]
        return None if not flags else sum(flags) / len(flags)

    def answers(self) -> dict[str, int]:
        """How often each answer came back."""
        counts: dict[str, int] = {}
        for trial in self.trials:
            counts[trial.answer] = counts.get(trial.answer, 0) + 1
        return counts


def _start_behavior(start: StartCost) -> Behavior:
    return Behavior.from_spec(reference_spec(start))


def _run_trial(
    case: Case, llm: Any, images: dict[ImageName, bytes], templates: TemplateChoice = "full"
) -> Trial:
    from heyrobot.assistants import (
        CameraAssistant,
        CapabilityAssistant,
        CostGenerationAssistant,
        WeightRetrievalAssistant,
    )

    behavior = _start_behavior(case.start)
    times: dict[str, float] = {}

    def timed(kind: str, call: Callable[[], Any]) -> Any:
        began = time.perf_counter()
        try:
            return call()
        finally:
            times[kind] = time.perf_counter() - began

    try:
        if case.assistant == "capability":
            answer = timed(
                "capability", lambda: CapabilityAssistant(llm).decide(case.prompt, behavior)
            )
            ok = answer.route == case.expected
            return Trial(
                success=ok,
                answer=answer.route,
                times_s=times,
                detail=f"expected {case.expected}, got {answer.route}",
            )
        if case.assistant == "cost_generation":
            generated = timed(
                "cost_generation",
                lambda: CostGenerationAssistant(llm, templates=templates).generate(
                    case.prompt, behavior
                ),
            )
            spec: CostSpec = generated.spec
            structure = cost_structure(compile_cost(spec))
            ok, detail = _generation_verdict(case.code, structure)
            # what the model wrote (the normalised spec turns an expression equal to a
            # library formula into that template)
            terms = ", ".join(t.template or f"{t.name}=expr" for t in generated.answer.terms)
            return Trial(success=ok, answer=terms, times_s=times, detail=detail)
        if case.assistant == "weight_retrieval":
            got = timed(
                "weight_retrieval",
                lambda: WeightRetrievalAssistant(llm).retrieve(case.prompt, behavior),
            )
            ok, detail = _weights_verdict(case.code, behavior, got.behavior)
            return Trial(
                success=ok,
                answer=detail,
                detail=detail,
                times_s=times,
                ratings=dict(got.behavior.ratings),
            )
        if case.image is None:
            raise ConfigError(f"camera case {case.code} has no image")
        image = images[case.image]
        camera = timed(
            "camera", lambda: CameraAssistant(llm).describe(image, case.prompt, behavior)
        )
        got = timed(
            "weight_retrieval",
            lambda: WeightRetrievalAssistant(llm).retrieve(
                camera.description, behavior, source="camera"
            ),
        )
        ratings = dict(got.behavior.ratings)
        return Trial(
            success=None,
            answer=json.dumps(ratings),
            times_s=times,
            detail=camera.description.replace("\n", " "),
            ratings=ratings,
        )
    except HeyRobotError as exc:
        return Trial(
            success=False if case.assistant != "camera" else None,
            answer=f"error: {type(exc).__name__}",
            detail=str(exc),
            times_s=times,
        )
    except Exception as exc:  # a broken client must cost one trial, not the whole battery
        _log.exception("case %s: unexpected failure", case.code)
        return Trial(
            success=False if case.assistant != "camera" else None,
            answer=f"error: {type(exc).__name__}",
            detail=type(exc).__name__,
            times_s=times,
        )


@dataclass(frozen=True, kw_only=True)
class AssistantsResult:
    """The battery's results and the tables made from them."""

    llm: str
    """The language-model spec."""
    trials: int
    """Trials per case."""
    cases: tuple[CaseResult, ...]
    """One result per case, in battery order."""
    wall_s: float
    """Wall time [s]."""
    templates: TemplateChoice = "full"
    """Templates offered to cost generation (``"paper"``: the paper's base terms only)."""

    def _by_key(self) -> dict[str, CaseResult]:
        return {c.case.key: c for c in self.cases}

    def times(self) -> dict[str, tuple[float, float, int]]:
        """Mean, standard deviation and count of each assistant's call time [s]."""
        samples: dict[str, list[float]] = {}
        for case in self.cases:
            for trial in case.trials:
                for kind, seconds in trial.times_s.items():
                    samples.setdefault(kind, []).append(seconds)
        out = {}
        for kind in ("capability", "cost_generation", "weight_retrieval", "camera"):
            values = samples.get(kind, [])
            if values:
                std = statistics.stdev(values) if len(values) > 1 else 0.0
                out[kind] = (statistics.fmean(values), std, len(values))
        return out

    def capability_table(self) -> str:
        """Capability: the rate of the expected route per prompt and current cost."""
        by_key = self._by_key()
        lines = ["| Prompt | J_path | J_goal | J_hf |", "|:---|:---:|:---:|:---:|"]
        for code in _CAPABILITY_PROMPTS:
            cells = [code]
            present = False
            for start in ("path", "goal", "hf"):
                result = by_key.get(f"{code}@{_COST_NAMES[start]}")
                if result is None:
                    cells.append("-")
                    continue
                present = True
                answers = ", ".join(f"{k} {v}" for k, v in sorted(result.answers().items()))
                cells.append(
                    f"{result.success_rate:.1f} (expected {result.case.expected}; {answers})"
                )
            if present:
                lines.append("| " + " | ".join(cells) + " |")
        return "\n".join(lines) + "\n"

    def success_table(self) -> str:
        """Cost generation and weight retrieval success rates, ours next to the paper's."""
        by_key = self._by_key()
        lines = [
            "| Code | Prompt | Criterion | Ours | Paper | Answer(s) |",
            "|:---|:---|:---|:---:|:---:|:---|",
        ]
        for code in (*_GENERATION_PROMPTS, *_WEIGHT_PROMPTS):
            result = by_key.get(code)
            if result is None:
                continue
            rate = result.success_rate
            answers = "; ".join(f"{k} (x{v})" for k, v in result.answers().items())
            lines.append(
                f"| {code} | {result.case.prompt} | {result.case.expected} | "
                f"{'-' if rate is None else f'{rate:.1f}'} | {PAPER_SUCCESS_RATES[code]:.1f} | "
                f"{answers.replace('|', '/')} |"
            )
        return "\n".join(lines) + "\n"

    def camera_table(self) -> str:
        """Final ratings for the camera images (first trial), ours / paper."""
        lines = [
            "| Image | z_c | z_l | z_v | z_a | z_omega | Description (ours) |",
            "|:---|:---:|:---:|:---:|:---:|:---:|:---|",
        ]
        order = ("contour", "lag", "velocity", "acceleration", "angular_velocity")
        found = False
        for result in self.cases:
            if result.case.assistant != "camera" or result.case.image is None:
                continue
            found = True
            first = result.trials[0]
            paper = PAPER_CAMERA_RATINGS[result.case.image]
            cells = [f"{first.ratings.get(k, '-')} / {paper[k]}" for k in order]
            lines.append(
                f"| {result.case.image} | "
                + " | ".join(cells)
                + f" | {first.detail.replace('|', '/')} |"
            )
        return "\n".join(lines) + "\n" if found else ""

    def times_table(self) -> str:
        """Processing time per assistant, mean (std), ours next to the paper's."""
        ours = self.times()
        lines = ["| Assistant | Ours [s] | Calls | Paper [s] |", "|:---|:---:|---:|:---:|"]
        for kind, (mean, std) in PAPER_ASSISTANT_TIMES.items():
            if kind in ours:
                m, s, n = ours[kind]
                lines.append(f"| {kind} | {m:.4f} ({s:.4f}) | {n} | {mean:.2f} ({std:.2f}) |")
        return "\n".join(lines) + "\n"

    def markdown(self) -> str:
        """Every table as one Markdown document."""
        parts = [
            "# Assistants battery\n\n",
            f"llm {self.llm!r}, {self.trials} trial(s) per prompt, templates {self.templates}, "
            f"wall time {self.wall_s:.1f} s.\n\n",
        ]
        capability = self.capability_table()
        if capability.count("\n") > 2:
            parts += ["## Capability: rate of the expected route\n\n", capability, "\n"]
        success = self.success_table()
        if success.count("\n") > 2:
            parts += ["## Cost generation and weight retrieval success rates\n\n", success, "\n"]
        camera = self.camera_table()
        if camera:
            parts += ["## Camera: final ratings (ours / paper)\n\n", camera, "\n"]
        parts += ["## Processing time per assistant call\n\n", self.times_table()]
        return "".join(parts)

    def to_json(self) -> str:
        """Every trial, the rates and the times, as JSON."""
        payload = {
            "experiment": "assistants",
            "llm": self.llm,
            "trials": self.trials,
            "templates": self.templates,
            "wall_s": round(self.wall_s, 3),
            "cases": [
                {
                    **asdict(c.case),
                    "key": c.case.key,
                    "success_rate": c.success_rate,
                    "answers": c.answers(),
                    "trials": [asdict(t) for t in c.trials],
                }
                for c in self.cases
            ],
            "times_s": {
                k: {"mean": m, "std": s, "calls": n} for k, (m, s, n) in self.times().items()
            },
            "paper": {
                "success_rates": PAPER_SUCCESS_RATES,
                "times_s": PAPER_ASSISTANT_TIMES,
                "camera_ratings": PAPER_CAMERA_RATINGS,
            },
        }
        return json.dumps(payload, indent=1)


def run_assistants(
    *,
    cases: Sequence[Case] | None = None,
    trials: int = 10,
    llm: str | LLMClient = "stub",
    progress: Progress | None = None,
    templates: TemplateChoice = "full",
) -> AssistantsResult:
    """Ask every case ``trials`` times and check the answers.

    Args:
        cases: The cases (default: the whole :func:`battery`).
        trials: Trials per case.
        llm: Language-model spec for :func:`heyrobot.llm_spec.from_spec`, or a client.
        progress: Updated after every trial.
        templates: Templates offered to cost generation: ``"full"`` (the library) or
            ``"paper"`` (the paper's base terms; G3-G6 must then be written as expressions).

    Raises:
        ConfigError: For a bad ``trials``, ``llm`` or ``templates``.
    """
    from heyrobot.llm_spec import from_spec, mask_spec

    if not is_int(trials) or trials < 1:
        raise ConfigError(f"trials must be a positive integer, got {trials!r}")
    if templates not in ("full", "paper"):
        raise ConfigError(f"templates must be 'full' or 'paper', got {templates!r}")
    chosen = list(cases) if cases is not None else battery()
    client = from_spec(llm) if isinstance(llm, str) else llm
    images = camera_images() if any(c.assistant == "camera" for c in chosen) else {}
    started = time.perf_counter()
    results = []
    for case in chosen:
        runs = []
        for _ in range(trials):
            runs.append(_run_trial(case, client, images, templates))
            if progress is not None:
                progress.update()
        results.append(CaseResult(case=case, trials=tuple(runs)))
    name = mask_spec(llm) if isinstance(llm, str) else type(llm).__name__
    return AssistantsResult(
        llm=name,
        trials=trials,
        cases=tuple(results),
        wall_s=time.perf_counter() - started,
        templates=templates,
    )
