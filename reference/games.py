"""Small deterministic games for tree search, and their exact solutions.

A game here is an object with six methods (the :class:`Game` protocol): ``initial_state()``,
``to_play(state)`` (the player to move, 0 or 1; always 0 in a one-player game),
``legal_actions(state)`` (a tuple of ints in increasing order, empty exactly at a terminal
state), ``next_state(state, action)``, ``is_terminal(state)`` and ``outcome(state, player)``
(the payoff to ``player`` at a terminal state). States are hashable and immutable, so they
key transposition tables and search trees. Two-player games are zero-sum:
``outcome(s, 1) == -outcome(s, 0)``.

The games: :class:`TicTacToe`, :class:`ConnectFour` on a small board, :class:`Nim` (normal
play: whoever takes the last object wins), :class:`TreeGame` (an explicit game tree, the
random trees of the checks), and :class:`MDPGame` (a deterministic :class:`TabularMDP` as a
one-player game over a finite horizon).

The exact oracles: :func:`negamax` (alpha-beta with a transposition table; Knuth and Moore
1975, Russell & Norvig 2020 section 5.2-5.3), :func:`optimal_actions` (every move that keeps
the game value), and Nim's Sprague-Grundy value :func:`nim_sum` with :func:`grundy`
(Bouton 1901; Berlekamp, Conway and Guy 2001, chapter 2).
"""

from __future__ import annotations

import math
from collections.abc import Hashable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from .mdp import TabularMDP

__all__ = [
    "Game",
    "TicTacToe",
    "ConnectFour",
    "Nim",
    "TreeGame",
    "MDPGame",
    "negamax",
    "optimal_actions",
    "reachable_states",
    "worst_case",
    "worst_cases",
    "nim_sum",
    "grundy",
]

State = Any


class Game(Protocol):
    """The interface every game here implements (see the module docstring)."""

    n_players: int

    def initial_state(self) -> State: ...

    def to_play(self, state: State) -> int: ...

    def legal_actions(self, state: State) -> tuple[int, ...]: ...

    def next_state(self, state: State, action: int) -> State: ...

    def is_terminal(self, state: State) -> bool: ...

    def outcome(self, state: State, player: int) -> float: ...


def _check_action(game: Any, state: State, action: Any) -> int:
    if isinstance(action, bool) or not isinstance(action, (int, np.integer)):
        raise ValueError(f"an action is an int, got {action!r}")
    if int(action) not in game.legal_actions(state):
        raise ValueError(
            f"action {action!r} is not legal in state {state!r}: legal {game.legal_actions(state)}"
        )
    return int(action)


def _check_player(player: Any, n_players: int) -> int:
    if (
        isinstance(player, bool)
        or not isinstance(player, (int, np.integer))
        or not 0 <= player < n_players
    ):
        raise ValueError(f"player must be an int in 0..{n_players - 1}, got {player!r}")
    return int(player)


