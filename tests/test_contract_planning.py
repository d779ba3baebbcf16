"""Contracts of reference/bellman.py and reference/planning.py that the theorems leave to tests.

The registry's input contracts (:mod:`theory.contracts`) ask only that a refusal name the
argument and its first bad entry, never the wording, and the other theorems feed valid
inputs; so ``make mutate`` found the rest of these modules' input checks, their error
messages and the aliasing of their results unjudged by the theorems. DESIGN.md's
contract: "Anything invalid (...) raises ``ValueError`` naming what is wrong and where"
and "Inputs are never modified". Each test below asserts the exact message (anchored, so
that a wrong index or a wrong bound in it fails), with the offending entry not the first
one and two offending entries, so that a mutant naming ``[1]`` or ``[-1]`` instead of
``[0]`` is told apart; and the edge of the valid range is accepted. The docstrings name
the surviving mutants each test kills.
"""

from __future__ import annotations

import dataclasses
import re
from typing import Any

import numpy as np
import pytest

import reference as ref
from reference import TabularMDP


def _mdp(S: int = 4, A: int = 2, gamma: float = 0.9) -> TabularMDP:
    rng = np.random.default_rng(0)
    return TabularMDP(
        rng.dirichlet(np.ones(S), size=(S, A)), rng.normal(size=(S, A)), gamma
    )


def _exactly(message: str) -> str:
    """A ``match`` pattern for exactly ``message``."""
    return "^" + re.escape(message) + "$"


# ---------------------------------------------------------------- bellman.check_values
@pytest.mark.parametrize("length", [3, 5])
def test_values_must_have_one_entry_per_state(length: int) -> None:
    """Kills `shape > (S,)` and `shape < (S,)` for `shape != (S,)` in check_values (the
    wrong-length V then fails later, in the matrix product, with another message)."""
    with pytest.raises(
        ValueError, match=_exactly(f"V must have shape (S,) = (4,), got ({length},)")
    ):
        ref.q_from_v(_mdp(), np.zeros(length))
    with pytest.raises(
        ValueError, match=_exactly(f"V0 must have shape (S,) = (4,), got ({length},)")
    ):
        ref.value_iteration(_mdp(), V0=np.zeros(length))


def test_values_name_their_first_entry_that_is_not_finite() -> None:
    """Kills `[1]` and `[-1]` for `[0]`, and `np.isfinite`, `not np.isfinite`,
    `+np.isfinite`, `-np.isfinite` for `~np.isfinite` in check_values's message: of the
    non-finite entries V[1] and V[3], the first is named."""
    V = np.array([0.0, np.nan, 2.0, np.inf])
    with pytest.raises(ValueError, match=_exactly("V[1] is not finite")):
        ref.bellman_optimality_backup(_mdp(), V)
    with pytest.raises(ValueError, match=_exactly("V0[1] is not finite")):
        ref.value_iteration(_mdp(), V0=V)


# ---------------------------------------------------------------- bellman.policy_matrix: shapes
@pytest.mark.parametrize(
    "policy",
    [np.array(1), np.array(0.5), np.full((4, 2, 1), 0.5)],
    ids=["0-d int", "0-d float", "3-d"],
)
def test_a_policy_is_one_or_two_dimensional(policy: np.ndarray) -> None:
    """Kills `ndim <= 1` for `ndim == 1` (a 0-d integer policy then gets the deterministic
    branch's message), and `ndim >= 2`, `ndim <= 2` for `ndim == 2` (a 3-d or 0-d policy
    then gets the stochastic branch's)."""
    with pytest.raises(
        ValueError,
        match=_exactly(f"a policy must have shape (4,) or (4, 2), got {policy.shape}"),
    ):
        ref.policy_matrix(_mdp(), policy)


@pytest.mark.parametrize(
    ("policy", "dtype"),
    [(np.array([0.0, 1.0, 0.0, 1.0]), "float64"), (np.ones(4, dtype=bool), "bool")],
)
def test_a_deterministic_policy_must_be_an_integer_array(
    policy: np.ndarray, dtype: str
) -> None:
    """Kills `not integer and bool` for `not integer or bool` (a float policy is then used
    as an index)."""
    with pytest.raises(
        ValueError,
        match=_exactly(
            "a deterministic policy must be an integer array of shape (4,), "
            f"got dtype {dtype}"
        ),
    ):
        ref.policy_matrix(_mdp(), policy)


@pytest.mark.parametrize("length", [3, 5])
def test_a_deterministic_policy_has_one_action_per_state(length: int) -> None:
    """Kills `shape > (S,)` and `shape < (S,)` for `shape != (S,)` in policy_matrix."""
    with pytest.raises(
        ValueError,
        match=_exactly(
            f"a deterministic policy must have shape (S,) = (4,), got ({length},)"
        ),
    ):
        ref.policy_matrix(_mdp(), np.zeros(length, dtype=np.int64))


@pytest.mark.parametrize(
    "policy",
    [[0, 5, 0, -1], [0, -1, 0, 5], [1, 2, 0, 3], [0, 3, 1, 2]],
    ids=["5 then -1", "-1 then 5", "A then A+1", "A+1 then A"],
)
def test_a_deterministic_policy_names_its_first_action_out_of_range(
    policy: list[int],
) -> None:
    """policy[1] is the first entry outside 0..A-1 = 0..1, and policy[3] another. Kills
    `arr < -1` for `arr < 0` (-1 first), `&` for `|` (nothing out of range), `arr == A` (A+1
    first) and `arr > A` (A first) for `arr >= A`, `bad[1]` and `bad[-1]` for `bad[0]`, and
    every change of the message's `A - 1` (`A - 2`, `A + 1`, `A / 1`, `A % 1`, ...)."""
    arr = np.array(policy, dtype=np.int64)
    with pytest.raises(
        ValueError,
        match=_exactly(f"policy[1] = {policy[1]} is not an action in 0..1"),
    ):
        ref.policy_matrix(_mdp(), arr)


