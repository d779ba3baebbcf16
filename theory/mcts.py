"""Theorems of Monte Carlo tree search (the notes' deep-dive, section 4), judged by exact minimax.

Every check raises TheoremViolation when its statement is false for ``impl``;
``tests/test_mcts_checks_can_fail.py`` shows each one catching a plausible bug. The oracle
is plain minimax, written here over the explicit trees of :class:`reference.TreeGame`
(the inputs: a game tree is data, like an MDP), never the implementation's own search.

Randomness comes from a seed in the example, so a counterexample replays exactly. The two
statistical checks state their bounds: ``uct-finds-minimax`` (see :data:`UCT_RUNS`) and
``dirichlet-noise-mixes-the-prior`` (see :data:`DIRICHLET_DELTA`). The games' rules (Nim,
Connect Four, tic-tac-toe) are written out here too, independently of ``reference.games``.
"""

from __future__ import annotations

import math
from fractions import Fraction
from functools import cache
from typing import Any

import numpy as np
import scipy.stats
import sympy
from hypothesis import strategies as st

import reference as ref

from . import symbolic_bandits as sb
from ._judging import call, fmt, vector
from .registry import TheoremViolation, theorem

NOTES = (
    "CS229 notes, deep-dive section 4 (Monte Carlo tree search, UCT, AlphaGo's PUCT)"
)
KOCSIS = "Kocsis and Szepesvari (2006), Bandit based Monte-Carlo planning"
BROWNE = (
    "Browne et al. (2012), A survey of Monte Carlo tree search methods, Algorithm 2"
)
SILVER = "Silver et al. (2016), Mastering the game of Go with deep neural networks and tree search, Methods"

#: uct-finds-minimax: the budgets tried, in simulations per node of the tree (each is tried
#: only if the one before missed too often), independent searches per budget, and the number
#: of those that may miss a minimax-optimal move. If a search at the largest budget misses
#: with probability p <= 0.01, at least UCT_MAX_MISSES + 1 = 4 misses of 8 happen with
#: probability at most C(8, 4) p^4 <= 7e-7 per example (4e-5 over 60 examples).
#: Measured with c = 2 sqrt 2 (see UCT_C), 200 searches per budget on one-player traps (a sure
#: 0 at the root against one winning line among losses, Coquelin and Munos 2007):
#: [0, [[-1, [-1, -1, 1]]]] misses 0% at 10 per node; [0, [[-1, -1, [-1, -1, 1]]]] 53% at 10,
#: 0% at 40; with the 1 four moves deep (13 nodes) 100% at 10, 97% at 40, 10.5% at 160 and 0
#: of 40 at 640.
UCT_BUDGETS_PER_NODE = (10, 40, 160, 640)
UCT_RUNS = 8
UCT_MAX_MISSES = 3
#: UCB1's constant for payoffs in [-1, 1]: Auer et al.'s sqrt(2) is for rewards in [0, 1], and
#: a payoff range of width 2 scales the confidence radius by 2. With c = sqrt 2 on these
#: payoffs, a tree such as [0, [[-1, [-1, -1, 1]]]] (one player; the 1 is three moves deep)
#: is missed in 63% of searches at 10 simulations per node, 20% at 40.
UCT_C = 2.0 * math.sqrt(2.0)
#: puct-with-exact-values: simulations per node of the subtree searched.
PUCT_BUDGET_PER_NODE = 10
#: PUCT's exploration constant in the checks (the reference's default, AlphaZero's c_init).
PUCT_C = 1.25


# ---------------------------------------------------------------------------- the oracle
def minimax(tree: Any, n_players: int = 2, depth: int = 0) -> float:
    """The value to player 0 of an explicit tree, by plain minimax (no pruning, no table):
    player 0 maximizes; in a two-player tree player 1 (odd depths) minimizes."""
    if not isinstance(tree, list):
        return float(tree)
    values = [minimax(sub, n_players, depth + 1) for sub in tree]
    return min(values) if n_players == 2 and depth % 2 == 1 else max(values)


def optimal_root_moves(tree: list[Any], n_players: int = 2) -> set[int]:
    """The root moves of maximal minimax value to player 0 (ties: all of them)."""
    values = [minimax(sub, n_players, 1) for sub in tree]
    return {a for a, v in enumerate(values) if v == max(values)}


def _nodes(tree: Any, path: tuple[int, ...] = ()) -> list[tuple[tuple[int, ...], Any]]:
    """Every (path, subtree) of the tree, root first."""
    out = [(path, tree)]
    if isinstance(tree, list):
        for a, sub in enumerate(tree):
            out += _nodes(sub, (*path, a))
    return out


def _size(tree: Any) -> int:
    return len(_nodes(tree))


#: Tic-tac-toe written out here, independently of ``reference.games``: cells 0-8 row by
#: row, 0 empty, 1 the first player's mark (X), 2 the second's; its eight lines.
_TTT_LINES = (
    (0, 1, 2),
    (3, 4, 5),
    (6, 7, 8),
    (0, 3, 6),
    (1, 4, 7),
    (2, 5, 8),
    (0, 4, 8),
    (2, 4, 6),
)


def _ttt_to_play(state: tuple[int, ...]) -> int:
    return 0 if state.count(1) == state.count(2) else 1


def _ttt_winner(state: tuple[int, ...]) -> int | None:
    """The player (0 or 1) with three in a line, or None."""
    for a, b, c in _TTT_LINES:
        if state[a] and state[a] == state[b] == state[c]:
            return state[a] - 1
    return None


def _ttt_play(state: tuple[int, ...], cell: int) -> tuple[int, ...]:
    return state[:cell] + (_ttt_to_play(state) + 1,) + state[cell + 1 :]


@cache
def _ttt_minimax(state: tuple[int, ...]) -> float:
    """Tic-tac-toe's value for the player to move, by plain memoized minimax on the rules above."""
    w = _ttt_winner(state)
    if w is not None:
        return 1.0 if w == _ttt_to_play(state) else -1.0
    empty = [i for i, c in enumerate(state) if c == 0]
    if not empty:
        return 0.0
    return max(-_ttt_minimax(_ttt_play(state, i)) for i in empty)


# ---------------------------------------------------------------------------- strategies
_PM = st.sampled_from([-1.0, 0.0, 1.0])
_QUARTERS = st.integers(0, 4).map(lambda i: i / 4)


@st.composite
def _tree(draw: Any, depth: int = 4, leaves: Any = None, root: bool = True) -> Any:
    """A random game tree of depth <= ``depth`` and branching 1..3, leaves drawn from ``leaves``."""
    if depth == 0 or (not root and draw(st.integers(0, 3)) == 0):
        return draw(leaves)
    k = draw(st.integers(1, 3))
    return [draw(_tree(depth - 1, leaves, False)) for _ in range(k)]


def _leaves(draw: Any) -> Any:
    return _PM if draw(st.booleans()) else _QUARTERS


@st.composite
def _backup_examples(draw: Any) -> dict[str, Any]:
    tree = draw(_tree(3, _leaves(draw)))
    n_leaves = sum(1 for _, sub in _nodes(tree) if not isinstance(sub, list))
    ops = draw(
        st.lists(
            st.tuples(
                st.integers(0, n_leaves - 1), st.floats(-1, 1, allow_subnormal=False)
            ),
            min_size=1,
            max_size=12,
        )
    )
    return {
        "tree": tree,
        "n_players": draw(st.sampled_from([1, 2])),
        "backups": ops,
        "n_simulations": draw(st.integers(1, 60)),
        "seed": draw(st.integers(0, 2**32 - 1)),
    }


@st.composite
def _bandit_tree_examples(draw: Any) -> dict[str, Any]:
    k = draw(st.integers(1, 5))
    if draw(st.booleans()):  # quarters: equal arms and so ties are common
        leaves = draw(st.lists(_QUARTERS, min_size=k, max_size=k))
    else:
        leaves = draw(
            st.lists(st.floats(0, 1, allow_subnormal=False), min_size=k, max_size=k)
        )
    return {
        "leaves": leaves,
        "steps": draw(st.integers(1, 40)),
        "seed": draw(st.integers(0, 2**32 - 1)),
    }


@st.composite
def _tree_examples(draw: Any, win_draw_loss: bool = False) -> dict[str, Any]:
    return {
        "tree": draw(_tree(4, _PM if win_draw_loss else _leaves(draw))),
        "n_players": draw(st.sampled_from([1, 2, 2])),
        "seed": draw(st.integers(0, 2**32 - 1)),
    }


@st.composite
def _negamax_examples(draw: Any) -> dict[str, Any]:
    ex = draw(_tree_examples())
    del ex["seed"]
    # The empty board (a whole solve, the slowest case) in about one example in ten.
    ex["tictactoe_moves"] = (
        []
        if draw(st.integers(0, 9)) == 0
        else draw(st.lists(st.integers(0, 8), min_size=2, max_size=9))
    )
    # 8 of the alpha-beta windows (alpha < beta) on the payoffs' grid, in a random order;
    # the ends -2 and 2 lie beyond every payoff, as infinite ones would (and replay as
    # Python, which inf does not)
    ex["windows"] = draw(st.permutations(_WINDOWS))[:8]
    # and a deeper tree for them, its payoffs mixing both grids (bounds and exact values
    # then differ more often)
    ex["window_tree"] = draw(
        _tree(5, st.sampled_from([-1.0, -0.5, 0.0, 0.25, 0.5, 1.0]))
    )
    return ex


_WINDOW_ENDS = (-2.0, -1.0, -0.5, -0.25, 0.0, 0.25, 0.5, 0.75, 1.0, 2.0)
_WINDOWS = [(a, b) for a in _WINDOW_ENDS for b in _WINDOW_ENDS if a < b]


@st.composite
def _ucb1_examples(draw: Any) -> dict[str, Any]:
    t = draw(st.integers(1, 10**7))
    return {"q": draw(st.floats(-1, 1)), "t": t, "n": draw(st.integers(1, t))}


# ---------------------------------------------------------------------------- helpers
def _movers(path: tuple[int, ...], n_players: int) -> list[int]:
    """The player who chose each edge of ``path`` (player 0 at the root)."""
    return [i % 2 if n_players == 2 else 0 for i in range(len(path))]