# ---------------------------------------------------------------------------- boards
@dataclass(frozen=True)
class _Board:
    """An m x n board where two players alternately drop (or place) stones; k in a row wins.

    A state is a tuple of rows*cols cells, row-major with row 0 at the top: 0 empty, 1 the
    first player's stone (X), 2 the second's (O). Player 0 moves when the stones are even.
    """

    rows: int
    cols: int
    k: int
    n_players: int = field(default=2, init=False)

    def __post_init__(self) -> None:
        for name in ("rows", "cols", "k"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"{name} must be a positive int, got {v!r}")
        if self.k > max(self.rows, self.cols):
            raise ValueError(
                f"k = {self.k} in a row cannot fit on a {self.rows} x {self.cols} board"
            )
        lines = []
        for r in range(self.rows):
            for c in range(self.cols):
                for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
                    end_r, end_c = r + (self.k - 1) * dr, c + (self.k - 1) * dc
                    if 0 <= end_r < self.rows and 0 <= end_c < self.cols:
                        lines.append(
                            tuple(
                                (r + i * dr) * self.cols + c + i * dc
                                for i in range(self.k)
                            )
                        )
        object.__setattr__(self, "_lines", tuple(lines))
        object.__setattr__(self, "_cache", {})

    def initial_state(self) -> tuple[int, ...]:
        return (0,) * (self.rows * self.cols)

    def _validate(self, state: Any) -> tuple[int, ...]:
        if type(state) is not tuple or len(state) != self.rows * self.cols:
            raise ValueError(
                f"a state is a tuple of {self.rows * self.cols} cells in {{0, 1, 2}}, got {state!r}"
            )
        return state

    def to_play(self, state: State) -> int:
        s = self._validate(state)
        return 0 if s.count(1) == s.count(2) else 1

    def winner(self, state: State) -> int | None:
        """The player with k in a row (0 or 1), or None (memoized per board)."""
        cache: dict[tuple[int, ...], int | None] = self._cache  # type: ignore[attr-defined]
        if state in cache:
            return cache[state]
        s = self._validate(state)
        if any(x not in (0, 1, 2) for x in s):
            raise ValueError(
                f"a state is a tuple of cells in {{0, 1, 2}}, got {state!r}"
            )
        w = None
        for line in self._lines:  # type: ignore[attr-defined]
            first = s[line[0]]
            if first and all(s[i] == first for i in line):
                w = first - 1
                break
        if len(cache) > 2**18:
            cache.clear()
        cache[state] = w
        return w

    def is_terminal(self, state: State) -> bool:
        return self.winner(state) is not None or 0 not in state

    def outcome(self, state: State, player: int) -> float:
        """+1 to the player with k in a row, -1 to the other, 0 to both in a full-board draw."""
        p = _check_player(player, 2)
        if not self.is_terminal(state):
            raise ValueError(f"outcome of a state that is not terminal: {state!r}")
        w = self.winner(state)
        return 0.0 if w is None else (1.0 if w == p else -1.0)

    def render(self, state: State) -> str:
        s = self._validate(state)
        return "\n".join(
            "".join(".XO"[s[r * self.cols + c]] for c in range(self.cols))
            for r in range(self.rows)
        )


@dataclass(frozen=True)
class TicTacToe(_Board):
    """Tic-tac-toe: 3 x 3, three in a row wins; an action is a cell 0..8 (row-major).

    Its value under perfect play is a draw (Russell & Norvig 2020, section 5.2; checked by
    ``negamax-is-exact``).
    """

    rows: int = 3
    cols: int = 3
    k: int = 3

    def legal_actions(self, state: State) -> tuple[int, ...]:
        if self.is_terminal(state):
            return ()
        return tuple(i for i, x in enumerate(state) if x == 0)

    def next_state(self, state: State, action: int) -> tuple[int, ...]:
        a = _check_action(self, state, action)
        s = list(state)
        s[a] = 1 + self.to_play(state)
        return tuple(s)


@dataclass(frozen=True)
class ConnectFour(_Board):
    """Connect Four on a small board (default 4 x 4, four in a row): an action is a column,
    and the stone falls to the lowest empty cell of that column.

    The standard board is 6 x 7; on the 4 x 4 board perfect play draws (Tromp, "John's
    Connect Four Playground", table of solved board sizes), small enough that
    :func:`negamax` solves it in seconds.
    """

    rows: int = 4
    cols: int = 4
    k: int = 4

    def legal_actions(self, state: State) -> tuple[int, ...]:
        if self.is_terminal(state):
            return ()
        return tuple(c for c in range(self.cols) if state[c] == 0)

    def next_state(self, state: State, action: int) -> tuple[int, ...]:
        c = _check_action(self, state, action)
        r = max(r for r in range(self.rows) if state[r * self.cols + c] == 0)
        s = list(state)
        s[r * self.cols + c] = 1 + self.to_play(state)
        return tuple(s)


