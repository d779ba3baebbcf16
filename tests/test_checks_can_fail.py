"""Every registered check can fail: each one catches a plausible bug.

Each mutant below is the reference with one realistic mistake. ``run_theorem`` runs the
theorem's check on it with a fixed seed, so the outcome is deterministic; the test asserts
that the check fails, names a counterexample, and that the counterexample, pasted back into
Python, reproduces the failure.
"""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
from mutant_harness import assert_caught, edited, overlay, theorems_of

import reference as ref
import theory
from reference import PlanningResult, TabularMDP


# ---------------------------------------------------------------- backups
def backup_without_discount(mdp: TabularMDP, V: np.ndarray) -> np.ndarray:
    PV = np.asarray(mdp.P_matrix @ V).reshape(mdp.n_states, mdp.n_actions)
    return (mdp.R + PV).max(axis=1)  # BUG: gamma forgotten


def backup_summing_actions(mdp: TabularMDP, V: np.ndarray) -> np.ndarray:
    return ref.q_from_v(mdp, V).sum(axis=1)  # BUG: sum over actions instead of max


def backup_with_sign_error(mdp: TabularMDP, V: np.ndarray) -> np.ndarray:
    PV = np.asarray(mdp.P_matrix @ V).reshape(mdp.n_states, mdp.n_actions)
    return (mdp.R - mdp.gamma * PV).max(axis=1)  # BUG: minus


def expectation_backup_without_discount(
    mdp: TabularMDP, V: np.ndarray, policy: Any
) -> np.ndarray:
    pi = ref.policy_matrix(mdp, policy)
    PV = np.asarray(mdp.P_matrix @ V).reshape(mdp.n_states, mdp.n_actions)
    return np.einsum("sa,sa->s", pi, mdp.R + PV)  # BUG: gamma forgotten


def expectation_backup_with_sign_error(
    mdp: TabularMDP, V: np.ndarray, policy: Any
) -> np.ndarray:
    pi = ref.policy_matrix(mdp, policy)
    PV = np.asarray(mdp.P_matrix @ V).reshape(mdp.n_states, mdp.n_actions)
    return np.einsum("sa,sa->s", pi, mdp.R - mdp.gamma * PV)  # BUG: minus


def q_without_discount(mdp: TabularMDP, V: np.ndarray) -> np.ndarray:
    return mdp.R + np.asarray(mdp.P_matrix @ V).reshape(mdp.n_states, mdp.n_actions)


def backup_discounting_twice(mdp: TabularMDP, V: np.ndarray) -> np.ndarray:
    """BUG: gamma applied twice, max_a [R + gamma P (gamma V)]: still a gamma-contraction
    (gamma^2 <= gamma) and monotone, but its fixed point is V* of the discount gamma^2."""
    PgV = np.asarray(mdp.P_matrix @ (mdp.gamma * V)).reshape(
        mdp.n_states, mdp.n_actions
    )
    return (mdp.R + mdp.gamma * PgV).max(axis=1)


def expectation_backup_discounting_twice(
    mdp: TabularMDP, V: np.ndarray, policy: Any
) -> np.ndarray:
    """BUG: gamma applied twice, as when a helper that already discounts (``lookahead`` scales
    V by gamma) is multiplied by gamma again: a monotone gamma^2-contraction, not T^pi."""
    pi = ref.policy_matrix(mdp, policy)
    PgV = np.asarray(mdp.P_matrix @ (mdp.gamma * V)).reshape(
        mdp.n_states, mdp.n_actions
    )
    return np.einsum("sa,sa->s", pi, mdp.R + mdp.gamma * PgV)


