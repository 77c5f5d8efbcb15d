"""The structured derivatives equal CasADi's own derivatives of the transcribed problem."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from heyrobot.costs import CostLimits, compile_cost, reference_spec
from heyrobot.mpc import MPCConfig
from heyrobot.mpc._problem import build_problem

CONFIG = MPCConfig(horizon=6, n_humans=2, n_halfspaces=3)


@pytest.mark.parametrize("name", ["path", "sd", "hf"])
def test_structured_jacobian_and_hessian_match_automatic_differentiation(name: str) -> None:
    cost = compile_cost(
        reference_spec(name), n_humans=2, limits=CostLimits.from_unicycle(CONFIG.limits)
    )
    problem = build_problem(CONFIG, cost, ("rti",))
    assert problem.derivatives is not None
    jac_fg, hess_lag = problem.derivatives
    nlp = problem.nlp
    x, p = nlp["x"], nlp["p"]
    reference = ca.Function(
        "reference",
        [x, p],
        [
            nlp["f"],
            ca.gradient(nlp["f"], x),
            nlp["g"],
            ca.jacobian(nlp["g"], x),
            ca.hessian(nlp["f"], x)[0],
        ],
    )
    rng = np.random.default_rng(3)
    layout = problem.layout
    for _ in range(3):
        z = rng.normal(size=layout.n_z)
        params = rng.normal(size=layout.size)
        stages = params[layout.stages_start :].reshape(-1, layout.stride)
        stages[:, layout.human_inv_r2] = np.abs(stages[:, layout.human_inv_r2])
        stages[:, layout.human_active] = rng.integers(0, 2, size=(stages.shape[0], 2))
        expected = reference(z, params)
        got = jac_fg(z, params)
        for want, have in zip(expected[:4], got, strict=True):
            np.testing.assert_allclose(
                ca.densify(have).full(), ca.densify(want).full(), rtol=1e-9, atol=1e-9
            )
        hess = hess_lag(z, params, 1.0, rng.normal(size=problem.lbg.shape[0]))
        np.testing.assert_allclose(
            ca.densify(hess).full(), ca.densify(expected[4]).full(), rtol=1e-9, atol=1e-9
        )
    # Equality rows are exactly the dynamics defects and the initial state.
    equality = problem.lbg == problem.ubg
    assert set(np.flatnonzero(equality)) == set(problem.gap_rows) | set(range(5, 10))