def _node_stats(node: Any, what: str) -> tuple[int, float]:
    n, q = getattr(node, "N", None), getattr(node, "Q", None)
    if not isinstance(n, (int, np.integer)) or not isinstance(
        q, (float, int, np.floating)
    ):
        raise TheoremViolation(
            f"{what} has no integer N and real Q: N = {n!r}, Q = {q!r}"
        )
    return int(n), float(q)


def _root_counts(root: Any, k: int, what: str) -> tuple[np.ndarray, np.ndarray]:
    children = getattr(root, "children", None)
    if not isinstance(children, dict) or not set(children) <= set(range(k)):
        raise TheoremViolation(
            f"{what}: the root's children must be a dict keyed by actions 0..{k - 1}"
        )
    N, Q = np.zeros(k, dtype=np.int64), np.zeros(k)
    for a, child in children.items():
        N[a], Q[a] = _node_stats(child, f"{what}, child {a}")
    return N, Q


# ---------------------------------------------------------------------------- backups
@theorem(
    id="mcts-backup-is-mean",
    title="After any sequence of backups a node's value is the mean of the returns through it",
    statement=r"""
Backing up returns $G^{(1)}, \dots, G^{(m)}$ along paths through an edge $(s, a)$ with
$N(s, a) \leftarrow N(s, a) + 1$, $Q(s, a) \leftarrow Q(s, a) + (G - Q(s, a)) / N(s, a)$
leaves $N(s, a) = m$ and $Q(s, a) = \frac1m \sum_{j \le m} G^{(j)}_{\mathrm{mover}}$, the mean
return to the player who chose $a$ ($G$ for player 0 and $-G$ for player 1 in a zero-sum
game). Checked on random sequences of backups along the paths of a random tree, and on the
tree `uct_search` grows: every node's $N$ is the number of simulations whose leaf lies at or
below it, and its $Q$ the mean of their returns from its mover's side. The same holds when
the search goes on in a reused tree: after a move, the subtree `advance` returns keeps its
statistics (and is `None` for a move never expanded), and searching on from it adds the new
simulations to the old ones (below its root, which as the search's root has no edge and no
$Q$ of its own).
""",
    source=f"{NOTES} (the backup step); {BROWNE}; Sutton & Barto (2018), equation (2.3)",
    uses=("mcts_backup", "uct_search", "advance"),
    strategy=_backup_examples(),
    chapter="mcts",
)
def check_backup_is_mean(ex: dict[str, Any], impl: Any) -> None:
    tree, n_players = ex["tree"], ex["n_players"]
    leaves = [p for p, sub in _nodes(tree) if not isinstance(sub, list)]
    # A state machine over the tree's edges: each step backs one return up one root-to-leaf path.
    Q: dict[tuple[int, ...], float] = {}
    N: dict[tuple[int, ...], int] = {}
    returns: dict[tuple[int, ...], list[float]] = {}
    for step, (leaf, g) in enumerate(ex["backups"]):
        path = leaves[leaf]
        edges = [path[: i + 1] for i in range(len(path))]
        movers = _movers(path, n_players)
        q_in, n_in = [Q.get(e, 0.0) for e in edges], [N.get(e, 0) for e in edges]
        out = call(impl, "mcts_backup", list(q_in), list(n_in), list(movers), float(g))
        try:
            q_out, n_out = (list(np.asarray(x).tolist()) for x in out)
        except (TypeError, ValueError) as exc:
            raise TheoremViolation(
                f"mcts_backup returned {out!r}, not (values, counts)"
            ) from exc
        if len(q_out) != len(edges) or len(n_out) != len(edges):
            raise TheoremViolation(
                f"mcts_backup returned {len(q_out)} values for a path of {len(edges)} edges"
            )
        for e, m, qe, ne in zip(edges, movers, q_out, n_out, strict=True):
            returns.setdefault(e, []).append(g if m == 0 else -g)
            Q[e], N[e] = float(qe), int(ne)
            mean = float(np.mean(returns[e]))
            if N[e] != len(returns[e]) or abs(Q[e] - mean) > 1e-9:
                raise TheoremViolation(
                    f"after backup {step} (return {g!r} to player 0 along {path}), edge {e} chosen by player "
                    f"{m} has N = {N[e]}, Q = {Q[e]!r}; its {len(returns[e])} returns {fmt(returns[e])} "
                    f"have mean {mean!r}"
                )
    # The same invariant on the tree that UCT grows, from the returns its rollouts produced.
    game = ref.TreeGame(tree, n_players)
    log: list[tuple[tuple[int, ...], float]] = []

    def rollout(game: Any, state: Any, rng: np.random.Generator) -> float:
        g = ref.random_rollout(game, state, rng)
        log.append((state, g))
        return g

    rng = np.random.default_rng(ex["seed"])
    n_sim = ex["n_simulations"]
    root = call(impl, "uct_search", game, (), n_sim, rng, rollout=rollout)
    _check_tree_means(root, (), None, log, n_players, f"after {n_sim} simulations")
    # Tree reuse: the subtree below a move keeps its statistics, and searching on from it
    # adds the new simulations to them.
    for a in sorted(getattr(root, "children", {})):
        sub = call(impl, "advance", root, a)
        n_sub, _ = _node_stats(sub, f"advance(root, {a})")
        if n_sub != root.children[a].N:
            raise TheoremViolation(
                f"advance(root, {a}) has N = {n_sub}, but the root's child for move {a} had "
                f"N = {root.children[a].N}: the subtree's statistics are not kept"
            )
        more = ex["n_simulations"] // 2 + 1
        call(impl, "uct_search", game, (a,), more, rng, rollout=rollout, root=sub)
        mover = _movers((a,), n_players)[-1]
        what = f"after {n_sim} simulations, the move {a} and {more} more from the reused subtree"
        _check_tree_means(sub, (a,), mover, log, n_players, what)
        break
    unexpanded = [a for a in range(3) if a not in getattr(root, "children", {})]
    if unexpanded and call(impl, "advance", root, unexpanded[0]) is not None:
        raise TheoremViolation(
            f"advance(root, {unexpanded[0]}) of a move the search never expanded is not None"
        )


def _check_tree_means(
    top: Any,
    at: tuple[int, ...],
    mover: int | None,
    log: list[tuple[tuple[int, ...], float]],
    n_players: int,
    what: str,
) -> None:
    """Every node of the tree below ``top`` (the node of state ``at``) has N = the number of
    logged simulations whose leaf lies at or below it, and Q = their mean to its mover."""
    stack: list[tuple[tuple[int, ...], Any, int | None]] = [(at, top, mover)]
    while stack:
        path, node, mover = stack.pop()
        n, q = _node_stats(node, f"the node at {path}")
        through = [
            g if mover in (None, 0) else -g
            for leaf, g in log
            if leaf[: len(path)] == path
        ]
        if n != len(through):
            raise TheoremViolation(
                f"{what} the node at {path} has N = {n}, but "
                f"{len(through)} simulations ended at or below it"
            )
        # the search's root has no edge of its own, so no Q (a reused root keeps the Q of its
        # old edge, which the new simulations do not back up)
        if path != at and abs(q - float(np.mean(through))) > 1e-9:
            raise TheoremViolation(
                f"{what} the node at {path} has Q = {q!r}; the returns through it to its mover "
                f"(player {mover}) are {fmt(through)}, mean {float(np.mean(through))!r}"
            )
        for a, child in getattr(node, "children", {}).items():
            stack.append(((*path, a), child, _movers((*path, a), n_players)[-1]))


@st.composite
def _tied_roots(draw: Any) -> dict[str, Any]:
    k = draw(st.integers(1, 6))
    N = draw(st.lists(st.integers(0, 3), min_size=k, max_size=k))
    if max(N) == 0:
        N[draw(st.integers(0, k - 1))] = 1
    Q = draw(st.lists(st.sampled_from([-1.0, 0.0, 0.5, 1.0]), min_size=k, max_size=k))
    rule = draw(st.sampled_from(["visits", "value"]))
    return {"N": N, "Q": Q, "rule": rule, "seed": draw(st.integers(0, 2**32 - 1))}


#: Draws of ``best-action-breaks-ties-at-random``, and its false-failure probability.
TIE_DRAWS, TIE_DELTA = 2000, 1e-9


@theorem(
    id="best-action-breaks-ties-at-random",
    title="The move after a search is a best child, tied best children equally likely",
    statement=r"""
After a search, `best_action(root, rng, rule)` returns a child of the root with the most
visits ($\texttt{rule} = \texttt{"visits"}$) or with the highest $Q$ among the visited ones
($\texttt{"value"}$), and breaks ties uniformly at random: each of the $m$ tied best children
is returned with probability $1/m$, and no other child ever. Checked on roots with small
integer counts and values, so that ties are common, over 2000 draws, by Hoeffding's
inequality with a union bound over the children (false-failure probability at most
$10^{-9}$).
""",
    source=f"{NOTES} (the move after the search); {BROWNE}, section 3.3.3",
    uses=("best_action",),
    strategy=_tied_roots(),
    chapter="mcts",
)
def check_best_action_ties(ex: dict[str, Any], impl: Any) -> None:
    N, Q, rule = ex["N"], ex["Q"], ex["rule"]
    k = len(N)
    game = ref.TreeGame([0.0] * k, 1)
    root = ref.Node(game, ())
    root.N = sum(N)
    for a in range(k):
        child = ref.Node(game, (a,), mover=0)
        child.N, child.Q = N[a], Q[a]
        root.children[a] = child
    scores = (
        np.array(N, dtype=float)
        if rule == "visits"
        else np.where(np.array(N) > 0, Q, -np.inf)
    )
    best = np.flatnonzero(scores == scores.max())
    counts = np.zeros(k)
    for i in range(TIE_DRAWS):
        # a generator of its own for each draw: the grader sends arguments to its worker by
        # value, so one generator passed again and again would draw the same number each time
        a = call(
            impl, "best_action", root, np.random.default_rng([ex["seed"], i]), rule
        )
        if a not in best:
            raise TheoremViolation(
                f"best_action(rule={rule!r}) chose {a!r} at a root with N = {N}, Q = {Q}: "
                f"the best children are {best.tolist()}"
            )
        counts[int(a)] += 1
    radius = math.sqrt(math.log(2 * k / TIE_DELTA) / (2 * TIE_DRAWS))
    freq = counts[best] / TIE_DRAWS
    worst = int(np.argmax(np.abs(freq - 1.0 / best.size)))
    if abs(freq[worst] - 1.0 / best.size) > radius:
        raise TheoremViolation(
            f"best_action(rule={rule!r}) at a root with N = {N}, Q = {Q} chose the tied best "
            f"child {int(best[worst])} with frequency {freq[worst]:.4f} in {TIE_DRAWS} draws, "
            f"not 1/{best.size} (tolerance {radius:.4f})"
        )


