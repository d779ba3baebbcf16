"""The contract of reference/games.py and reference/mcts.py that the theorems leave to the
tests: input checks and their messages, documented defaults, frozen games, inputs left
unchanged, the edges of the valid ranges, and the small helpers no theorem calls.

``make mutate`` plants one-line changes in these modules; each test below fails on the
mutants named in its docstring (the survivors of the theorems in issue 16). The defaults
are the ones the signatures and docstrings document (the classes' fields, shown in
book/mcts.md): tic-tac-toe is 3 x 3 with three in a row, Connect Four defaults to 4 x 4
with four in a row, ``TreeGame`` to two players, UCB1's c = sqrt 2 (Auer et al. 2002),
PUCT's c = 1.25 (the AlphaZero pseudocode's c_init), AlphaZero's noise fraction 0.25.
"""

from __future__ import annotations

import dataclasses
import math
import re
from typing import Any
from unittest import mock

import numpy as np
import pytest
import seeds

import reference as ref
from reference import (
    ConnectFour,
    MDPGame,
    Nim,
    Node,
    TabularMDP,
    TicTacToe,
    TreeGame,
)
from theory import mcts as tm


def _raises(match: str) -> Any:
    """pytest.raises(ValueError) with ``match`` taken literally."""
    return pytest.raises(ValueError, match=re.escape(match))


# ---------------------------------------------------------------- games: the rules' edges
def test_games_have_their_documented_defaults_and_are_frozen() -> None:
    """Defaults: TicTacToe 3 x 3 x 3, ConnectFour 4 x 4 x 4, n_players 2 for the boards, Nim
    and TreeGame, 1 for MDPGame; n_players is not a constructor argument where it is fixed."""
    t, c = TicTacToe(), ConnectFour()
    assert (t.rows, t.cols, t.k, t.n_players) == (3, 3, 3, 2)
    assert (c.rows, c.cols, c.k, c.n_players) == (4, 4, 4, 2)
    assert Nim((1, 2)).n_players == 2 and TreeGame([1, 0]).n_players == 2
    P = np.zeros((1, 1, 1))
    P[0, 0, 0] = 1.0
    mdp_game = MDPGame(TabularMDP(P, np.zeros((1, 1)), 0.5), 0, 2)
    assert mdp_game.n_players == 1
    for cls, kwargs in [
        (TicTacToe, {}),
        (ConnectFour, {}),
        (Nim, {"heaps": (1,)}),
    ]:
        with pytest.raises(TypeError):
            cls(n_players=3, **kwargs)
    with pytest.raises(TypeError):
        MDPGame(TabularMDP(P, np.zeros((1, 1)), 0.5), 0, 2, n_players=2)
    for game in (t, c, Nim((1,)), TreeGame([1]), mdp_game):
        with pytest.raises(dataclasses.FrozenInstanceError):
            game.n_players = 3  # type: ignore[misc]


def test_boards_refuse_bad_sizes_and_accept_the_smallest() -> None:
    """rows, cols, k: positive ints (1 allowed), k at most the longer side (equal allowed)."""
    with _raises("rows must be a positive int, got 0"):
        ConnectFour(rows=0)
    with _raises("cols must be a positive int, got -1"):
        ConnectFour(cols=-1)
    with _raises("k must be a positive int, got True"):
        ConnectFour(k=True)
    with _raises("rows must be a positive int, got 4.0"):
        ConnectFour(rows=4.0)  # type: ignore[arg-type]
    with _raises("k = 5 in a row cannot fit on a 4 x 3 board"):
        ConnectFour(rows=4, cols=3, k=5)
    assert ConnectFour(rows=4, cols=4, k=1).k == 1
    assert ConnectFour(rows=1, cols=4, k=4).winner((1, 1, 1, 1)) == 0
    assert TicTacToe(rows=3, cols=3, k=3).k == 3  # k = the longer side fits