def test_every_action_of_the_range_is_a_deterministic_policy() -> None:
    """The edge of the range: actions 0 and A - 1 are accepted, one-hot rows."""
    pi = ref.policy_matrix(_mdp(), np.array([1, 0, 1, 1]))
    np.testing.assert_array_equal(pi, [[0, 1], [1, 0], [0, 1], [0, 1]])


@pytest.mark.parametrize("shape", [(4, 3), (4, 1), (5, 2), (3, 2)])
def test_a_stochastic_policy_has_one_distribution_per_state(
    shape: tuple[int, int],
) -> None:
    """Kills `shape > (S, A)` and `shape < (S, A)` for `shape != (S, A)` (rows that are
    distributions, of the wrong number or length, then pass)."""
    pi = np.full(shape, 1.0 / shape[1])
    with pytest.raises(
        ValueError,
        match=_exactly(
            f"a stochastic policy must have shape (S, A) = (4, 2), got {shape}"
        ),
    ):
        ref.policy_matrix(_mdp(), pi)


def test_a_stochastic_policy_names_its_first_row_with_a_negative_probability() -> None:
    """Rows 1 and 3 hold -0.5 in column 0; row 0 holds a zero, a valid probability, and
    sums to 1 as every row does. Kills `arr < -1` for `arr < 0` and `and` for `or` (a row
    summing to 1 with -0.5 accepted); in the search for the row, `arr >= 1`, `arr >= -1`,
    `arr == 0`, `arr > 0`, `arr < 0`, `arr <= 0`, `arr != 0` for `arr >= 0`, `|` for `&`,
    `[1][0]`, `[-1][0]` (row 3), `[0][1]`, `[0][-1]` (the column, 0) for `[0][0]`, and
    dropping or replacing the `~`."""
    pi = np.array([[1.0, 0.0], [-0.5, 1.5], [0.5, 0.5], [-0.5, 1.5]])
    with pytest.raises(
        ValueError,
        match=_exactly(
            "policy[1] has a negative or non-finite probability: [-0.5, 1.5]"
        ),
    ):
        ref.policy_matrix(_mdp(), pi)


def test_a_stochastic_policy_names_its_first_row_that_is_not_finite() -> None:
    """Kills `and` for `or` (NaN is not negative, and a NaN sum is not "off by more than
    the tolerance", so the NaN row would pass)."""
    pi = np.array([[1.0, 0.0], [np.nan, 1.0], [0.5, 0.5], [0.0, np.inf]])
    with pytest.raises(
        ValueError,
        match=_exactly(
            "policy[1] has a negative or non-finite probability: [nan, 1.0]"
        ),
    ):
        ref.policy_matrix(_mdp(), pi)


def test_a_stochastic_policy_names_its_first_row_that_does_not_sum_to_one() -> None:
    """Rows 1 and 3 sum to 0.5 and 0.9. Kills `== ROW_SUM_TOL` for `> ROW_SUM_TOL` (no row
    is then off by exactly the tolerance), and `bad[1]`, `bad[-1]` for `bad[0]`."""
    pi = np.array([[0.5, 0.5], [0.5, 0.0], [0.5, 0.5], [0.9, 0.0]])
    with pytest.raises(
        ValueError,
        match=_exactly("policy[1] (the distribution pi(.|s=1)) sums to 0.5, not 1"),
    ):
        ref.policy_matrix(_mdp(), pi)


def test_a_stochastic_policy_may_sum_to_one_within_the_tolerance() -> None:
    """The edge of the range: zeros, and rows off by half of ROW_SUM_TOL, are accepted."""
    pi = np.array([[1.0, 0.0], [0.5, 0.5 + 5e-9], [0.5, 0.5 - 5e-9], [0.0, 1.0]])
    np.testing.assert_array_equal(ref.policy_matrix(_mdp(), pi), pi)


@pytest.mark.parametrize(
    "policy",
    [np.full((4, 2), 0.5), np.array([0, 1, 1, 0])],
    ids=["stochastic", "deterministic"],
)
def test_policy_matrix_returns_a_new_array(policy: np.ndarray) -> None:
    """Inputs are never modified (DESIGN.md): the matrix returned is the caller's to change,
    as the one-hot matrix of a deterministic policy is, so changing it leaves the policy as
    it was. Kills `copy=False` for `copy=True` (the float64 input itself returned)."""
    before = policy.copy()
    pi = ref.policy_matrix(_mdp(), policy)
    assert not np.shares_memory(pi, policy)
    pi *= 2.0
    np.testing.assert_array_equal(policy, before)


# ---------------------------------------------------------------- planning: results
def test_a_planning_result_is_frozen_and_owns_read_only_arrays() -> None:
    """PlanningResult is a frozen dataclass whose arrays are read-only copies of what it was
    given (``__post_init__``), so neither the caller's arrays nor later writes change it.
    Kills the loop over ("V", "policy", "Q", "residuals") made empty."""
    V, policy, Q = np.array([1.0, 2.0]), np.array([0, 1]), np.zeros((2, 2))
    res = ref.PlanningResult(V=V, policy=policy, Q=Q, iterations=3)
    V[0], policy[0], Q[0, 0] = 9.0, 1, 9.0
    np.testing.assert_array_equal(res.V, [1.0, 2.0])
    np.testing.assert_array_equal(res.policy, [0, 1])
    np.testing.assert_array_equal(res.Q, np.zeros((2, 2)))
    for name in ("V", "policy", "Q", "residuals"):
        assert not getattr(res, name).flags.writeable, name
    assert res.residuals.shape == (0,)  # the documented default: no residuals
    with pytest.raises(ValueError, match="read-only"):
        res.V[0] = 5.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.V = np.zeros(2)  # type: ignore[misc]
    out = ref.value_iteration(_mdp())
    assert not out.V.flags.writeable and not out.residuals.flags.writeable