# ---------------------------------------------------------------- value iteration
def vi_discounting_the_reward(
    mdp: TabularMDP, tol: float = 1e-8, V0: Any = None
) -> PlanningResult:
    """BUG: V <- gamma * max_a [R + P V], the discount applied to the reward too."""
    V = np.zeros(mdp.n_states) if V0 is None else np.array(V0, dtype=float)
    for k in range(1, 100_000):  # noqa: B007  (k is returned)
        PV = np.asarray(mdp.P_matrix @ V).reshape(mdp.n_states, mdp.n_actions)
        V_new = mdp.gamma * (mdp.R + PV).max(axis=1)
        if np.max(np.abs(V_new - V)) < tol * (1 - mdp.gamma) / 2:
            break
        V = V_new
    Q = ref.q_from_v(mdp, V_new)
    return PlanningResult(V_new, Q.argmax(axis=1), Q, k)


def vi_naive_stopping_rule(
    mdp: TabularMDP, tol: float = 1e-8, V0: Any = None
) -> PlanningResult:
    """BUG: stops when ||V_{k+1} - V_k|| < tol, which does not make V tol-accurate."""
    V = np.zeros(mdp.n_states) if V0 is None else np.array(V0, dtype=float)
    for k in range(1, 1_000_000):  # noqa: B007  (k is returned)
        V_new = ref.bellman_optimality_backup(mdp, V)
        done = np.max(np.abs(V_new - V)) < tol
        V = V_new
        if done:
            break
    Q = ref.q_from_v(mdp, V)
    return PlanningResult(V, Q.argmax(axis=1), Q, k)


def vi_threshold_twice_too_loose(
    mdp: TabularMDP, tol: float = 1e-8, V0: Any = None
) -> PlanningResult:
    """BUG: stops once ||V_{k+1} - V_k|| < tol (1 - gamma) / gamma, twice Puterman's threshold:
    that guarantees ||V - V*|| < tol, not the documented tol / 2."""
    V = np.zeros(mdp.n_states) if V0 is None else np.array(V0, dtype=float)
    threshold = np.inf if mdp.gamma == 0 else tol * (1 - mdp.gamma) / mdp.gamma
    for k in range(1, 1_000_000):  # noqa: B007  (k is returned)
        V_new = ref.bellman_optimality_backup(mdp, V)
        done = np.max(np.abs(V_new - V)) < threshold
        V = V_new
        if done:
            break
    Q = ref.q_from_v(mdp, V)
    return PlanningResult(V, Q.argmax(axis=1), Q, k)


def vi_myopic_policy(
    mdp: TabularMDP, tol: float = 1e-8, V0: Any = None
) -> PlanningResult:
    """BUG: the policy is read off R alone, not off Q."""
    res = ref.value_iteration(mdp, tol=tol, V0=V0)
    return PlanningResult(res.V, mdp.R.argmax(axis=1), res.Q, res.iterations)


# ---------------------------------------------------------------- policy iteration
def pi_one_improvement(mdp: TabularMDP, policy0: Any = None) -> PlanningResult:
    """BUG: off by one, returns after the first improvement step."""
    policy = np.zeros(mdp.n_states, dtype=np.int64)
    V = ref.policy_evaluation(mdp, policy)
    policy = ref.greedy_policy(mdp, V)
    return PlanningResult(V, policy, ref.q_from_v(mdp, V), 1)


def greedy_argmin(mdp: TabularMDP, V: np.ndarray) -> np.ndarray:
    return ref.q_from_v(mdp, V).argmin(axis=1)  # BUG: argmin


# ---------------------------------------------------------------- evaluation
def evaluation_transposed(mdp: TabularMDP, policy: Any) -> np.ndarray:
    """BUG: solves (I - gamma P_pi^T) V = R_pi, the transition matrix transposed."""
    P_pi, R_pi = ref.markov_chain(mdp, policy)
    P_pi = P_pi.toarray() if hasattr(P_pi, "toarray") else P_pi
    return np.linalg.solve(np.eye(mdp.n_states) - mdp.gamma * P_pi.T, R_pi)


def evaluation_of_the_mode(mdp: TabularMDP, policy: Any) -> np.ndarray:
    """BUG: evaluates the most likely action of a stochastic policy instead of the mixture."""
    pi = ref.policy_matrix(mdp, policy)
    return ref.policy_evaluation(mdp, pi.argmax(axis=1))