def test_board_states_are_validated() -> None:
    g = TicTacToe()
    with _raises("a state is a tuple of 9 cells in {0, 1, 2}, got [0, 0, 0"):
        g.to_play([0] * 9)
    with _raises("a state is a tuple of 9 cells in {0, 1, 2}, got (0, 0)"):
        g.winner((0, 0))
    with _raises("a state is a tuple of 9 cells in {0, 1, 2}, got (0, 0, 0"):
        g.to_play((0,) * 10)
    with _raises("a state is a tuple of cells in {0, 1, 2}, got (0, 3, 0"):
        g.winner((0, 3) + (0,) * 7)
    with _raises("a state is a tuple of 12 cells"):
        ConnectFour(rows=3, cols=4, k=3).render((0,) * 9)
    with _raises("outcome of a state that is not terminal"):
        g.outcome(g.initial_state(), 0)


def test_actions_and_players_are_validated_with_their_messages() -> None:
    g = TicTacToe()
    s = g.next_state(g.initial_state(), 4)
    with _raises("an action is an int, got True"):
        g.next_state(s, True)
    with _raises("action 4 is not legal in state"):
        g.next_state(s, 4)
    assert g.next_state(s, np.int64(0))[0] == 2  # numpy ints are ints
    won = (1, 1, 1, 2, 2, 0, 0, 0, 0)
    with _raises("player must be an int in 0..1, got 2"):
        g.outcome(won, 2)
    with _raises("player must be an int in 0..1, got -1"):
        g.outcome(won, -1)
    with _raises("player must be an int in 0..1, got True"):
        g.outcome(won, True)
    assert g.outcome(won, np.int64(1)) == -1.0 and g.outcome(won, 0) == 1.0
    with _raises("player must be an int in 0..0, got 1"):
        TreeGame([1.0, 2.0], n_players=1).outcome((0,), 1)


def test_render_draws_the_rows_top_first() -> None:
    g = ConnectFour(rows=2, cols=3, k=2)
    s = g.next_state(g.next_state(g.initial_state(), 2), 2)
    assert g.render(s) == "..O\n..X"
    assert TicTacToe().render((1, 0, 2, 0, 1, 0, 0, 0, 0)) == "X.O\n.X.\n..."


# ---------------------------------------------------------------- Nim
def test_nim_refuses_bad_heaps_and_states() -> None:
    for bad in ([1, 2], (), (1, -1), (1, True), (1, 2.0)):
        with _raises(
            f"heaps must be a nonempty tuple of nonnegative ints, got {bad!r}"
        ):
            Nim(bad)  # type: ignore[arg-type]
    g = Nim((0, 2))  # a heap of 0 is allowed
    assert g.legal_actions(g.initial_state()) == (2, 3)
    msg = "a Nim state is (heaps, player) with 2 heaps, got "
    for bad_state in (
        ((2,), 0),
        ((0, 2, 0), 0),
        ((0, 3), 0),
        ((0, -1), 0),
        ((0, 2), 2),
        ([0, 2], 0),
        ((0, 2),),
        ((0, 2), 0, 0),
        [(0, 2), 0],
        ((0, 1.0), 0),
    ):
        with _raises(msg + repr(bad_state)):
            g.to_play(bad_state)
    assert g.to_play(((2, 2), 1)) == 1  # a heap as large as the largest initial one
    with _raises("outcome of a state that is not terminal"):
        g.outcome(g.initial_state(), 0)
    assert g.outcome(((0, 0), 1), 1) == -1.0 and g.outcome(((0, 0), 1), 0) == 1.0
    with _raises("player must be an int in 0..1, got 2"):
        g.outcome(((0, 0), 1), 2)
    # m is the largest initial heap (1 when every heap is empty): take 1 from heap i = i m
    small = Nim((1, 1))
    assert small.legal_actions(small.initial_state()) == (0, 1)
    assert small.next_state(small.initial_state(), 1) == ((1, 0), 1)
    assert Nim((0, 0)).legal_actions(((0, 0), 0)) == ()


