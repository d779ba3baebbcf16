"""Buggy versions of the tree-search functions, shared by the tests that plant them.

Each is the reference with one realistic mistake (the grader's list of MCTS bugs among
them): the wrong logarithm in UCB1, a division by zero on unvisited children, PUCT without
the 1 + N(s, a), the same sign backed up for both players, the wrong root move, and
mistakes in exact search and in the game rules.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

import reference as ref
from reference.mcts import SQRT2, Node, _argmax_random, _expand


# ---------------------------------------------------------------- scores and backups
def ucb1_log_child(q: float, n_parent: int, n_child: int, c: float = SQRT2) -> float:
    """BUG: ln N(s, a) instead of ln N(s)."""
    if n_child == 0:
        return math.inf
    return q + c * math.sqrt(math.log(n_child) / n_child)


def ucb1_divides_by_zero(q: float, n_parent: int, n_child: int, c: float = SQRT2) -> float:
    """BUG: no special case for an unvisited child: division by zero."""
    return q + c * math.sqrt(math.log(n_parent) / n_child)


def puct_without_one(q: float, prior: float, n_parent: int, n_child: int, c: float = 1.25) -> float:
    """BUG: c P sqrt(N(s)) / N(s, a), the 1 + forgotten (division by zero when unvisited)."""
    return q + c * prior * math.sqrt(n_parent) / n_child


def backup_same_sign(q: Sequence[float], n: Sequence[int], movers: Sequence[int], g: float) -> Any:
    """BUG: the same return backed up for both players, G_i = g whoever chose edge i."""
    return [qi + (g - qi) / (ni + 1) for qi, ni in zip(q, n, strict=True)], [ni + 1 for ni in n]


# ---------------------------------------------------------------- searches with one bug
def _uct_with(score: Callable[..., float], backup: Callable[..., Any]) -> Callable[..., Node]:
    """The reference UCT loop with its score or its backup replaced."""

    def uct_search(
        game: Any,
        state: Any,
        n_simulations: int,
        rng: np.random.Generator,
        c: float = SQRT2,
        rollout: Any = ref.random_rollout,
        root: Node | None = None,
    ) -> Node:
        root = Node(game, state) if root is None else root
        for _ in range(n_simulations):
            node, path = root, [root]
            while not node.terminal and not node.untried:
                kids = list(node.children.values())
                node = kids[_argmax_random([score(k.Q, node.N, k.N, c) for k in kids], rng)]
                path.append(node)
            if node.untried:
                a = node.untried.pop(int(rng.random() * len(node.untried)))
                child = Node(game, game.next_state(node.state, a), mover=node.to_play)
                node.children[a] = child
                path.append(child)
                node = child
            g = rollout(game, node.state, rng)
            path[0].N += 1
            edges = path[1:]
            q, n = backup([e.Q for e in edges], [e.N for e in edges], [e.mover for e in edges], g)
            for e, qi, ni in zip(edges, q, n, strict=True):
                e.Q, e.N = qi, ni
        return root

    return uct_search


uct_log_child = _uct_with(ucb1_log_child, ref.mcts_backup)
uct_log_child.__doc__ = "BUG: UCB1 with ln N(s, a) instead of ln N(s)."
uct_same_sign = _uct_with(ref.ucb1_score, backup_same_sign)
uct_same_sign.__doc__ = "BUG: the same return backed up for both players."


def _puct_with(score: Callable[..., float], backup: Callable[..., Any]) -> Callable[..., Node]:
    def puct_search(
        game: Any,
        state: Any,
        n_simulations: int,
        evaluate: Any,
        rng: np.random.Generator,
        c: float = 1.25,
        dirichlet_alpha: float | None = None,
        noise_fraction: float = 0.25,
        root: Node | None = None,
    ) -> Node:
        root = Node(game, state) if root is None else root
        for _ in range(n_simulations):
            node, path = root, [root]
            while node.expanded and not node.terminal:
                kids = list(node.children.values())
                node = kids[_argmax_random([score(k.Q, k.prior, node.N, k.N, c) for k in kids], rng)]
                path.append(node)
            if node.terminal:
                g = float(game.outcome(node.state, 0))
            else:
                priors, v = evaluate(node.state)
                _expand(game, node, priors)
                g = float(v) if node.to_play == 0 else -float(v)
            path[0].N += 1
            edges = path[1:]
            q, n = backup([e.Q for e in edges], [e.N for e in edges], [e.mover for e in edges], g)
            for e, qi, ni in zip(edges, q, n, strict=True):
                e.Q, e.N = qi, ni
        return root

    return puct_search


puct_same_sign = _puct_with(ref.puct_score, backup_same_sign)
puct_same_sign.__doc__ = "BUG: the same value backed up for both players."
puct_no_one = _puct_with(puct_without_one, ref.mcts_backup)
puct_no_one.__doc__ = "BUG: PUCT without the 1 + N(s, a): division by zero on unvisited children."


# ---------------------------------------------------------------- the root move
def best_action_least_visited(root: Node, rng: np.random.Generator, rule: str = "visits") -> int:
    """BUG: argmin for argmax, the least visited child."""
    actions, N, _ = ref.root_statistics(root)
    return actions[int(np.argmin(N))]


def best_action_by_value(root: Node, rng: np.random.Generator, rule: str = "visits") -> int:
    """BUG: the highest-valued child although the switch says visits."""
    return ref.best_action(root, rng, rule="value")


# ---------------------------------------------------------------- exact search and rules
def negamax_bounds_as_exact(
    game: Any, state: Any, alpha: float = -math.inf, beta: float = math.inf, table: dict | None = None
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
    game: Any, state: Any, alpha: float = -math.inf, beta: float = math.inf, table: dict | None = None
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


def optimal_actions_first_only(game: Any, state: Any, table: dict | None = None, tol: float = 1e-9) -> tuple:
    """BUG: only the first optimal move, ties lost."""
    return ref.optimal_actions(game, state, table, tol)[:1]


@dataclass(frozen=True)
class TicTacToeNoDiagonals(ref.TicTacToe):
    """BUG: three in a row on a diagonal does not win."""

    def __post_init__(self) -> None:
        super().__post_init__()
        lines = tuple(line for line in self._lines if line not in ((0, 4, 8), (2, 4, 6)))  # type: ignore[attr-defined]
        object.__setattr__(self, "_lines", lines)
