"""Input checks of reference/ that mutation testing found unjudged: each refuses bad input
with a ValueError that names the offending entry, and accepts the valid input at the edge
of its range (an epsilon of 1, a discount of 1, m = 0, a single play).

``make mutate`` plants one-line changes in these checks (``|`` for ``&``, ``<`` for
``<=``, the first offending index for the second); each test below fails on at least one
of them, named in its docstring. The theorems leave input checks to the tests, as the
mutation report says.
"""

from __future__ import annotations

import numpy as np
import pytest

import reference as ref
from reference import TreeGame


def _mdp(S: int = 3, A: int = 2) -> ref.TabularMDP:
    rng = np.random.default_rng(0)
    return ref.TabularMDP(
        rng.dirichlet(np.ones(S), size=(S, A)), rng.normal(size=(S, A)), 0.9
    )


# ---------------------------------------------------------------- policies
def test_a_deterministic_policy_must_be_integers() -> None:
    """Kills `not integer and bool` for `not integer or bool` (a float policy then indexes)."""
    mdp = _mdp()
    with pytest.raises(ValueError, match="integer array"):
        ref.policy_matrix(mdp, np.array([0.0, 1.0, 0.0]))
    with pytest.raises(ValueError, match="integer array"):
        ref.policy_matrix(mdp, np.array([True, False, True]))


@pytest.mark.parametrize("length", [2, 4])
def test_a_deterministic_policy_must_have_one_action_per_state(length: int) -> None:
    """Kills `shape < (S,)` for `shape != (S,)` (a longer policy then fails to broadcast)."""
    with pytest.raises(ValueError, match=r"shape \(S,\) = \(3,\)"):
        ref.policy_matrix(_mdp(), np.zeros(length, dtype=int))


@pytest.mark.parametrize(("s", "a"), [(0, 2), (2, -1), (1, 7)])
def test_a_deterministic_policy_names_its_first_bad_action(s: int, a: int) -> None:
    """Kills `(arr < 0) & (arr >= A)`, `bad[1]` and the message's `A + 1`."""
    policy = np.zeros(3, dtype=int)
    policy[s] = a
    with pytest.raises(
        ValueError, match=rf"policy\[{s}\] = {a} is not an action in 0\.\.1$"
    ):
        ref.policy_matrix(_mdp(), policy)


def test_a_stochastic_policy_names_its_first_bad_row() -> None:
    """Kills `arr >= -1` and `arr > 0` for `arr >= 0`, and `[-1]` for `[0]`: a zero is a valid
    probability, -0.5 is not, and of two bad rows the first is named."""
    pi = np.full((3, 2), 0.5)
    pi[0] = [1.0, 0.0]  # a zero probability: valid
    pi[1] = [1.5, -0.5]
    pi[2] = [np.nan, 1.0]
    with pytest.raises(ValueError, match=r"policy\[1\] has a negative"):
        ref.policy_matrix(_mdp(), pi)


def test_a_stochastic_policy_names_its_first_row_that_does_not_sum_to_one() -> None:
    """Kills `bad[1]` for `bad[0]` (one bad row: IndexError instead of the message)."""
    pi = np.full((3, 2), 0.5)
    pi[2] = [0.5, 0.6]
    with pytest.raises(ValueError, match=r"policy\[2\] .* sums to 1\.1"):
        ref.policy_matrix(_mdp(), pi)


# ---------------------------------------------------------------- bandits and exploration
def test_bernoulli_means_name_the_entry_outside_the_unit_interval() -> None:
    """Kills `m < -1` for `m < 0` in the index search (IndexError for a mean of -0.5)."""
    with pytest.raises(ValueError, match=r"means\[0, 1\] = -0\.5"):
        ref.BernoulliBandit(np.array([[0.5, -0.5]]))


def test_ucb1_regret_bound_needs_arms_and_accepts_one_play() -> None:
    """Kills `shape[-1] < 0` (no arms accepted) and `n <= 1` (one play refused)."""
    with pytest.raises(ValueError, match="last axis of arms"):
        ref.ucb1_regret_bound(np.zeros(0), 10)
    assert np.isfinite(ref.ucb1_regret_bound(np.array([0.2, 0.8]), 1))


def test_epsilon_may_be_one_but_not_more() -> None:
    """Kills `0 <= x != 1` for `0 <= x <= 1` (epsilon = 1, a uniform policy, refused)."""
    assert np.allclose(ref.epsilon_greedy_probs(np.array([1.0, 0.0]), 1.0), 0.5)
    with pytest.raises(ValueError, match=r"in \[0, 1\]"):
        ref.epsilon_greedy_probs(np.array([1.0, 0.0]), 1.5)


def test_ucb_scores_refuse_a_negative_exploration_constant() -> None:
    """Kills `c >= -1` for `c >= 0`."""
    with pytest.raises(ValueError):
        ref.ucb_scores(np.array([0.5, 0.5]), np.array([1, 1]), 3, c=-0.5)
    assert np.all(
        np.isfinite(ref.ucb_scores(np.array([0.5, 0.5]), np.array([1, 1]), 3, c=0.0))
    )


# ---------------------------------------------------------------- discounts and trajectories
def test_td_trajectories_accept_a_discount_of_one_and_name_a_bad_one() -> None:
    """Kills `d == 1` for `d > 1` (gamma = 1 refused) and `d <= 0` for `d >= 0` in the index."""
    assert np.allclose(ref.discounted_returns([1.0, 1.0], [1.0, 1.0]), [2.0, 1.0])
    with pytest.raises(ValueError, match=r"discount_t\[1\] = 1\.5 is not in \[0, 1\]"):
        ref.discounted_returns([1.0, 1.0, 1.0], [0.5, 1.5, 0.5])