def test_nim_sum_refuses_what_is_not_a_list_of_nonnegative_ints() -> None:
    for bad in ([-1, 2], [1.5, 2.0], [[1, 2]], [1, -3]):
        with _raises("heaps must be a 1-d sequence of nonnegative ints"):
            ref.nim_sum(bad)
    assert ref.nim_sum([0]) == 0 and ref.nim_sum((5, 3)) == 6


def test_grundy_fills_the_table_it_is_given_by_heaps() -> None:
    g, table = Nim((1, 2)), {}
    assert ref.grundy(g, g.initial_state(), table) == 3
    assert table[(1, 2)] == 3 and table[(0, 0)] == 0
    assert all(isinstance(k, tuple) and len(k) == 2 for k in table)


# ---------------------------------------------------------------- explicit trees
def test_tree_game_refuses_bad_trees_and_paths() -> None:
    with _raises("tree[1] is an empty list"):
        TreeGame([1, []])
    with _raises("tree[0][1] must be a list of subtrees or a finite number"):
        TreeGame([[1, math.inf]])
    with _raises(
        "tree[1] must be a list of subtrees or a finite number (a leaf), got True"
    ):
        TreeGame([1, True])
    with _raises(
        "tree must be a list of subtrees or a finite number (a leaf), got 'a'"
    ):
        TreeGame("a")
    with _raises("n_players must be 1 or 2, got 3"):
        TreeGame([1], n_players=3)
    g = TreeGame([1, [2, 3]])
    with _raises("a TreeGame state is a tuple of actions, got [1]"):
        g.to_play([1])
    with _raises("(2,) is not a path in the tree"):
        g.legal_actions((2,))
    with _raises("(0, 0) is not a path in the tree"):
        g.is_terminal((0, 0))
    with _raises("outcome of a state that is not terminal"):
        g.outcome((1,), 0)
    assert g.outcome((1, 1), 1) == -3.0 and g.to_play((1,)) == 1


# ---------------------------------------------------------------- MDPGame
def _one_hot(nxt: list[list[int]]) -> np.ndarray:
    arr = np.array(nxt)
    S, A = arr.shape
    P = np.zeros((S, A, S))
    P[np.arange(S)[:, None], np.arange(A)[None, :], arr] = 1.0
    return P


def test_mdp_game_refuses_bad_input_naming_where() -> None:
    P = _one_hot([[1, 0], [2, 2], [0, 1]])
    R = np.zeros((3, 2))
    P_bad = P.copy()
    P_bad[1, 1] = [0.5, 0.0, 0.5]  # the first row that is not one-hot is (1, 1)
    with _raises("MDPGame needs a deterministic MDP; P[1, 1] is not one-hot"):
        MDPGame(TabularMDP(P_bad, R, 0.9), 0, 3)
    mdp = TabularMDP(P, R, 0.9)
    with _raises("start must be a state index, got True"):
        MDPGame(mdp, True, 3)  # type: ignore[arg-type]
    with _raises("start must be a state index, got 1.0"):
        MDPGame(mdp, 1.0, 3)  # type: ignore[arg-type]
    with _raises("start must be in 0..2, got 3"):
        MDPGame(mdp, 3, 3)
    with _raises("start must be in 0..2, got -1"):
        MDPGame(mdp, -1, 3)
    with _raises("horizon must be a nonnegative int, got -1"):
        MDPGame(mdp, 0, -1)
    with _raises("horizon must be a nonnegative int, got True"):
        MDPGame(mdp, 0, True)  # type: ignore[arg-type]
    with _raises("horizon must be a nonnegative int, got 2.0"):
        MDPGame(mdp, 0, 2.0)  # type: ignore[arg-type]
    # the edges: the last state, a numpy index, a horizon of 0
    assert MDPGame(mdp, 2, 0).initial_state() == (2, 0, 0.0, 1.0)
    g = MDPGame(mdp, np.int64(1), 1)
    assert g.initial_state() == (1, 1, 0.0, 1.0) and type(g.initial_state()[0]) is int
    with _raises("outcome of a state that is not terminal"):
        g.outcome(g.initial_state(), 0)
    with _raises("player must be an int in 0..0, got 1"):
        g.outcome(g.next_state(g.initial_state(), 0), 1)


