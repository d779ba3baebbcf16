"""The input contract of the games: boards, heaps, trees, MDPs, players, actions, states."""

from __future__ import annotations

from typing import Any

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from reference import TabularMDP

from .._judging import accepts, refuses
from ..registry import theorem
from ._common import two_places

SOURCE = (
    "DESIGN.md, the data model: anything invalid raises ValueError naming what is wrong "
    "and where; CS229 notes, deep-dive section 4 (games and tree search)"
)

#: Sizes that are not positive integers.
BAD_SIZES = (0, -1, True, 3.0)
#: Players that are not 0 or 1 in a two-player game.
BAD_PLAYERS = (2, 3, -1, 1.0, True)


# ---------------------------------------------------------------------------- boards
#: A tic-tac-toe board X won on the top row, and a full board nobody won.
TTT_WON = (1, 1, 1, 2, 2, 0, 0, 0, 0)
TTT_DRAWN = (1, 2, 1, 1, 2, 2, 2, 1, 1)
#: A 4 x 4 Connect Four board X won on the bottom row (O's three stones above).
C4_WON = (0,) * 8 + (2, 2, 2, 0) + (1, 1, 1, 1)


@st.composite
def _board_inputs(draw: Any) -> dict[str, Any]:
    return {
        "moves": draw(st.lists(st.integers(0, 8), min_size=0, max_size=4, unique=True)),
        "columns": draw(st.lists(st.integers(0, 3), min_size=0, max_size=4)),
    }


@theorem(
    id="board-games-inputs-refused",
    title="Tic-tac-toe and Connect Four refuse bad sizes, states, moves and players",
    statement=r"""
A board game of $r \times c$ cells where $k$ in a row wins takes positive integers $r$, $c$,
$k$ with $k \le \max(r, c)$; its states are tuples of $r c$ cells, its moves legal ones
(ints), its players $0$ and $1$. Given $r$, $c$ or $k$ in $\{0, -1, \text{True}, 3.0\}$,
`TicTacToe` and `ConnectFour` raise `ValueError` naming `rows`, `cols` or `k`, and
given $k > \max(r, c)$ naming `k`; their `to_play` given a state of $r c \pm 1$ cells or
a list names `state`; their `next_state` given a float, a bool, an occupied cell or a
full column, or a move off the board names `action`; their `outcome` given a player in
$\{2, 3, -1, 1.0, \text{True}\}$ names `player`, and given a state that is not terminal
names `state`. The edges are valid: $r = 1$, $c = 1$, $k = 1$, players 0 and 1.
""",
    source=SOURCE + "; Russell & Norvig (2020), section 5.1",
    uses=("TicTacToe", "ConnectFour"),
    strategy=_board_inputs(),
    chapter="contracts",
)
def check_board_games_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    for cls, big in (("TicTacToe", 4), ("ConnectFour", 5)):
        for name in ("rows", "cols", "k"):
            for bad in BAD_SIZES:
                what = f"{name} = {bad!r}"
                refuses(impl, cls, what=what, naming=(name,), **{name: bad})
            accepts(impl, cls, what=f"{name} = 1", **{name: 1})
        what = f"k = {big} on the default board"
        refuses(impl, cls, k=big, what=what, naming=("k",))

    ttt = impl.TicTacToe()
    state = ttt.initial_state()
    for m in ex["moves"]:
        if m in ttt.legal_actions(state):
            state = ttt.next_state(state, m)
    _check_board(ttt, state, 9, (TTT_WON, TTT_DRAWN), off=(9, -1))

    c4 = impl.ConnectFour()
    state = c4.initial_state()
    for c in ex["columns"]:
        if c in c4.legal_actions(state):
            state = c4.next_state(state, c)
    _check_board(c4, state, 16, (C4_WON,), off=(4, -1))
    full = c4.initial_state()
    for _ in range(4):
        full = c4.next_state(full, 0)
    what = "a move in the full column 0"
    refuses(c4, "next_state", full, 0, what=what, naming=("action",))