# ---------------------------------------------------------------- planning: tolerances
@pytest.mark.parametrize("tol", [0.0, -1e-3])
def test_value_iteration_needs_a_positive_tolerance(tol: float) -> None:
    """Kills `tol >= 0` (0 accepted) and `tol != 0` (a negative tol accepted) for `tol > 0`
    in value_iteration (under gamma = 1, where no other check sees tol), and the same in
    iterative_policy_evaluation and _discounted_threshold (modified policy iteration,
    Gauss-Seidel)."""
    mdp = _mdp()
    message = _exactly(f"tol must be positive, got {tol!r}")
    with pytest.raises(ValueError, match=message):
        ref.value_iteration(_slow_episode(), tol=tol)
    with pytest.raises(ValueError, match=message):
        ref.value_iteration(mdp, tol=tol)
    with pytest.raises(ValueError, match=message):
        ref.iterative_policy_evaluation(mdp, np.zeros(4, dtype=np.int64), tol=tol)
    with pytest.raises(ValueError, match=message):
        ref.modified_policy_iteration(mdp, tol=tol)
    with pytest.raises(ValueError, match=message):
        ref.gauss_seidel_value_iteration(mdp, tol=tol)


# ---------------------------------------------------------------- planning: iteration limits
def _one_state(reward: float, gamma: float) -> TabularMDP:
    return TabularMDP(np.ones((1, 1, 1)), [[reward]], gamma)


def test_value_iteration_says_what_its_last_residual_was() -> None:
    """V_k = 1, 1.9, 2.71 on the one-state MDP earning 1 with gamma = 0.9: the residuals are
    1, 0.9, 0.81, and the error names the last. Kills `residuals[-0]` for `residuals[-1]`."""
    with pytest.raises(
        ValueError,
        match=_exactly(
            "value iteration did not converge in 3 sweeps (last residual 0.81, gamma = 0.9); "
            "under gamma = 1 this means some policy never reaches an absorbing state while "
            "earning nonnegative reward"
        ),
    ):
        ref.value_iteration(_one_state(1.0, 0.9), max_iterations=3)


@pytest.mark.parametrize(
    "planner",
    [
        ref.value_iteration,
        ref.gauss_seidel_value_iteration,
        ref.modified_policy_iteration,
        ref.policy_iteration,
    ],
    ids=lambda f: f.__name__,
)
@pytest.mark.parametrize("gamma", [0.0, 0.5, 0.9])
def test_a_planner_may_use_exactly_max_iterations(
    planner: object, gamma: float
) -> None:
    """``iterations`` counts the planner's own steps (PlanningResult's docstring), and
    ``max_iterations`` bounds them: the planner that needs n succeeds with n (and returns
    the same result) and refuses with n - 1. Kills `max_iterations + 0` for
    `max_iterations + 1` in the loops' ranges."""
    mdp = _mdp(gamma=gamma)
    res = planner(mdp)  # type: ignore[operator]
    n = int(res.iterations)
    if planner is not ref.policy_iteration:  # one residual per iteration
        assert res.residuals.size == n
    again = planner(mdp, max_iterations=n)  # type: ignore[operator]
    assert again.iterations == n
    np.testing.assert_array_equal(again.V, res.V)
    np.testing.assert_array_equal(again.policy, res.policy)
    if n > 1:
        with pytest.raises(ValueError, match=f"in {n - 1} "):
            planner(mdp, max_iterations=n - 1)  # type: ignore[operator]


def _loop_behind_a_mirage(n: int = 100) -> tuple[TabularMDP, np.ndarray]:
    """Undiscounted, S = n + 2: state 0 is terminal; from state 1 action 0 stays and earns 1
    forever (V* is unbounded), action 1 enters a chain of n zero-reward states 2..n+1 that
    leads to the terminal state (a proper policy exists). V0 puts 1e6 - 10 d on the chain
    state d steps from the end: for the first n sweeps the value of entering the chain
    rises by 10 a sweep, faster than the loop's 1, so the greedy policy leaves the loop;
    after sweep n the chain shows its true value 0 and the loop is greedy."""
    S = n + 2
    P = np.zeros((S, 2, S))
    P[0, :, 0] = P[1, 0, 1] = P[1, 1, n + 1] = P[2, :, 0] = 1.0
    for s in range(3, S):
        P[s, :, s - 1] = 1.0
    R = np.zeros((S, 2))
    R[1, 0] = 1.0
    V0 = np.zeros(S)
    V0[2:] = 1e6 - 10.0 * np.arange(1, n + 1)
    return TabularMDP(P, R, 1.0), V0


def test_value_iteration_looks_for_an_unbounded_value_at_powers_of_two() -> None:
    """Under gamma = 1 value iteration checks for an unbounded V* at the sweeps k >= 64
    that are powers of two. Here the loop is greedy only after sweep 100, so the check
    at 64 passes and the one at 128 raises; with 127 sweeps it runs out instead. Kills
    `k & (k // 1) == 0` (never checked), `k == 64` for `k >= 64` (checked once) and
    `k & (k - 1) > 0` for `k & (k - 1) == 0` (checked at sweeps 65 to 127)."""
    mdp, V0 = _loop_behind_a_mirage()
    with pytest.raises(
        ValueError,
        match=_exactly(
            "under gamma = 1 the optimal value is unbounded: from state 1 a policy stays "
            "forever in states [1] that earn positive reward; use gamma < 1"
        ),
    ):
        ref.value_iteration(mdp, V0=V0, max_iterations=128)
    with pytest.raises(ValueError, match=r"^value iteration did not converge in 127 "):
        ref.value_iteration(mdp, V0=V0, max_iterations=127)


def _slow_episode() -> TabularMDP:
    """Undiscounted: state 2 is terminal; state 1 earns 1 a step and ends with probability
    0.1 (V*(1) = 10); from state 0, action 0 ends at once with reward 6, action 1 enters
    state 1 (V*(0) = 10, by action 1); state 3 ends at once with reward 100 (it makes the
    scale 1 + max |V| of the certificate's margin 101)."""
    P = np.zeros((4, 2, 4))
    P[0, 0, 2] = P[0, 1, 1] = P[3, :, 2] = 1.0
    P[1, :, 1], P[1, :, 2] = 0.9, 0.1
    P[2, :, 2] = 1.0
    R = [[6.0, 0.0], [1.0, 1.0], [0.0, 0.0], [100.0, 100.0]]
    return TabularMDP(P, R, 1.0)