# ---------------------------------------------------------------- exact search
def test_negamax_and_optimal_actions_fill_the_table_they_are_given() -> None:
    """The transposition table is shared across calls (negamax's docstring): a table passed
    in is the one filled, so a second call reuses it."""
    g = TicTacToe()
    s = (1, 1, 0, 2, 2, 0, 0, 0, 0)
    table: dict = {}
    assert ref.optimal_actions(g, s, table) == (2,)
    assert table and all(k in table for k in (g.next_state(s, a) for a in (2, 5)))
    table2: dict = {}
    assert ref.negamax(g, s, table=table2) == 1.0 and table2[s][0] == 1.0


def test_worst_case_refuses_bad_players_with_the_message() -> None:
    g = TicTacToe()
    first = lambda s: g.legal_actions(s)[0]  # noqa: E731
    with _raises("player must be an int in 0..1, got 2"):
        ref.worst_case(g, first, 2)
    with _raises("replies((0, 0, 0, 0, 0, 0, 0, 0, 0)) offers the opponent no move"):
        ref.worst_case(g, first, 1, replies=lambda s: ())


# ---------------------------------------------------------------- MCTS: the equations' inputs
def test_ucb1_score_refuses_bad_counts_and_accepts_the_edges() -> None:
    """N(s, a) = N(s) is allowed (every simulation through one child); N(s) = 0 with an
    unvisited child is +inf; the default c is sqrt 2."""
    for n_parent, n_child in ((2, 3), (-1, 0), (3, -1)):
        with _raises(
            f"need 0 <= N(s, a) <= N(s), got N(s) = {n_parent}, N(s, a) = {n_child}"
        ):
            ref.ucb1_score(0.0, n_parent, n_child)
    assert ref.ucb1_score(0.5, 4, 4) == pytest.approx(
        0.5 + math.sqrt(2 * math.log(4) / 4)
    )
    assert ref.ucb1_score(0.5, 1, 1) == 0.5
    assert ref.ucb1_score(0.0, 0, 0) == math.inf
    assert ref.ucb1_score(0.2, 10, 3) == ref.ucb1_score(0.2, 10, 3, math.sqrt(2.0))


def test_puct_score_refuses_bad_input_and_accepts_the_edges() -> None:
    """Counts 0 and priors 0 and 1 are allowed; the default c is 1.25."""
    for n_parent, n_child in ((-1, 0), (0, -1)):
        with _raises(
            f"visit counts must be nonnegative, got N(s) = {n_parent}, N(s, a) = {n_child}"
        ):
            ref.puct_score(0.0, 0.5, n_parent, n_child)
    for prior in (-0.1, 1.5, math.nan):
        with _raises(f"a prior probability must be in [0, 1], got {prior!r}"):
            ref.puct_score(0.0, prior, 4, 1)
    assert ref.puct_score(0.25, 1.0, 0, 0) == 0.25
    assert ref.puct_score(0.25, 0.0, 9, 0) == 0.25
    assert ref.puct_score(0.0, 1.0, 9, 2) == pytest.approx(1.25 * 3 / 3)
    assert ref.puct_score(0.1, 0.3, 16, 1) == ref.puct_score(0.1, 0.3, 16, 1, 1.25)