def evaluation_normalized_twice(mdp: TabularMDP, policy: Any) -> np.ndarray:
    """BUG: an extra 1 / (1 - gamma), as if rewards were averaged."""
    return ref.policy_evaluation(mdp, policy) / (1.0 - mdp.gamma)


def evaluation_absorbing_as_terminal(mdp: TabularMDP, policy: Any) -> np.ndarray:
    """BUG: every absorbing state is treated as terminal (V = 0), whatever its reward. With
    the old strategies, whose absorbing states all had zero reward, this was always right."""
    P_pi, R_pi = ref.markov_chain(mdp, policy)
    P_pi = P_pi.toarray() if hasattr(P_pi, "toarray") else np.asarray(P_pi)
    P = mdp.dense_P()
    S = mdp.n_states
    absorbing = np.all(P[np.arange(S), :, np.arange(S)] == 1.0, axis=1)
    keep = ~absorbing
    V = np.zeros(S)
    M = np.eye(S) - mdp.gamma * P_pi
    V[keep] = np.linalg.solve(M[np.ix_(keep, keep)], R_pi[keep])
    return V


def evaluation_absorbing_shortcut(mdp: TabularMDP, policy: Any) -> np.ndarray:
    """BUG: a shortcut for absorbing states, V(s) = max_a R(s, a) / (1 - gamma): the optimal
    value there, not the policy's. Right for a one-state, one-action MDP."""
    V = np.array(ref.policy_evaluation(mdp, policy))
    P = mdp.dense_P()
    S = mdp.n_states
    absorbing = np.all(P[np.arange(S), :, np.arange(S)] == 1.0, axis=1)
    if mdp.gamma < 1.0:
        V[absorbing] = mdp.R[absorbing].max(axis=1) / (1.0 - mdp.gamma)
    return V


def evaluation_with_sign_error(mdp: TabularMDP, policy: Any) -> np.ndarray:
    P_pi, R_pi = ref.markov_chain(mdp, policy)
    P_pi = P_pi.toarray() if hasattr(P_pi, "toarray") else P_pi
    return np.linalg.solve(np.eye(mdp.n_states) + mdp.gamma * P_pi, R_pi)  # BUG: plus


def iterative_naive_stopping(
    mdp: TabularMDP, policy: Any, tol: float = 1e-10, V0: Any = None
) -> np.ndarray:
    """BUG: stops when one sweep changes V by less than tol."""
    P_pi, R_pi = ref.markov_chain(mdp, policy)
    V = np.zeros(mdp.n_states)
    while True:
        V_new = R_pi + mdp.gamma * (P_pi @ V)
        if np.max(np.abs(V_new - V)) < tol:
            return V_new
        V = V_new


def gauss_seidel_naive_stopping(
    mdp: TabularMDP, tol: float = 1e-8, V0: Any = None
) -> PlanningResult:
    """BUG: in-place sweeps stopped when one sweep changes V by less than tol."""
    S, A = mdp.n_states, mdp.n_actions
    P = mdp.dense_P()
    V = np.zeros(S)
    for k in range(1, 1_000_000):  # noqa: B007  (k is returned)
        change = 0.0
        for s in range(S):
            best = max(mdp.R[s, a] + mdp.gamma * P[s, a] @ V for a in range(A))
            change, V[s] = max(change, abs(best - V[s])), best
        if change < tol:
            break
    Q = ref.q_from_v(mdp, V)
    return PlanningResult(V, Q.argmax(axis=1), Q, k)


def gauss_seidel_threshold_twice_too_loose(
    mdp: TabularMDP, tol: float = 1e-8, V0: Any = None
) -> PlanningResult:
    """BUG: in-place sweeps certified by ||T V - V|| < tol (1 - gamma) / gamma, twice the threshold."""
    S, A = mdp.n_states, mdp.n_actions
    P = mdp.dense_P()
    threshold = np.inf if mdp.gamma == 0 else tol * (1 - mdp.gamma) / mdp.gamma
    V = np.zeros(S)
    for k in range(1, 1_000_000):  # noqa: B007  (k is returned)
        for s in range(S):
            V[s] = max(mdp.R[s, a] + mdp.gamma * P[s, a] @ V for a in range(A))
        TV = ref.bellman_optimality_backup(mdp, V)
        if np.max(np.abs(TV - V)) < threshold:
            break
    Q = ref.q_from_v(mdp, TV)
    return PlanningResult(TV, Q.argmax(axis=1), Q, k)


