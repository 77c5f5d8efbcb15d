"""The registered ``headon`` scenario: an oncoming group that does not make way; both
planners get out of its way (closed loop through the Navigator)."""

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


def test_both_planners_get_out_of_the_groups_way() -> None:
    single, tmpc = _drive("single"), _drive("tmpc")
    single_m, tmpc_m = single.metrics(), tmpc.metrics()
    # The single MPC used to brake in front of the group and be walked into; keeping its
    # rest point out of their predicted path, it leaves the centre line early, like the
    # T-MPC (docs/safety.md). Never a contact the robot causes, and here none at all.
    assert single_m.at_fault_contacts == 0 and tmpc_m.at_fault_contacts == 0
    assert single_m.passive_contacts == 0 and tmpc_m.passive_contacts == 0
    assert tmpc.success and tmpc_m.collisions == 0 and tmpc_m.duration < 20.0
    assert single.success and single_m.collisions == 0 and single_m.duration < 25.0
    assert tmpc_m.min_distance > 0.0 and single_m.min_distance > 0.0