# ---------------------------------------------------------------------------- rollouts
#: random-rollout-is-uniform: rollouts per example, and the bound on the probability that a
#: correct implementation fails one example (Hoeffding, union bound over the leaves).
ROLLOUTS, ROLLOUT_DELTA = 1000, 1e-6


@st.composite
def _rollout_examples(draw: Any) -> dict[str, Any]:
    return {
        "tree": draw(_tree(3, st.just(0.0))),  # the shape; the leaves are relabelled
        "n_players": draw(st.sampled_from([1, 2])),
        "start": draw(st.integers(0, 3)),
        "seed": draw(st.integers(0, 2**32 - 1)),
    }


def _labelled(tree: Any, counter: list[int]) -> Any:
    """The tree with its leaves replaced by 0.5, 1.5, 2.5, ... in depth-first order."""
    if not isinstance(tree, list):
        counter[0] += 1
        return counter[0] - 0.5
    return [_labelled(sub, counter) for sub in tree]


@theorem(
    id="random-rollout-is-uniform",
    title="A random rollout ends at each leaf with the product of 1/(number of moves) on its path",
    statement=r"""
The default simulation policy plays a uniformly random legal move at every position until
the game ends and returns the payoff to player 0, so from a position $s$ it ends at a leaf
$\ell$ below $s$ with probability $\prod_{u} 1 / |A(u)|$ over the positions $u$ on the path
from $s$ to $\ell$ (and at once, with its outcome, when $s$ is terminal). Checked on random
trees (depth $\le 3$, branching $\le 3$, one or two players, each leaf paying its own
label), from the root or one of its children: each of $M = 1000$ rollouts returns a leaf's
payoff, and each leaf's frequency is within $\sqrt{\ln(2L/\delta)/(2M)}$ of its
probability (Hoeffding with a union bound over the $L \le 27$ leaves, $\delta = 10^{-6}$: a
correct implementation fails an example with probability at most $10^{-6}$).
""",
    source=f"{NOTES} (the simulation phase); {BROWNE}; Hoeffding (1963), Theorem 2",
    uses=("random_rollout",),
    strategy=_rollout_examples(),
    chapter="mcts",
)
def check_random_rollout(ex: dict[str, Any], impl: Any) -> None:
    tree = _labelled(ex["tree"], [0])
    game = ref.TreeGame(tree, ex["n_players"])
    start: tuple[int, ...] = (
        () if ex["start"] == 0 else ((ex["start"] - 1) % len(tree),)
    )
    top = tree if not start else tree[start[0]]
    probs: dict[float, float] = {}
    stack: list[tuple[Any, float]] = [(top, 1.0)]
    while stack:
        node, p = stack.pop()
        if isinstance(node, list):
            stack += [(sub, p / len(node)) for sub in node]
        else:
            probs[float(node)] = p
    rng = np.random.default_rng(ex["seed"])
    counts = dict.fromkeys(probs, 0)
    where = f"random_rollout from {start} of the tree {tree!r}"
    for i in range(ROLLOUTS):
        g = call(impl, "random_rollout", game, start, rng)
        if g not in counts:
            raise TheoremViolation(
                f"{where}: rollout {i} returned {g!r}, the payoff of no leaf below {start} "
                f"(those are {sorted(counts)})"
            )
        counts[g] += 1
    radius = math.sqrt(math.log(2 * len(probs) / ROLLOUT_DELTA) / (2 * ROLLOUTS))
    for leaf, p in probs.items():
        freq = counts[leaf] / ROLLOUTS
        if abs(freq - p) > radius:
            raise TheoremViolation(
                f"{where}: {ROLLOUTS} rollouts ended at the leaf paying {leaf} with frequency "
                f"{freq:.4f}; uniformly random moves end there with probability {p:.4f} "
                f"(Hoeffding allows {radius:.4f}, failure probability {ROLLOUT_DELTA:g})"
            )


# ---------------------------------------------------------------------------- UCT = UCB1
@theorem(
    id="uct-at-the-root-is-ucb1",
    title="On a depth-one tree UCT's choices are UCB1's",
    statement=r"""
On a tree whose root's $k$ moves end the game with payoffs $r_1, \dots, r_k \in [0, 1]$,
simulation $t = 1, 2, \dots$ of UCT chooses $\arg\max_a Q(a) + \sqrt{2 \ln N / N(a)}$
(every untried move first) with $N = t - 1$ the simulations so far: the choice of UCB1
(`UCB` of the bandits chapter) on arms that pay $r_a$, with the same counts and means after
every step. Ties are broken at random by both, so at each step UCT's move and the moves of
`UCB` (256 draws from the same statistics) must all maximize the UCB1 score.
""",
    source=f"{KOCSIS}, section 2 (UCT is UCB1 at every node); Auer, Cesa-Bianchi and Fischer (2002), "
    f"Figure 1; {NOTES}",
    uses=("uct_search", "UCB"),
    strategy=_bandit_tree_examples(),
    chapter="mcts",
)
def check_uct_root_is_ucb1(ex: dict[str, Any], impl: Any) -> None:
    r = [float(x) for x in ex["leaves"]]
    k, M = len(r), 256
    game = ref.TreeGame(list(r), n_players=1)
    rng = np.random.default_rng(ex["seed"])
    Nb, Sb = np.zeros(k), np.zeros(k)
    root = None
    ucb = call(impl, "UCB", math.sqrt(2.0))
    for t in range(1, ex["steps"] + 1):
        before = (
            np.zeros(k, dtype=np.int64)
            if root is None
            else _root_counts(root, k, "uct_search")[0]
        )
        root = call(impl, "uct_search", game, (), 1, rng, root=root)
        after, Q = _root_counts(root, k, "uct_search")
        moved = np.flatnonzero(after - before)
        if len(moved) != 1 or (after - before)[moved[0]] != 1:
            raise TheoremViolation(
                f"simulation {t} changed the root counts from {fmt(before)} to {fmt(after)}"
            )
        a = int(moved[0])
        Qb = np.where(Nb > 0, Sb / np.maximum(Nb, 1), 0.0)
        state = ref.BanditState(
            np.tile(Qb, (M, 1)), np.tile(Nb, (M, 1)), np.tile(Sb, (M, 1))
        )
        chosen = set(np.asarray(ucb.select(state, t, rng)).tolist())
        with np.errstate(divide="ignore", invalid="ignore"):
            scores = np.where(
                Nb > 0,
                Qb + math.sqrt(2.0) * np.sqrt(math.log(max(t - 1, 1)) / Nb),
                np.inf,
            )
        # The maximizers of the UCB1 score, up to 1e-9 (rounding may order near-equal scores).
        top = scores.max()
        best = set(
            np.flatnonzero(
                scores == top if np.isinf(top) else scores >= top - 1e-9
            ).tolist()
        )
        where = (
            f"simulation {t} on payoffs {fmt(r)} (counts {fmt(Nb)}, means {fmt(Qb)}, "
            f"UCB1 scores {fmt(scores)})"
        )
        if not chosen <= best:
            raise TheoremViolation(
                f"{where}: UCB chose {sorted(chosen)}, UCB1's maximizers are {sorted(best)}"
            )
        if a not in best:
            raise TheoremViolation(
                f"{where}: UCT chose move {a}, UCB1 chooses {sorted(chosen)}"
            )
        Nb[a] += 1
        Sb[a] += r[a]
        Qb = np.where(Nb > 0, Sb / np.maximum(Nb, 1), 0.0)
        if not np.array_equal(after, Nb) or not np.allclose(Q, Qb, rtol=0, atol=1e-12):
            raise TheoremViolation(
                f"after {t} simulations UCT's root has N = {fmt(after)}, Q = {fmt(Q)}; UCB1's arms "
                f"N = {fmt(Nb)}, Q = {fmt(Qb)}"
            )


# ---------------------------------------------------------------------------- UCT finds minimax
@theorem(
    id="uct-finds-minimax",
    title="UCT with enough simulations chooses a minimax-optimal move",
    statement=r"""
On game trees of depth $\le 4$ and branching $\le 3$ with payoffs in $\{-1, 0, 1\}$ (two
players alternating, or one player), UCT with random rollouts and $c = 2\sqrt 2$ (UCB1's
$\sqrt 2$ is for returns in $[0, 1]$; a payoff range of width 2 doubles the confidence radius)
plays a most visited root move that is minimax-optimal (any of tied optimal moves counts) in
at least 5 of 8 independent searches, at a budget of $10$, else $40$, $160$ or $640$
simulations per node of the tree. UCT is consistent: its failure probability vanishes as the budget grows
(Kocsis and Szepesvari 2006, Theorem 6), but it can be exponentially slow on traps
(Coquelin and Munos 2007): a single winning line four moves deep among losses, against a
sure draw, is missed in 97% of searches at 40 simulations per node and 10% at 160. If one
search at the largest budget misses with probability $p \le 0.01$, the check fails with
probability at most $\binom84 p^4 < 10^{-6}$. The budgets are for gaps of at least 1 between distinct values.
""",
    source=f"{KOCSIS}, Theorem 6; {NOTES}",
    uses=("uct_search", "best_action"),
    strategy=_tree_examples(win_draw_loss=True),
    chapter="mcts",
)
def check_uct_finds_minimax(ex: dict[str, Any], impl: Any) -> None:
    tree, n_players = ex["tree"], ex["n_players"]
    if not isinstance(tree, list):
        return  # the root is a leaf: there is no move to choose
    game = ref.TreeGame(tree, n_players)
    best = optimal_root_moves(tree, n_players)
    rng = np.random.default_rng(ex["seed"])
    for per_node in UCT_BUDGETS_PER_NODE:
        budget = per_node * _size(tree)
        chosen = []
        for _ in range(UCT_RUNS):
            root = call(impl, "uct_search", game, (), budget, rng, UCT_C)
            chosen.append(int(call(impl, "best_action", root, rng)))
        misses = sum(a not in best for a in chosen)
        if misses <= UCT_MAX_MISSES:
            return
    values = [minimax(sub, n_players, 1) for sub in tree]
    raise TheoremViolation(
        f"UCT (c = 2 sqrt 2) with {budget} simulations chose root moves {chosen} in {UCT_RUNS} "
        f"searches; the minimax values of the moves are {values}, optimal {sorted(best)}: {misses} "
        f"misses (and more than {UCT_MAX_MISSES} at the smaller budgets too)"
    )