def _check_board(
    game: Any,
    state: Any,
    cells: int,
    terminals: tuple[Any, ...],
    off: tuple[int, int],
) -> None:
    """The refusals of one board's methods, from the legal nonterminal ``state``."""
    g = game
    for bad, what in [
        (state[:-1], f"a state of {cells - 1} cells"),
        ((*state, 0), f"a state of {cells + 1} cells"),
        (list(state), "a list of cells"),
    ]:
        refuses(g, "to_play", bad, what=what, naming=("state",))
    legal = game.legal_actions(state)
    first = legal[0]
    for action in (float(first), True, *off):
        what = f"the move {action!r} in {state}"
        refuses(g, "next_state", state, action, what=what, naming=("action",))
    taken = [i for i, x in enumerate(state) if x != 0]
    if taken and cells == 9:
        what = f"the occupied cell {taken[0]}"
        refuses(g, "next_state", state, taken[0], what=what, naming=("action",))
    for terminal in terminals:
        for player in BAD_PLAYERS:
            what = f"player = {player!r}"
            refuses(g, "outcome", terminal, player, what=what, naming=("player",))
        for player in (0, 1):
            accepts(
                g, "outcome", terminal, player, what=f"player {player} at {terminal}"
            )
    what = f"the outcome of the nonterminal state {state}"
    refuses(g, "outcome", state, 0, what=what, naming=("state",))


# ---------------------------------------------------------------------------- Nim
@st.composite
def _nim_inputs(draw: Any) -> dict[str, Any]:
    n = draw(st.integers(2, 4))
    heaps = draw(st.lists(st.integers(0, 4), min_size=n, max_size=n))
    heaps[draw(st.integers(0, n - 1))] = draw(st.integers(1, 4))
    return {"heaps": tuple(heaps), "where": draw(two_places(n))}


@theorem(
    id="nim-inputs-refused",
    title="Nim and the nim-sum refuse heaps that are not nonnegative ints, and bad states",
    statement=r"""
A Nim position is a nonempty tuple of heaps $h_i \in \{0, 1, \dots\}$, a state a pair
(heaps, player to move) with as many heaps, each at most the largest initial heap $m$,
and a player 0 or 1. Given no heaps, a list, or heaps $-1$, True or $2.0$ (two of them),
`Nim` raises `ValueError` naming `heaps`; its `to_play` given a state that is not such a
pair (a list of heaps, one entry or three, a heap fewer or more, a heap $-1$, $m + 1$ or
$1.0$, a player 2) names `state`; its `next_state` given a float or an illegal move names
`action`; its `outcome` given a player in $\{2, 3, -1, 1.0, \text{True}\}$ names
`player`, and a state that is not terminal names `state`. `nim_sum` given heaps of 0 or
2 dimensions, negative, or floats names `heaps`.
""",
    source=SOURCE + "; Bouton (1901)",
    uses=("Nim", "nim_sum"),
    strategy=_nim_inputs(),
    chapter="contracts",
)
def check_nim_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    heaps, (i, j) = ex["heaps"], ex["where"]
    n, m = len(heaps), max(heaps)

    def planted(value: Any) -> tuple[Any, ...]:
        h: list[Any] = list(heaps)
        h[i] = h[j] = value
        return tuple(h)

    for bad, what in [
        ((), "no heaps"),
        (list(heaps), "a list of heaps"),
        (planted(-1), f"heaps {planted(-1)}"),
        (planted(True), f"heaps {planted(True)}"),
        (planted(2.0), f"heaps {planted(2.0)}"),
    ]:
        refuses(impl, "Nim", bad, what=what, naming=("heaps",))

    nim = impl.Nim(heaps)
    g = nim
    state = nim.initial_state()
    for bad_state, what in [
        ((list(heaps), 0), "a state with a list of heaps"),
        ((heaps,), "a state of one entry"),
        ((heaps, 0, 0), "a state of three entries"),
        ((heaps[:-1], 0), f"a state of {n - 1} heaps"),
        (((*heaps, 0), 0), f"a state of {n + 1} heaps"),
        ((planted(-1), 0), f"a state with heaps {planted(-1)}"),
        ((planted(m + 1), 0), f"a state with heaps {planted(m + 1)}, m = {m}"),
        ((planted(1.0), 0), f"a state with heaps {planted(1.0)}"),
        ((heaps, 2), "a state with player 2"),
    ]:
        refuses(g, "to_play", bad_state, what=what, naming=("state",))
    ones = impl.Nim((1,) * n)
    two = (tuple(2 if x == i else 1 for x in range(n)), 0)
    what = f"the state {two} where the largest initial heap is 1"
    refuses(ones, "to_play", two, what=what, naming=("state",))
    legal = nim.legal_actions(state)
    for action in (float(legal[0]), max(legal) + 1, -1):
        what = f"the move {action!r}"
        refuses(g, "next_state", state, action, what=what, naming=("action",))
    empty = ((0,) * n, 1)
    for player in BAD_PLAYERS:
        what = f"player = {player!r}"
        refuses(g, "outcome", empty, player, what=what, naming=("player",))
    for player in (0, 1):
        accepts(g, "outcome", empty, player, what=f"player = {player}")
    refuses(g, "outcome", state, 0, what="a nonterminal state", naming=("state",))

    arrays: list[tuple[Any, str]] = [
        (np.int64(m), "a 0-d heap"),
        (np.array([heaps]), f"heaps of shape (1, {n})"),
        (np.array(planted(-1)), f"heaps {planted(-1)}"),
        (np.array(heaps, dtype=float), "float heaps"),
    ]
    for arr, what in arrays:
        refuses(impl, "nim_sum", arr, what=what, naming=("heaps",))
    accepts(impl, "nim_sum", list(heaps), what=f"heaps {list(heaps)}")


