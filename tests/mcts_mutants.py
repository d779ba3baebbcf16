"""Buggy versions of the tree-search functions, shared by the tests that plant them.

Each is the reference with one realistic mistake (the grader's list of MCTS bugs among
them): the wrong logarithm in UCB1, a division by zero on unvisited children, PUCT without
the 1 + N(s, a), the same sign backed up for both players, the wrong root move, and
mistakes in exact search and in the game rules.
"""

from __future__ import annotations

import copy
import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any
from unittest import mock

import numpy as np
from mutant_harness import edited

import reference as ref
import reference.mcts
from reference.mcts import SQRT2, Node


# ---------------------------------------------------------------- scores and backups
def ucb1_log_child(q: float, n_parent: int, n_child: int, c: float = SQRT2) -> float:
    """BUG: ln N(s, a) instead of ln N(s)."""
    if n_child == 0:
        return math.inf
    return q + c * math.sqrt(math.log(n_child) / n_child)


def ucb1_divides_by_zero(
    q: float, n_parent: int, n_child: int, c: float = SQRT2
) -> float:
    """BUG: no special case for an unvisited child: division by zero."""
    return q + c * math.sqrt(math.log(n_parent) / n_child)


def puct_without_one(
    q: float, prior: float, n_parent: int, n_child: int, c: float = 1.25
) -> float:
    """BUG: c P sqrt(N(s)) / N(s, a), the 1 + forgotten (division by zero when unvisited)."""
    return q + c * prior * math.sqrt(n_parent) / n_child


def backup_same_sign(
    q: Sequence[float], n: Sequence[int], movers: Sequence[int], g: float
) -> Any:
    """BUG: the same return backed up for both players, G_i = g whoever chose edge i."""
    return [qi + (g - qi) / (ni + 1) for qi, ni in zip(q, n, strict=True)], [
        ni + 1 for ni in n
    ]


# ---------------------------------------------------------------- searches with one bug
def _search_with(search: str, **replaced: Callable[..., Any]) -> Callable[..., Node]:
    """The reference search ``search`` of reference/mcts.py with the functions it calls by name
    (``ucb1_score``, ``puct_score``, ``mcts_backup``) replaced for the length of each call."""
    reference_search = getattr(reference.mcts, search)

    @functools.wraps(reference_search)
    def mutant(*args: Any, **kwargs: Any) -> Node:
        with mock.patch.multiple(reference.mcts, **replaced):
            return reference_search(*args, **kwargs)

    return mutant


uct_log_child = _search_with("uct_search", ucb1_score=ucb1_log_child)
uct_log_child.__doc__ = "BUG: UCB1 with ln N(s, a) instead of ln N(s)."
uct_same_sign = _search_with("uct_search", mcts_backup=backup_same_sign)
uct_same_sign.__doc__ = "BUG: the same return backed up for both players."
puct_same_sign = _search_with("puct_search", mcts_backup=backup_same_sign)
puct_same_sign.__doc__ = "BUG: the same value backed up for both players."
puct_no_one = _search_with("puct_search", puct_score=puct_without_one)
puct_no_one.__doc__ = (
    "BUG: PUCT without the 1 + N(s, a): division by zero on unvisited children."
)


# ---------------------------------------------------------------- the root move
def best_action_least_visited(
    root: Node, rng: np.random.Generator, rule: str = "visits"
) -> int:
    """BUG: argmin for argmax, the least visited child."""
    actions, N, _ = ref.root_statistics(root)
    return actions[int(np.argmin(N))]


def best_action_by_value(
    root: Node, rng: np.random.Generator, rule: str = "visits"
) -> int:
    """BUG: the highest-valued child although the switch says visits."""
    return ref.best_action(root, rng, rule="value")