@pytest.mark.parametrize("tol", [2.0, 1e-8])
def test_undiscounted_value_iteration_is_certified_by_the_greedy_policy(
    tol: float,
) -> None:
    """Under gamma = 1 a small residual bounds nothing: with tol = 2 the residual of sweep
    2 is 0.9 while V_2 = (6, 1.9, 0, 100) is far from V* = (10, 10, 0, 100), and its greedy policy
    (action 0 in state 0) is not greedy for its own values (Q^pi(0, 1) = 10 > 6). So the
    sweeps go on until a greedy policy certifies V = V^pi = V* (value_iteration's
    docstring), exactly. Kills `residual != 0.0` for `residual == 0.0` in _stop (a raise
    at the first uncertified stop), and `Q_pi[pi] / 1e-9 * scale`, `Q_pi[pi] ** 1e-9 *
    scale` and `1.000000001 * scale` for `Q_pi[pi] + 1e-9 * scale` in
    _certify_undiscounted (V^pi = (6, 10, 0, 100) accepted)."""
    res = ref.value_iteration(_slow_episode(), tol=tol)
    np.testing.assert_allclose(res.V, [10.0, 10.0, 0.0, 100.0], rtol=0, atol=1e-12)
    assert res.policy[0] == 1 and res.policy[1] in (0, 1)


def test_undiscounted_value_iteration_refuses_a_fixed_point_no_policy_ends_from() -> (
    None
):
    """From state 1 action 0 stays at reward 0 and action 1 ends the episode at reward -1:
    V = 0 is a fixed point of T (residual 0 in the first sweep) that only the improper
    policy attains, and the proper policy's value is -1. T does not determine V* here.
    Kills `residual == 1.0`, `residual == -1.0` for `residual == 0.0` in _stop."""
    P = np.zeros((2, 2, 2))
    P[0, :, 0] = P[1, 0, 1] = P[1, 1, 0] = 1.0
    mdp = TabularMDP(P, [[0.0, 0.0], [0.0, -1.0]], 1.0)
    with pytest.raises(
        ValueError,
        match=_exactly(
            "value iteration reached a fixed point of T under gamma = 1 at which no "
            "greedy policy terminates; V* is not determined by T here"
        ),
    ):
        ref.value_iteration(mdp, max_iterations=100)  # a bug that goes on stops soon


# ---------------------------------------------------------------- planning: gamma = 1
def test_an_improper_policy_names_its_first_state_that_earns_forever() -> None:
    """States 1 and 3 each stay forever, earning 1 and -2 (state 0 is terminal, state 2
    ends there): the first, state 1, is named. Kills `[1]` for `[0]` in
    _recurrent_zero_states."""
    P = np.zeros((4, 1, 4))
    P[0, 0, 0] = P[1, 0, 1] = P[2, 0, 0] = P[3, 0, 3] = 1.0
    mdp = TabularMDP(P, [[0.0], [1.0], [0.5], [-2.0]], 1.0)
    message = _exactly(
        "the policy is improper under gamma = 1: from state 1 it stays forever in the "
        "states [1], which earn nonzero reward (R_pi[1] = 1.0), so its undiscounted "
        "return diverges; use gamma < 1 or a policy that reaches an absorbing "
        "zero-reward state"
    )
    policy = np.zeros(4, dtype=np.int64)
    with pytest.raises(ValueError, match=message):
        ref.policy_evaluation(mdp, policy)
    with pytest.raises(ValueError, match=message):
        ref.iterative_policy_evaluation(mdp, policy)


# ---------------------------------------------------------------- planning: policy iteration
def test_policy_iteration_ties_within_its_relative_margin() -> None:
    """policy_iteration changes an action only when another is better by more than
    1e-12 (1 + |V|_max) (its docstring). Here V = 1e8 (a reward of 1e6 forever, gamma =
    0.99), so the margin is about 1e-4: action 1, better by 1e-5, does not replace
    policy0 = [0], which is returned after one evaluation; better by 1e-3 it does. Kills
    `1e-12 % (1 + |V|)` and `1e-12 * (1 % |V|)` (an absolute margin of 1e-12)."""
    mdp = TabularMDP(np.ones((1, 2, 1)), [[1e6, 1e6 + 1e-5]], 0.99)
    res = ref.policy_iteration(mdp, policy0=np.array([0]))
    np.testing.assert_array_equal(res.policy, [0])
    assert res.iterations == 1
    # and a difference above the margin is an improvement
    better = TabularMDP(np.ones((1, 2, 1)), [[1e6, 1e6 + 1e-3]], 0.99)
    res = ref.policy_iteration(better, policy0=np.array([0]))
    np.testing.assert_array_equal(res.policy, [1])
    assert res.iterations == 2


@pytest.mark.parametrize("m", [-1, True, 1.5])
def test_modified_policy_iteration_needs_a_nonnegative_integer_m(m: object) -> None:
    """m = 0 is value iteration (Puterman 1994, section 6.5) and is accepted; a negative m,
    a bool or a float is refused. Kills `m <= 0` and `m < 1` for `m < 0`."""
    mdp = _mdp()
    with pytest.raises(
        ValueError, match=_exactly(f"m must be a nonnegative integer, got {m!r}")
    ):
        ref.modified_policy_iteration(mdp, m=m)  # type: ignore[arg-type]
    zero = ref.modified_policy_iteration(mdp, m=0, tol=1e-8)
    vi = ref.value_iteration(mdp, tol=1e-8)
    np.testing.assert_allclose(zero.V, vi.V, rtol=0, atol=1e-7)


def _near_ties(small: float, smaller: float, big: float) -> TabularMDP:
    """Undiscounted: state 0 is terminal; from state 1 action 0 ends the episode at reward
    -small, action 1 at reward -smaller, action 2 stays at reward 0 (V = 0 is a fixed point
    of T that only this improper action attains); state 2 ends at reward ``big``, so the
    scale 1 + max |V| of the certificate's margins is 1 + big."""
    P = np.zeros((3, 3, 3))
    P[0, :, 0] = P[1, 0, 0] = P[1, 1, 0] = P[1, 2, 1] = P[2, :, 0] = 1.0
    R = [[0.0, 0.0, 0.0], [-small, -smaller, 0.0], [big, big, big]]
    return TabularMDP(P, R, 1.0)