# ---------------------------------------------------------------------------- trees
#: Leaves that are not finite numbers, and an empty inner node.
BAD_LEAVES: tuple[Any, ...] = (None, float("nan"), float("inf"), "1", True, [])


@st.composite
def _tree_inputs(draw: Any) -> dict[str, Any]:
    k = draw(st.integers(2, 4))
    leaves = st.integers(-2, 2).map(float)
    tree = [draw(st.lists(leaves, min_size=1, max_size=3)) for _ in range(k)]
    return {
        "tree": tree,
        "where": draw(two_places(k)),
        "bad": draw(st.sampled_from(BAD_LEAVES)),
    }


@theorem(
    id="tree-game-inputs-refused",
    title="Game trees, negamax and the worst case refuse bad leaves, paths, windows and players",
    statement=r"""
A game tree is a nested list whose leaves are finite numbers and whose inner nodes have a
child at least; its states are paths (tuples of moves) from the root; it is played by 1
or 2 players. Given a tree whose subtrees $i < j$ hold a bad leaf (None, NaN, $\infty$, a
string, a bool, an empty list) at their first leaf, `TreeGame` raises `ValueError`
naming the first, as `tree[i][0]`; given $n \notin \{1, 2\}$ players it names
`n_players`. Its `to_play` given a list names `state`, and given a path off the tree
(past the last move, or through a leaf) names `state` or the path itself; `next_state`
given a float or an illegal move names `action`; `outcome` given a player outside
$\{0, \dots, n - 1\}$ names `player`, and a state that is not terminal `state`.
`negamax` given $\alpha \ge \beta$ names `alpha` and `beta`; `worst_case` given a player
outside $\{0, 1\}$ names `player` (even for a game whose `outcome` checks no player), a
policy that plays an illegal move `action`, replies that offer no move `replies`.
Players 0 and 1 of the default two-player tree are valid.
""",
    source=SOURCE + "; Knuth and Moore (1975)",
    uses=("TreeGame", "negamax", "worst_case"),
    strategy=_tree_inputs(),
    chapter="contracts",
)
def check_tree_game_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    tree, (i, j), bad = ex["tree"], ex["where"], ex["bad"]
    k = len(tree)
    broken = [list(sub) for sub in tree]
    broken[i][0] = broken[j][0] = bad
    what = f"a tree with the leaf {bad!r} at [{i}][0] and [{j}][0]"
    refuses(impl, "TreeGame", broken, what=what, naming=(f"tree[{i}][0]",))
    for n_players in (0, 3):
        what = f"n_players = {n_players}"
        refuses(impl, "TreeGame", tree, n_players, what=what, naming=("n_players",))

    game = impl.TreeGame(tree)
    g = game
    refuses(g, "to_play", [i], what="a list as a state", naming=("state",))
    for path in ((k,), (i, len(tree[i])), (i, 0, 0)):
        what = f"the path {path} off the tree"
        refuses(g, "to_play", path, what=what, naming=(("state", repr(path)),))
    for action in (float(i), k, -1):
        what = f"the move {action!r} at the root"
        refuses(g, "next_state", (), action, what=what, naming=("action",))
    leaf = (i, 0)
    for player in BAD_PLAYERS:
        what = f"player = {player!r}"
        refuses(g, "outcome", leaf, player, what=what, naming=("player",))
    for player in (0, 1):
        accepts(g, "outcome", leaf, player, what=f"player = {player}")
    refuses(g, "outcome", (), 0, what="the outcome at the root", naming=("state",))
    solo = impl.TreeGame(tree, 1)
    refuses(solo, "outcome", leaf, 1, what="player 1 of one", naming=("player",))

    for alpha, beta in ((0.5, 0.5), (1.0, -1.0)):
        what = f"the window alpha = {alpha}, beta = {beta}"
        refuses(
            impl, "negamax", game, (), alpha, beta, what=what, naming=("alpha", "beta")
        )
    accepts(impl, "negamax", game, (), -0.5, 0.5, what="the window (-0.5, 0.5)")

    def first_move(state: Any) -> int:
        return int(game.legal_actions(state)[0])

    lax = _LaxOutcome(game)
    for player in BAD_PLAYERS:
        for g_, where in (
            (game, ""),
            (lax, " of a game whose outcome checks no player"),
        ):
            what = f"player = {player!r}{where}"
            refuses(
                impl, "worst_case", g_, first_move, player, what=what,
                naming=("player",),
            )  # fmt: skip

    def illegal(state: Any) -> int:
        return len(game.legal_actions(state))

    what = "a policy that plays off the board"
    refuses(impl, "worst_case", game, illegal, 0, what=what, naming=("action",))

    def no_reply(state: Any) -> tuple[int, ...]:
        return ()

    what = "replies that offer no move"
    refuses(
        impl, "worst_case", game, first_move, 0, no_reply, what=what,
        naming=("replies",),
    )  # fmt: skip