# ---------------------------------------------------------------- exact search and rules
def negamax_bounds_as_exact(
    game: Any,
    state: Any,
    alpha: float = -math.inf,
    beta: float = math.inf,
    table: dict | None = None,
) -> float:
    """BUG: the transposition table stores a cut-off bound as if it were the exact value."""
    table = {} if table is None else table
    if state in table:
        return table[state]
    player = game.to_play(state)
    if game.is_terminal(state):
        table[state] = float(game.outcome(state, player))
        return table[state]
    best = -math.inf
    for a in game.legal_actions(state):
        child = game.next_state(state, a)
        if game.to_play(child) == player:
            v = negamax_bounds_as_exact(game, child, alpha, beta, table)
        else:
            v = -negamax_bounds_as_exact(game, child, -beta, -alpha, table)
        best, alpha = max(best, v), max(alpha, v)
        if alpha >= beta:
            break
    table[state] = best
    return best


def negamax_no_negation(
    game: Any,
    state: Any,
    alpha: float = -math.inf,
    beta: float = math.inf,
    table: dict | None = None,
) -> float:
    """BUG: no change of sign between the players: the opponent's value taken as the mover's."""
    table = {} if table is None else table
    if state not in table:
        if game.is_terminal(state):
            table[state] = float(game.outcome(state, game.to_play(state)))
        else:
            kids = [game.next_state(state, a) for a in game.legal_actions(state)]
            table[state] = max(negamax_no_negation(game, s, table=table) for s in kids)
    return table[state]


def optimal_actions_first_only(
    game: Any, state: Any, table: dict | None = None, tol: float = 1e-9
) -> tuple:
    """BUG: only the first optimal move, ties lost."""
    return ref.optimal_actions(game, state, table, tol)[:1]


@dataclass(frozen=True)
class TicTacToeNoDiagonals(ref.TicTacToe):
    """BUG: three in a row on a diagonal does not win."""

    def __post_init__(self) -> None:
        super().__post_init__()
        # type: ignore[attr-defined]
        lines = tuple(
            line for line in self._lines if line not in ((0, 4, 8), (2, 4, 6))
        )
        object.__setattr__(self, "_lines", lines)


@dataclass(frozen=True)
class TicTacToeNoAntiDiagonal(ref.TicTacToe):
    """BUG: the direction (1, -1) mistyped, so the anti-diagonal 2-4-6 never wins."""

    def __post_init__(self) -> None:
        super().__post_init__()
        lines = tuple(line for line in self._lines if line != (2, 4, 6))  # type: ignore[attr-defined]
        object.__setattr__(self, "_lines", lines)


# ---------------------------------------------------------------- impartial games
def nim_sum_or(heaps: Any) -> int:
    """BUG: | for xor, the bitwise or of the heaps."""
    return int(np.bitwise_or.reduce(np.asarray(heaps, dtype=np.int64), initial=0))


#: BUG: the mex searched from 1, so a position whose successors all have g > 0 gets the
#: smallest missing positive value (and a terminal position g = 1).
grundy_mex_from_one = edited(
    ref.grundy, "range(len(seen) + 1)", "range(1, len(seen) + 2)"
)
#: BUG: max {g(s')} + 1 for the mex, which skips the gaps below the maximum.
grundy_max_plus_one = edited(
    ref.grundy,
    "g = next(i for i in range(len(seen) + 1) if i not in seen)",
    "g = max(seen, default=-1) + 1",
)


@dataclass(frozen=True)
class NimTakesOneLess(ref.Nim):
    """BUG: action i m + (j - 1) decoded as taking j - 1 objects, one less than it says
    (the first action of each heap takes nothing)."""

    def next_state(self, state: Any, action: int) -> tuple[tuple[int, ...], int]:
        heaps, player = super().next_state(state, action)
        i = action // self._m
        return (heaps[:i] + (heaps[i] + 1,) + heaps[i + 1 :], player)


@dataclass(frozen=True)
class ConnectFourNoAntiDiagonal(ref.ConnectFour):
    """BUG: the direction (1, -1) left out, so four on an anti-diagonal never wins."""

    def __post_init__(self) -> None:
        super().__post_init__()
        lines = tuple(
            line
            for line in self._lines  # type: ignore[attr-defined]
            if line[1] - line[0] != self.cols - 1
        )
        object.__setattr__(self, "_lines", lines)