# ---------------------------------------------------------------------------- PUCT
def puct_exploration_budget(k: int, c: float = PUCT_C, value_range: float = 1.0) -> int:
    """Simulations after which PUCT with a uniform prior has tried each of the root's ``k`` moves.

    An untried move scores c (1/k) sqrt(N); a tried one at most v_max + c (1/k) sqrt(N) / 2.
    Once c sqrt(N) / (2k) > v_max (N > (2 k v_max / c)^2) every simulation picks an untried
    move while one is left, so floor((2 k v_max / c)^2) + 1 + k simulations try them all.
    """
    return math.floor((2 * k * value_range / c) ** 2) + 1 + k


@theorem(
    id="puct-with-exact-values",
    title="PUCT with the exact value function tries every move and chooses an optimal one",
    statement=r"""
With a uniform prior $P(s, a) = 1/k$, the exact minimax value as its evaluator and payoffs in
$[-1, 1]$, PUCT's selection $\arg\max_a Q(s, a) + c P(s, a) \sqrt{N(s)} / (1 + N(s, a))$ has
visited each of the $k$ root moves after $B_k = \lfloor (2k/c)^2 \rfloor + 1 + k$ simulations
(an untried move scores $c \sqrt{N} / k$, a tried one at most $1 + c \sqrt N / (2k)$). With
$\max(B_k, 10 \times \text{nodes})$ simulations its most visited root move is minimax-optimal
(ties count) at the root and at every child of the root of every random tree tried (depth
$\le 4$, branching $\le 3$, payoffs in $\{-1, 0, 1\}$, one or two players, $c = 1.25$;
measured: no miss in 3600 trees). The budget matters: the mean backs up the exact values of
the exploratory moves below too, so after $B_k$ simulations alone PUCT missed at 45
positions of 1500 random trees; and with payoffs in steps of $\frac14$ even the larger
budget can miss (one player, `[0, 0.75, [0, [0, 0, [0, 1]]]]`: 110 simulations prefer the
sure $0.75$ to the $1$ hidden at depth 4). And after the first $B_k$ simulations every node
visited once has $Q$ equal to the exact value of its position to the player who moved into
it: its one simulation ended there, expanding it, and backed up its exact value.
""",
    source=f"{SILVER} (PUCT selection, value network in place of rollouts); Silver et al. (2018), "
    f"AlphaZero; {NOTES}",
    uses=("puct_search", "best_action"),
    strategy=_tree_examples(win_draw_loss=True),
    chapter="mcts",
)
def check_puct_exact(ex: dict[str, Any], impl: Any) -> None:
    tree, n_players = ex["tree"], ex["n_players"]
    rng = np.random.default_rng(ex["seed"])
    for path, sub in _nodes(tree):
        # the positions tried: the root and its children
        if not isinstance(sub, list) or len(path) > 1:
            continue
        game = ref.TreeGame(sub, n_players)
        player0_moves = n_players == 1 or len(path) % 2 == 0
        # The subtree is a game of its own; its player 0 is whoever moves at ``path``.
        if not player0_moves:
            game = ref.TreeGame(_negated(sub), n_players)
            sub = _negated(sub)

        def evaluate(
            state: Any, game: Any = game, sub: Any = sub
        ) -> tuple[np.ndarray, float]:
            node = sub
            for a in state:
                node = node[a]
            k = len(node) if isinstance(node, list) else 1
            v = minimax(node, n_players, len(state))
            return np.full(k, 1.0 / k), (v if game.to_play(state) == 0 else -v)

        k = len(sub)
        explore = puct_exploration_budget(k)
        root = call(impl, "puct_search", game, (), explore, evaluate, rng, c=PUCT_C)
        N, _ = _root_counts(root, k, "puct_search")
        if np.any(N == 0):
            raise TheoremViolation(
                f"after {explore} simulations from {path} (k = {k} moves, uniform prior) PUCT left moves "
                f"{np.flatnonzero(N == 0).tolist()} unvisited (counts {fmt(N)})"
            )
        _check_single_visits(
            root, sub, n_players, f"after {explore} simulations from {path}"
        )
        budget = max(explore, PUCT_BUDGET_PER_NODE * _size(sub))
        root = call(
            impl,
            "puct_search",
            game,
            (),
            budget - explore,
            evaluate,
            rng,
            c=PUCT_C,
            root=root,
        )
        N, _ = _root_counts(root, k, "puct_search")
        a = int(call(impl, "best_action", root, rng))
        best = optimal_root_moves(sub, n_players)
        if a not in best:
            values = [minimax(s, n_players, 1) for s in sub]
            raise TheoremViolation(
                f"at {path} PUCT with exact values chose move {a} (counts {fmt(N)}); the moves' values "
                f"to the player moving are {values}, optimal {sorted(best)}"
            )


def _check_single_visits(root: Any, tree: Any, n_players: int, what: str) -> None:
    """Every node below ``root`` visited once holds the one value backed up through it: a
    node is expanded (or found terminal) on its first visit, which ends there, so with the
    exact evaluator its Q is the exact minimax value of its position to its mover."""
    stack: list[tuple[tuple[int, ...], Any]] = [((), root)]
    while stack:
        path, node = stack.pop()
        if path:
            n, q = _node_stats(node, f"{what}, the node at {path}")
            sub = tree
            for a in path:
                sub = sub[a]
            v = minimax(sub, n_players, len(path))
            want = v if _movers(path, n_players)[-1] == 0 else -v
            if n == 1 and abs(q - want) > 1e-12:
                raise TheoremViolation(
                    f"{what}, the node at {path}, visited once, has Q = {q!r}: the exact value "
                    f"of its position to the player who moved into it is {want!r}"
                )
        stack += [((*path, a), k) for a, k in getattr(node, "children", {}).items()]


def _negated(tree: Any) -> Any:
    return [_negated(s) for s in tree] if isinstance(tree, list) else -float(tree)


# ---------------------------------------------------------------------------- UCB1 and Hoeffding
@theorem(
    id="ucb1-from-hoeffding",
    title="UCT's exploration bonus is Hoeffding's radius at confidence N(s)^-4",
    statement=r"""
For returns in $[0, 1]$, Hoeffding's inequality bounds the chance that the mean of
$n = N(s, a)$ of them exceeds its expectation by $\varepsilon$ by $e^{-2 n \varepsilon^2}$.
Setting this to $t^{-4}$ with $t = N(s)$ and solving (in sympy) gives
$\varepsilon = \sqrt{2 \ln t / n}$, so $Q(s, a) + \sqrt{2 \ln N(s) / N(s, a)}$, the
`ucb1_score` with $c = \sqrt 2$, is an upper confidence bound that fails with probability
at most $N(s)^{-4}$; an untried move scores $+\infty$.
""",
    source="Auer, Cesa-Bianchi and Fischer (2002), Figure 1 and the proof of Theorem 1; "
    f"Hoeffding (1963), Theorem 2; {KOCSIS}; {NOTES}",
    uses=("ucb1_score", "hoeffding_bound"),
    strategy=_ucb1_examples(),
    chapter="mcts",
)
def check_ucb1_from_hoeffding(ex: dict[str, Any], impl: Any) -> None:
    derived, closed = sb.ucb_radius()
    if sympy.simplify(derived - closed) != 0:
        raise TheoremViolation(f"sympy derived the radius {derived}, not {closed}")
    q, t, n = ex["q"], ex["t"], ex["n"]
    radius = float(derived.subs({sb.n: n, sb.t: t}))
    score = float(call(impl, "ucb1_score", q, t, n, math.sqrt(2.0)))
    if not math.isclose(score - q, radius, rel_tol=1e-9, abs_tol=1e-12):
        raise TheoremViolation(
            f"ucb1_score({q!r}, N(s) = {t}, N(s, a) = {n}) - Q = {score - q!r}, the radius "
            f"sqrt(2 ln N(s) / N(s, a)) = {radius!r}"
        )
    untried = call(impl, "ucb1_score", q, t, 0, math.sqrt(2.0))
    if not untried == math.inf:
        raise TheoremViolation(
            f"an untried move (N(s, a) = 0) scores {untried!r}, not +inf"
        )
    conf = float(np.asarray(call(impl, "hoeffding_bound", float(n), radius)))
    if not math.isclose(conf, float(t) ** -4, rel_tol=1e-7, abs_tol=0):
        raise TheoremViolation(
            f"hoeffding_bound(n, radius) = {conf!r}, expected N(s)^-4 = {float(t) ** -4!r}"
        )