class _LaxOutcome:
    """A two-player game that pays every player but 0 what it pays player 1: its outcome
    checks no player, so a player outside {0, 1} is for `worst_case` to refuse."""

    n_players = 2

    def __init__(self, game: Any) -> None:
        self.game = game

    def initial_state(self) -> Any:
        return self.game.initial_state()

    def to_play(self, state: Any) -> int:
        return int(self.game.to_play(state))

    def legal_actions(self, state: Any) -> tuple[int, ...]:
        return tuple(self.game.legal_actions(state))

    def next_state(self, state: Any, action: int) -> Any:
        return self.game.next_state(state, action)

    def is_terminal(self, state: Any) -> bool:
        return bool(self.game.is_terminal(state))

    def outcome(self, state: Any, player: Any) -> float:
        return float(self.game.outcome(state, 0 if player == 0 else 1))


# ---------------------------------------------------------------------------- MDPs
@st.composite
def _mdp_game_inputs(draw: Any) -> dict[str, Any]:
    S, A = draw(st.integers(2, 5)), draw(st.integers(1, 3))
    nxt = draw(hnp.arrays(np.int64, (S, A), elements=st.integers(0, S - 1)))
    R = draw(hnp.arrays(np.float64, (S, A), elements=st.floats(-1.0, 1.0)))
    return {
        "next": nxt,
        "R": R,
        "gamma": draw(st.floats(0.0, 1.0)),
        "where": draw(two_places(S * A)),
        "start": draw(st.integers(0, S - 1)),
        "horizon": draw(st.integers(1, 3)),
    }