def mpi_threshold_twice_too_loose(
    mdp: TabularMDP, m: int = 10, tol: float = 1e-8, V0: Any = None
) -> PlanningResult:
    """BUG: modified policy iteration stopped once ||T V - V|| < tol (1 - gamma) / gamma."""
    threshold = np.inf if mdp.gamma == 0 else tol * (1 - mdp.gamma) / mdp.gamma
    V = np.zeros(mdp.n_states)
    for k in range(1, 1_000_000):  # noqa: B007  (k is returned)
        Q = ref.q_from_v(mdp, V)
        TV = Q.max(axis=1)
        if np.max(np.abs(TV - V)) < threshold:
            break
        P_pi, R_pi = ref.markov_chain(mdp, Q.argmax(axis=1))
        V = TV
        for _ in range(m):
            V = R_pi + mdp.gamma * (P_pi @ V)
    Q = ref.q_from_v(mdp, TV)
    return PlanningResult(TV, Q.argmax(axis=1), Q, k)


def lp_pinning_absorbing_states(mdp: TabularMDP) -> PlanningResult:
    """BUG: the linear program pins every absorbing state to V = 0 (as if terminal), also
    under gamma < 1 and where the state earns a nonzero reward forever."""
    from scipy.optimize import linprog

    S, A = mdp.n_states, mdp.n_actions
    P = mdp.dense_P()
    A_ub = mdp.gamma * P.reshape(S * A, S) - np.repeat(np.eye(S), A, axis=0)
    absorbing = np.all(P[np.arange(S), :, np.arange(S)] == 1.0, axis=1)
    bounds = [(0.0, 0.0) if absorbing[s] else (None, None) for s in range(S)]
    res = linprog(
        np.ones(S), A_ub=A_ub, b_ub=-mdp.R.ravel(), bounds=bounds, method="highs"
    )
    V = np.asarray(res.x, dtype=float)
    Q = ref.q_from_v(mdp, V)
    return PlanningResult(V, Q.argmax(axis=1), Q, int(res.nit))


def mpi_undiscounted_evaluation(
    mdp: TabularMDP, m: int = 10, tol: float = 1e-8, V0: Any = None
) -> PlanningResult:
    """BUG: the partial evaluation backups forget the discount."""
    V = np.zeros(mdp.n_states)
    for k in range(1, 200):  # noqa: B007  (k is returned)
        Q = ref.q_from_v(mdp, V)
        policy = Q.argmax(axis=1)
        TV = Q.max(axis=1)
        if np.max(np.abs(TV - V)) < tol * (1 - mdp.gamma) / (2 * max(mdp.gamma, 1e-12)):
            break
        P_pi, R_pi = ref.markov_chain(mdp, policy)
        V = TV
        for _ in range(m):
            V = np.clip(R_pi + P_pi @ V, -1e6, 1e6)  # gamma missing
    Q = ref.q_from_v(mdp, TV)
    return PlanningResult(TV, Q.argmax(axis=1), Q, k)


# ---------------------------------------------------------------- defaults and residuals
#: BUG (a survivor of make mutate): the default tolerance 1.00000001 for 1e-8.
vi_default_tol_wrong = edited(
    ref.value_iteration, "tol: float = 1e-8,", "tol: float = 1.00000001,"
)
#: BUG (a survivor of make mutate): MPI records |T V + V| as its residual.
mpi_residual_of_the_sum = edited(
    ref.modified_policy_iteration,
    "residuals.append(float(np.max(np.abs(TV - V))))",
    "residuals.append(float(np.max(np.abs(TV + V))))",
)