# ---------------------------------------------------------------------------- exact search
@theorem(
    id="negamax-is-exact",
    title="Alpha-beta negamax with a transposition table computes the minimax value",
    statement=r"""
Negamax, $v(s) = \max_a \sigma\, v(s_a)$ ($\sigma = -1$ when the player to move changes),
with alpha-beta pruning and a transposition table returns the minimax value of plain
minimax, and `optimal_actions` the set of moves that attain it, at every position of random
game trees (depth $\le 4$, branching $\le 3$, one or two players) and at random tic-tac-toe
positions; tic-tac-toe's value from the empty board is $0$, a draw. With a window
$\alpha < \beta$ it fails soft: the value $v$ it returns is exact if $\alpha < v < \beta$,
an upper bound on $v^*$ if $v \le \alpha$ and a lower bound if $v \ge \beta$, also when one
transposition table is shared by searches with different windows (whose stored bounds are
then reused), as checked at every position of random trees of depth $\le 5$ for 8 random
windows in a random order and then the whole one, with
ends in $\{-2, -1, -\frac12, -\frac14, 0, \frac14, \frac12, \frac34, 1, 2\}$ ($\pm 2$ lie
beyond every payoff, as $\pm\infty$ would).
""",
    source="Knuth and Moore (1975), An analysis of alpha-beta pruning; Russell & Norvig (2020), "
    f"sections 5.2-5.3 (tic-tac-toe is a draw); {NOTES}",
    uses=("negamax", "optimal_actions", "TicTacToe"),
    strategy=_negamax_examples(),
    chapter="mcts",
)
def check_negamax(ex: dict[str, Any], impl: Any) -> None:
    tree, n_players = ex["tree"], ex["n_players"]
    game = ref.TreeGame(tree, n_players)
    table: dict[
        Any, Any
    ] = {}  # one transposition table for negamax, one for optimal_actions
    table_moves: dict[Any, Any] = {}
    for path, sub in _nodes(tree):
        v = minimax(sub, n_players, len(path))
        mover = game.to_play(path)
        want = v if mover == 0 else -v
        got = float(call(impl, "negamax", game, path, table=table))
        if abs(got - want) > 1e-12:
            raise TheoremViolation(
                f"negamax at {path} of tree {tree!r} = {got!r}; minimax gives {want!r}"
            )
        if isinstance(sub, list):
            values = [minimax(s, n_players, len(path) + 1) for s in sub]
            values = values if mover == 0 else [-x for x in values]
            best = {a for a, x in enumerate(values) if x == max(values)}
            # the default tolerance, and exact ties (the payoffs are exact)
            for tol in (1e-9, 0.0):
                got_set = set(
                    call(
                        impl, "optimal_actions", game, path, table=table_moves, tol=tol
                    )
                )
                if got_set != best:
                    raise TheoremViolation(
                        f"optimal_actions at {path} with tol = {tol!r} = {sorted(got_set)}; the "
                        f"moves' values {values} make {sorted(best)} optimal"
                    )
    # Fail-soft windows, one table shared by every window: the stored bounds get reused.
    wtree = ex["window_tree"]
    wgame = ref.TreeGame(wtree, n_players)
    wanted = {}
    for path, sub in _nodes(wtree):
        v = minimax(sub, n_players, len(path))
        wanted[path] = v if wgame.to_play(path) == 0 else -v
    table_windows: dict[Any, Any] = {}
    for alpha, beta in [*ex["windows"], (-2.0, 2.0)]:  # then the whole window
        for path, want in wanted.items():
            got = float(
                call(impl, "negamax", wgame, path, alpha, beta, table=table_windows)
            )
            if got <= alpha:
                ok, what = want <= got + 1e-12, "an upper bound on"
            elif got >= beta:
                ok, what = want >= got - 1e-12, "a lower bound on"
            else:
                ok, what = abs(got - want) <= 1e-12, "equal to"
            if not ok:
                raise TheoremViolation(
                    f"negamax at {path} of tree {wtree!r} ({n_players} players) with the "
                    f"window ({alpha}, {beta}) (the table shared with the windows before) = "
                    f"{got!r}, which must be {what} the minimax value {want!r}"
                )
    game_ttt = call(impl, "TicTacToe")
    state: tuple[int, ...] = (0,) * 9
    for i in ex["tictactoe_moves"]:
        winner = game_ttt.winner(state)
        if winner != _ttt_winner(state):
            raise TheoremViolation(
                f"TicTacToe().winner({state}) = {winner!r}; its lines give {_ttt_winner(state)!r}"
            )
        empty = [c for c, v in enumerate(state) if v == 0]
        if winner is not None or not empty:
            break
        state = _ttt_play(state, empty[i % len(empty)])
    got = float(call(impl, "negamax", game_ttt, state))
    want = _ttt_minimax(state)
    if abs(got - want) > 1e-12:
        raise TheoremViolation(
            f"negamax on the tic-tac-toe position {state} (cells row by row, 1 = X, 2 = O) = "
            f"{got!r} for the player to move; minimax: {want!r}"
        )
    if state == (0,) * 9 and got != 0:
        raise TheoremViolation(
            f"tic-tac-toe from the empty board has value {got!r}, not 0 (a draw)"
        )


# ---------------------------------------------------------------------------- impartial games
BOUTON = "Bouton (1901), Nim, a game with a complete mathematical theory, Annals of Mathematics 3"
SPRAGUE_GRUNDY = (
    "Sprague (1935), Uber mathematische Kampfspiele; Grundy (1939), Mathematics and games; "
    "Berlekamp, Conway and Guy (2001), Winning Ways, chapter 2"
)


def _nim_children(heaps: tuple[int, ...]) -> list[tuple[int, ...]]:
    """Nim's rules, written out here: take any positive number of objects from one heap."""
    return [
        heaps[:i] + (h - k,) + heaps[i + 1 :]
        for i, h in enumerate(heaps)
        for k in range(1, h + 1)
    ]


@cache
def _nim_wins(heaps: tuple[int, ...]) -> bool:
    """Whether the player to move wins Nim at ``heaps``, by brute-force negamax on the rules
    above: some move leaves a position the opponent loses (at the empty position, none does)."""
    return any(not _nim_wins(child) for child in _nim_children(heaps))


@cache
def _nim_mex(heaps: tuple[int, ...]) -> int:
    """The Grundy number by its definition, mex {g(s') : s' a successor}, on the rules above."""
    seen = {_nim_mex(child) for child in _nim_children(heaps)}
    g = 0
    while g in seen:
        g += 1
    return g


def _xor(heaps: tuple[int, ...]) -> int:
    out = 0
    for h in heaps:
        out ^= h
    return out


@st.composite
def _nim_examples(draw: Any) -> dict[str, Any]:
    n = draw(st.integers(1, 4))
    # Four heaps of up to 7 are 4096 positions for grundy to solve: at most 5 then.
    heaps = draw(st.lists(st.integers(0, 7 if n < 4 else 5), min_size=n, max_size=n))
    return {
        "heaps": heaps,
        "moves": draw(st.lists(st.integers(0, 27), max_size=28)),
    }


@theorem(
    id="sprague-grundy-nim",
    title="A Nim position's Grundy number is the xor of its heaps, nonzero exactly when the mover wins",
    statement=r"""
In Nim under normal play (take any positive number of objects from one heap; whoever cannot
move loses) the Sprague-Grundy number $g(s) = \operatorname{mex}\{g(s') : s \to s'\}$ of
heaps $h_1, \dots, h_n$ is the nim-sum $h_1 \oplus h_2 \oplus \dots \oplus h_n$ (bitwise
xor), and the player to move wins exactly when it is nonzero. Checked at every position of
random plays from 1 to 3 heaps of sizes 0 to 7 (or 4 heaps of up to 5): `nim_sum` is the
xor, `grundy` on `Nim` is the mex of the rules written in the check, and the mover wins by
brute-force negamax on those rules iff $g(s) \ne 0$; `Nim`'s legal moves (taking $j$ from heap $i$ is action
$i m + j - 1$, $m$ the largest initial heap, in increasing order), successors, player to
move, end and payoff ($-1$ to the player to move at the empty position) are the rules'.
""",
    source=f"{BOUTON}; {SPRAGUE_GRUNDY}",
    uses=("nim_sum", "grundy", "Nim"),
    strategy=_nim_examples(),
    chapter="mcts",
)
def check_sprague_grundy_nim(ex: dict[str, Any], impl: Any) -> None:
    heaps0 = tuple(int(h) for h in ex["heaps"])
    m = max(1, *heaps0)
    game = call(impl, "Nim", heaps0)
    state = game.initial_state()
    heaps, player = heaps0, 0
    for step in range(len(ex["moves"]) + 1):
        where = f"Nim{heaps0} after {step} moves, at heaps {heaps} (player {player} to move)"
        if state != (heaps, player):
            raise TheoremViolation(
                f"{where}: the game's state is {state!r}, the rules give {(heaps, player)!r}"
            )
        want = _xor(heaps)
        if _nim_mex(heaps) != want:  # the theorem itself, on the rules written here
            raise TheoremViolation(
                f"{where}: the mex of the rules is {_nim_mex(heaps)}, the xor {want}"
            )
        if _nim_wins(heaps) != (want != 0):
            raise TheoremViolation(
                f"{where}: negamax says the mover {'wins' if _nim_wins(heaps) else 'loses'}, "
                f"the xor is {want}"
            )
        got = call(impl, "nim_sum", list(heaps))
        if (
            isinstance(got, bool)
            or not isinstance(got, (int, np.integer))
            or got != want
        ):
            raise TheoremViolation(
                f"{where}: nim_sum({list(heaps)}) = {got!r}, the xor is {want}"
            )
        g = call(impl, "grundy", game, state)
        if isinstance(g, bool) or not isinstance(g, (int, np.integer)) or g != want:
            raise TheoremViolation(
                f"{where}: grundy = {g!r}; mex over the successors gives {want}, and the mover "
                f"{'wins' if want else 'loses'} by negamax"
            )
        if game.to_play(state) != player:
            raise TheoremViolation(f"{where}: to_play = {game.to_play(state)!r}")
        moves = {
            i * m + j - 1: heaps[:i] + (h - j,) + heaps[i + 1 :]
            for i, h in enumerate(heaps)
            for j in range(1, h + 1)
        }
        legal = tuple(game.legal_actions(state))
        if legal != tuple(sorted(moves)):
            raise TheoremViolation(
                f"{where}: legal_actions = {legal}; the moves (heap i, taking j) encoded "
                f"i * {m} + j - 1 are {tuple(sorted(moves))}"
            )
        for a, after in moves.items():
            nxt = game.next_state(state, a)
            if nxt != (after, 1 - player):
                i, j = divmod(a, m)
                raise TheoremViolation(
                    f"{where}: action {a} (take {j + 1} from heap {i}) leads to {nxt!r}, the rules "
                    f"to {(after, 1 - player)!r}"
                )
        terminal = game.is_terminal(state)
        if terminal != (not moves):
            raise TheoremViolation(f"{where}: is_terminal = {terminal!r}")
        if not moves:
            pay = (game.outcome(state, player), game.outcome(state, 1 - player))
            if pay != (-1.0, 1.0):
                raise TheoremViolation(
                    f"{where}: the payoffs to the mover and the other player are {pay}; the "
                    f"player who took the last object wins: (-1, 1)"
                )
            return
        if step < len(ex["moves"]):
            a = sorted(moves)[ex["moves"][step] % len(moves)]
            state, heaps, player = game.next_state(state, a), moves[a], 1 - player