@dataclass(frozen=True)
class ConnectFourStoneOnTop(ref.ConnectFour):
    """BUG: min for max, the stone lands in the highest empty cell of the column (row 0 is
    the top), not the lowest."""

    def next_state(self, state: Any, action: int) -> tuple[int, ...]:
        c = ref.games._check_action(self, state, action)
        r = min(r for r in range(self.rows) if state[r * self.cols + c] == 0)
        s = list(state)
        s[r * self.cols + c] = 1 + self.to_play(state)
        return tuple(s)


# ---------------------------------------------------------------- AlphaZero's helpers
def visit_policy_power_tau(counts: Any, temperature: float) -> np.ndarray:
    """BUG: N^tau for N^(1/tau)."""
    n = np.asarray(counts, dtype=float)
    if temperature == 0:
        best = n == n.max()
        return best / best.sum()
    w = (n / n.max()) ** temperature
    return w / w.sum()


def visit_policy_first_argmax(counts: Any, temperature: float) -> np.ndarray:
    """BUG: at tau = 0 all the probability on the first most visited move, ties lost."""
    if temperature == 0:
        n = np.asarray(counts, dtype=float)
        return np.eye(n.size)[int(np.argmax(n))]
    return ref.visit_policy(counts, temperature)


def visit_policy_overflows(counts: Any, temperature: float) -> np.ndarray:
    """BUG: N^(1/tau) without dividing by max N first: inf / inf = nan at small tau."""
    n = np.asarray(counts, dtype=float)
    if temperature == 0:
        return ref.visit_policy(counts, 0.0)
    with np.errstate(over="ignore", invalid="ignore"):
        w = n ** (1.0 / temperature)
        return w / w.sum()


def dirichlet_noise_swapped(
    priors: Any, alpha: float, epsilon: float, rng: np.random.Generator
) -> np.ndarray:
    """BUG: epsilon and 1 - epsilon swapped, epsilon P + (1 - epsilon) eta."""
    p = np.asarray(priors, dtype=float)
    return epsilon * p + (1.0 - epsilon) * rng.dirichlet(np.full(p.size, float(alpha)))


def dirichlet_noise_alpha_ignored(
    priors: Any, alpha: float, epsilon: float, rng: np.random.Generator
) -> np.ndarray:
    """BUG: eta ~ Dirichlet(1, ..., 1), uniform on the simplex whatever alpha is."""
    return ref.dirichlet_noise(priors, 1.0, epsilon, rng)


def dirichlet_noise_unnormalized(
    priors: Any, alpha: float, epsilon: float, rng: np.random.Generator
) -> np.ndarray:
    """BUG: eta the Gamma(alpha) draws themselves, not divided by their sum."""
    p = np.asarray(priors, dtype=float)
    return (1.0 - epsilon) * p + epsilon * rng.gamma(float(alpha), size=p.size)


# ---------------------------------------------------------------- tree reuse
def advance_fresh(root: Any, action: int) -> Any:
    """BUG: the subtree below the move returned with its statistics reset."""
    child = root.children.get(action)
    if child is None:
        return None
    fresh = copy.copy(child)
    fresh.N, fresh.Q, fresh.children = 0, 0.0, {}
    return fresh


def advance_wrong_child(root: Any, action: int) -> Any:
    """BUG: the child of another move (the next expanded one) is returned."""
    moves = sorted(root.children)
    if action not in root.children:
        return None
    return root.children[moves[(moves.index(action) + 1) % len(moves)]]


def uct_reuse_resets(
    game: Any, state: Any, n: int, rng: Any, *args: Any, root: Any = None, **kw: Any
) -> Any:
    """BUG: a reused root is dropped and the search starts from a fresh tree."""
    return ref.uct_search(game, state, n, rng, *args, **kw)


# ---------------------------------------------------------------- ties
#: _argmax_random with rng.random() % m in place of rng.random() * m: always the first tie.
_argmax_first_tie = edited(
    reference.mcts._argmax_random,
    "rng.random() * len(winners)",
    "rng.random() % len(winners)",
)


