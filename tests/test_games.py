"""The games' rules and the exact oracles: negamax, optimal moves, Sprague-Grundy for Nim.

The oracles are what the tree-search theorems measure against, so they are checked here
against independent computations: plain minimax over explicit trees (theory.mcts), Bouton's
xor rule for Nim, backward induction for a deterministic MDP, and published game values.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import reference as ref
from reference import ConnectFour, MDPGame, Nim, TabularMDP, TicTacToe, TreeGame
from theory import mcts as tm

FAST = settings(max_examples=40, deadline=None, database=None)


# ---------------------------------------------------------------- rules
def test_tictactoe_rules() -> None:
    g = TicTacToe()
    s = g.initial_state()
    assert (
        g.legal_actions(s) == tuple(range(9))
        and g.to_play(s) == 0
        and not g.is_terminal(s)
    )
    for line in [(0, 1, 2), (3, 4, 5), (0, 3, 6), (2, 5, 8), (0, 4, 8), (2, 4, 6)]:
        board = [0] * 9
        for i in line:
            board[i] = 2
        board[[i for i in range(9) if i not in line][0]] = 1
        board[[i for i in range(9) if i not in line][1]] = 1
        b = tuple(board)
        assert g.winner(b) == 1 and g.is_terminal(b) and g.legal_actions(b) == ()
        assert g.outcome(b, 1) == 1.0 and g.outcome(b, 0) == -1.0
    draw = (1, 2, 1, 1, 2, 2, 2, 1, 1)
    assert g.is_terminal(draw) and g.winner(draw) is None and g.outcome(draw, 0) == 0.0
    s1 = g.next_state(s, 4)
    # the input state is unchanged
    assert s1[4] == 1 and g.to_play(s1) == 1 and s == (0,) * 9
    assert g.next_state(s1, 0)[0] == 2


def test_rules_refuse_bad_input() -> None:
    g = TicTacToe()
    s = g.next_state(g.initial_state(), 4)
    with pytest.raises(ValueError, match="not legal"):
        g.next_state(s, 4)
    with pytest.raises(ValueError, match="an action is an int"):
        g.next_state(s, 1.0)
    with pytest.raises(ValueError, match="tuple of 9 cells"):
        g.to_play([0] * 9)
    with pytest.raises(ValueError, match="not terminal"):
        g.outcome(s, 0)
    with pytest.raises(ValueError, match="player"):
        g.outcome((1, 1, 1, 2, 2, 0, 0, 0, 0), 2)
    with pytest.raises(ValueError, match="cannot fit"):
        ConnectFour(rows=2, cols=3, k=4)
    with pytest.raises(ValueError, match="nonnegative ints"):
        Nim((1, -1))
    with pytest.raises(ValueError, match=r"tree\[1\] is an empty list"):
        TreeGame([1, []])
    with pytest.raises(ValueError, match="finite number"):
        TreeGame([1, math.nan])
    P = np.full((2, 1, 2), 0.5)
    with pytest.raises(ValueError, match="deterministic MDP"):
        MDPGame(TabularMDP(P, np.zeros((2, 1)), 0.9), 0, 3)


def test_refusals_name_the_valid_range() -> None:
    # the messages state the range a value must lie in: players 0..n-1, states 0..S-1
    with pytest.raises(ValueError, match=r"player must be an int in 0\.\.1, got 2$"):
        TicTacToe().outcome((1, 1, 1, 2, 2, 0, 0, 0, 0), 2)
    with pytest.raises(ValueError, match=r"player must be an int in 0\.\.0, got 1$"):
        TreeGame([1.0], n_players=1).outcome((0,), 1)
    mdp = TabularMDP(np.ones((3, 1, 1)) * np.eye(3)[:, None, :], np.zeros((3, 1)), 0.9)
    with pytest.raises(ValueError, match=r"start must be in 0\.\.2, got 3$"):
        MDPGame(mdp, 3, 2)


def test_a_one_hot_entry_must_be_exactly_one() -> None:
    # P[1, 0] = (0, 1 + 5e-9) passes the MDP's row-sum tolerance (1e-8) but is not one-hot
    P = np.zeros((2, 1, 2))
    P[0, 0, 0] = 1.0
    P[1, 0, 1] = 1.0 + 5e-9
    with pytest.raises(ValueError, match=r"P\[1, 0\] is not one-hot"):
        MDPGame(TabularMDP(P, np.zeros((2, 1)), 0.9), 0, 3)


def test_games_are_frozen_and_fix_their_number_of_players() -> None:
    mdp = TabularMDP(np.ones((1, 1, 1)), np.zeros((1, 1)), 0.9)
    games = [
        (TicTacToe(), 2),
        (ConnectFour(), 2),
        (Nim((1, 2)), 2),
        (TreeGame([[1, 0], [0.5]]), 2),
        (MDPGame(mdp, 0, 2), 1),
    ]
    for game, n in games:
        assert game.n_players == n, type(game).__name__
        with pytest.raises(dataclasses.FrozenInstanceError):
            game.n_players = 3  # type: ignore[misc]
    # a board game, Nim and an MDP game have no n_players argument: it is the game's
    for make in (
        lambda: TicTacToe(n_players=3),  # type: ignore[call-arg]
        lambda: ConnectFour(n_players=1),  # type: ignore[call-arg]
        lambda: Nim((1,), n_players=3),  # type: ignore[call-arg]
        lambda: MDPGame(mdp, 0, 2, n_players=2),  # type: ignore[call-arg]
    ):
        with pytest.raises(TypeError, match="n_players"):
            make()
    # a frozen dataclass of hashable fields is a hashable value (a key of a table)
    assert {Nim((1, 2)): 0}[Nim((1, 2))] == 0 and hash(TicTacToe()) == hash(TicTacToe())


def test_a_one_in_a_row_board_is_won_by_its_first_stone() -> None:
    g = TicTacToe(rows=1, cols=3, k=1)
    assert g.winner((0, 0, 0)) is None and g.legal_actions((0, 0, 0)) == (0, 1, 2)
    s = g.next_state(g.initial_state(), 1)
    assert s == (0, 1, 0) and g.winner(s) == 0 and g.is_terminal(s)
    assert g.outcome(s, 0) == 1.0 and g.outcome(s, 1) == -1.0
    assert TicTacToe(rows=1, cols=1, k=1).winner((2,)) == 1


def test_grundy_numbers_of_a_game_that_is_not_nim() -> None:
    # g(leaf) = 0; g([0]) = mex{0} = 1; g([0, [0]]) = mex{0, 1} = 2;
    # g([[0, [0]], 0]) = mex{2, 0} = 1 (Berlekamp, Conway and Guy 2001, chapter 2)
    game = TreeGame([[0, [0]], 0])
    table: dict = {}
    assert ref.grundy(game, (), table) == 1
    assert table == {(0, 0): 0, (0, 1, 0): 0, (0, 1): 1, (0,): 2, (1,): 0, (): 1}


def test_optimal_actions_fill_the_table_they_are_given() -> None:
    g = TicTacToe()
    s = (1, 2, 0, 0, 1, 0, 0, 0, 0)  # X to move
    best = ref.optimal_actions(g, s)
    assert 8 in best  # three in a row at once
    table: dict = {}
    assert ref.optimal_actions(g, s, table) == best
    # the children's searches were stored in the caller's table, for the next call
    assert table
    for a in g.legal_actions(s):
        child = g.next_state(s, a)
        assert table[child][0] == ref.negamax(g, child)
    assert ref.optimal_actions(g, s, table) == best


def test_connect_four_stones_fall_and_columns_fill() -> None:
    g = ConnectFour()
    s = g.initial_state()
    for _ in range(4):
        s = g.next_state(s, 2)
    assert [s[r * 4 + 2] for r in range(4)] == [2, 1, 2, 1]  # row 0 is the top
    assert 2 not in g.legal_actions(s) and g.legal_actions(s) == (0, 1, 3)
    s = g.initial_state()
    for a in (0, 1, 0, 1, 0, 1, 0):
        s = g.next_state(s, a)
    assert g.winner(s) == 0 and g.is_terminal(s)


def test_connect_four_4x4_is_a_draw() -> None:
    # Tromp, "John's Connect Four Playground": perfect play draws on the 4 x 4 board.
    g = ConnectFour()
    assert ref.negamax(g, g.initial_state()) == 0.0


def test_tictactoe_is_a_draw_and_every_first_move_draws() -> None:
    # Russell & Norvig (2020), section 5.2: tic-tac-toe is a draw; by symmetry and by
    # exhaustive search, no first move loses, so every one of the nine is optimal.
    g = TicTacToe()
    assert ref.negamax(g, g.initial_state()) == 0.0
    assert ref.optimal_actions(g, g.initial_state()) == tuple(range(9))
    # After X takes a corner, O must take the centre: every other reply loses.
    s = g.next_state(g.initial_state(), 0)
    assert ref.optimal_actions(g, s) == (4,)


# ---------------------------------------------------------------- Nim: Sprague-Grundy
heaps = st.lists(st.integers(0, 5), min_size=1, max_size=3).map(tuple)


@FAST
@given(heaps)
def test_nim_first_player_wins_iff_xor_nonzero(h: tuple[int, ...]) -> None:
    g = Nim(h)
    s = g.initial_state()
    v = ref.negamax(g, s)
    if any(h):
        assert v == (1.0 if ref.nim_sum(h) != 0 else -1.0)
    # Sprague-Grundy: the Grundy number of a Nim position is the xor of its heaps.
    assert ref.grundy(g, s) == ref.nim_sum(h)
    # A winning move is exactly one that leaves xor 0 (Bouton 1901).
    if ref.nim_sum(h) != 0:
        for a in ref.optimal_actions(g, s):
            assert ref.nim_sum(g.next_state(s, a)[0]) == 0
        to_zero = [
            a for a in g.legal_actions(s) if ref.nim_sum(g.next_state(s, a)[0]) == 0
        ]
        assert set(ref.optimal_actions(g, s)) == set(to_zero)


def test_nim_sum_refuses_bad_heaps() -> None:
    with pytest.raises(ValueError, match="nonnegative ints"):
        ref.nim_sum([1.5, 2])


# ---------------------------------------------------------------- negamax against oracles
@FAST
@given(tm._tree_examples())
def test_negamax_windows_bound_the_value(ex: dict) -> None:
    """Fail-soft alpha-beta: v <= alpha means true <= v; v >= beta means true >= v; else exact."""
    tree, n = ex["tree"], ex["n_players"]
    g = TreeGame(tree, n)
    true = tm.minimax(tree, n)
    for alpha, beta in [(-0.5, 0.5), (0.0, 0.25), (-math.inf, 0.0), (0.75, math.inf)]:
        v = ref.negamax(g, (), alpha, beta)
        if v <= alpha:
            assert true <= v + 1e-12
        elif v >= beta:
            assert true >= v - 1e-12
        else:
            assert v == true


@pytest.mark.parametrize(
    "alpha, beta", [(-1.0, -1.0), (0.5, 0.25), (math.nan, 1.0), (0.0, math.nan)]
)
def test_negamax_refuses_an_empty_window(alpha: float, beta: float) -> None:
    """An empty window (alpha >= beta, or NaN) is refused before the table is touched. It
    used to cut off after the first move and store that move's value as an upper bound:
    on this tree negamax(g, (), -1, -1, table) left the root at 1.0 in the table, and the
    next full-window call with the same table returned 1.0, where minimax gives 0.5."""
    g = TreeGame([[1.0, [0.5, 0.0]], [[-0.5, -1.0]]], 2)
    table: dict = {}
    with pytest.raises(ValueError, match="negamax needs alpha < beta"):
        ref.negamax(g, (), alpha, beta, table)
    assert table == {}
    assert ref.negamax(g, (), table=table) == tm.minimax(g.tree, 2) == 0.5


@st.composite
def deterministic_mdps(draw: st.DrawFn) -> tuple[TabularMDP, int, int]:
    S, A = draw(st.integers(1, 4)), draw(st.integers(1, 3))
    nxt = np.array(
        draw(st.lists(st.integers(0, S - 1), min_size=S * A, max_size=S * A))
    ).reshape(S, A)
    P = np.zeros((S, A, S))
    P[np.arange(S)[:, None], np.arange(A)[None, :], nxt] = 1.0
    R = np.array(
        draw(st.lists(st.integers(-3, 3), min_size=S * A, max_size=S * A)), float
    ).reshape(S, A)
    gamma = draw(st.sampled_from([0.0, 0.5, 0.9, 1.0]))
    return TabularMDP(P, R, gamma), draw(st.integers(0, S - 1)), draw(st.integers(0, 5))


@FAST
@given(deterministic_mdps())
def test_mdp_game_value_is_backward_induction(
    case: tuple[TabularMDP, int, int],
) -> None:
    mdp, s0, H = case
    V = np.zeros(mdp.n_states)
    # V_h(s) = max_a R(s, a) + gamma V_{h-1}(s') (Puterman 1994, section 4.5)
    for _ in range(H):
        V = (mdp.R + mdp.gamma * np.einsum("sat,t->sa", mdp.P, V)).max(axis=1)
    g = MDPGame(mdp, s0, H)
    assert ref.negamax(g, g.initial_state()) == pytest.approx(V[s0], abs=1e-9)


def test_mdp_game_approaches_the_optimal_value() -> None:
    rng = np.random.default_rng(3)
    S, A, gamma, H = 5, 2, 0.5, 12
    P = np.zeros((S, A, S))
    P[np.arange(S)[:, None], np.arange(A)[None, :], rng.integers(0, S, (S, A))] = 1.0
    mdp = TabularMDP(P, rng.uniform(-1, 1, (S, A)), gamma)
    V = ref.value_iteration(mdp, tol=1e-12).V
    g = MDPGame(mdp, 0, H)
    # |V_H - V*| <= gamma^H max|R| / (1 - gamma)
    assert (
        abs(ref.negamax(g, g.initial_state()) - V[0])
        <= gamma**H * np.abs(mdp.R).max() / (1 - gamma) + 1e-9
    )


# ---------------------------------------------------------------- judging a player
def _legal_boards() -> list[tuple[int, ...]]:
    """The reachable tic-tac-toe boards by the rules alone, from all 3^9 fillings: X has as
    many stones as O or one more; X has a line only with one more stone and O none, O a line
    only with as many stones and X none. (On 3 x 3 every such board is reachable: two lines
    of one player share the cell played last.)"""
    lines = tm._TTT_LINES  # written out in theory/mcts.py, apart from reference.games
    out = []
    for s in itertools.product((0, 1, 2), repeat=9):
        x, o = s.count(1), s.count(2)
        wx = any(all(s[i] == 1 for i in line) for line in lines)
        wo = any(all(s[i] == 2 for i in line) for line in lines)
        if x - o in (0, 1) and not (wx and (wo or x == o)) and not (wo and x != o):
            out.append(s)
    return out


def test_reachable_states_are_the_legal_boards() -> None:
    states = ref.reachable_states(TicTacToe())
    assert states[0] == (0,) * 9 and len(states) == len(set(states))
    assert set(states) == set(_legal_boards())
    # 5,478 positions, by number of stones 1, 9, 72, 252, 756, 1260, 1520, 1140, 390, 78
    # (the figures usually quoted for tic-tac-toe; _legal_boards derives them again).
    by_stones = np.bincount([9 - s.count(0) for s in states]).tolist()
    assert (
        by_stones == [1, 9, 72, 252, 756, 1260, 1520, 1140, 390, 78]
        and len(states) == 5478
    )


def test_worst_case_counts_every_game_and_takes_the_minimum() -> None:
    # A two-level tree: player 0 moves (2 moves), player 1 answers (2 or 3 moves), payoffs to 0.
    g = TreeGame([[1, -1], [0, 0.5, 1]])
    first = lambda s: g.legal_actions(s)[0]  # noqa: E731
    second = lambda s: g.legal_actions(s)[1]  # noqa: E731
    assert ref.worst_case(g, first, 0) == (
        -1.0,
        2,
    )  # the opponent can answer move 0 with -1
    assert ref.worst_case(g, second, 0) == (0.0, 3)
    # As player 1, answering each of player 0's two moves with its first reply: payoffs -1, 0.
    assert ref.worst_case(g, first, 1) == (-1.0, 2)
    # Only the replies offered count: against an opponent who always plays move 1.
    assert ref.worst_case(g, first, 1, replies=lambda s: (1,)) == (0.0, 1)


def test_worst_case_of_perfect_play_is_the_game_value() -> None:
    g, table = TicTacToe(), {}
    perfect = lambda s: ref.optimal_actions(g, s, table)[0]  # noqa: E731
    for player in (0, 1):
        worst, games = ref.worst_case(g, perfect, player)
        assert worst == 0.0 and games > 100
    # A player who always takes the lowest empty cell loses to some opponent, from either side.
    lowest = lambda s: g.legal_actions(s)[0]  # noqa: E731
    assert (
        ref.worst_case(g, lowest, 0)[0] == -1.0
        and ref.worst_case(g, lowest, 1)[0] == -1.0
    )


def test_worst_cases_are_the_four_walks() -> None:
    g, table = TicTacToe(), {}
    lowest = lambda s: g.legal_actions(s)[0]  # noqa: E731
    perfect = lambda s: ref.optimal_actions(g, s, table)  # noqa: E731
    want = {
        (p, who): ref.worst_case(g, lowest, p, replies)
        for p in (0, 1)
        for who, replies in (("any", None), ("perfect", perfect))
    }
    assert ref.worst_cases(g, lowest) == want
    assert list(want) == [(0, "any"), (0, "perfect"), (1, "any"), (1, "perfect")]


def test_worst_case_refuses_bad_input() -> None:
    g = TicTacToe()
    with pytest.raises(ValueError, match="player"):
        ref.worst_case(g, lambda s: g.legal_actions(s)[0], 2)
    with pytest.raises(ValueError, match="not legal"):
        ref.worst_case(g, lambda s: 0, 0)  # plays cell 0 again on its second move
    with pytest.raises(ValueError, match="no move"):
        ref.worst_case(g, lambda s: g.legal_actions(s)[0], 0, replies=lambda s: ())