# ---------------------------------------------------------------------------- Connect Four
ALLIS = (
    "Allis (1988), A knowledge-based approach of Connect-Four, section 2 (the rules)"
)


def _c4_lines(board: list[list[int]]) -> list[str]:
    """Every row, column, diagonal and anti-diagonal of the board, as strings of 0, 1 and 2."""
    rows, cols = len(board), len(board[0])
    out = ["".join(map(str, row)) for row in board]
    out += ["".join(str(board[r][c]) for r in range(rows)) for c in range(cols)]
    for d in range(-rows, cols + 1):  # c - r = d, down and to the right
        out.append(
            "".join(str(board[r][r + d]) for r in range(rows) if 0 <= r + d < cols)
        )
    for d in range(rows + cols):  # r + c = d, down and to the left
        out.append(
            "".join(str(board[r][d - r]) for r in range(rows) if 0 <= d - r < cols)
        )
    return out


def _c4_winner(board: list[list[int]]) -> int | None:
    """The player (0 or 1) with four stones in a row on some line, or None."""
    lines = _c4_lines(board)
    for player in (0, 1):
        if any(str(player + 1) * 4 in line for line in lines):
            return player
    return None


@st.composite
def _c4_examples(draw: Any) -> dict[str, Any]:
    rows, cols = draw(st.sampled_from([(4, 4), (4, 4), (4, 5), (5, 4), (5, 5), (6, 7)]))
    return {
        "rows": rows,
        "cols": cols,
        "moves": draw(
            st.lists(
                st.integers(0, cols - 1), min_size=rows * cols, max_size=rows * cols
            )
        ),
    }


@theorem(
    id="connect-four-ends-at-four-in-a-row",
    title="In ConnectFour stones fall to the lowest empty cell and the game ends at the first four in a line",
    statement=r"""
On an $r \times c$ board (4 x 4 to the standard 6 x 7) a move of `ConnectFour` drops the
mover's stone into the lowest empty cell of a column that is not full; the game ends,
won by the player who just moved, at the first move that completes four of a player's
stones in a row, a column, a diagonal or an anti-diagonal, and otherwise as a draw when
the board is full; the payoff is $+1$ to the winner, $-1$ to the loser, $0$ to both in a
draw. Checked move by move on random games against a board written in the check, whose
winner is found by scanning every line of each of the four directions for four equal stones:
the state, `winner`, `is_terminal`, `legal_actions` (the columns that are not full, none once
the game is over), `to_play` and `outcome` agree with it at every position, `render` draws
it (row 0 at the top, `.` empty, `X` and `O` the players' stones), and `n_players` is 2.
""",
    source=f"{ALLIS}; {NOTES}",
    uses=("ConnectFour",),
    strategy=_c4_examples(),
    chapter="mcts",
)
def check_connect_four(ex: dict[str, Any], impl: Any) -> None:
    rows, cols = ex["rows"], ex["cols"]
    game = call(impl, "ConnectFour", rows=rows, cols=cols)
    if getattr(game, "n_players", None) != 2:
        raise TheoremViolation(
            f"ConnectFour(rows={rows}, cols={cols}).n_players = "
            f"{getattr(game, 'n_players', None)!r}, not 2"
        )
    state = game.initial_state()
    board = [[0] * cols for _ in range(rows)]  # row 0 at the top
    played: list[int] = []
    for step in range(rows * cols + 1):
        player = step % 2
        flat = tuple(x for row in board for x in row)
        where = f"ConnectFour(rows={rows}, cols={cols}) after the columns {played}"
        if tuple(state) != flat:
            raise TheoremViolation(
                f"{where}: the state is {state!r}; the stones fall to {flat} (row 0 at the top)"
            )
        w = _c4_winner(board)
        if w is not None and w != 1 - player:
            raise TheoremViolation(
                f"{where}: the rules let the game go on after a line"
            )
        drawn = "\n".join("".join(".XO"[x] for x in row) for row in board)
        if game.render(state) != drawn:
            raise TheoremViolation(
                f"{where}: render gives\n{game.render(state)}\nnot the board, row 0 at the "
                f"top, . empty, X and O the players' stones:\n{drawn}"
            )
        full = all(board[0])
        got_w = game.winner(state)
        if got_w != w:
            raise TheoremViolation(
                f"{where}: winner = {got_w!r}; scanning the lines gives {w!r}\n"
                + "\n".join("".join(".XO"[x] for x in row) for row in board)
            )
        over = w is not None or full
        if game.is_terminal(state) != over:
            raise TheoremViolation(
                f"{where}: is_terminal = {game.is_terminal(state)!r}; four in a line: {w is not None}, "
                f"full board: {full}"
            )
        open_cols = () if over else tuple(c for c in range(cols) if board[0][c] == 0)
        if tuple(game.legal_actions(state)) != open_cols:
            raise TheoremViolation(
                f"{where}: legal_actions = {game.legal_actions(state)}, the rules give {open_cols}"
            )
        if game.to_play(state) != player:
            raise TheoremViolation(
                f"{where}: to_play = {game.to_play(state)!r}, not {player}"
            )
        if over:
            pay = (game.outcome(state, 0), game.outcome(state, 1))
            want = (0.0, 0.0) if w is None else ((1.0, -1.0) if w == 0 else (-1.0, 1.0))
            if pay != want:
                raise TheoremViolation(
                    f"{where}: the payoffs to players 0 and 1 are {pay}, the rules give {want}"
                )
            return
        c = open_cols[ex["moves"][step] % len(open_cols)]
        r = max(r for r in range(rows) if board[r][c] == 0)
        board[r][c] = player + 1
        played.append(c)
        state = game.next_state(state, c)


# ---------------------------------------------------------------------------- MDPs as games
PUTERMAN = (
    "Puterman (1994), Markov Decision Processes, section 4.5 (backward induction)"
)


@st.composite
def _mdp_game_examples(draw: Any) -> dict[str, Any]:
    S, A = draw(st.integers(1, 4)), draw(st.integers(1, 3))
    row = st.lists(st.integers(0, S - 1), min_size=A, max_size=A)
    rewards = st.lists(st.integers(-3, 3), min_size=A, max_size=A)
    return {
        "next": draw(st.lists(row, min_size=S, max_size=S)),
        "rewards": draw(st.lists(rewards, min_size=S, max_size=S)),
        "gamma": draw(st.sampled_from([0.0, 0.5, 0.9, 1.0])),
        "start": draw(st.integers(0, S - 1)),
        # at most 3^5 = 243 plays, every one of them walked
        "horizon": draw(st.integers(0, 5)),
    }


@theorem(
    id="mdp-game-is-backward-induction",
    title="A deterministic MDP played as a one-player game over H steps is worth V_H(s0)",
    statement=r"""
For a deterministic MDP (each $P_{sa}$ puts mass 1 on one successor $f(s, a)$), `MDPGame`
over a horizon $H$ is the one-player game whose state after the moves $a_0, \dots, a_{t-1}$
from $s_0$ is $(s_t, H - t, \sum_{u < t} \gamma^u R(s_u, a_u), \gamma^t)$ with
$s_{u+1} = f(s_u, a_u)$; every action is legal until no steps are left, and then the game
ends with the discounted return as its payoff. So the best payoff over all $A^H$ plays is
the $H$-step optimal value of backward induction, $V_0 = 0$,
$V_h(s) = \max_a R(s, a) + \gamma V_{h-1}(f(s, a))$, at $s_0$. Checked on random
deterministic MDPs ($S \le 4$, $A \le 3$, integer rewards in $[-3, 3]$,
$\gamma \in \{0, 0.5, 0.9, 1\}$, $H \le 5$) by walking every play: the states, `to_play`,
`legal_actions`, `is_terminal` and `outcome` agree with the play written out in the check
(to $10^{-12}$, the rounding of a sum of at most 5 terms of size at most 3), and the best
payoff is $V_H(s_0)$ (to $10^{-9}$).
""",
    source=f"{PUTERMAN}; {NOTES}",
    uses=("MDPGame",),
    strategy=_mdp_game_examples(),
    chapter="mcts",
)
def check_mdp_game(ex: dict[str, Any], impl: Any) -> None:
    nxt, R = np.array(ex["next"]), np.array(ex["rewards"], dtype=float)
    gamma, s0, H = float(ex["gamma"]), int(ex["start"]), int(ex["horizon"])
    S, A = R.shape
    P = np.zeros((S, A, S))
    P[np.arange(S)[:, None], np.arange(A)[None, :], nxt] = 1.0
    game = call(impl, "MDPGame", ref.TabularMDP(P, R, gamma), s0, H)
    what = (
        f"MDPGame(start={s0}, horizon={H}) of the MDP with successors {nxt.tolist()}, "
        f"rewards {R.tolist()} and gamma = {gamma}"
    )
    if getattr(game, "n_players", None) != 1:
        raise TheoremViolation(f"{what} has n_players = {game.n_players!r}, not 1")
    V = np.zeros(S)  # backward induction, V_0 = 0
    for _ in range(H):
        V = (R + gamma * V[nxt]).max(axis=1)
    best = -math.inf
    stack: list[tuple[tuple[int, ...], Any]] = [((), game.initial_state())]
    while stack:
        moves, state = stack.pop()
        s, g, d = s0, 0.0, 1.0  # the play written out
        for a in moves:
            s, g, d = int(nxt[s, a]), g + d * R[s, a], d * gamma
        t = len(moves)
        where = f"{what}, after the actions {list(moves)}"
        want = (s, H - t, g, d)
        if (
            not isinstance(state, tuple)
            or len(state) != 4
            or tuple(state[:2]) != want[:2]
            or not np.allclose(state[2:], want[2:], rtol=0, atol=1e-12)
        ):
            raise TheoremViolation(
                f"{where}: the state is {state!r}; (s_t, steps left, discounted return, "
                f"gamma^t) = {want!r}"
            )
        legal = tuple(game.legal_actions(state))
        want_legal = () if t == H else tuple(range(A))
        if legal != want_legal:
            raise TheoremViolation(
                f"{where}: legal_actions = {legal}, not {want_legal}"
            )
        if game.to_play(state) != 0:
            raise TheoremViolation(f"{where}: to_play = {game.to_play(state)!r}, not 0")
        if game.is_terminal(state) != (t == H):
            raise TheoremViolation(
                f"{where}: is_terminal = {game.is_terminal(state)!r} with {H - t} steps left"
            )
        if t == H:
            pay = float(game.outcome(state, 0))
            if abs(pay - g) > 1e-12:
                raise TheoremViolation(
                    f"{where}: the payoff is {pay!r}, the discounted return {g!r}"
                )
            best = max(best, pay)
        else:
            stack += [((*moves, a), game.next_state(state, a)) for a in legal]
    if abs(best - V[s0]) > 1e-9:
        raise TheoremViolation(
            f"{what}: the best payoff over every play is {best!r}; backward induction gives "
            f"V_{H}(s0) = {V[s0]!r}"
        )