@pytest.mark.parametrize(
    ("small", "smaller", "big", "tol", "action"),
    [
        (1e-10, 5e-12, 10.0, 1e-8, 1),  # -5e-12 within 1e-12 * 11
        (1e-7, 1e-9, 10.0, 1e-6, 1),  # -1e-9 within 1e-9 * 11, not 1e-12 * 11
        (1e-10, 5e-13, 0.0, 1e-8, 1),  # -5e-13 within 1e-12 * 1
        (5e-10, 1.5e-12, 0.0, 1e-8, 0),  # both within 1e-9 * 1, neither within 1e-12
        (5e-9, 1.5e-11, 10.0, 1e-8, 0),  # both within 1e-9 * 11, neither 1e-12 * 11
        (5e-13, 0.0, 0.0, 1e-8, 1),  # action 1 ties exactly; action 0 within 1e-12
    ],
)
def test_undiscounted_value_iteration_widens_ties_only_as_needed(
    small: float, smaller: float, big: float, tol: float, action: int
) -> None:
    """_certify_undiscounted widens "best" from exact ties to within 1e-12 * scale, then
    1e-9 * scale, then tol of the maximum, "only if needed" (its docstring), scale =
    1 + max |V|, and accepts a policy within 1e-9 * scale of greedy for its own values.
    Its search for a terminating policy takes the lowest admitted action, so the
    margin that first admits a terminating action decides which one is returned. Kills,
    in the scale, `0.0 +` and `2.0 +` for `1.0 +` and `1.0 **` for `1.0 +`; in the
    margins, `1e-12 - scale`, `1e-12 + scale`, `1e-12 / scale`, `1e-12 % scale`,
    `1.000000000001 * scale`, `1e-9 - scale`, `1e-9 ** scale`, `1.000000001 * scale`; in
    the acceptance, `1e-9 ** scale` for `1e-9 * scale`; `-1.0` for the first margin 0.0
    (exact ties); and `except` of another exception than ValueError (the failed search at
    margin 0 then escapes)."""
    res = ref.value_iteration(_near_ties(small, smaller, big), tol=tol)
    np.testing.assert_array_equal(res.policy[1:], [action, 0])
    np.testing.assert_array_equal(res.V, [0.0, -(small, smaller)[action], big])


def test_iterative_policy_evaluation_stops_at_its_threshold() -> None:
    """It stops when gamma / (1 - gamma) ||V_{k+1} - V_k|| <= tol (its docstring): on the
    one-state MDP earning 1 with gamma = 1/2, V_k = 1, 1.5, 1.75, 1.875 (exact in binary),
    and with tol = 1/4 it returns 1.75, the first within the threshold. Kills `<` for `<=`
    in the stopping test."""
    mdp = _one_state(1.0, 0.5)
    np.testing.assert_array_equal(
        ref.iterative_policy_evaluation(mdp, np.array([0]), tol=0.25), [1.75]
    )
    np.testing.assert_array_equal(
        ref.iterative_policy_evaluation(mdp, np.array([0]), tol=0.2), [1.875]
    )


def _positive_loop() -> TabularMDP:
    """Undiscounted: state 0 is terminal; from state 1 action 0 stays and earns 1 forever
    (V* is unbounded), action 1 ends the episode at no reward (a proper policy exists)."""
    P = np.zeros((2, 2, 2))
    P[0, :, 0] = P[1, 0, 1] = P[1, 1, 0] = 1.0
    return TabularMDP(P, [[0.0, 0.0], [1.0, 0.0]], 1.0)


def test_value_iteration_finds_an_unbounded_value_at_sweep_64() -> None:
    """The first check for an unbounded V* is at sweep 64 (the loop is greedy from sweep
    2 on). Kills `k >= 65` for `k >= 64`, and `R_pi > 1` for `R_pi > 0` and `R_pi == 0`
    for `R_pi > 0` (the loop earns exactly 1)."""
    with pytest.raises(
        ValueError, match=r"^under gamma = 1 the optimal value is unbounded"
    ):
        ref.value_iteration(_positive_loop(), max_iterations=64)
    with pytest.raises(ValueError, match=r"^value iteration did not converge in 63 "):
        ref.value_iteration(_positive_loop(), max_iterations=63)


def _cycle(rewards: list[float]) -> TabularMDP:
    """Undiscounted: state 0 is terminal; states 1..n form a cycle (s -> s + 1, n -> 1) under
    action 0, earning ``rewards``; action 1 ends the episode from every state at no reward."""
    n = len(rewards)
    P = np.zeros((n + 1, 2, n + 1))
    P[0, :, 0] = P[1:, 1, 0] = 1.0
    for i in range(1, n + 1):
        P[i, 0, i % n + 1] = 1.0
    R = np.zeros((n + 1, 2))
    R[1:, 0] = rewards
    return TabularMDP(P, R, 1.0)


@pytest.mark.parametrize(
    ("rewards", "states"),
    [([0.0, 1.0], "[1, 2]"), ([1.0] * 11, str(list(range(1, 11))))],
    ids=["a zero and a gain", "eleven states"],
)
def test_value_iteration_names_the_states_of_an_unbounded_loop(
    rewards: list[float], states: str
) -> None:
    """A cycle whose rewards are all >= 0 and not all 0 earns +infinity; the message lists
    its first ten states. Kills `all(R > 0)`, `all(R != 0)`, `all(R == 0)` for
    `all(R >= 0)`, `labels < c` for `labels == c`, and `[:11]` for `[:10]`."""
    with pytest.raises(
        ValueError,
        match=_exactly(
            "under gamma = 1 the optimal value is unbounded: from state 1 a policy stays "
            f"forever in states {states} that earn positive reward; use gamma < 1"
        ),
    ):
        ref.value_iteration(_cycle(rewards), max_iterations=64)


