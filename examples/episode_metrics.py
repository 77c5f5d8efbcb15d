"""Read the navigation metrics of several episodes and print them like the paper's table."""

from heyrobot import Navigator, scenarios
from heyrobot.metrics import aggregate, format_table


def main() -> None:
    rows = []
    for query in ("Drive quickly.", "Drive carefully."):
        episodes = []
        for seed in (0, 1):
            with Navigator(scenarios.make("corridor", seed=seed), seed=seed) as nav:
                nav.schedule(query, at=0.0)
                episodes.append(nav.run(max_time=40.0).metrics())
        rows.append((query, aggregate(episodes)))
    print(format_table(rows), end="")


if __name__ == "__main__":
    main()