# ---------------------------------------------------------------------------- Nim
@dataclass(frozen=True)
class Nim:
    """Nim under normal play: take any positive number of objects from one heap; whoever
    takes the last object wins (the player to move at the empty position has lost).

    A state is (heaps, player to move). An action takes ``k`` objects from heap ``i`` and is
    encoded as ``i * m + (k - 1)``, with ``m`` the largest initial heap. The first player
    wins exactly when the xor of the heaps (:func:`nim_sum`) is nonzero (Bouton 1901).
    """

    heaps: tuple[int, ...]
    n_players: int = field(default=2, init=False)

    def __post_init__(self) -> None:
        h = self.heaps
        if (
            not isinstance(h, tuple)
            or not h
            or any(isinstance(x, bool) or not isinstance(x, int) or x < 0 for x in h)
        ):
            raise ValueError(
                f"heaps must be a nonempty tuple of nonnegative ints, got {h!r}"
            )

    @property
    def _m(self) -> int:
        return max(1, max(self.heaps))

    def initial_state(self) -> tuple[tuple[int, ...], int]:
        return (self.heaps, 0)

    def _validate(self, state: Any) -> tuple[tuple[int, ...], int]:
        ok = (
            isinstance(state, tuple)
            and len(state) == 2
            and isinstance(state[0], tuple)
            and len(state[0]) == len(self.heaps)
            and all(isinstance(x, int) and 0 <= x <= self._m for x in state[0])
            and state[1] in (0, 1)
        )
        if not ok:
            raise ValueError(
                f"a Nim state is (heaps, player) with {len(self.heaps)} heaps, got {state!r}"
            )
        return state

    def to_play(self, state: State) -> int:
        return self._validate(state)[1]

    def legal_actions(self, state: State) -> tuple[int, ...]:
        heaps, _ = self._validate(state)
        return tuple(
            i * self._m + k - 1 for i, h in enumerate(heaps) for k in range(1, h + 1)
        )

    def next_state(self, state: State, action: int) -> tuple[tuple[int, ...], int]:
        a = _check_action(self, state, action)
        heaps, player = state
        i, k = divmod(a, self._m)
        new = list(heaps)
        new[i] -= k + 1
        return (tuple(new), 1 - player)

    def is_terminal(self, state: State) -> bool:
        return not any(self._validate(state)[0])

    def outcome(self, state: State, player: int) -> float:
        """-1 to the player to move at the empty position (the other took the last object)."""
        p = _check_player(player, 2)
        if not self.is_terminal(state):
            raise ValueError(f"outcome of a state that is not terminal: {state!r}")
        return -1.0 if p == state[1] else 1.0


def nim_sum(heaps: Any) -> int:
    """h_1 xor h_2 xor ... xor h_n: the Sprague-Grundy value of a Nim position.

    Bouton (1901): the player to move wins exactly when it is nonzero, and a winning move
    makes it zero. ``heaps`` is a sequence of nonnegative ints.
    """
    h = np.asarray(heaps)
    if h.ndim != 1 or not np.issubdtype(h.dtype, np.integer) or np.any(h < 0):
        raise ValueError(
            f"heaps must be a 1-d sequence of nonnegative ints, got {heaps!r}"
        )
    return int(np.bitwise_xor.reduce(h, initial=0))


def grundy(game: Any, state: State, table: dict[Hashable, int] | None = None) -> int:
    """The Sprague-Grundy number of ``state`` in an impartial game under normal play:
    g(s) = mex {g(s') : s' a successor of s}, and g = 0 at a terminal state.

    Sprague (1935), Grundy (1939); Berlekamp, Conway and Guy (2001), chapter 2. The player
    to move wins exactly when g(s) != 0. The key of ``table`` ignores who is to move (the
    game is impartial), so for :class:`Nim` it is the heaps alone.
    """
    table = {} if table is None else table
    key = state[0] if isinstance(game, Nim) else state
    if key in table:
        return table[key]
    seen = {
        grundy(game, game.next_state(state, a), table)
        for a in game.legal_actions(state)
    }
    g = next(i for i in range(len(seen) + 1) if i not in seen)
    table[key] = g
    return g


