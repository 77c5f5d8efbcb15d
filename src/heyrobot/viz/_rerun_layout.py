"""The Rerun viewer's default layout (blueprint) for the recorder."""

from __future__ import annotations

from typing import Any


def _blueprint(rr: Any) -> Any:
    import rerun.blueprint as rrb

    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial2DView(origin="world", name="world (top view)"),
                rrb.TextLogView(origin="events", name="queries, plan events, contacts"),
                row_shares=[3, 1],
            ),
            rrb.Vertical(
                rrb.TimeSeriesView(origin="timeseries/motion", name="v, a, omega"),
                rrb.TimeSeriesView(origin="timeseries/gap", name="free space to people, walls [m]"),
                rrb.Tabs(
                    rrb.TimeSeriesView(origin="timeseries/weights", name="weights"),
                    rrb.TimeSeriesView(
                        origin="timeseries/weighted_terms", name="cost terms (weighted)"
                    ),
                    rrb.TimeSeriesView(origin="timeseries/terms", name="cost terms"),
                ),
                rrb.Tabs(
                    rrb.TextDocumentView(origin="behavior", name="cost in effect"),
                    rrb.Spatial2DView(origin="camera", name="camera"),
                ),
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=False,
    )