def test_a_loop_that_also_loses_is_not_called_unbounded() -> None:
    """The cycle earning -0.5 and 1 gains 0.5 a lap, but it does not "only gain reward"
    (_raise_if_unbounded's docstring), so value iteration runs out of sweeps instead.
    Kills `all(R >= -1)` for `all(R >= 0)`."""
    with pytest.raises(ValueError, match=r"^value iteration did not converge in 64 "):
        ref.value_iteration(_cycle([-0.5, 1.0]), max_iterations=64)


def _improper(sizes: list[int], reward: float) -> tuple[TabularMDP, np.ndarray]:
    """Undiscounted, one action: state 0 is terminal; then one closed cycle per entry of
    ``sizes``, of that many states each earning ``reward``; then a transient state that
    enters the first cycle."""
    S = 1 + sum(sizes) + 1
    P = np.zeros((S, 1, S))
    P[0, 0, 0] = 1.0
    R = np.zeros((S, 1))
    start = 1
    for n in sizes:
        for i in range(n):
            P[start + i, 0, start + (i + 1) % n] = 1.0
        R[start : start + n, 0] = reward
        start += n
    P[S - 1, 0, 1] = 1.0
    return TabularMDP(P, R, 1.0), np.zeros(S, dtype=np.int64)


@pytest.mark.parametrize(
    ("sizes", "reward", "listed"),
    [
        ([2, 1], -2.0, "[1, 2]"),
        ([10], 1.0, str(list(range(1, 11)))),
        ([11], 1.0, str(list(range(1, 11))) + " ..."),
    ],
    ids=["negative, two classes", "ten states", "eleven states"],
)
def test_an_improper_policy_lists_the_states_it_stays_in(
    sizes: list[int], reward: float, listed: str
) -> None:
    """The message names the first state of a closed class that earns nonzero reward, its
    class (the first ten states, then " ..."), and its reward. Kills `R_pi > 0` for
    `R_pi != 0` (a losing class), `>`, `>=`, `<`, `!=` for `==` in the class's members,
    `[:9]` for `[:10]`, and `!= 10`, `>= 10`, `< 10`, `not > 10`, `> 9` for `> 10`."""
    mdp, policy = _improper(sizes, reward)
    with pytest.raises(
        ValueError,
        match=_exactly(
            "the policy is improper under gamma = 1: from state 1 it stays forever in the "
            f"states {listed}, which earn nonzero reward (R_pi[1] = {reward!r}), so its "
            "undiscounted return diverges; use gamma < 1 or a policy that reaches an "
            "absorbing zero-reward state"
        ),
    ):
        ref.policy_evaluation(mdp, policy)


def test_proper_policy_moves_toward_termination() -> None:
    """From state 1 only action 1 reaches the terminal state, so proper_policy takes it
    (the lowest such action); policy_iteration starts from it under gamma = 1, so it never
    evaluates the improper all-zeros policy. Kills `>= 0`, `> -1` for `> 0` in
    _reach_absorbing's test of "moves into the reached states", and `gamma > 1.0` for
    `gamma == 1.0` in policy_iteration's first policy."""
    P = np.zeros((2, 2, 2))
    P[0, :, 0] = P[1, 0, 1] = P[1, 1, 0] = 1.0
    mdp = TabularMDP(P, [[0.0, 0.0], [-1.0, -5.0]], 1.0)
    np.testing.assert_array_equal(ref.proper_policy(mdp), [0, 1])
    res = ref.policy_iteration(mdp)
    np.testing.assert_array_equal(res.V, [0.0, -5.0])
    np.testing.assert_array_equal(res.policy, [0, 1])


def test_no_proper_policy_names_the_first_state_that_cannot_end() -> None:
    """States 1 and 3 can only stay, earning 1 (absorbing, not terminal); state 2 ends the
    episode. Kills `[1]`, `[-1]` for `[0]` and `not reached` for `~reached`."""
    P = np.zeros((4, 1, 4))
    P[0, 0, 0] = P[1, 0, 1] = P[2, 0, 0] = P[3, 0, 3] = 1.0
    mdp = TabularMDP(P, [[0.0], [1.0], [0.0], [1.0]], 1.0)
    with pytest.raises(
        ValueError,
        match=_exactly(
            "under gamma = 1 no policy reaches an absorbing zero-reward state from state "
            "1; every policy is improper, so use gamma < 1"
        ),
    ):
        ref.proper_policy(mdp)


@pytest.mark.parametrize("policy0", [np.zeros((4, 2)), np.array(0)], ids=["2-d", "0-d"])
def test_policy_iteration_needs_a_deterministic_first_policy(
    policy0: np.ndarray,
) -> None:
    """Kills `ndim <= 1`, `not ndim != 1` and `ndim != 2` for `ndim != 1`."""
    with pytest.raises(
        ValueError,
        match=_exactly(
            f"policy0 must be a deterministic policy of shape (4,), got {policy0.shape}"
        ),
    ):
        ref.policy_iteration(_mdp(), policy0=policy0)
    res = ref.policy_iteration(_mdp(), policy0=np.array([0, 1, 0, 1]))
    assert res.policy.shape == (4,)


def test_policy_iteration_keeps_an_action_tied_with_the_best() -> None:
    """Two copies of one action: an action changes only when another is better by more
    than the margin, so from policy0 = [1] policy iteration keeps action 1 and stops after
    one evaluation. Kills `>=` for `>` in the improvement test."""
    mdp = TabularMDP(np.ones((1, 2, 1)), [[1.0, 1.0]], 0.5)
    res = ref.policy_iteration(mdp, policy0=np.array([1]))
    np.testing.assert_array_equal(res.policy, [1])
    assert res.iterations == 1


