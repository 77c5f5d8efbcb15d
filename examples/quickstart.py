"""Quickstart: drive through a crowded corridor and change the behaviour by talking.

Runs offline: the stub language model and the simulator stand in for GPT and a real robot.
"""

from heyrobot import Navigator, scenarios


def main() -> None:
    robot = scenarios.make("corridor", seed=1)
    with Navigator(robot, seed=1) as nav:
        careful = nav.schedule("Drive carefully, there are people around.", at=2.0)
        episode = nav.run(max_time=40.0)
        change = careful.result()
        print(f"route: {change.route}; {change.summary}")
        for query in nav.history:
            print(f"{query.text!r}: asked {query.issued_at:.1f} s, in effect {query.applied_at} s")
        m = episode.metrics()
        print(
            f"success={episode.success} duration={m.duration:.1f} s "
            f"mean speed={m.mean_speed:.2f} m/s min distance to people={m.min_distance:.2f} m "
            f"collisions={m.collisions}"
        )


if __name__ == "__main__":
    main()
