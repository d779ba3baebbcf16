"""The input contract of tree search: visit counts, priors, returns, searches, the move."""

from __future__ import annotations

from typing import Any

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from reference import TreeGame

from .._judging import accepts, refuses
from ..registry import theorem
from ._common import two_places

SOURCE = (
    "DESIGN.md, the data model: anything invalid raises ValueError naming what is wrong "
    "and where; CS229 notes, deep-dive section 4 (Monte Carlo tree search, UCT, PUCT)"
)

#: The tokens that name each visit count: the argument and its symbol.
CHILD = ("n_child", "N(s, a)")
PARENT = ("n_parent", "N(s)")


# ---------------------------------------------------------------------------- scores
@st.composite
def _score_inputs(draw: Any) -> dict[str, Any]:
    L = draw(st.integers(2, 5))
    return {
        "q": draw(st.floats(-1.0, 1.0)),
        "n_parent": draw(st.integers(0, 20)),
        "prior": draw(st.floats(0.0, 1.0)),
        "qs": draw(st.lists(st.floats(-1.0, 1.0), min_size=L, max_size=L)),
        "ns": draw(st.lists(st.integers(0, 5), min_size=L, max_size=L)),
        "movers": draw(st.lists(st.integers(0, 1), min_size=L, max_size=L)),
        "where": draw(two_places(L)),
    }


@theorem(
    id="mcts-scores-inputs-refused",
    title="UCB1, PUCT and the backup refuse bad visit counts, priors, paths and returns",
    statement=r"""
UCB1's score $Q + c \sqrt{\ln N(s) / N(s, a)}$ needs counts $0 \le N(s, a) \le N(s)$;
PUCT's $Q + c P(s, a) \sqrt{N(s)} / (1 + N(s, a))$ counts $N(s), N(s, a) \ge 0$ and a
prior $P(s, a) \in [0, 1]$; the backup of a return $g$ along a path of edges
$(Q_i, N_i, \text{mover}_i)$ a finite $g$, three sequences of one length, integer counts
$N_i \ge 0$ and movers in $\{0, 1\}$. Given $N(s, a) < 0$ or $N(s, a) > N(s)$,
`ucb1_score` and `puct_score` raise `ValueError` naming $N(s, a)$ (as `n_child` or
`N(s, a)`), given $N(s) < 0$ naming $N(s)$ (as `n_parent` or `N(s)`); `puct_score`
given $P(s, a) \in \{-0.5, 1.5, \text{NaN}\}$ names `prior`. `mcts_backup` given
sequences of different lengths names the one that differs (`q`, `n` or `movers`); of two
edges $i < j$ with counts $-1$, $1.0$ or True it names `n[i]`, with movers 2 or $-1$
`movers[i]`; a return $g = \pm\infty$ or NaN it names `g`. The edges are valid:
$N(s) = N(s, a) = 0$, $P(s, a) \in \{0, 1\}$.
""",
    source=SOURCE + "; Auer, Cesa-Bianchi and Fischer (2002); Silver et al. (2016)",
    uses=("ucb1_score", "puct_score", "mcts_backup"),
    strategy=_score_inputs(),
    chapter="contracts",
)
def check_mcts_scores_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    q, N, prior = ex["q"], ex["n_parent"], ex["prior"]
    for n_parent, n_child, naming in [
        (N, -1, CHILD),
        (N, -2, CHILD),
        (N, N + 1, CHILD),
        (-1, 0, PARENT),
    ]:
        what = f"N(s) = {n_parent}, N(s, a) = {n_child}"
        refuses(impl, "ucb1_score", q, n_parent, n_child, what=what, naming=(naming,))
    for n_parent, n_child, naming in [(N, -1, CHILD), (N, -2, CHILD), (-1, 0, PARENT)]:
        what = f"N(s) = {n_parent}, N(s, a) = {n_child}"
        refuses(
            impl, "puct_score", q, prior, n_parent, n_child, what=what, naming=(naming,)
        )
    for bad in (-0.5, 1.5, float("nan")):
        what = f"the prior {bad}"
        refuses(impl, "puct_score", q, bad, N, 0, what=what, naming=("prior",))
    accepts(impl, "ucb1_score", q, 0, 0, what="N(s) = N(s, a) = 0")
    accepts(impl, "ucb1_score", q, N, N, what=f"N(s) = N(s, a) = {N}")
    for p in (0.0, 1.0):
        accepts(impl, "puct_score", q, p, 0, 0, what=f"P(s, a) = {p}, N(s) = 0")

    qs, ns, movers, (i, j) = ex["qs"], ex["ns"], ex["movers"], ex["where"]
    L = len(qs)
    backup = "mcts_backup"
    for name in ("q", "n", "movers"):
        for delta in (-1, 1):
            seqs = {"q": list(qs), "n": list(ns), "movers": list(movers)}
            seqs[name] = seqs[name][:-1] if delta < 0 else seqs[name] + seqs[name][:1]
            what = f"{len(seqs[name])} entries in {name}, {L} in the others"
            args = (seqs["q"], seqs["n"], seqs["movers"], 1.0)
            refuses(impl, backup, *args, what=what, naming=(name,))
    for bad in (-1, 1.0, True):
        n_bad: list[Any] = list(ns)
        n_bad[i] = n_bad[j] = bad
        what = f"counts {n_bad}"
        refuses(impl, backup, qs, n_bad, movers, 1.0, what=what, naming=(f"n[{i}]",))
    for bad in (2, -1):
        m_bad = list(movers)
        m_bad[i] = m_bad[j] = bad
        what = f"movers {m_bad}"
        refuses(impl, backup, qs, ns, m_bad, 1.0, what=what, naming=(f"movers[{i}]",))
    for g in (np.inf, -np.inf, np.nan):
        refuses(impl, backup, qs, ns, movers, g, what=f"g = {g}", naming=("g",))