def test_mcts_backup_names_the_bad_entry_and_leaves_its_inputs_alone() -> None:
    with _raises("q, n and movers must have one length, got 2, 2, 1"):
        ref.mcts_backup([0.0, 0.0], [0, 0], [0], 1.0)
    with _raises("q, n and movers must have one length, got 1, 2, 2"):
        ref.mcts_backup([0.0], [0, 0], [0, 1], 1.0)
    with _raises("q, n and movers must have one length, got 2, 1, 2"):
        ref.mcts_backup([0.0, 0.0], [0], [0, 1], 1.0)
    with _raises("q, n and movers must have one length, got 1, 1, 2"):
        ref.mcts_backup([0.0], [0], [0, 1], 1.0)
    with _raises("q, n and movers must have one length, got 2, 1, 1"):  # q alone longer
        ref.mcts_backup([0.0, 0.0], [0], [0], 1.0)
    for g in (math.inf, -math.inf, math.nan):
        with _raises(f"the return g must be finite, got {g!r}"):
            ref.mcts_backup([0.0], [0], [0], g)
    with _raises("movers[1] must be player 0 or 1, got 2"):
        ref.mcts_backup([0.0, 0.0, 0.0], [0, 0, 0], [0, 2, -1], 1.0)
    for bad in (-1, True, 1.0):
        with _raises(f"n[1] must be a nonnegative int count, got {bad!r}"):
            ref.mcts_backup([0.0, 0.0, 0.0], [0, bad, -2], [0, 1, 0], 1.0)
    q, n, m = [0.5, 0.0], [np.int64(3), 0], [1, 0]
    q_new, n_new = ref.mcts_backup(q, n, m, 1.0)
    assert q == [0.5, 0.0] and n == [3, 0] and m == [1, 0]
    assert q_new == [0.5 + (-1.0 - 0.5) / 4, 1.0] and n_new == [4, 1]
    assert all(type(x) is int for x in n_new) and all(type(x) is float for x in q_new)
    assert ref.mcts_backup([], [], [], 0.0) == ([], [])


def test_dirichlet_noise_refuses_bad_input_and_accepts_the_edges() -> None:
    rng = np.random.default_rng(0)
    for bad in (1.0, [[0.5, 0.5]], [], [1.5, -0.5], [0.5, 0.6]):
        with _raises("priors must be a nonempty probability vector, got"):
            ref.dirichlet_noise(bad, 0.3, 0.25, rng)
    for alpha in (0.0, -1.0, math.nan):
        with _raises(
            f"the Dirichlet concentration alpha must be positive, got {alpha!r}"
        ):
            ref.dirichlet_noise([0.5, 0.5], alpha, 0.25, rng)
    for eps in (-0.1, 1.1, math.nan):
        with _raises(f"the noise fraction epsilon must be in [0, 1], got {eps!r}"):
            ref.dirichlet_noise([0.5, 0.5], 0.3, eps, rng)
    p = np.array([0.25, 0.75])
    assert np.array_equal(ref.dirichlet_noise(p, 0.3, 0.0, rng), p)
    pure = ref.dirichlet_noise(p, 0.3, 1.0, np.random.default_rng(1))
    assert np.array_equal(pure, np.random.default_rng(1).dirichlet([0.3, 0.3]))
    assert np.array_equal(p, [0.25, 0.75])


def test_visit_policy_refuses_bad_counts_and_temperatures() -> None:
    for bad in (5, [[1, 2]], [], [1, -1], [1, math.inf], [1, math.nan], [0, 0]):
        with _raises(
            "counts must be a nonempty 1-d array of nonnegative counts, not all 0"
        ):
            ref.visit_policy(bad, 1.0)
    for tau in (-1.0, math.nan):
        with _raises(f"the temperature must be nonnegative, got {tau!r}"):
            ref.visit_policy([1, 2], tau)
    counts = np.array([3, 1])
    assert np.array_equal(ref.visit_policy(counts, 0.0), [1.0, 0.0])
    assert np.array_equal(counts, [3, 1])