def test_documented_defaults() -> None:
    """The defaults of the signatures (the API DESIGN.md and the docstrings document):
    value_iteration's tol = 1e-8 and MAX_ITERATIONS = 1_000_000 sweeps; policy iteration,
    Gauss-Seidel and modified policy iteration stop after 100_000; modified policy
    iteration's m = 10; iterative_policy_evaluation's tol = 1e-10. Kills the changed
    literals; m and tol are also checked by behaviour."""
    import inspect

    assert ref.planning.MAX_ITERATIONS == 1_000_000
    defaults = {
        (f.__name__, k): v.default
        for f in (
            ref.value_iteration,
            ref.policy_iteration,
            ref.gauss_seidel_value_iteration,
            ref.modified_policy_iteration,
            ref.iterative_policy_evaluation,
        )
        for k, v in inspect.signature(f).parameters.items()
        if v.default is not inspect.Parameter.empty
    }
    assert defaults[("value_iteration", "max_iterations")] == 1_000_000
    assert defaults[("iterative_policy_evaluation", "max_iterations")] == 1_000_000
    assert defaults[("policy_iteration", "max_iterations")] == 100_000
    assert defaults[("gauss_seidel_value_iteration", "max_iterations")] == 100_000
    assert defaults[("modified_policy_iteration", "max_iterations")] == 100_000
    assert defaults[("modified_policy_iteration", "m")] == 10
    assert defaults[("iterative_policy_evaluation", "tol")] == 1e-10
    mdp = _mdp()
    a, b = ref.modified_policy_iteration(mdp), ref.modified_policy_iteration(mdp, m=10)
    np.testing.assert_array_equal(a.residuals, b.residuals)
    policy = np.array([0, 1, 1, 0])
    np.testing.assert_array_equal(
        ref.iterative_policy_evaluation(mdp, policy),
        ref.iterative_policy_evaluation(mdp, policy, tol=1e-10),
    )


@pytest.mark.parametrize("bad", [0, -3, 2.0, True, np.int64(0)])
def test_max_iterations_must_be_a_positive_integer(bad: object) -> None:
    """Kills `or` for `and` in the integer test (a float or bool accepted) and `== 1` for
    `< 1` (0 and -3 accepted); 1 is accepted."""
    with pytest.raises(
        ValueError,
        match=_exactly(f"max_iterations must be a positive integer, got {bad!r}"),
    ):
        ref.value_iteration(_mdp(), max_iterations=bad)  # type: ignore[arg-type]
    mdp = _one_state(1.0, 0.0)
    assert ref.value_iteration(mdp, max_iterations=1).iterations == 1


def test_iterative_policy_evaluation_uses_the_documented_threshold() -> None:
    """Under gamma = 1 it stops when ||V_{k+1} - V_k|| <= tol: state 1 earns 1 and ends
    with probability 1/2, V_k(1) = 1, 1.5, 1.75, ... (exact in binary), so tol = 1/4 gives
    1.75. Under gamma = 1/2 with tol = 3/4 the threshold is tol (1 - gamma) / gamma = 3/4:
    V = 1, 1.5 stops at 1.5. Kills `gamma < 2` for `gamma < 1` (threshold 0 under
    gamma = 1) and `tol % (1 - gamma)` for `tol * (1 - gamma)`."""
    P = np.zeros((2, 1, 2))
    P[0, 0, 0] = 1.0
    P[1, 0, 0] = P[1, 0, 1] = 0.5
    episodic = TabularMDP(P, [[0.0], [1.0]], 1.0)
    np.testing.assert_array_equal(
        ref.iterative_policy_evaluation(
            episodic, np.zeros(2, dtype=np.int64), tol=0.25
        ),
        [0.0, 1.75],
    )
    np.testing.assert_array_equal(
        ref.iterative_policy_evaluation(_one_state(1.0, 0.5), np.array([0]), tol=0.75),
        [1.5],
    )


@pytest.mark.parametrize("solver", ["cg", "lu"])
def test_policy_evaluation_names_its_solvers(solver: str) -> None:
    """An unknown solver is refused, whether it sorts before or after "direct". Kills `<`
    and `>` for `!=`."""
    with pytest.raises(
        ValueError,
        match=_exactly(
            f"solver must be 'direct', 'gmres' or 'bicgstab', got {solver!r}"
        ),
    ):
        ref.policy_evaluation(_mdp(), np.zeros(4, dtype=np.int64), solver=solver)


@pytest.mark.parametrize(
    "planner",
    [ref.gauss_seidel_value_iteration, ref.modified_policy_iteration],
    ids=lambda f: f.__name__,
)
def test_the_discounted_planners_refuse_gamma_one(planner: object) -> None:
    """Their stopping threshold tol (1 - gamma) / (2 gamma) is 0 under gamma = 1, so they
    refuse it. Kills `gamma > 1.0` for `gamma == 1.0` in _discounted_threshold."""
    name = planner.__name__  # type: ignore[attr-defined]
    with pytest.raises(
        ValueError,
        match=_exactly(
            f"{name} needs gamma < 1; for gamma = 1 use value_iteration or "
            "policy_iteration"
        ),
    ):
        planner(_slow_episode())  # type: ignore[operator]


def test_policy_iteration_margin_is_relative_to_one_plus_the_values() -> None:
    """With V = 0 (gamma = 0, rewards 0 and 1.5e-12) the margin is 1e-12 (1 + 0) = 1e-12,
    so action 1, better by 1.5e-12, replaces policy0 = [0]. Kills `initial=1.0` for
    `initial=0.0` (a margin of 2e-12)."""
    mdp = TabularMDP(np.ones((1, 2, 1)), [[0.0, 1.5e-12]], 0.0)
    res = ref.policy_iteration(mdp, policy0=np.array([0]))
    np.testing.assert_array_equal(res.policy, [1])
    assert res.iterations == 2
    # better by 5e-13 < 1e-12 (1 + 0): kept (kills `1.0 * |V|` for `1.0 + |V|`)
    mdp = TabularMDP(np.ones((1, 2, 1)), [[0.0, 5e-13]], 0.0)
    res = ref.policy_iteration(mdp, policy0=np.array([0]))
    np.testing.assert_array_equal(res.policy, [0])
    assert res.iterations == 1