@theorem(
    id="mdp-game-inputs-refused",
    title="MDPGame refuses a stochastic MDP, a bad start state or horizon, and bad players",
    statement=r"""
`MDPGame` plays a deterministic MDP, every $P_{sa}$ one-hot, from a start state
$s_0 \in \{0, \dots, S - 1\}$ (an int) for a horizon $H \in \{0, 1, \dots\}$, with one
player, 0. Given an MDP whose rows $P_{s a}$ and $P_{s' a'}$, $(s, a)$ before $(s', a')$,
are split between two states, it raises `ValueError` naming the first, as `P[s, a]`;
given $s_0 \in \{-1, S, S + 1, 1.0, \text{True}\}$ it names `start`; given
$H \in \{-1, -2, 2.0, \text{True}\}$ it names `horizon`. Its `next_state` given a move
$-1$, $A$ or a float names `action`; its `outcome` given a player $1$, $-1$ or $0.0$
names `player`, and a state that is not terminal names `state`. The edges
$s_0 \in \{0, S - 1\}$ and $H = 0$ are valid.
""",
    source=SOURCE + "; Puterman (1994), section 4.5",
    uses=("MDPGame",),
    strategy=_mdp_game_inputs(),
    chapter="contracts",
)
def check_mdp_game_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    nxt, R, gamma, (f, h) = ex["next"], ex["R"], ex["gamma"], ex["where"]
    S, A = nxt.shape
    P = np.zeros((S, A, S))
    P[np.arange(S)[:, None], np.arange(A)[None, :], nxt] = 1.0
    mdp = TabularMDP(P, R, gamma)
    split = P.copy()
    for flat in (f, h):
        s, a = divmod(flat, A)
        split[s, a] = 0.0
        split[s, a, [0, 1]] = 0.5
    s, a = divmod(f, A)
    what = f"an MDP with P[{s}, {a}] split between states 0 and 1"
    refuses(
        impl, "MDPGame", TabularMDP(split, R, gamma), 0, 1, what=what,
        naming=(f"P[{s}, {a}]",),
    )  # fmt: skip
    start, H = ex["start"], ex["horizon"]
    for bad in (-1, S, S + 1, 1.0, True):
        what = f"start = {bad!r} for S = {S}"
        refuses(impl, "MDPGame", mdp, bad, H, what=what, naming=("start",))
    for bad in (-1, -2, 2.0, True):
        what = f"horizon = {bad!r}"
        refuses(impl, "MDPGame", mdp, start, bad, what=what, naming=("horizon",))
    for s0 in (0, S - 1):
        accepts(impl, "MDPGame", mdp, s0, H, what=f"start = {s0}")
    accepts(impl, "MDPGame", mdp, start, 0, what="horizon = 0")

    game = impl.MDPGame(mdp, start, H)
    g = game
    state = game.initial_state()
    for action in (-1, A, 0.0):
        what = f"the move {action!r} for A = {A}"
        refuses(g, "next_state", state, action, what=what, naming=("action",))
    end = impl.MDPGame(mdp, start, 0).initial_state()
    for player in (1, -1, 0.0):
        what = f"player = {player!r} of one"
        refuses(g, "outcome", end, player, what=what, naming=("player",))
    accepts(g, "outcome", end, 0, what="player 0")
    refuses(g, "outcome", state, 0, what="a nonterminal state", naming=("state",))