# ---------------------------------------------------------------- MCTS: nodes and searches
def test_a_node_starts_empty_with_its_documented_defaults() -> None:
    g = TicTacToe()
    node = Node(g, g.initial_state())
    assert (node.N, node.Q, node.prior, node.mover, node.expanded) == (
        0,
        0.0,
        1.0,
        None,
        False,
    )
    assert node.children == {} and node.untried == list(range(9))
    assert not node.terminal and node.to_play == 0
    won = Node(g, (1, 1, 1, 2, 2, 0, 0, 0, 0), mover=0, prior=0.5)
    assert won.terminal and won.untried == [] and won.mover == 0 and won.prior == 0.5
    assert repr(node) == f"Node(state={g.initial_state()!r}, N=0, Q=0, children=0)"
    node.N, node.Q = 3, 1 / 3
    node.children[0] = won
    assert repr(node).endswith("N=3, Q=0.3333, children=1)")


def test_searches_refuse_bad_budgets_and_accept_zero() -> None:
    g, rng = TicTacToe(), np.random.default_rng(0)
    s = g.initial_state()
    for bad in (-1, True, 2.0):
        with _raises(f"n_simulations must be a nonnegative int, got {bad!r}"):
            ref.uct_search(g, s, bad, rng)  # type: ignore[arg-type]
        with _raises(f"n_simulations must be a nonnegative int, got {bad!r}"):
            ref.puct_search(g, s, bad, ref.exact_evaluator(g), rng)  # type: ignore[arg-type]
    root = ref.uct_search(g, s, 0, rng)
    assert root.N == 0 and root.children == {}
    root = ref.uct_search(g, s, np.int64(2), rng)
    assert root.N == 2
    other = g.next_state(s, 0)
    with _raises(
        f"the reused tree's root holds {s!r}, not the state searched {other!r}"
    ):
        ref.uct_search(g, other, 1, rng, root=root)
    with _raises(
        f"the reused tree's root holds {s!r}, not the state searched {other!r}"
    ):
        ref.puct_search(g, other, 1, ref.exact_evaluator(g), rng, root=root)
    later = ref.uct_search(
        g, other, 1, rng
    )  # a root whose state sorts after the searched
    with _raises(
        f"the reused tree's root holds {other!r}, not the state searched {s!r}"
    ):
        ref.uct_search(g, s, 1, rng, root=later)


def test_puct_refuses_priors_that_are_not_a_distribution_over_the_moves() -> None:
    g, rng = TreeGame([0.0, 1.0, 0.5]), np.random.default_rng(0)
    for priors in (
        [0.5, 0.5],
        [0.25] * 4,
        [0.5, 0.7, -0.2],
        [0.2, 0.2, 0.2],
        [[0.3, 0.3, 0.4]],
    ):
        with _raises(
            "evaluate must return priors over the 3 legal actions summing to 1, got"
        ):
            ref.puct_search(g, (), 1, lambda s, p=priors: (p, 0.0), rng)
    root = ref.puct_search(g, (), 1, lambda s: ([0.0, 1.0, 0.0], 0.0), rng)
    assert [k.prior for k in root.children.values()] == [0.0, 1.0, 0.0]
    assert root.expanded and root.untried == []


def test_exact_evaluator_is_uniform_priors_and_the_negamax_value() -> None:
    g = TicTacToe()
    evaluate = ref.exact_evaluator(g)
    for s in [
        g.initial_state(),
        (1, 1, 0, 2, 2, 0, 0, 0, 0),
        (1, 2, 1, 0, 2, 0, 0, 0, 0),
        (1, 2, 1, 2, 2, 1, 0, 1, 0),
    ]:
        priors, v = evaluate(s)
        k = s.count(0)
        assert np.array_equal(priors, np.full(k, 1.0 / k))
        assert v == tm._ttt_minimax(s)  # the check's own minimax on the rules