# ---------------------------------------------------------------------------- explicit trees
def _tree_at(tree: Any, path: tuple[int, ...]) -> Any:
    node = tree
    for a in path:
        node = node[a]
    return node


def _validate_tree(tree: Any, where: str = "tree") -> None:
    if isinstance(tree, (list, tuple)):
        if not tree:
            raise ValueError(
                f"{where} is an empty list: an inner node needs at least one child"
            )
        for i, sub in enumerate(tree):
            _validate_tree(sub, f"{where}[{i}]")
    elif (
        isinstance(tree, bool)
        or not isinstance(tree, (int, float))
        or not math.isfinite(tree)
    ):
        raise ValueError(
            f"{where} must be a list of subtrees or a finite number (a leaf), got {tree!r}"
        )


@dataclass(frozen=True)
class TreeGame:
    """An explicit game tree: nested lists whose leaves are the payoffs to player 0.

    ``[[1, 0], [0.5]]``: the root has two moves; after move 0 the opponent chooses between
    payoffs 1 and 0, after move 1 the game ends with 0.5 after one forced move. A state is
    the path of actions from the root. With ``n_players = 2`` the players alternate
    (player 0 at the root) and the game is zero-sum: player 1's payoff is minus the leaf;
    with ``n_players = 1`` player 0 makes every move.
    """

    tree: Any
    n_players: int = 2

    def __post_init__(self) -> None:
        _validate_tree(self.tree)
        if self.n_players not in (1, 2):
            raise ValueError(f"n_players must be 1 or 2, got {self.n_players!r}")

    def initial_state(self) -> tuple[int, ...]:
        return ()

    def _node(self, state: Any) -> Any:
        if not isinstance(state, tuple):
            raise ValueError(f"a TreeGame state is a tuple of actions, got {state!r}")
        try:
            return _tree_at(self.tree, state)
        except (IndexError, TypeError):
            raise ValueError(f"{state!r} is not a path in the tree") from None

    def to_play(self, state: State) -> int:
        self._node(state)
        return len(state) % 2 if self.n_players == 2 else 0

    def legal_actions(self, state: State) -> tuple[int, ...]:
        node = self._node(state)
        return tuple(range(len(node))) if isinstance(node, (list, tuple)) else ()

    def next_state(self, state: State, action: int) -> tuple[int, ...]:
        return (*state, _check_action(self, state, action))

    def is_terminal(self, state: State) -> bool:
        return not isinstance(self._node(state), (list, tuple))

    def outcome(self, state: State, player: int) -> float:
        p = _check_player(player, self.n_players)
        if not self.is_terminal(state):
            raise ValueError(f"outcome of a state that is not terminal: {state!r}")
        v = float(self._node(state))
        return v if p == 0 else -v