#: BUG (a survivor of make mutate): Gauss-Seidel records |best % V(s)| as a sweep's change.
gauss_seidel_change_by_modulo = edited(
    ref.gauss_seidel_value_iteration,
    "change = max(change, abs(best - V[s]))",
    "change = max(change, abs(best % V[s]))",
)


# ---------------------------------------------------------------- Krylov policy evaluation
#: BUG (the reference before its fix): the Krylov solve of (I - gamma P_pi) V = R_pi without
#: the scaling by ||R_pi||_inf and without the fallback, so BiCGSTAB's absolute breakdown test
#: and ||b||_2's underflow (a returned b) at tiny rewards, and overflow at huge ones, go
#: unguarded.
evaluation_krylov_unscaled = edited(
    ref.policy_evaluation,
    "V[idx] = _krylov_solve(solver, M, R_pi[idx], rtol)",
    "V[idx] = ITERATIVE_SOLVERS[solver](M, R_pi[idx], rtol=rtol, atol=0.0)[0]",
)
#: BUG: the caller's rtol dropped for a fixed 1e-2. (A fixed 1e-6 is caught too, but late:
#: on the small systems GMRES often reaches full precision in any case, and over seeds 0-7
#: its first failing example was as late as the 299th of 300; at 1e-2 it was at most the 63rd.)
evaluation_krylov_fixed_rtol = edited(
    ref.policy_evaluation,
    "V[idx] = _krylov_solve(solver, M, R_pi[idx], rtol)",
    "V[idx] = _krylov_solve(solver, M, R_pi[idx], 1e-2)",
)


def chain_of_the_uniform_policy(mdp: TabularMDP, policy: Any) -> tuple[Any, Any]:
    """BUG: P_pi and R_pi averaged over the actions, whatever the policy."""
    uniform = np.full((mdp.n_states, mdp.n_actions), 1.0 / mdp.n_actions)
    return ref.markov_chain(mdp, uniform)


def vi_residuals_shifted(mdp: TabularMDP, *args: Any, **kwargs: Any) -> PlanningResult:
    """BUG: the residuals recorded one sweep late (a leading 0 and the last one dropped)."""
    res = ref.value_iteration(mdp, *args, **kwargs)
    shifted = (
        np.concatenate([[0.0], res.residuals[:-1]])
        if res.residuals.size > 1
        else res.residuals
    )
    return PlanningResult(res.V, res.policy, res.Q, res.iterations, shifted)