def test_best_action_refuses_bad_rules_and_empty_roots_in_that_order() -> None:
    g, rng = TreeGame([0.0, 1.0]), np.random.default_rng(0)
    with _raises("rule must be 'visits' or 'value', got 'prior'"):
        ref.best_action(Node(g, ()), rng, rule="prior")
    root = Node(g, ())
    for a in (0, 1):
        root.children[a] = Node(g, (a,), mover=0)
    with _raises("best_action needs a root with at least one visited child"):
        ref.best_action(root, rng, rule="value")
    root.children[1].N, root.children[1].Q, root.N = 1, -1.0, 1
    assert (
        ref.best_action(root, rng, rule="value") == 1
    )  # the unvisited one never counts


def test_uct_policy_is_the_seeded_search_and_refuses_bad_seeds() -> None:
    """The documented player: best_action after uct_search from a fresh tree, the search's rng
    seeded by the seed and the position's cells (the seed 0 by default, c = sqrt 2)."""
    g = TicTacToe()
    for bad in (-1, True, 1.0):
        with _raises(f"seed must be a nonnegative int, got {bad!r}"):
            ref.uct_policy(g, 10, seed=bad)  # type: ignore[arg-type]
    for s in (g.initial_state(), g.next_state(g.initial_state(), 4)):
        for seed in (0, 3):
            rng = np.random.default_rng([seed, *s])
            want = ref.best_action(ref.uct_search(g, s, 30, rng, c=math.sqrt(2)), rng)
            assert ref.uct_policy(g, 30, seed=seed)(s) == want
        assert ref.uct_policy(g, 30)(s) == ref.uct_policy(g, 30, seed=0)(s)
    # seeds 0 and 1 are different players: on the empty board at 30 simulations they differ
    s = g.initial_state()
    assert ref.uct_policy(g, 30, seed=0)(s) != ref.uct_policy(g, 30, seed=1)(s)


def _spy_scores(name: str) -> tuple[list[tuple[float, ...]], object]:
    """A stand-in for reference.mcts's ``name`` (ucb1_score or puct_score) that records the
    arguments of every call, and the patch that plants it."""
    calls: list[tuple[float, ...]] = []
    real = getattr(ref.mcts, name)

    def spy(*args: float) -> float:
        calls.append(args)
        return real(*args)

    return calls, mock.patch.object(ref.mcts, name, spy)


def test_searches_use_their_documented_exploration_constants_by_default() -> None:
    """uct_search's c = sqrt 2 and puct_search's c = 1.25 reach every score computed."""
    g = TreeGame([[1.0, 0.0], [0.5, -1.0, 0.0], 0.25])
    calls, patch = _spy_scores("ucb1_score")
    with patch:
        ref.uct_search(g, (), 40, np.random.default_rng(0))
    assert calls and all(args[3] == math.sqrt(2.0) for args in calls)
    calls, patch = _spy_scores("puct_score")
    with patch:
        ref.puct_search(g, (), 40, ref.exact_evaluator(g), np.random.default_rng(0))
    assert calls and all(args[4] == 1.25 for args in calls)


def test_root_noise_is_drawn_once_per_search_and_used_at_the_root_only() -> None:
    """With dirichlet_alpha, every selection at the root scores the children with
    (1 - 0.25) P + 0.25 eta (the default noise fraction), eta the Dirichlet draw that is the
    search's first use of its rng (the first simulation only expands the root); the stored
    priors stay clean, and a search on the reused root draws its own noise."""
    g = TreeGame([0.0, 0.0, 0.0, 0.0])  # depth one: every selection is at the root
    p = np.array([0.1, 0.2, 0.3, 0.4])

    def evaluate(state: tuple[int, ...]) -> tuple[np.ndarray, float]:
        return p, 0.0

    root = None
    for seed, n in ((7, 30), (8, 6)):
        calls, patch = _spy_scores("puct_score")
        with patch:
            root = ref.puct_search(
                g,
                (),
                n,
                evaluate,
                np.random.default_rng(seed),
                dirichlet_alpha=0.3,
                root=root,
            )
        eta = np.random.default_rng(seed).dirichlet(np.full(4, 0.3))
        noisy = (1.0 - 0.25) * p + 0.25 * eta
        used = np.array([args[1] for args in calls]).reshape(-1, 4)
        assert len(used) == (n - 1 if seed == 7 else n)
        np.testing.assert_allclose(used, np.tile(noisy, (len(used), 1)), rtol=1e-12)
        assert [k.prior for k in root.children.values()] == p.tolist()
    assert root is not None and root.N == 36


