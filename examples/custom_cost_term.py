"""A custom cost term: write an expression in the safe DSL and drive with it.

The expression is compiled by heyrobot's allowlisted compiler (no eval); unknown names,
attributes or calls are rejected with a message that says where.
"""

from heyrobot import Behavior, CostSpec, CostSpecError, Navigator, ParamSpec, TermSpec, scenarios
from heyrobot.costs import compile_expression, library_terms


def main() -> None:
    # Keep a standoff distance from the closest person instead of driving into them.
    spec = CostSpec(
        terms=(
            TermSpec(name="contour", template="contour", expr=None, description="stay on the path"),
            TermSpec(name="lag", template="lag", expr=None, description="keep up with the path"),
            TermSpec(
                name="standoff",
                template=None,
                expr="if_else(closest_human_dist < d_keep, (d_keep - closest_human_dist)**2, 0)",
                description="stay at least d_keep from the closest person",
            ),
        ),
        params=(
            ParamSpec(
                name="d_keep",
                value=1.5,
                min=0.5,
                max=3.0,
                unit="m",
                description="distance to keep from people",
            ),
        ),
    )
    behavior = Behavior.from_spec(spec, ratings={"standoff": 8})
    print(behavior.to_source())
    print("library terms:", ", ".join(term.template for term in library_terms()))

    try:
        import casadi

        compile_expression("__import__('os').getcwd()", {"x": casadi.SX.sym("x")})
    except CostSpecError as exc:
        print(f"rejected as it should be: {exc}")

    with Navigator(scenarios.make("corridor", seed=2), behavior=behavior, seed=2) as nav:
        episode = nav.run(max_time=20.0)
    m = episode.metrics()
    print(f"min distance to people {m.min_distance:.2f} m, mean speed {m.mean_speed:.2f} m/s")


if __name__ == "__main__":
    main()