MUTANTS = [
    (
        "value-iteration-epsilon-optimal",
        "default tolerance wrong",
        {"value_iteration": vi_default_tol_wrong},
    ),
    (
        "value-iteration-epsilon-optimal",
        "residuals one sweep late",
        {"value_iteration": vi_residuals_shifted},
    ),
    (
        "gauss-seidel-epsilon-optimal",
        "change of a sweep by modulo",
        {"gauss_seidel_value_iteration": gauss_seidel_change_by_modulo},
    ),
    (
        "modified-policy-iteration-epsilon-optimal",
        "residual of T V + V",
        {"modified_policy_iteration": mpi_residual_of_the_sum},
    ),
    (
        "bellman-contraction",
        "missing discount",
        {"bellman_optimality_backup": backup_without_discount},
    ),
    (
        "bellman-contraction",
        "sum over actions",
        {"bellman_optimality_backup": backup_summing_actions},
    ),
    (
        "bellman-contraction",
        "gamma applied twice",
        {"bellman_optimality_backup": backup_discounting_twice},
    ),
    (
        "bellman-expectation-contraction",
        "missing discount",
        {"bellman_expectation_backup": expectation_backup_without_discount},
    ),
    (
        "bellman-expectation-contraction",
        "gamma applied twice",
        {"bellman_expectation_backup": expectation_backup_discounting_twice},
    ),
    (
        "bellman-monotonicity",
        "sign error",
        {"bellman_optimality_backup": backup_with_sign_error},
    ),
    (
        "bellman-monotonicity",
        "sign error in T^pi",
        {"bellman_expectation_backup": expectation_backup_with_sign_error},
    ),
    (
        "bellman-fixed-point",
        "discounted reward",
        {"value_iteration": vi_discounting_the_reward},
    ),
    (
        "value-iteration-rate",
        "missing discount",
        {"bellman_optimality_backup": backup_without_discount},
    ),
    (
        "value-iteration-epsilon-optimal",
        "naive stopping rule",
        {"value_iteration": vi_naive_stopping_rule},
    ),
    (
        "value-iteration-epsilon-optimal",
        "threshold twice too loose",
        {"value_iteration": vi_threshold_twice_too_loose},
    ),
    ("policy-improvement", "argmin", {"greedy_policy": greedy_argmin}),
    (
        "policy-improvement",
        "transposed P",
        {"policy_evaluation": evaluation_transposed},
    ),
    (
        "policy-iteration-optimal",
        "stops after one step",
        {"policy_iteration": pi_one_improvement},
    ),
    ("planners-agree", "myopic policy", {"value_iteration": vi_myopic_policy}),
    (
        "planners-agree",
        "LP pins absorbing states",
        {"linear_programming": lp_pinning_absorbing_states},
    ),
    (
        "value-q-consistency",
        "mode of pi",
        {"policy_evaluation": evaluation_of_the_mode},
    ),
    ("value-q-consistency", "Q without discount", {"q_from_v": q_without_discount}),
    (
        "value-q-consistency",
        "absorbing states as terminal",
        {"policy_evaluation": evaluation_absorbing_as_terminal},
    ),
    (
        "policy-improvement",
        "absorbing states as terminal",
        {"policy_evaluation": evaluation_absorbing_as_terminal},
    ),
    (
        "geometric-series-bound",
        "absorbing states as terminal",
        {"policy_evaluation": evaluation_absorbing_as_terminal},
    ),
    (
        "geometric-series-bound",
        "absorbing shortcut uses max_a R",
        {"policy_evaluation": evaluation_absorbing_shortcut},
    ),
    (
        "value-bound",
        "normalized twice",
        {"policy_evaluation": evaluation_normalized_twice},
    ),
    (
        "iterative-evaluation-accuracy",
        "naive stopping",
        {"iterative_policy_evaluation": iterative_naive_stopping},
    ),
    (
        "geometric-series-bound",
        "sign error",
        {"policy_evaluation": evaluation_with_sign_error},
    ),
    (
        "two-state-closed-form",
        "transposed P",
        {"policy_evaluation": evaluation_transposed},
    ),
    (
        "gauss-seidel-epsilon-optimal",
        "naive stopping",
        {"gauss_seidel_value_iteration": gauss_seidel_naive_stopping},
    ),
    (
        "gauss-seidel-epsilon-optimal",
        "threshold twice too loose",
        {"gauss_seidel_value_iteration": gauss_seidel_threshold_twice_too_loose},
    ),
    (
        "modified-policy-iteration-epsilon-optimal",
        "undiscounted evaluation",
        {"modified_policy_iteration": mpi_undiscounted_evaluation},
    ),
    (
        "modified-policy-iteration-epsilon-optimal",
        "threshold twice too loose",
        {"modified_policy_iteration": mpi_threshold_twice_too_loose},
    ),
    (
        "krylov-evaluation-accuracy",
        "Krylov solve unscaled, with no fallback",
        {"policy_evaluation": evaluation_krylov_unscaled},
    ),
    (
        "krylov-evaluation-accuracy",
        "rtol ignored",
        {"policy_evaluation": evaluation_krylov_fixed_rtol},
    ),
    (
        "krylov-evaluation-accuracy",
        "chain of the uniform policy",
        {"markov_chain": chain_of_the_uniform_policy},
    ),
]


@pytest.mark.parametrize(
    ("theorem_id", "bug", "overrides"), MUTANTS, ids=[f"{t}:{b}" for t, b, _ in MUTANTS]
)
def test_check_catches_the_bug(
    theorem_id: str, bug: str, overrides: dict[str, Any]
) -> None:
    assert_caught(theorem_id, bug, overrides, max_examples=300)