def best_action_first_tie(root: Any, rng: Any, rule: str = "visits") -> int:
    """BUG (a survivor of make mutate): best_action through _argmax_first_tie, which always
    picks the first of the tied best children."""
    with mock.patch.object(reference.mcts, "_argmax_random", _argmax_first_tie):
        return int(ref.best_action(root, rng, rule))


def best_action_value_ignores_unvisited(
    root: Any, rng: Any, rule: str = "visits"
) -> int:
    """BUG: rule="value" takes the highest Q over all children, unvisited ones (Q = 0) too."""
    if rule != "value":
        return int(ref.best_action(root, rng, rule))
    actions, N, Q = ref.root_statistics(root)
    best = np.flatnonzero(Q == Q.max())
    return int(actions[int(best[int(rng.random() * best.size)])])


#: BUG (a survivor of make mutate): v > best - tol, which drops every best move at tol = 0.
optimal_actions_strict = edited(
    ref.optimal_actions,
    "return tuple(a for a, v in values.items() if v >= best - tol)",
    "return tuple(a for a, v in values.items() if v > best - tol)",
)


# ---------------------------------------------------------------- MDPs as games, judging a player
@dataclass(frozen=True)
class MDPGameUndiscounted(ref.MDPGame):
    """BUG: the discount so far never multiplied by gamma, so the payoff is the undiscounted
    return sum_t R(s_t, a_t)."""

    next_state = edited(
        ref.MDPGame.next_state, "discount * self.mdp.gamma,", "discount,"
    )


#: BUG: the best reply for the opponent's worst: max for min over the replies.
worst_case_best_reply = edited(
    ref.worst_case,
    "out = (min(v for v, _ in below), sum(n for _, n in below))",
    "out = (max(v for v, _ in below), sum(n for _, n in below))",
)
#: BUG: one perfect opponent (the first optimal reply) standing in for every perfect one.
worst_cases_one_perfect = edited(
    ref.worst_cases,
    '"perfect": lambda s: optimal_actions(game, s, table)}',
    '"perfect": lambda s: optimal_actions(game, s, table)[:1]}',
)
#: BUG: a position reached by two move orders listed twice (no set of the positions seen).
reachable_states_twice = edited(ref.reachable_states, "if c not in seen:", "if True:")

#: BUG (a survivor of make mutate): a stored upper bound ends the search only when it equals
#: alpha, not when it is below it; then it narrows beta under alpha, and the empty window
#: returns a "bound" on the wrong side.
negamax_upper_bound_only_at_alpha = edited(
    ref.negamax,
    "or (flag == _UPPER and v <= alpha)",
    "or (flag == _UPPER and v == alpha)",
)


@dataclass(frozen=True)
class ConnectFourRenderPower(ref.ConnectFour):
    """BUG (a survivor of make mutate): render reads the cell r ** cols + c for r * cols + c."""

    render = edited(
        ref.games._Board.render, "s[r * self.cols + c]", "s[r ** self.cols + c]"
    )


@dataclass(frozen=True)
class ConnectFourThreePlayers(ref.ConnectFour):
    """BUG (a survivor of make mutate): the boards' n_players defaults to 3."""

    n_players: int = field(default=3, init=False)


#: BUG (a survivor of make mutate): the leaf's value, to the player to move there, backed up
#: as the payoff to player 0 whoever is to move (player >= 0 for player == 0).
puct_leaf_value_unsigned = _search_with(
    "puct_search",
    _payoff_to_player0=edited(
        reference.mcts._payoff_to_player0,
        "return v if player == 0 else -v",
        "return v if player >= 0 else -v",
    ),
)

#: BUG (a survivor of make mutate): u - len(actions) for u * len(actions), so the rollout
#: always plays the same move (actions[-(k - 1)]), no random move at all.
random_rollout_fixed_move = edited(
    ref.random_rollout, "rng.random() * len(actions)", "rng.random() - len(actions)"
)