# ---------------------------------------------------------------------------- searches
@st.composite
def _search_inputs(draw: Any) -> dict[str, Any]:
    k = draw(st.integers(2, 4))
    leaves = st.integers(-1, 1).map(float)
    tree = [draw(st.lists(leaves, min_size=1, max_size=3)) for _ in range(k)]
    return {
        "tree": tree,
        "where": draw(two_places(k)),
        "seed": draw(st.integers(0, 2**16)),
        "n_simulations": draw(st.integers(2, 8)),
    }


def _uniform(game: Any) -> Any:
    def evaluate(state: Any) -> tuple[np.ndarray, float]:
        k = len(game.legal_actions(state))
        return np.full(k, 1.0 / k), 0.0

    return evaluate


def _constant(priors: np.ndarray) -> Any:
    def evaluate(state: Any) -> tuple[np.ndarray, float]:
        return priors, 0.0

    return evaluate


@theorem(
    id="mcts-search-inputs-refused",
    title="UCT, PUCT, the move and the UCT player refuse bad budgets, trees, priors and seeds",
    statement=r"""
A search runs $n \in \{0, 1, \dots\}$ simulations (an int) from a state, in a fresh tree
or in a reused one whose root holds that state; PUCT's `evaluate(s)` returns priors over
the $k$ legal moves of $s$, a distribution of shape $(k,)$; the move after a search
needs a root with a visited child, and a rule `"visits"` or `"value"`; the UCT player a
seed in $\{0, 1, \dots\}$. Given $n \in \{-1, -2, 2.0, \text{True}\}$, `uct_search` and
`puct_search` raise `ValueError` naming `n_simulations`; given a reused root of another
state (before or after it in the order of paths), naming `root`. `puct_search` whose
`evaluate` returns priors of $k \pm 1$ entries, with negative entries (summing to 1
nonetheless), or summing to $0.5$ or $2$ names `evaluate`. `best_action` given a root
with no child, or with no visited child, names `root`, and given another rule names
`rule`. `uct_policy` given a seed $-1$, $-2$, $1.5$ or True names `seed`. The edges are
valid: $n = 0$, priors with zeros, root noise at its default fraction, seeds 0 and 3.
""",
    source=SOURCE
    + "; Browne et al. (2012), Algorithm 2; Silver et al. (2016), Methods",
    uses=("uct_search", "puct_search", "best_action", "uct_policy"),
    strategy=_search_inputs(),
    chapter="contracts",
)
def check_mcts_search_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    tree, (i, j), n = ex["tree"], ex["where"], ex["n_simulations"]
    game = TreeGame(tree)
    k = len(tree)
    rng = np.random.default_rng(ex["seed"])
    evaluate = _uniform(game)
    searches: list[tuple[str, tuple[Any, ...]]] = [
        ("uct_search", ()),
        ("puct_search", (evaluate,)),
    ]
    for name, extra in searches:
        for bad in (-1, -2, 2.0, True):
            what = f"n_simulations = {bad!r}"
            refuses(
                impl, name, game, (), bad, *extra, rng, what=what,
                naming=("n_simulations",),
            )  # fmt: skip
        for here, there in (((i,), (j,)), ((j,), (i,))):
            root = accepts(impl, name, game, here, 0, *extra, rng, what="0 simulations")
            what = f"a root at {here} reused for a search at {there}"
            refuses(
                impl, name, game, there, n, *extra, rng, root=root, what=what,
                naming=("root",),
            )  # fmt: skip

    for priors, what in [
        (np.full(k - 1, 1.0 / max(k - 1, 1)), f"{k - 1} priors for {k} moves"),
        (np.full(k + 1, 1.0 / (k + 1)), f"{k + 1} priors for {k} moves"),
        (np.full((1, k), 1.0 / k), f"priors of shape (1, {k})"),
        (_negative(k, (i, j)), f"priors {_negative(k, (i, j)).tolist()}"),
        (np.full(k, 0.5 / k), "priors summing to 0.5"),
        (np.full(k, 2.0 / k), "priors summing to 2"),
    ]:
        refuses(
            impl, "puct_search", game, (), n, _constant(priors), rng, what=what,
            naming=("evaluate",),
        )  # fmt: skip
    one_hot = np.eye(k)[i]
    accepts(
        impl, "puct_search", game, (), 1, _constant(one_hot), rng,
        what=f"the priors {one_hot.tolist()}",
    )  # fmt: skip
    accepts(
        impl, "puct_search", game, (), n, evaluate, rng, dirichlet_alpha=0.3,
        what="root noise at the default fraction",
    )  # fmt: skip

    fresh = impl.uct_search(game, (), 0, rng)
    refuses(
        impl, "best_action", fresh, rng, what="a root with no child", naming=("root",)
    )
    unvisited = impl.puct_search(game, (), 1, evaluate, rng)
    what = "a root with no visited child"
    refuses(impl, "best_action", unvisited, rng, what=what, naming=("root",))
    searched = impl.uct_search(game, (), n, rng)
    for rule in ("visit", "values", "Visits"):
        what = f"rule = {rule!r}"
        refuses(impl, "best_action", searched, rng, rule, what=what, naming=("rule",))
    for rule in ("visits", "value"):
        accepts(impl, "best_action", searched, rng, rule, what=f"rule = {rule!r}")

    for seed in (-1, -2, 1.5, True):
        what = f"seed = {seed!r}"
        refuses(impl, "uct_policy", game, 2, seed=seed, what=what, naming=("seed",))
    for seed in (0, 3):
        accepts(impl, "uct_policy", game, 2, seed=seed, what=f"seed = {seed}")
    accepts(impl, "uct_policy", game, 2, what="the default seed")