def test_dqn_targets_name_their_first_bad_discount() -> None:
    """Kills `(d < 0) & (d > 1)` (never refused) and `[1]` for `[0]`."""
    q = np.zeros((2, 2))
    with pytest.raises(ValueError, match=r"discount_t\[0\] = 2\.0 is not in \[0, 1\]"):
        ref.dqn_targets([0.0, 0.0], [2.0, 0.5], q)


def test_batch_td0_update_checks_each_shape() -> None:
    """Kills `... or rr.shape != (n,) and w.shape != (n,)`: a wrong r_t alone is refused."""
    X = np.eye(2)
    with pytest.raises(ValueError, match="disagree"):
        ref.batch_td0_update(np.zeros(2), X, np.zeros(3), 0.9, X, 0.1)
    with pytest.raises(ValueError, match="disagree"):
        ref.batch_td0_update(np.zeros(2), X, np.zeros(2), 0.9, X, 0.1, np.ones(3) / 3)


def test_n_step_transitions_need_a_transition_and_a_positive_n() -> None:
    """Kills `T < 0` for `T == 0` and `n < 0` for `n < 1`."""
    with pytest.raises(ValueError, match="at least one transition"):
        ref.n_step_transitions([], [], [], 0.9, 2)
    with pytest.raises(ValueError, match="positive integer"):
        ref.n_step_transitions([1.0], [True], [False], 0.9, 0)


def test_per_weights_need_a_distribution() -> None:
    """Kills `P <= 0 and not close to 1` for `or`: positive entries that sum to 2 are refused."""
    with pytest.raises(ValueError, match="summing to 1"):
        ref.per_weights(np.array([1.0, 1.0]), 0.5)


def test_the_constant_baseline_needs_a_trajectory() -> None:
    """Kills `shape[1] == 0` for `shape[0] == 0`: no trajectories, d = 2 scores each."""
    with pytest.raises(ValueError, match="N >= 1"):
        ref.optimal_constant_baseline(np.zeros((0, 2)), np.zeros(0))


def test_quadratic_form_says_how_many_entries_theta_needs() -> None:
    """Kills `1 - i.size` for `1 + i.size` in the message: d = 2 needs 1 + 3 = 4."""
    with pytest.raises(ValueError, match=r"1 \+ d\(d\+1\)/2 = 4 entries, got 3"):
        ref.quadratic_form(np.zeros(3), 2)


# ---------------------------------------------------------------- planning
@pytest.mark.parametrize("tol", [0.0, -1e-3])
def test_planning_tolerances_must_be_positive(tol: float) -> None:
    """Kills `tol != 0` for `tol > 0` (a negative tolerance accepted)."""
    mdp = _mdp()
    with pytest.raises(ValueError, match="tol must be positive"):
        ref.iterative_policy_evaluation(mdp, np.zeros(3, dtype=int), tol=tol)
    with pytest.raises(ValueError, match="tol must be positive"):
        ref.value_iteration(mdp, tol=tol)
    # modified policy iteration has no check of its own: _discounted_threshold's
    with pytest.raises(ValueError, match="tol must be positive"):
        ref.modified_policy_iteration(mdp, tol=tol)


def test_modified_policy_iteration_accepts_m_zero() -> None:
    """Kills `m < 1` for `m < 0`: m = 0 is value iteration (Puterman, section 6.5)."""
    mdp = _mdp()
    a = ref.modified_policy_iteration(mdp, m=0, tol=1e-8)
    b = ref.value_iteration(mdp, tol=1e-8)
    assert np.allclose(a.V, b.V, atol=1e-7)
    with pytest.raises(ValueError, match="nonnegative integer"):
        ref.modified_policy_iteration(mdp, m=-1)


def test_step_sizes_must_be_positive() -> None:
    """Kills `0 <= a` for `0 < a` in the loops' step-size check: alpha = 0 learns nothing."""
    env = ref.envs.random_walk(5)
    with pytest.raises(ValueError, match=r"alpha\(0\) = 0\.0 is not in \(0, 1\]"):
        ref.td0_prediction(
            env, np.zeros(7, dtype=int), 1, np.random.default_rng(0), alpha=0.0
        )


# ---------------------------------------------------------------- search
def test_a_reused_tree_must_hold_the_state_searched() -> None:
    """Kills `root.state < state` for `!=`: a root of a later state is refused too."""
    game = TreeGame([[1.0, 0.0], [0.0, 1.0]], 1)
    rng = np.random.default_rng(0)
    root = ref.uct_search(game, (1,), 4, rng)
    with pytest.raises(ValueError, match="reused tree's root holds"):
        ref.uct_search(game, (0,), 4, rng, root=root)
    root = ref.uct_search(game, (0,), 4, rng)
    with pytest.raises(ValueError, match="reused tree's root holds"):
        ref.uct_search(game, (1,), 4, rng, root=root)


def test_priors_must_be_a_distribution() -> None:
    """Kills `p < -1` for `p < 0`: a prior of -0.5 (with the sum still 1) is refused."""
    game = TreeGame([1.0, 0.0], 1)

    def evaluate(state: object) -> tuple[np.ndarray, float]:
        return np.array([1.5, -0.5]), 0.0

    with pytest.raises(ValueError, match="priors over the 2 legal actions"):
        ref.puct_search(game, (), 3, evaluate, np.random.default_rng(0))