# ---------------------------------------------------------------------------- MDPs
@dataclass(frozen=True)
class MDPGame:
    """A deterministic :class:`TabularMDP` as a one-player game over ``horizon`` steps.

    A state is (s, steps left, discounted return so far, discount so far); action a moves to
    the s' with P_sa(s') = 1 and adds gamma^t R(s, a). The payoff at the end is the
    discounted return sum_{t < H} gamma^t R(s_t, a_t), so the game value from s0 is the
    H-step optimal value V_H(s0) of backward induction (Puterman 1994, section 4.5), which
    approaches V*(s0) within gamma^H max|R| / (1 - gamma). Every P[s, a] must be one-hot.
    """

    mdp: TabularMDP
    start: int
    horizon: int
    n_players: int = field(default=1, init=False)

    def __post_init__(self) -> None:
        dense = self.mdp.dense_P()
        nxt = np.argmax(dense, axis=2)
        if not np.all(np.take_along_axis(dense, nxt[..., None], axis=2)[..., 0] == 1.0):
            s, a = np.argwhere(
                np.take_along_axis(dense, nxt[..., None], axis=2)[..., 0] != 1.0
            )[0]
            raise ValueError(
                f"MDPGame needs a deterministic MDP; P[{s}, {a}] is not one-hot"
            )
        if isinstance(self.start, bool) or not isinstance(
            self.start, (int, np.integer)
        ):
            raise ValueError(f"start must be a state index, got {self.start!r}")
        if not 0 <= self.start < self.mdp.n_states:
            raise ValueError(
                f"start must be in 0..{self.mdp.n_states - 1}, got {self.start}"
            )
        if (
            isinstance(self.horizon, bool)
            or not isinstance(self.horizon, int)
            or self.horizon < 0
        ):
            raise ValueError(f"horizon must be a nonnegative int, got {self.horizon!r}")
        object.__setattr__(self, "_next", nxt)

    def initial_state(self) -> tuple[int, int, float, float]:
        return (int(self.start), self.horizon, 0.0, 1.0)

    def to_play(self, state: State) -> int:
        return 0

    def legal_actions(self, state: State) -> tuple[int, ...]:
        return () if state[1] == 0 else tuple(range(self.mdp.n_actions))

    def next_state(self, state: State, action: int) -> tuple[int, int, float, float]:
        a = _check_action(self, state, action)
        s, left, g, discount = state
        return (
            int(self._next[s, a]),  # type: ignore[attr-defined]
            left - 1,
            g + discount * float(self.mdp.R[s, a]),
            discount * self.mdp.gamma,
        )

    def is_terminal(self, state: State) -> bool:
        return state[1] == 0

    def outcome(self, state: State, player: int) -> float:
        _check_player(player, 1)
        if not self.is_terminal(state):
            raise ValueError(f"outcome of a state that is not terminal: {state!r}")
        return float(state[2])


# ---------------------------------------------------------------------------- exact search
_EXACT, _LOWER, _UPPER = 0, 1, 2


def negamax(
    game: Any,
    state: State,
    alpha: float = -math.inf,
    beta: float = math.inf,
    table: dict[Hashable, tuple[float, int]] | None = None,
) -> float:
    """The game value of ``state`` for the player to move, by alpha-beta negamax.

    v(s) = outcome(s, to_play(s)) at a terminal state, else max_a sigma(s, a) v(s_a) with
    sigma = -1 when the player to move changes and +1 when it does not (one-player games).
    Alpha-beta (Knuth and Moore 1975; Russell & Norvig 2020, Figure 5.7) skips moves that
    cannot change the result: the returned v is exact when alpha < v < beta, an upper bound
    on the true value when v <= alpha, a lower bound when v >= beta. ``table`` is a
    transposition table, state -> (value, EXACT / LOWER / UPPER bound), shared across calls
    on the same game. Checked against plain minimax by ``negamax-is-exact``. The window
    must not be empty (alpha < beta): on an empty one a cut-off after the first move would
    store a bound that is neither, and corrupt the table for later calls.
    """
    if not alpha < beta:
        raise ValueError(
            f"negamax needs alpha < beta, got alpha = {alpha}, beta = {beta}"
        )
    table = {} if table is None else table
    alpha0 = alpha
    hit = table.get(state)
    if hit is not None:
        v, flag = hit
        if (
            flag == _EXACT
            or (flag == _LOWER and v >= beta)
            or (flag == _UPPER and v <= alpha)
        ):
            return v
        if flag == _LOWER:
            alpha = max(alpha, v)
        elif flag == _UPPER:
            beta = min(beta, v)
    player = game.to_play(state)
    if game.is_terminal(state):
        v = float(game.outcome(state, player))
        table[state] = (v, _EXACT)
        return v
    best = -math.inf
    for a in game.legal_actions(state):
        child = game.next_state(state, a)
        if game.to_play(child) == player:  # one-player games: no change of sign
            v = negamax(game, child, alpha, beta, table)
        else:
            v = -negamax(game, child, -beta, -alpha, table)
        best = max(best, v)
        alpha = max(alpha, v)
        if alpha >= beta:
            break
    flag = _UPPER if best <= alpha0 else (_LOWER if best >= beta else _EXACT)
    table[state] = (best, flag)
    return best


