"""The Krylov solvers of ``policy_evaluation`` never raise on a valid MDP and agree with the direct solve.

BiCGSTAB declares a breakdown when |<r_0, r_k>| < eps^2, an absolute threshold: on a 1-state
MDP with reward 1.2e-38 it stopped at once (info = -10), and ``policy_evaluation`` raised.
Near 1e-300 both solvers saw ||b|| underflow to 0 and returned b itself (silently wrong), and
near 1e300 the inner products overflowed (GMRES returned 0, BiCGSTAB gave up). The solve now
runs on the system scaled by ||R_pi||_inf and falls back to ``scipy.sparse.linalg.spsolve``
when a Krylov solver still breaks down or does not converge.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import reference as ref
from reference import TabularMDP, planning
from theory import strategies as sts

SOLVERS = sorted(planning.ITERATIVE_SOLVERS)

#: Where subnormal numbers appear, every floating-point operation may err by half of the
#: smallest subnormal (about 2.5e-324) in absolute terms; a handful of 6-state solves does far
#: fewer than 4000 such operations, so 1e-320 bounds that absolute error.
SUBNORMAL_SLACK = 1e-320


def assert_matches_direct(
    V: np.ndarray, direct: np.ndarray, rtol: float = 1e-8
) -> None:
    """Normwise: ||V - V_direct||_inf <= rtol ||V_direct||_inf (+ the subnormal slack)."""
    assert np.all(np.isfinite(V)), V
    err = float(np.max(np.abs(V - direct), initial=0.0))
    assert err <= rtol * float(np.max(np.abs(direct), initial=0.0)) + SUBNORMAL_SLACK, (
        V,
        direct,
    )


def one_state(reward: float, gamma: float) -> TabularMDP:
    return TabularMDP(np.ones((1, 1, 1)), [[reward]], gamma)


def chain_with_terminals(reward: float) -> TabularMDP:
    """gamma = 1: terminal states 0 and 3; 1 -> 2 -> 0 and 2 -> 3 with probability 1/2 each."""
    P = np.zeros((4, 1, 4))
    P[0, 0, 0] = P[3, 0, 3] = 1.0
    P[1, 0, 2] = 1.0
    P[2, 0, [0, 3]] = 0.5
    return TabularMDP(P, [[0.0], [reward], [reward], [0.0]], 1.0)


TINY_AND_HUGE = [1.2e-38, 1e-20, 2.2e-308, 1e-300, 1e-310, 5e-324, 1.0, 1e30, 1e300]


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("reward", [*TINY_AND_HUGE, -1.2e-38, -1e300])
@pytest.mark.parametrize("gamma", [0.0, 0.5, 0.99])
def test_one_state_mdps_with_tiny_and_huge_rewards(
    solver: str, reward: float, gamma: float
) -> None:
    mdp = one_state(reward, gamma)
    direct = ref.policy_evaluation(mdp, [0])
    # V = R / (1 - gamma)
    np.testing.assert_allclose(direct, [reward / (1 - gamma)], rtol=1e-15)
    for m in (mdp, mdp.to_sparse()):
        assert_matches_direct(
            ref.policy_evaluation(m, [0], solver=solver), direct, rtol=1e-10
        )


def test_the_reported_breakdown() -> None:
    # BiCGSTAB: rho = <r_0, r_0> = (1.2e-38)^2 < eps^2 at the first step, info = -10.
    mdp = one_state(1.2e-38, 0.0)
    np.testing.assert_allclose(
        ref.policy_evaluation(mdp, [0], solver="bicgstab"), [1.2e-38], rtol=1e-12
    )


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("reward", [*TINY_AND_HUGE, 1e307])
def test_gamma_one_with_terminal_states(solver: str, reward: float) -> None:
    mdp = chain_with_terminals(reward)
    direct = ref.policy_evaluation(mdp, np.zeros(4, dtype=int))
    # V(2) = R, V(1) = R + V(2) = 2 R, the terminal states 0 and 3 have V = 0.
    np.testing.assert_allclose(direct, [0.0, 2 * reward, reward, 0.0], rtol=1e-15)
    for m in (mdp, mdp.to_sparse()):
        V = ref.policy_evaluation(m, np.zeros(4, dtype=int), solver=solver)
        assert_matches_direct(V, direct, rtol=1e-10)
        assert V[0] == V[3] == 0.0


@pytest.mark.parametrize("solver", SOLVERS)
def test_zero_rewards_give_zero_values(solver: str) -> None:
    for mdp in (one_state(0.0, 0.9), chain_with_terminals(0.0)):
        V = ref.policy_evaluation(mdp, np.zeros(mdp.n_states, dtype=int), solver=solver)
        np.testing.assert_array_equal(V, np.zeros(mdp.n_states))


def _broken(result: str) -> Any:
    def solver(M: Any, b: np.ndarray, **kwargs: Any) -> tuple[np.ndarray, int]:
        if result == "breakdown":
            return np.zeros_like(b), -10
        if result == "no convergence":
            return np.zeros_like(b), 7
        return np.full_like(b, np.nan), 0  # "converged" to NaN

    return solver


@pytest.mark.parametrize("result", ["breakdown", "no convergence", "nan"])
def test_a_solver_that_fails_falls_back_to_the_direct_solve(
    monkeypatch: Any, result: str
) -> None:
    mdp = ref.grid_world_mdp(3, 3).with_gamma(0.9)
    policy = np.zeros(9, dtype=int)
    direct = ref.policy_evaluation(mdp, policy)
    for name in SOLVERS:
        monkeypatch.setitem(planning.ITERATIVE_SOLVERS, name, _broken(result))
        assert_matches_direct(
            ref.policy_evaluation(mdp, policy, solver=name), direct, rtol=1e-12
        )


def test_an_unreachable_tolerance_falls_back_instead_of_raising() -> None:
    mdp = ref.grid_world_mdp(3, 3).with_gamma(0.99)
    policy = np.zeros(9, dtype=int)
    direct = ref.policy_evaluation(mdp, policy)
    for solver in SOLVERS:
        assert_matches_direct(
            ref.policy_evaluation(mdp, policy, solver=solver, rtol=0.0), direct
        )


@pytest.mark.parametrize("solver", SOLVERS)
def test_a_well_conditioned_system_needs_no_fallback(
    monkeypatch: Any, solver: str
) -> None:
    """On a 400-state grid world with gamma = 0.9 (||(I - gamma P_pi)^-1||_inf <= 10) both
    Krylov solvers converge by themselves within their iteration cap, 10 S + 100: the direct
    sparse solve, patched to fail here, is never called. Kills an iteration cap that does not
    grow with S (``maxiter=10 - b.size + 100`` is negative at S = 400)."""
    mdp = ref.grid_world_mdp(20, 20).with_gamma(0.9).to_sparse()
    policy = np.arange(400) % 4
    direct = ref.policy_evaluation(mdp.to_dense(), policy)

    def no_fallback(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("the Krylov solve fell back to spsolve")

    monkeypatch.setattr(planning.spla, "spsolve", no_fallback)
    assert_matches_direct(
        ref.policy_evaluation(mdp, policy, solver=solver), direct, rtol=1e-9
    )


# ---------------------------------------------------------------- random MDPs at every scale
SCALES = [5e-324, 1e-310, 1e-300, 1e-200, 1.2e-38, 1e-20, 1e-8, 1e30, 1e300]


@st.composite
def _mdp_at_some_scale(draw: Any) -> TabularMDP:
    scale = draw(st.sampled_from(SCALES))
    return draw(
        st.one_of(
            sts.mdps(reward_scale=scale, absorbing=True),
            sts.episodic_mdps(reward_scale=scale),
        )
    )


@settings(max_examples=100)
@given(_mdp_at_some_scale(), st.data())
def test_krylov_solvers_agree_with_the_direct_solve_at_every_reward_scale(
    mdp: TabularMDP, data: st.DataObject
) -> None:
    policy = data.draw(sts.policies(mdp))
    direct = ref.policy_evaluation(mdp, policy)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow or invalid-value warnings either
        for solver in SOLVERS:
            assert_matches_direct(
                ref.policy_evaluation(mdp, policy, solver=solver), direct
            )


@settings(max_examples=30)
@given(st.sampled_from(SCALES), st.data())
def test_rewards_stay_within_any_positive_scale(
    scale: float, data: st.DataObject
) -> None:
    # Not only float32-representable scales: 1e-300 and 1e300 work too.
    mdp = data.draw(
        st.one_of(sts.mdps(reward_scale=scale), sts.episodic_mdps(reward_scale=scale))
    )
    assert np.all(np.isfinite(mdp.R)) and np.max(np.abs(mdp.R), initial=0.0) <= scale


@pytest.mark.parametrize("scale", [0.0, -1.0, np.inf, np.nan])
def test_a_reward_scale_must_be_positive_and_finite(scale: float) -> None:
    with pytest.raises(ValueError, match="reward scale must be positive and finite"):
        sts.rewards(2, 2, scale)