def test_negamax_fails_soft_with_a_table_shared_across_windows() -> None:
    """A counterexample negamax-is-exact found (seed 2) for the mutant that cuts off only at
    alpha > beta: it then searches children with empty windows (alpha = beta) and stores a
    fail-high value as an upper bound. Every window here is alpha < beta, the table shared."""
    tree = [-1.0, -1.0, [[0.5, -1.0], [[[0.5, 1.0]]]]]
    g = TreeGame(tree, 2)
    windows = [
        (1.0, 2.0), (-1.0, 2.0), (-1.0, 0.25), (0.5, 2.0), (-2.0, 0.5), (-0.25, 1.0),
        (0.5, 1.0), (-2.0, -1.0), (-0.5, 0.5), (-1.0, 0.5), (-0.5, 0.25), (0.75, 1.0),
        (-0.5, 1.0), (0.0, 0.25), (0.25, 0.5), (-2.0, 0.75), (-0.25, 0.75), (0.25, 2.0),
        (-2.0, -0.25), (-1.0, 0.0), (-1.0, -0.25), (-2.0, 0.0), (-2.0, 0.25), (0.25, 1.0),
        (-0.5, 0.75), (0.0, 1.0), (-2.0, -0.5), (-2.0, 1.0), (-0.25, 2.0), (-0.5, 2.0),
        (-0.25, 0.0), (0.0, 2.0), (0.5, 0.75), (-0.25, 0.25), (-0.5, 0.0), (-1.0, 1.0),
        (-1.0, 0.75), (0.75, 2.0), (-0.25, 0.5), (-1.0, -0.5), (0.0, 0.75), (0.25, 0.75),
        (-0.5, -0.25), (-2.0, 2.0), (0.0, 0.5),
    ]  # fmt: skip
    wanted = {}
    for path, sub in tm._nodes(tree):
        v = tm.minimax(sub, 2, len(path))
        wanted[path] = v if g.to_play(path) == 0 else -v
    table: dict = {}
    for alpha, beta in [*windows, (-2.0, 2.0)]:
        for path, want in wanted.items():
            v = ref.negamax(g, path, alpha, beta, table)
            if v <= alpha:
                assert want <= v, (path, alpha, beta, v, want)
            elif v >= beta:
                assert want >= v, (path, alpha, beta, v, want)
            else:
                assert v == want, (path, alpha, beta, v, want)


@pytest.mark.statistical
def test_uct_expands_an_untried_child_uniformly_at_random() -> None:
    """Expansion adds one untried child chosen uniformly at random (uct_search's docstring):
    the first simulation from a fresh root of k = 4 moves expands each with probability 1/4.
    Hoeffding per move and a union bound over 4: P(|freq - 1/4| > r) <= 8 exp(-2 M r^2) =
    1e-9 at the r below."""
    g = TreeGame([0.0, 0.0, 0.0, 0.0])
    rng = seeds.rng(0)
    M = 4000
    first = [next(iter(ref.uct_search(g, (), 1, rng).children)) for _ in range(M)]
    freq = np.bincount(first, minlength=4) / M
    r = math.sqrt(math.log(8 / 1e-9) / (2 * M))
    assert np.all(np.abs(freq - 0.25) <= r), freq


def test_ties_alone_use_the_rng() -> None:
    """Random numbers break ties and nothing else (the module's convention): a single best
    score is chosen without a draw, so a search's random stream goes to its ties, its
    expansions and its rollouts."""
    rng = np.random.default_rng(5)
    assert ref.mcts._argmax_random([0.0, 1.0, 0.5], rng) == 1
    assert rng.random() == np.random.default_rng(5).random()