def _negative(k: int, where: tuple[int, int]) -> np.ndarray:
    """Priors over ``k`` moves, -0.25 at both places of ``where``, summing to 1."""
    p = np.zeros(k)
    p[list(where)] = -0.25
    rest = [a for a in range(k) if a not in where]
    if rest:
        p[rest] = 1.5 / len(rest)
    else:  # k = 2: one negative entry
        p = np.array([1.25, -0.25])
    return p


# ---------------------------------------------------------------------------- AlphaZero
@st.composite
def _alphazero_inputs(draw: Any) -> dict[str, Any]:
    k = draw(st.integers(2, 6))
    w = draw(hnp.arrays(np.float64, (k,), elements=st.floats(0.1, 1.0)))
    counts = draw(hnp.arrays(np.int64, (k,), elements=st.integers(0, 20)))
    counts[draw(st.integers(0, k - 1))] = draw(st.integers(1, 20))
    return {
        "priors": w / w.sum(),
        "counts": counts,
        "where": draw(two_places(k)),
        "seed": draw(st.integers(0, 2**16)),
    }


@theorem(
    id="alphazero-inputs-refused",
    title="AlphaZero's root noise and move distribution refuse bad priors, counts and parameters",
    statement=r"""
The root noise $(1 - \epsilon) P + \epsilon \eta$, $\eta \sim \text{Dirichlet}(\alpha)$,
takes priors $P$, a non-empty vector in the simplex, $\alpha > 0$ and
$\epsilon \in [0, 1]$; the move distribution
$\pi(a) \propto N(s, a)^{1 / \tau}$ non-empty counts $N \ge 0$, finite, not all 0, and a
temperature $\tau \ge 0$. Given priors of 0 or 2 dimensions, empty, negative at two
entries (summing to 1 nonetheless), summing to $0.5$ or $2$, or with NaN entries,
`dirichlet_noise` raises `ValueError` naming `priors`; given
$\alpha \in \{0, -0.5, \text{NaN}\}$ naming `alpha`; given
$\epsilon \in \{-0.5, 1.5, \text{NaN}\}$ naming `epsilon`. Given counts of 0 or 2
dimensions, empty, negative at two entries, infinite, NaN, or all 0, `visit_policy`
names `counts`; given $\tau \in \{-0.5, -1.5, \text{NaN}\}$, `temperature`. The edges
are valid: $\epsilon \in \{0, 1\}$, one-hot priors, $\tau = 0$, counts with zeros.
""",
    source=SOURCE + "; Silver et al. (2017), AlphaGo Zero, Methods",
    uses=("dirichlet_noise", "visit_policy"),
    strategy=_alphazero_inputs(),
    chapter="contracts",
)
def check_alphazero_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    p, counts, (i, j) = ex["priors"], ex["counts"], ex["where"]
    k = p.size
    rng = np.random.default_rng(ex["seed"])
    noise = "dirichlet_noise"
    nan_p = p.copy()
    nan_p[[i, j]] = np.nan
    for priors, what in [
        (np.float64(1.0), "a 0-d prior"),
        (p[None, :], f"priors of shape (1, {k})"),
        (np.zeros(0), "no priors"),
        (_negative(k, (i, j)), f"priors {_negative(k, (i, j)).tolist()}"),
        (p * 0.5, "priors summing to 0.5"),
        (p * 2.0, "priors summing to 2"),
        (nan_p, "priors with NaN entries"),
    ]:
        refuses(impl, noise, priors, 0.3, 0.25, rng, what=what, naming=("priors",))
    for alpha in (0.0, -0.5, float("nan")):
        what = f"alpha = {alpha}"
        refuses(impl, noise, p, alpha, 0.25, rng, what=what, naming=("alpha",))
    for eps in (-0.5, 1.5, float("nan")):
        what = f"epsilon = {eps}"
        refuses(impl, noise, p, 0.3, eps, rng, what=what, naming=("epsilon",))
    for eps in (0.0, 1.0):
        accepts(impl, noise, p, 0.3, eps, rng, what=f"epsilon = {eps}")
    accepts(impl, noise, np.eye(k)[i], 0.3, 0.25, rng, what="one-hot priors")

    vp = "visit_policy"
    c = counts.astype(float)
    negative, inf, nan = c.copy(), c.copy(), c.copy()
    negative[[i, j]], inf[[i, j]], nan[[i, j]] = -0.5, np.inf, np.nan
    for bad, what in [
        (np.float64(3.0), "a 0-d count"),
        (c[None, :], f"counts of shape (1, {k})"),
        (np.zeros(0), "no counts"),
        (negative, f"counts {negative.tolist()}"),
        (inf, "infinite counts"),
        (nan, "NaN counts"),
        (np.zeros(k), "all-zero counts"),
    ]:
        refuses(impl, vp, bad, 1.0, what=what, naming=("counts",))
    for tau in (-0.5, -1.5, float("nan")):
        what = f"temperature = {tau}"
        refuses(impl, vp, counts, tau, what=what, naming=("temperature",))
    with_zero = counts.copy()
    with_zero[i] = 0
    with_zero[j] = max(1, int(with_zero[j]))
    for tau in (0.0, 1.0):
        accepts(
            impl, vp, with_zero, tau, what=f"counts {with_zero.tolist()}, tau = {tau}"
        )
