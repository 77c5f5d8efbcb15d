""":class:`ExperimentSetup`: what an experiment runs (rows, seeds, scenario, model, planner)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Literal

from heyrobot.errors import ConfigError
from heyrobot.experiments._fanout import EpisodeJob, OptionValue, QueryProtocol, seed_range
from heyrobot.experiments._preset import paper_mpc_config, paper_planner
from heyrobot.llm_spec import mask_spec
from heyrobot.mpc import MPCConfig, PlannerFactory, planner_label

__all__ = ["ExperimentSetup"]


@dataclass(frozen=True, kw_only=True)
class ExperimentSetup:
    """What an experiment runs: which rows (labels), how many seeds, on which scenario,
    with which model and planner. The navigation table
    (:class:`~heyrobot.experiments.NavigationSetup`) and the tasks
    (:class:`~heyrobot.experiments.TasksSetup`) are this with their own defaults and rows."""

    runs: int = 5
    """Runs (seeds) per row."""
    first_seed: int = 0
    """Seeds are ``first_seed, first_seed + 1, ...``."""
    labels: tuple[str, ...] = ()
    """Rows to run, by label."""
    scenario: str = "paper_corridor"
    """Scenario name."""
    options: tuple[tuple[str, OptionValue], ...] = ()
    """Scenario options as ``(name, value)`` pairs."""
    max_time: float = 30.0
    """Robot-time limit of each run [s]."""
    llm: str = "stub"
    """Language-model spec."""
    mpc: MPCConfig | None = paper_mpc_config()
    """The planning problem (default: the authors' settings; ``None``: the navigator's
    default MPC configuration)."""
    planner: PlannerFactory | None = paper_planner()
    """The planner (default: the authors' T-MPC, :func:`paper_planner`; ``None``: the single
    MPC)."""
    protocol: QueryProtocol = "paper"
    """``"paper"``: each run's cost is generated from scratch for its request;
    ``"incremental"``: the request is asked to the running navigator, which may only update
    the default cost."""
    templates: Literal["full", "paper"] = "full"
    """Templates offered to cost generation (``"paper"``: the paper's base terms only)."""

    def __post_init__(self) -> None:
        seed_range(self.runs, self.first_seed)
        if not self.labels:
            raise ConfigError("give at least one label")
        # Checks protocol, templates and mpc as a job would.
        EpisodeJob(
            label="a",
            mpc=self.mpc,
            planner=self.planner,
            protocol=self.protocol,
            templates=self.templates,
        )

    def to_dict(self) -> dict[str, object]:
        """The setup as JSON-ready values (the planner by its label, the options as a
        mapping)."""
        values = dataclasses.asdict(self)
        values["llm"] = mask_spec(self.llm)  # a base URL's credentials never reach a file
        values["options"] = dict(self.options)
        values["planner"] = None if self.planner is None else planner_label(self.planner)
        return values

    @property
    def planner_line(self) -> str:
        """The planner and its problem, for a table's heading (``tmpc (N=30, dt=0.2 s)``)."""
        name = "single" if self.planner is None else planner_label(self.planner)
        if self.mpc is None:
            return f"{name} (the navigator's default configuration)"
        return f"{name} (N={self.mpc.horizon}, dt={self.mpc.dt:g} s)"

    @property
    def seeds(self) -> tuple[int, ...]:
        """The seeds of every row."""
        return seed_range(self.runs, self.first_seed)

    def job(
        self, *, label: str, query: str, seed: int, options: tuple[tuple[str, OptionValue], ...]
    ) -> EpisodeJob:
        """The episode job of one run (with its trajectory, for the figures)."""
        return EpisodeJob(
            label=label,
            scenario=self.scenario,
            seed=seed,
            query=query,
            query_at=0.0,
            options=options,
            max_time=self.max_time,
            llm=self.llm,
            trajectory=True,
            mpc=self.mpc,
            planner=self.planner,
            protocol=self.protocol,
            templates=self.templates,
        )
