"""The Rerun viewer's layout (blueprint) for the recorder.

The top view is fitted to the scene's bounds (``VisualBounds2D``) and drawn with y up: the
``world`` entity carries a scale of -1 along y (Rerun's 2D views point y down), so the view's
space is the root and its contents ``/world/**``. A wide scene (a corridor) gets the whole
width above the plots; a compact one (a room) sits beside them. Every plot shows one
quantity, named in its title, without a legend to cover it; the cost terms are small
multiples, one plot per term, so the layout is sent again when a cost with other terms comes.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

__all__ = ["WIDE_ASPECT", "blueprint", "view_bounds"]

WIDE_ASPECT = 2.5
"""A scene at least this much wider than tall is drawn across the whole width."""
MARGIN_M = 1.0
"""Space kept around the scene's bounds in the top view [m]."""
PLOT_WINDOW_S = 30.0
"""The plots show this much robot time up to the time cursor [s] (a live view draws the
same number of points however long the run; scrub back in time to see earlier parts)."""

Bounds = tuple[float, float, float, float]
"""``(x_min, x_max, y_min, y_max)`` of a scene [m]."""


def view_bounds(bounds: Bounds) -> tuple[list[float], list[float]]:
    """The x and y ranges of the top view in the view's (y-flipped) space, with a margin."""
    x_min, x_max, y_min, y_max = bounds
    return (
        [x_min - MARGIN_M, x_max + MARGIN_M],
        [-(y_max + MARGIN_M), -(y_min - MARGIN_M)],
    )


def _window(rrb: Any) -> Any:
    """The last :data:`PLOT_WINDOW_S` seconds of robot time up to the time cursor."""
    return rrb.VisibleTimeRange(
        "sim_time",
        start=rrb.TimeRangeBoundary.cursor_relative(seconds=-PLOT_WINDOW_S),
        end=rrb.TimeRangeBoundary.cursor_relative(),
    )


def _series(rr: Any, rrb: Any, origin: str, name: str, index: int, count: int) -> Any:
    """A plot of series ``index`` of the ``count`` series of ``origin``, without a legend,
    over the last :data:`PLOT_WINDOW_S` seconds."""
    only = rr.SeriesLines.from_fields(visible_series=[k == index for k in range(count)])
    return rrb.TimeSeriesView(
        origin=origin,
        name=name,
        plot_legend=rrb.PlotLegend(visible=False),
        overrides={origin: only},
        time_ranges=_window(rrb),
    )


def _terms(rr: Any, rrb: Any, kind: int, name: str, terms: Sequence[str]) -> Any:
    """Small multiples: one plot per cost term of series ``kind`` (0 weight, 1 value,
    2 weighted) of ``timeseries/cost`` (instance ``3 * slot + kind``)."""
    if not terms:  # before the first planned tick: every series
        return rrb.TimeSeriesView(origin="timeseries/cost", name=name, time_ranges=_window(rrb))
    count = 3 * len(terms)
    views = [
        _series(rr, rrb, "timeseries/cost", term, 3 * slot + kind, count)
        for slot, term in enumerate(terms)
    ]
    return rrb.Grid(*views, name=name, grid_columns=1 if len(views) < 4 else 2)


def blueprint(rr: Any, bounds: Bounds | None = None, terms: Sequence[str] = ()) -> Any:
    """The layout for a scene (``None``: not known yet) and the cost terms in effect."""
    import rerun.blueprint as rrb
    from rerun.blueprint import archetypes as rba

    view_options: dict[str, Any] = {}
    wide = False
    if bounds is not None:
        x_range, y_range = view_bounds(bounds)
        view_options["visual_bounds"] = rba.VisualBounds2D(x_range=x_range, y_range=y_range)
        width, height = x_range[1] - x_range[0], y_range[1] - y_range[0]
        wide = width >= WIDE_ASPECT * height
    world = rrb.Spatial2DView(
        origin="/", contents="/world/**", name="world (top view, 1 m grid)", **view_options
    )
    robot = "timeseries/robot"
    motion = rrb.Vertical(
        _series(rr, rrb, robot, "speed v [m/s]", 0, 7),
        _series(rr, rrb, robot, "acceleration a [m/s^2]", 1, 7),
        _series(rr, rrb, robot, "turn rate omega [rad/s]", 2, 7),
    )
    space = rrb.Vertical(
        _series(rr, rrb, robot, "free space to people [m]", 3, 7),
        _series(rr, rrb, robot, "free space to walls [m]", 4, 7),
        _series(rr, rrb, robot, "solve time [ms]", 5, 7),
    )
    cost = rrb.Tabs(
        _terms(rr, rrb, 0, "weights", terms),
        _terms(rr, rrb, 2, "cost terms (weighted)", terms),
        _terms(rr, rrb, 1, "cost terms", terms),
        rrb.TextDocumentView(origin="behavior", name="cost in effect"),
        rrb.Spatial2DView(origin="camera", name="camera"),
    )
    events = rrb.TextLogView(origin="events", name="queries, plan events, contacts")
    layout: Any
    if wide:
        layout = rrb.Vertical(
            world,
            rrb.Horizontal(motion, space, cost, events, column_shares=[2, 2, 3, 3]),
            row_shares=[2, 3],
        )
    else:
        layout = rrb.Horizontal(
            rrb.Vertical(world, events, row_shares=[3, 1]),
            rrb.Vertical(rrb.Horizontal(motion, space), cost, row_shares=[1, 1]),
            column_shares=[3, 2],
        )
    return rrb.Blueprint(
        layout,
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="collapsed", timeline="sim_time"),
    )