# ---------------------------------------------------------------------------- judging a player
def _tree_policy(tree: Any, k: int) -> Any:
    """A deterministic player on an explicit tree: at the path s it plays move
    (k + sum_i (i + 1)(s_i + 1)) mod (number of moves)."""

    def policy(state: tuple[int, ...]) -> int:
        node = tree
        for a in state:
            node = node[a]
        return (k + sum((i + 1) * (a + 1) for i, a in enumerate(state))) % len(node)

    return policy


def _every_game(
    tree: Any, path: tuple[int, ...], player: int, policy: Any, perfect: bool
) -> list[float]:
    """The payoffs to ``player`` of every game of the two-player ``tree`` from ``path`` in
    which ``player`` follows ``policy`` and the opponent plays any move (``perfect``: any
    move of maximal minimax value to it), one entry per game, by brute force."""
    node = tree
    for a in path:
        node = node[a]
    if not isinstance(node, list):
        return [float(node) if player == 0 else -float(node)]
    mover = len(path) % 2
    if mover == player:
        moves = [policy(path)]
    elif perfect:
        values = [minimax(sub, 2, len(path) + 1) for sub in node]
        values = values if mover == 0 else [-v for v in values]
        moves = [a for a, v in enumerate(values) if v == max(values)]
    else:
        moves = list(range(len(node)))
    return [
        x for a in moves for x in _every_game(tree, (*path, a), player, policy, perfect)
    ]


def _nim_reachable(heaps0: tuple[int, ...]) -> dict[tuple[Any, int], int]:
    """Every Nim state reachable from (heaps0, 0), with its distance in moves: (h, p) with
    h <= heaps0 heap by heap, d heaps changed and T objects taken is reached in exactly
    m moves for every m in [d, T] (a heap's objects taken in one move or several), so it
    is reachable when m = p (mod 2) for one of them, at distance the least such m."""
    out = {}
    for h in _boxes(heaps0):
        d = sum(x != y for x, y in zip(h, heaps0, strict=True))
        T = sum(heaps0) - sum(h)
        for p in (0, 1):
            m = d if d % 2 == p else d + 1
            if m <= T or (d == 0 and p == 0):
                out[(h, p)] = m
    return out


def _boxes(top: tuple[int, ...]) -> list[tuple[int, ...]]:
    if not top:
        return [()]
    return [(x, *rest) for x in range(top[0] + 1) for rest in _boxes(top[1:])]


@st.composite
def _worst_case_examples(draw: Any) -> dict[str, Any]:
    return {
        "tree": draw(_tree(4, _leaves(draw))),
        "policy": draw(st.integers(0, 5)),
        "heaps": draw(st.lists(st.integers(0, 3), min_size=1, max_size=3)),
    }


@theorem(
    id="worst-case-is-every-game",
    title="A deterministic player's worst case is the minimum over every game an opponent can make it play",
    statement=r"""
For a deterministic player $\pi$ (a function from positions to moves) and a two-player game,
`worst_case(game, policy, player)` is $(\min_g u(g), |G|)$ over the set $G$ of every game
$g$ from the initial position in which `player` plays $\pi$ and the opponent any legal move,
$u(g)$ the payoff to `player`; with `replies` it is the same over the games where the
opponent plays only the moves `replies` offers, and `worst_cases` gives it as each player
against every opponent ($\texttt{"any"}$) and every perfect one ($\texttt{"perfect"}$: the
moves of maximal minimax value), in the order (0, any), (0, perfect), (1, any),
(1, perfect), calling $\pi$ once per position it is asked about. And `reachable_states` is
every position reachable from the initial one, each once, the initial one first and in
order of distance. Checked on random two-player trees (depth $\le 4$, branching $\le 3$)
against the list of every game written out by brute force and the check's own minimax,
and for `reachable_states` also on Nim with up to 3 heaps of up to 3, where a position
$(h, p)$ with $h \le h^0$ heap by heap, $d$ heaps changed and $T$ objects taken is reached
in exactly $m$ moves for every $m \in [d, T]$.
""",
    source=f"{NOTES}; Russell & Norvig (2020), section 5.2 (game trees); {BOUTON}",
    uses=("worst_case", "worst_cases", "reachable_states"),
    strategy=_worst_case_examples(),
    chapter="mcts",
)
def check_worst_case(ex: dict[str, Any], impl: Any) -> None:
    tree, k = ex["tree"], int(ex["policy"])
    game = ref.TreeGame(tree, 2)
    policy = _tree_policy(tree, k)
    asked: list[tuple[int, ...]] = []

    def counted(state: tuple[int, ...]) -> int:
        asked.append(state)
        return policy(state)

    want: dict[tuple[int, str], tuple[float, int]] = {}
    for player in (0, 1):
        for who in ("any", "perfect"):
            games = _every_game(tree, (), player, policy, who == "perfect")
            want[(player, who)] = (min(games), len(games))
    for player in (0, 1):
        where = f"worst_case of the player {k} as player {player} on the tree {tree!r}"
        asked.clear()
        got = tuple(call(impl, "worst_case", game, counted, player))
        if got != want[(player, "any")]:
            raise TheoremViolation(
                f"{where} = {got!r}; every game written out gives (worst payoff, games) = "
                f"{want[(player, 'any')]!r}"
            )
        if len(asked) != len(set(asked)):
            raise TheoremViolation(
                f"{where} asked the player about the same position twice: {asked}"
            )
        first = call(impl, "worst_case", game, policy, player, lambda s: (0,))
        games = _first_reply_games(tree, (), player, policy)
        if tuple(first) != (min(games), len(games)):
            raise TheoremViolation(
                f"{where}, against the opponent who always plays move 0, = {tuple(first)!r}; "
                f"its games give {(min(games), len(games))!r}"
            )
    got_all = call(impl, "worst_cases", game, policy)
    if list(got_all) != list(want) or {a: tuple(b) for a, b in got_all.items()} != want:
        raise TheoremViolation(
            f"worst_cases of the player {k} on the tree {tree!r} = {got_all!r}; every game "
            f"written out gives {want!r}"
        )
    # reachable_states: on the tree every path, on Nim the closed form
    paths = [p for p, _ in _nodes(tree)]
    heaps = tuple(int(h) for h in ex["heaps"])
    nim = ref.Nim(heaps)
    for g, distance, name in (
        (game, {p: len(p) for p in paths}, f"the tree {tree!r}"),
        (nim, _nim_reachable(heaps), f"Nim{heaps}"),
    ):
        states = list(call(impl, "reachable_states", g))
        if (
            not states
            or states[0] != g.initial_state()
            or len(states) != len(set(states))
            or set(states) != set(distance)
        ):
            missing = sorted(set(distance) - set(states), key=str)
            extra = sorted(set(states) - set(distance), key=str)
            raise TheoremViolation(
                f"reachable_states of {name} = {states!r}: it must list each of the "
                f"{len(distance)} reachable positions once, the initial one first "
                f"(missing {missing}, not reachable {extra})"
            )
        d = [distance[s] for s in states]
        if d != sorted(d):
            raise TheoremViolation(
                f"reachable_states of {name} lists {states!r}, at distances {d} from the "
                "initial position: not breadth-first"
            )


def _first_reply_games(
    tree: Any, path: tuple[int, ...], player: int, policy: Any
) -> list[float]:
    """The payoffs of every game where the opponent always plays move 0."""
    node = tree
    for a in path:
        node = node[a]
    if not isinstance(node, list):
        return [float(node) if player == 0 else -float(node)]
    a = policy(path) if len(path) % 2 == player else 0
    return _first_reply_games(tree, (*path, a), player, policy)


# ---------------------------------------------------------------------------- AlphaZero's helpers
SILVER_ZERO = "Silver et al. (2017), Mastering the game of Go without human knowledge (AlphaGo Zero), Methods"


def _tempered(counts: list[int], tau: float) -> list[float]:
    """N^(1/tau) / sum N^(1/tau), in log space: log w = (ln N - ln max N) / tau (w = 1 at a
    maximum, 0 at N = 0); tau = 0 is the even split between the maxima."""
    top = max(counts)
    if tau == 0:
        best = [n == top for n in counts]
        return [b / sum(best) for b in best]
    w = [
        1.0
        if n == top
        else (0.0 if n == 0 else math.exp((math.log(n) - math.log(top)) / tau))
        for n in counts
    ]
    return [x / math.fsum(w) for x in w]


def _tempered_exact(counts: list[int], m: int) -> list[Fraction]:
    """N^m / sum N^m in exact rationals (tau = 1/m)."""
    w = [Fraction(n) ** m for n in counts]
    total = sum(w)
    return [x / total for x in w]