def _gauss_seidel_changes(mdp: TabularMDP, sweeps: int) -> list[float]:
    """The sup-norm change of each in-place sweep V(s) <- max_a [R + gamma P V](s), s in
    order, from V = 0: the oracle of gauss_seidel_value_iteration's residuals."""
    P = mdp.dense_P()
    V = np.zeros(mdp.n_states)
    out = []
    for _ in range(sweeps):
        change = 0.0
        for s in range(mdp.n_states):
            best = float(np.max(mdp.R[s] + mdp.gamma * (P[s] @ V)))
            change = max(change, abs(best - V[s]))
            V[s] = best
        out.append(change)
    return out


@pytest.mark.parametrize("gamma", [0.5, 0.9])
def test_gauss_seidel_records_the_change_of_each_sweep(gamma: float) -> None:
    """``residuals[k]`` of Gauss-Seidel value iteration is the sup-norm change of its
    sweep k, one per sweep. Kills `best % V[s]` for `best - V[s]` in the change and
    `range(0, ...)` for `range(1, ...)` (one sweep more than ``iterations``)."""
    mdp = _mdp(gamma=gamma)
    res = ref.gauss_seidel_value_iteration(mdp)
    assert res.residuals.size == res.iterations
    np.testing.assert_allclose(
        res.residuals, _gauss_seidel_changes(mdp, res.iterations), rtol=1e-9, atol=1e-12
    )


@pytest.mark.parametrize("solver", ["gmres", "bicgstab"])
@pytest.mark.parametrize("rtol", [1e-12, 0.0], ids=["converges", "falls back"])
@pytest.mark.parametrize("reward_max", [0.0, 1.0, 2.0])
def test_krylov_policy_evaluation_solves_the_bellman_equations(
    solver: str, rtol: float, reward_max: float
) -> None:
    """policy_evaluation(solver="gmres" or "bicgstab") is V^pi, the solution of
    (I - gamma P_pi) V = R_pi (a dense numpy.linalg.solve here), also when the Krylov solve
    cannot reach rtol = 0 and falls back to the direct sparse solve, and for rewards of
    ||R||_inf = 0 and 1, where the scaling by beta = ||R_pi||_inf is special. Kills, in
    _krylov_solve, `beta > 0`, `beta != 0`, `beta == 1.0` for `beta == 0.0`, `b // beta`
    and `b - beta` for `b / beta`, `b * beta` and `b ** beta` in the fallback, and
    `y - beta`, `y + beta`, `y // beta`, `y / beta` for `y * beta`; in policy_evaluation,
    every change of `I - gamma P_sub` in the Krylov branch."""
    rng = np.random.default_rng(1)
    S, A = 5, 2
    P = rng.dirichlet(np.ones(S), size=(S, A))
    R = rng.uniform(-1.0, 1.0, size=(S, A))
    if reward_max:
        R *= reward_max / np.max(np.abs(R))
    else:
        R[:] = 0.0
    mdp = TabularMDP(P, R, 0.9)
    policy = np.array([0, 1, 1, 0, 1])
    P_pi = P[np.arange(S), policy]
    R_pi = R[np.arange(S), policy]
    expected = np.linalg.solve(np.eye(S) - 0.9 * P_pi, R_pi)
    V = ref.policy_evaluation(mdp, policy, solver=solver, rtol=rtol)
    np.testing.assert_allclose(V, expected, rtol=1e-9, atol=1e-12)


def test_value_iteration_stops_at_an_exact_fixed_point_when_the_threshold_underflows() -> (
    None
):
    """tol = 5e-324 (the smallest positive float) is a valid tolerance, and its threshold
    tol (1 - gamma) / (2 gamma) rounds to 0, which no residual is below; value iteration
    still stops at the sweep whose residual is exactly 0 (V_k = 2 - 2^(1 - k) reaches 2
    in floating point). Kills `residual < 0.0` and `residual == -1.0` for
    `residual == 0.0`."""
    res = ref.value_iteration(_one_state(1.0, 0.5), tol=5e-324, max_iterations=200)
    np.testing.assert_array_equal(res.V, [2.0])
    assert res.residuals[-1] == 0.0 and res.iterations == res.residuals.size


@pytest.mark.parametrize(
    "planner",
    [
        lambda mdp: ref.value_iteration(mdp, tol=1.0, V0=[1.0]),
        lambda mdp: ref.modified_policy_iteration(mdp, m=0, tol=1.0, V0=[1.0]),
    ],
    ids=["value iteration", "MPI"],
)
def test_the_stopping_rule_is_strictly_below_the_threshold(planner: Any) -> None:
    """Value iteration and MPI stop once ||T V - V||_inf < tol (1 - gamma) / (2 gamma),
    strictly (Puterman 1994, Theorem 6.3.1 needs the strict bound for the tol/2 margin).
    One state earning 0 with gamma = 1/2 and tol = 1 has threshold 1/2; from V0 = 1,
    T V0 = 1/2 and the first residual is exactly 1/2 (all in binary), so neither stops there
    but at the second sweep (MPI with m = 0: improvement), with residual 1/4 and
    V = T V = 1/4. Kills ``residual <= threshold`` in value_iteration and ``> threshold`` in
    ``_certified_result``."""
    res = planner(_one_state(0.0, 0.5))
    assert res.iterations == 2, res
    np.testing.assert_array_equal(res.residuals, [0.5, 0.25])
    np.testing.assert_array_equal(res.V, [0.25])


def test_the_linear_program_says_when_it_fails() -> None:
    """Under gamma = 1, state 0 can loop on itself earning 1 forever (action 0) or end
    (action 1, into terminal state 1). A proper policy exists, but V* is infinite, so the
    constraint V(0) >= 1 + V(0) makes the linear program infeasible: linear_programming
    says so rather than return HiGHS's empty result. Kills ``res.status < 0``."""
    P = np.zeros((2, 2, 2))
    P[0, 0, 0] = P[0, 1, 1] = P[1, :, 1] = 1.0
    mdp = TabularMDP(P, [[1.0, 0.0], [0.0, 0.0]], 1.0)
    with pytest.raises(ValueError, match=r"^the linear program failed: "):
        ref.linear_programming(mdp)