def test_every_planning_theorem_has_a_mutant() -> None:
    assert {t for t, _, _ in MUTANTS} == theorems_of("theory.planning")


def test_missing_function_is_a_violation_not_a_crash() -> None:
    impl = SimpleNamespace()  # implements nothing
    result = theory.run_theorem("bellman-contraction", impl, max_examples=5)
    assert result.status == "failed"
    assert "no function 'bellman_optimality_backup'" in (result.error or "")


def test_wrong_shape_is_reported() -> None:
    # returns Q
    impl = overlay(bellman_optimality_backup=lambda mdp, V: ref.q_from_v(mdp, V))
    result = theory.run_theorem("bellman-contraction", impl, max_examples=50)
    assert result.status == "failed"
    assert "shape" in (result.error or "")


def test_same_seed_same_report() -> None:
    impl = overlay(value_iteration=vi_naive_stopping_rule)
    a = theory.run_theorem(
        "value-iteration-epsilon-optimal", impl, max_examples=300, seed_value=7
    )
    b = theory.run_theorem(
        "value-iteration-epsilon-optimal", impl, max_examples=300, seed_value=7
    )
    assert (a.status, a.examples, a.counterexample, a.error) == (
        b.status,
        b.examples,
        b.counterexample,
        b.error,
    )


# ---------------------------------------------------------------- a bug in shared reference code
# The checks take their expected answers from theory.oracles, never from reference/: a bug in
# code that the reference's functions share would otherwise make the function under test and
# its oracle wrong together, and the check would pass. Each test plants such a bug in the
# reference itself and runs the theorem on the reference.
_MARKOV_CHAIN = ref.planning.markov_chain
_LOOKAHEAD = ref.bellman.lookahead


def markov_chain_uniform_rewards(
    mdp: TabularMDP, policy: Any
) -> tuple[Any, np.ndarray]:
    """BUG: R_pi(s) = mean_a R(s, a), the rewards of the uniform policy, in the helper that
    policy_evaluation, iterative_policy_evaluation and modified policy iteration share."""
    P_pi, _ = _MARKOV_CHAIN(mdp, policy)
    return P_pi, mdp.R.mean(axis=1)


def lookahead_discounting_twice(mdp: TabularMDP, V: np.ndarray) -> np.ndarray:
    """BUG: R + gamma P (gamma V) in the helper that every backup and planner shares."""
    return _LOOKAHEAD(mdp, mdp.gamma * V)


def _fails_on_the_reference(theorem_id: str) -> bool:
    return not theory.run_theorem(
        theorem_id, max_examples=200, seed_value=0, shrink=False
    ).passed


def test_a_bug_shared_by_both_evaluations_is_caught(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(ref.planning, "markov_chain", markov_chain_uniform_rewards)
    # Iterative and exact evaluation now agree with each other, wrongly: the old check, which
    # compared iterative_policy_evaluation with reference.policy_evaluation, passed.
    mdp, pi = TabularMDP(np.ones((1, 2, 1)), [[1.0, 0.0]], 0.5), np.array([0])
    np.testing.assert_allclose(
        ref.iterative_policy_evaluation(mdp, pi, tol=1e-12), [1.0], atol=1e-9
    )
    # V^pi = 1 / (1 - 0.5) = 2
    np.testing.assert_allclose(ref.policy_evaluation(mdp, pi), [1.0])
    for theorem_id in (
        "iterative-evaluation-accuracy",
        "policy-improvement",
        "value-q-consistency",
    ):
        assert _fails_on_the_reference(theorem_id), theorem_id


def test_a_bug_shared_by_the_backups_and_the_planners_is_caught(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(ref.bellman, "lookahead", lookahead_discounting_twice)
    monkeypatch.setattr(ref.planning, "lookahead", lookahead_discounting_twice)
    for theorem_id in (
        "bellman-contraction",
        "bellman-expectation-contraction",
        "value-iteration-epsilon-optimal",
        "bellman-fixed-point",
        "planners-agree",
    ):
        assert _fails_on_the_reference(theorem_id), theorem_id