def _child_value(
    game: Any, state: State, action: int, table: dict[Hashable, tuple[float, int]]
) -> float:
    """The exact value of move ``action`` for the player to move at ``state``."""
    child = game.next_state(state, action)
    v = negamax(game, child, table=table)
    return v if game.to_play(child) == game.to_play(state) else -v


def optimal_actions(
    game: Any,
    state: State,
    table: dict[Hashable, tuple[float, int]] | None = None,
    tol: float = 1e-9,
) -> tuple[int, ...]:
    """Every legal move whose exact value is within ``tol`` of the game value, in order.

    The set a search is judged against: any of these moves is minimax-optimal (ties count).
    Empty at a terminal state.
    """
    table = {} if table is None else table
    values = {a: _child_value(game, state, a, table) for a in game.legal_actions(state)}
    if not values:
        return ()
    best = max(values.values())
    return tuple(a for a, v in values.items() if v >= best - tol)


# ---------------------------------------------------------------------------- judging a player
def reachable_states(game: Any) -> list[State]:
    """Every state reachable from ``game.initial_state()``, terminal ones included, in
    breadth-first order (tic-tac-toe: 5478)."""
    start = game.initial_state()
    seen, frontier = {start}, [start]
    order = [start]
    while frontier:
        nxt = []
        for s in frontier:
            for a in game.legal_actions(s):
                c = game.next_state(s, a)
                if c not in seen:
                    seen.add(c)
                    nxt.append(c)
        order += nxt
        frontier = nxt
    return order


def worst_case(
    game: Any,
    policy: Any,
    player: int,
    replies: Any = None,
) -> tuple[float, int]:
    """The lowest payoff a deterministic ``policy`` (state -> move) gets as ``player``
    from the initial state, over every game the opponent can make it play; and the
    number of those games.

    The opponent may answer with any move of ``replies(state)`` (default: every legal
    move, so the minimum is over all opponents, a uniformly random one included; pass
    ``lambda s: optimal_actions(game, s, table)`` for every perfect opponent). Each
    position is solved once (its minimum and its count of games are memoized), so this
    costs one call of ``policy`` per distinct position where it is to move.
    """
    p = _check_player(player, 2)
    replies = game.legal_actions if replies is None else replies
    memo: dict[Hashable, tuple[float, int]] = {}

    def solve(s: State) -> tuple[float, int]:
        hit = memo.get(s)
        if hit is not None:
            return hit
        if game.is_terminal(s):
            out = (float(game.outcome(s, p)), 1)
        elif game.to_play(s) == p:
            out = solve(game.next_state(s, _check_action(game, s, policy(s))))
        else:
            moves = tuple(replies(s))
            if not moves:
                raise ValueError(f"replies({s!r}) offers the opponent no move")
            below = [solve(game.next_state(s, a)) for a in moves]
            out = (min(v for v, _ in below), sum(n for _, n in below))
        memo[s] = out
        return out

    return solve(game.initial_state())


def worst_cases(game: Any, policy: Any) -> dict[tuple[int, str], tuple[float, int]]:
    """:func:`worst_case` of ``policy`` as each player of a two-player game, against every
    opponent (``"any"``: every legal reply) and every perfect one (``"perfect"``: every
    optimal reply, by :func:`optimal_actions` with one transposition table), keyed
    (player, "any" or "perfect"), player 0's first."""
    table: dict[Hashable, tuple[float, int]] = {}
    perfect = {"any": None, "perfect": lambda s: optimal_actions(game, s, table)}
    return {
        (player, who): worst_case(game, policy, player, replies)
        for player in (0, 1)
        for who, replies in perfect.items()
    }