@st.composite
def _visit_examples(draw: Any) -> dict[str, Any]:
    top = draw(st.sampled_from([2, 5, 50, 10**6]))  # small: ties and zeros are common
    counts = draw(st.lists(st.integers(0, top), min_size=1, max_size=6).filter(any))
    tau = draw(
        st.one_of(
            st.just(0.0),
            st.sampled_from([1.0, 0.5, 0.25, 2.0, 1e-300, 1e-12, 1e12, 1e300]),
            st.integers(1, 400).map(lambda m: 1.0 / m),
            st.floats(1e-3, 1e3),
        )
    )
    return {"counts": counts, "temperature": tau}


@theorem(
    id="visit-policy-is-tempered-counts",
    title="AlphaZero's move distribution is the visit counts raised to 1/tau, normalized",
    statement=r"""
For root visit counts $N(a) \ge 0$, not all $0$, and a temperature $\tau > 0$,
`visit_policy` is $\pi(a) = N(a)^{1/\tau} / \sum_b N(b)^{1/\tau}$: a distribution, equal
to $N(a) / \sum_b N(b)$ at $\tau = 1$, tending to the even split over the most visited moves
as $\tau \to 0$ (which is its value at $\tau = 0$) and to the even split over the visited
moves as $\tau \to \infty$. Checked to relative error $10^{-9}$ against the powers computed
in the check in log space, $\log \pi(a) = (\ln N(a) - \ln \max_b N(b)) / \tau$ up to
normalization, and in exact rationals when $1/\tau$ is an integer up to $400$; on counts of
1 to 6 moves with ties and zeros, counts up to $10^6$, and $\tau$ from $10^{-300}$ to $10^{300}$.
""",
    source=f"{SILVER_ZERO}, 'Play'; Silver et al. (2018), AlphaZero",
    uses=("visit_policy",),
    strategy=_visit_examples(),
    chapter="mcts",
)
def check_visit_policy(ex: dict[str, Any], impl: Any) -> None:
    counts, tau = [int(n) for n in ex["counts"]], float(ex["temperature"])
    k = len(counts)
    where = f"visit_policy({counts}, temperature={tau!r})"
    out = call(impl, "visit_policy", np.array(counts), tau)
    pi = vector(out, k, where)
    if np.any(pi < 0) or abs(math.fsum(pi) - 1.0) > 1e-12:
        raise TheoremViolation(
            f"{where} = {fmt(pi)} is not a distribution (sum {math.fsum(pi)!r})"
        )
    want = np.array(_tempered(counts, tau))
    if tau == 0 and not np.array_equal(pi, want):
        raise TheoremViolation(
            f"{where} = {fmt(pi)}; at tau = 0 it is the even split {fmt(want)} over the most visited"
        )
    if not np.allclose(pi, want, rtol=1e-9, atol=1e-15):
        raise TheoremViolation(
            f"{where} = {fmt(pi)}; N^(1/tau) / sum N^(1/tau) = {fmt(want)} (in log space)"
        )
    inv = 1.0 / tau if tau > 0 else math.inf
    if tau > 0 and abs(inv - round(inv)) < 1e-9 and 1 <= round(inv) <= 400:
        exact = _tempered_exact(counts, round(inv))
        if any(
            abs(Fraction(float(p)) - q) > 1e-9 * q + Fraction(1, 10**15)
            for p, q in zip(pi, exact, strict=True)
        ):
            raise TheoremViolation(
                f"{where} = {fmt(pi)}; N^{round(inv)} / sum N^{round(inv)} = "
                f"{fmt([float(q) for q in exact])} (exact)"
            )
    if tau == 1.0 and not np.allclose(pi * sum(counts), counts, rtol=1e-12, atol=1e-9):
        raise TheoremViolation(f"{where} = {fmt(pi)} is not proportional to the counts")


#: dirichlet-noise-mixes-the-prior: draws per example, and the bound on the probability that a
#: correct implementation fails one example (split evenly between the Hoeffding test of the
#: means and the chi-square tests of the marginals).
DIRICHLET_DRAWS = 1000
DIRICHLET_DELTA = 1e-6


@st.composite
def _dirichlet_examples(draw: Any) -> dict[str, Any]:
    k = draw(st.integers(1, 6))
    kind = draw(st.sampled_from(["uniform", "one-hot", "weights"]))
    if kind == "uniform":
        prior = [1.0 / k] * k
    elif kind == "one-hot":
        i = draw(st.integers(0, k - 1))
        prior = [float(j == i) for j in range(k)]
    else:
        w = draw(st.lists(st.integers(0, 10), min_size=k, max_size=k).filter(any))
        prior = [x / sum(w) for x in w]
    return {
        "prior": prior,
        "alpha": draw(
            st.one_of(st.sampled_from([0.03, 0.3, 1.0, 10.0 / k]), st.floats(0.01, 20))
        ),
        "epsilon": draw(
            st.one_of(st.sampled_from([0.0, 0.25, 1.0]), st.floats(0.05, 1))
        ),
        "seed": draw(st.integers(0, 2**32 - 1)),
    }


@theorem(
    id="dirichlet-noise-mixes-the-prior",
    title="AlphaZero's root noise is the prior mixed with a Dirichlet(alpha) draw",
    statement=r"""
`dirichlet_noise` returns $(1 - \epsilon) p + \epsilon \eta$ with
$\eta \sim \mathrm{Dir}(\alpha, \dots, \alpha)$ over the same $k$ moves: a distribution
with $(1 - \epsilon) p \le$ noisy $\le (1 - \epsilon) p + \epsilon$ entrywise, exactly $p$
at $\epsilon = 0$; over $M = 1000$ draws each entry's mean is within
$\epsilon \sqrt{\ln(4k / \delta) / (2M)}$ of $(1 - \epsilon) p(a) + \epsilon / k$ (Hoeffding,
each draw lying in an interval of width $\epsilon$; union over the $2k$ one-sided bounds,
$\delta = 10^{-6}$), and for $\epsilon \ge 0.05$ and $k \ge 2$ each recovered
$\eta(a) = (\text{noisy}(a) - (1 - \epsilon) p(a)) / \epsilon$ passes a chi-square test
(scipy) of its marginal $\mathrm{Beta}(\alpha, (k - 1)\alpha)$ on up to 10 bins of equal
probability at level $\delta / (2k)$. So a correct implementation fails an example with
probability at most about $\delta$.
""",
    source=f"{SILVER_ZERO}, 'Self-play' (epsilon = 0.25); Silver et al. (2018), AlphaZero; "
    "Hoeffding (1963), Theorem 2",
    uses=("dirichlet_noise",),
    strategy=_dirichlet_examples(),
    chapter="mcts",
)
def check_dirichlet_noise(ex: dict[str, Any], impl: Any) -> None:
    p, alpha, eps = (
        np.array(ex["prior"], dtype=float),
        float(ex["alpha"]),
        float(ex["epsilon"]),
    )
    k, M = p.size, DIRICHLET_DRAWS
    where = f"dirichlet_noise({fmt(p)}, alpha={alpha!r}, epsilon={eps!r})"
    rng = np.random.default_rng(ex["seed"])
    draws = np.array(
        [
            vector(call(impl, "dirichlet_noise", p.copy(), alpha, eps, rng), k, where)
            for _ in range(M if eps > 0 else 20)
        ]
    )
    low, high = (1.0 - eps) * p, (1.0 - eps) * p + eps
    bad = (
        (np.abs(draws.sum(axis=1) - 1.0) > 1e-9)
        | np.any(draws < low - 1e-12, axis=1)
        | np.any(draws > high + 1e-12, axis=1)
    )
    if eps == 0.0:
        bad |= np.any(np.abs(draws - p) > 1e-15, axis=1)
    if np.any(bad):
        i = int(np.argmax(bad))
        raise TheoremViolation(
            f"draw {i} of {where} = {fmt(draws[i])} (sum {math.fsum(draws[i])!r}): not a "
            f"distribution between (1 - eps) p = {fmt(low)} and (1 - eps) p + eps"
            + (", and not the prior, at epsilon = 0" if eps == 0.0 else "")
        )
    if eps == 0.0:
        return
    # Hoeffding: P(|mean - E| >= t) <= 2 exp(-2 M t^2 / eps^2) per entry; 2k exp(...) = delta/2.
    t = eps * math.sqrt(math.log(4 * k / DIRICHLET_DELTA) / (2 * M))
    want = (1.0 - eps) * p + eps / k
    mean = draws.mean(axis=0)
    if np.any(np.abs(mean - want) > t):
        raise TheoremViolation(
            f"the mean of {M} draws of {where} is {fmt(mean)}; E = (1 - eps) p + eps / k = {fmt(want)}, "
            f"and Hoeffding allows {t:.4f} (failure probability {DIRICHLET_DELTA / 2:g})"
        )
    if k == 1 or eps < 0.05:
        return
    eta = (draws - (1.0 - eps) * p) / eps
    marginal = scipy.stats.beta(alpha, (k - 1) * alpha)
    # Bins of equal probability; edges within 1e-9 of 0 or 1 are dropped, where rounding in
    # the mixture (about 1e-16 / eps) could move a draw across them.
    edges = np.unique(marginal.ppf(np.linspace(0.1, 0.9, 9)))
    edges = edges[(edges > 1e-9) & (edges < 1 - 1e-9)]
    if edges.size == 0:
        return
    probs = np.diff(np.concatenate([[0.0], marginal.cdf(edges), [1.0]]))
    for a in range(k):
        observed = np.histogram(
            eta[:, a], np.concatenate([[-np.inf], edges, [np.inf]])
        )[0]
        test = scipy.stats.chisquare(observed, M * probs)
        if test.pvalue < DIRICHLET_DELTA / (2 * k):
            raise TheoremViolation(
                f"{where}: over {M} draws the noise eta({a}) = (noisy - (1 - eps) p) / eps falls in the "
                f"bins {fmt(np.concatenate([[0.0], edges, [1.0]]))} {observed.tolist()} times, where "
                f"Beta({alpha:g}, {(k - 1) * alpha:g}) expects {fmt(M * probs)}: chi-square p-value "
                f"{test.pvalue:.2e} < {DIRICHLET_DELTA / (2 * k):.1e}"
            )
