"""The registered ``headon`` scenario: the single MPC is trapped by an oncoming group that
does not make way, the topology-guided MPC gets past (closed loop through the Navigator)."""

from __future__ import annotations

from typing import Literal

from heyrobot import scenarios
from heyrobot.mpc import MPCSolver, PlannerFactory, TopologyPlanner
from heyrobot.navigator import Episode, Navigator


def _drive(planner: Literal["single", "tmpc"]) -> Episode:
    robot = scenarios.make("headon", seed=0)
    kinds: dict[str, PlannerFactory] = {"single": MPCSolver, "tmpc": TopologyPlanner}
    kind = kinds[planner]
    with Navigator(robot, planner=kind, seed=0) as nav:
        return nav.run()


def test_single_mpc_is_trapped_and_tmpc_passes() -> None:
    single, tmpc = _drive("single"), _drive("tmpc")
    single_m, tmpc_m = single.metrics(), tmpc.metrics()
    # The single MPC brakes in front of the group and is walked into, or never gets past.
    assert single_m.collisions > 0 or not single.success or single_m.duration > 25.0
    assert single.status_counts().get("brake", 0) > 0
    # Walked into while standing: passive contacts only, never one the robot causes.
    assert single_m.at_fault_contacts == 0 and tmpc_m.at_fault_contacts == 0
    # T-MPC leaves the centre line early: through in about the free-path time, no contact.
    assert tmpc.success and tmpc_m.collisions == 0 and tmpc_m.duration < 20.0
    assert tmpc_m.min_distance > 0.0
    assert tmpc_m.collisions <= single_m.collisions
