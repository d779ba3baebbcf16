"""The input contract of experience replay (reference/replay.py): n-step transitions and
targets, prioritized replay's probabilities and weights, and the sum tree."""

from __future__ import annotations

from typing import Any

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from .._judging import call, refuses
from ..registry import theorem
from ._common import float_arrays

SOURCE = (
    "DESIGN.md, the data model: anything invalid raises ValueError naming what is wrong "
    "and where; CS229 notes, deep-dive on DQN and its variants"
)
SCHAUL = "Schaul et al. (2016), Prioritized experience replay"

#: Numbers that are not valid where a number in [0, 1] is asked for.
_NOT_UNIT: tuple[Any, ...] = (-0.5, 1.5, np.nan, True, "0.5", None)


def _resized(x: np.ndarray, n: int) -> np.ndarray:
    """``x`` cut to ``n`` rows, or with its first row repeated up to ``n``."""
    if n <= x.shape[0]:
        return x[:n].copy()
    return np.concatenate([x, np.repeat(x[:1], n - x.shape[0], axis=0)])


# --------------------------------------------------------------------- n-step transitions
@st.composite
def _streams(draw: Any) -> dict[str, Any]:
    T = draw(st.integers(2, 7))
    A = draw(st.integers(1, 3))
    return {
        "r": draw(float_arrays(T)),
        "terminated": draw(hnp.arrays(np.bool_, T)),
        "truncated": draw(hnp.arrays(np.bool_, T)),
        "q_next": draw(float_arrays((T, A))),
        "gamma": draw(st.floats(0.0, 1.0)),
        "n": draw(st.integers(1, 4)),
    }


def _stream_args(name: str, ex: dict[str, Any], **changes: Any) -> list[Any]:
    """The positional arguments of ``name`` for the stream ``ex``, with ``changes``."""
    args = {
        "r_t": ex["r"],
        "terminated_t": ex["terminated"],
        "truncated_t": ex["truncated"],
        "q_next_t": ex["q_next"],
        "gamma": ex["gamma"],
        "n": ex["n"],
    }
    args.update(changes)
    if name == "n_step_transitions":
        del args["q_next_t"]
    return list(args.values())


@theorem(
    id="n-step-inputs-refused",
    title="The n-step transitions and targets refuse invalid replay streams",
    statement=r"""
A replay stream of $T \ge 1$ transitions gives the $n$-step transitions
(`n_step_transitions`) and targets $y_i = R_i + \gamma^{m_i} \max_a Q(s'_{i + m_i - 1}, a)$
(`n_step_targets`) a reward vector $r \in \mathbb{R}^T$, two boolean vectors of $T$ flags
(`terminated_t`, `truncated_t`), a discount $\gamma \in [0, 1]$ (the ends accepted), an
integer $n \ge 1$ ($n = 1$ accepted) and, for the targets, next-state values of shape
$(T, A)$ with $A \ge 1$. Given an empty stream or rewards that are not a finite vector, they
raise `ValueError` naming `r_t`; flags that are integers or strings, or $T \pm 1$ of them,
naming the flags' argument; $\gamma \in \{-0.5, 1.5\}$, NaN, a boolean or not a number,
naming `gamma`; $n \in \{0, -1\}$, a boolean or a non-integer, naming `n`; next-state
values with $T \pm 1$ rows or no column, naming `q_next_t`.
""",
    source=SOURCE + "; Sutton & Barto (2018), equation (7.1)",
    uses=("n_step_transitions", "n_step_targets"),
    strategy=_streams(),
    chapter="contracts",
)
def check_n_step_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    r, q = ex["r"], ex["q_next"]
    T = q.shape[0]
    nothing = np.zeros(0, dtype=bool)
    bad_r = r.copy()
    bad_r[-1] = np.nan

    def refused(name: str, what: str, token: str, **changes: Any) -> None:
        args = _stream_args(name, ex, **changes)
        refuses(impl, name, *args, what=what, naming=(token,))

    for name in ("n_step_transitions", "n_step_targets"):
        for gamma in (0.0, 1.0, 0, 1):
            call(impl, name, *_stream_args(name, ex, gamma=gamma))
        call(impl, name, *_stream_args(name, ex, n=1))

        refused(
            name,
            "an empty stream",
            "r_t",
            r_t=np.zeros(0),
            terminated_t=nothing,
            truncated_t=nothing,
        )
        refused(name, "rewards with a NaN", "r_t", r_t=bad_r)
        refused(name, "rewards of shape (T, 1)", "r_t", r_t=r[:, None])
        for flag, flags in (
            ("terminated_t", ex["terminated"]),
            ("truncated_t", ex["truncated"]),
        ):
            for bad, what in [
                (flags.astype(np.int64), "integer flags"),
                (np.where(flags, "1", "0"), "flags as strings"),
                (_resized(flags, T - 1), f"{T - 1} flags for T = {T}"),
                (_resized(flags, T + 1), f"{T + 1} flags for T = {T}"),
            ]:
                refused(name, f"{flag}: {what}", flag, **{flag: bad})
        for gamma in _NOT_UNIT:
            refused(name, f"gamma = {gamma!r}", "gamma", gamma=gamma)
        for n in (0, -1, True, 1.5, 2.0):
            refused(name, f"n = {n!r}", "n", n=n)
    for bad_q in (_resized(q, T - 1), _resized(q, T + 1), np.zeros((T, 0))):
        refuses(
            impl,
            "n_step_targets",
            *_stream_args("n_step_targets", ex, q_next_t=bad_q),
            what=f"q_next_t of shape {bad_q.shape} for T = {T}",
            naming=("q_next_t",),
        )


# ---------------------------------------------------------------------- prioritized replay
@st.composite
def _priorities(draw: Any) -> dict[str, Any]:
    N = draw(st.integers(2, 6))
    p = draw(float_arrays(N, elements=st.floats(1e-3, 100.0)))
    w = draw(float_arrays(N, elements=st.floats(0.01, 1.0)))
    i = draw(st.integers(0, N - 2))
    return {
        "priorities": p,
        "probs": w / w.sum(),
        "alpha": draw(st.floats(0.0, 1.0)),
        "beta": draw(st.floats(0.0, 1.0)),
        "where": (i, draw(st.integers(i + 1, N - 1))),
    }


@theorem(
    id="per-inputs-refused",
    title="Prioritized replay refuses invalid priorities, probabilities and exponents",
    statement=r"""
Prioritized replay's probabilities $P(i) = p_i^\alpha / \sum_k p_k^\alpha$
(`per_probabilities`) take a non-empty vector of priorities $p_i > 0$ and an exponent
$\alpha \in [0, 1]$; its importance weights $w_i \propto (N P(i))^{-\beta}$ (`per_weights`)
take a non-empty vector of probabilities $P(i) > 0$ summing to 1 and $\beta \in [0, 1]$;
the ends $0$ and $1$ of the exponents are accepted. Given no priority, a matrix of them,
or priorities with a NaN, a $0$ or a negative entry, `per_probabilities` raises
`ValueError` naming `priorities`; given no probability, a $0$ or a negative one among
probabilities summing to 1, or probabilities summing to $1.5$, `per_weights` raises it
naming `probs`; given $\alpha$ or $\beta$ in $\{-0.5, 1.5\}$, NaN, a boolean or not a
number, they name `alpha` or `beta`.
""",
    source=SOURCE + f"; {SCHAUL}, equation (1) and section 3.4",
    uses=("per_probabilities", "per_weights"),
    strategy=_priorities(),
    chapter="contracts",
)
def check_per_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    p, P, (i, j) = ex["priorities"], ex["probs"], ex["where"]
    for a in (0.0, 1.0, 0, 1, ex["alpha"]):
        call(impl, "per_probabilities", p, a)
    for b in (0.0, 1.0, 0, 1, ex["beta"]):
        call(impl, "per_weights", P, b)

    def bad_priorities(what: str, bad: np.ndarray) -> None:
        refuses(
            impl,
            "per_probabilities",
            bad,
            ex["alpha"],
            what=what,
            naming=("priorities",),
        )

    def bad_probs(what: str, bad: np.ndarray) -> None:
        refuses(impl, "per_weights", bad, ex["beta"], what=what, naming=("probs",))

    bad_priorities("no priorities", np.zeros(0))
    bad_priorities("priorities of shape (N, 1)", p[:, None])
    for value in (np.nan, 0.0, -0.5):
        bad = p.copy()
        bad[[i, j]] = value
        bad_priorities(f"priorities with p[{i}] = p[{j}] = {value}", bad)
    bad_probs("no probabilities", np.zeros(0))
    rest = np.arange(P.size) != i
    for value in (0.0, -0.25):
        # the other entries scaled so that the sum stays 1
        bad = np.where(rest, P * (1.0 - value) / P[rest].sum(), value)
        bad_probs(f"probabilities with P[{i}] = {value} summing to 1", bad)
    bad_probs("probabilities summing to 1.5", 1.5 * P)
    for value in _NOT_UNIT:
        refuses(
            impl,
            "per_probabilities",
            p,
            value,
            what=f"alpha = {value!r}",
            naming=("alpha",),
        )
        refuses(
            impl, "per_weights", P, value, what=f"beta = {value!r}", naming=("beta",)
        )


# ----------------------------------------------------------------------------- the sum tree
@st.composite
def _trees(draw: Any) -> dict[str, Any]:
    capacity = draw(st.integers(2, 9))
    return {
        "capacity": capacity,
        "priorities": draw(float_arrays(capacity, elements=st.floats(0.0, 10.0))),
        "index": draw(st.integers(0, capacity - 1)),
        "seed": draw(st.integers(0, 2**32 - 1)),
    }


@theorem(
    id="sum-tree-inputs-refused",
    title="The sum tree refuses invalid capacities, indices, priorities, masses and batches",
    statement=r"""
A sum tree over $N$ priorities (`SumTree`) takes a capacity $N \ge 1$ (an integer;
$N = 1$ accepted); `update(i, p)` takes an integer index $0 \le i < N$ and a finite
priority $p \ge 0$ ($p = 0$ accepted); `find(u)` takes masses $u \in [0, T]$, $T$ the
total priority (both ends accepted), and needs $T > 0$; `sample(B, rng)` takes an integer
$B \ge 1$. Given a capacity in $\{0, -1\}$, a boolean or a non-integer, the constructor
raises `ValueError` naming `capacity`; given an index $-1$, $N$ or $N + 1$, a boolean or
a non-integer, `update` names `index`; given a priority $-0.5$, $\pm\infty$, NaN, a
boolean or not a number, `priority`; given a mass $-0.5$, $T + 1$ or NaN, `find` names
`mass`, and on an empty tree ($T = 0$) it names `total`; given a batch size in
$\{0, -1\}$, a boolean or a non-integer, `sample` names `batch_size`.
""",
    source=SOURCE + f"; {SCHAUL}, appendix B.2.1",
    uses=("SumTree",),
    strategy=_trees(),
    chapter="contracts",
)
def check_sum_tree_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    N, priorities, k = ex["capacity"], ex["priorities"], ex["index"]
    for bad in (0, -1, True, 2.5, "3", None):
        refuses(impl, "SumTree", bad, what=f"capacity {bad!r}", naming=("capacity",))
    call(impl, "SumTree", 1)
    empty = call(impl, "SumTree", N)
    refuses(
        empty, "find", np.zeros(1), what="a mass for an empty tree", naming=("total",)
    )

    tree = call(impl, "SumTree", N)
    tree.update(0, 0.0)
    for i, p in enumerate(priorities):
        tree.update(i, float(p))
    tree.update(k, float(priorities[k]) + 1.0)
    for bad_index in (-1, N, N + 1, True, 1.5, "0", None):
        refuses(
            tree,
            "update",
            bad_index,
            1.0,
            what=f"index {bad_index!r}",
            naming=("index",),
        )
    for bad_priority in (-0.5, np.inf, -np.inf, np.nan, True, "1", None):
        refuses(
            tree,
            "update",
            k,
            bad_priority,
            what=f"priority {bad_priority!r}",
            naming=("priority",),
        )
    total = float(tree.total)
    call(tree, "find", np.array([0.0, total]))
    for bad_mass in (-0.5, total + 1.0, np.nan):
        refuses(
            tree,
            "find",
            np.array([total / 2, bad_mass]),
            what=f"mass {bad_mass!r}",
            naming=("mass",),
        )
    rng = np.random.default_rng(ex["seed"])
    call(tree, "sample", 1, rng)
    for bad_batch in (0, -1, True, 1.5, "2", None):
        refuses(
            tree,
            "sample",
            bad_batch,
            rng,
            what=f"batch_size {bad_batch!r}",
            naming=("batch_size",),
        )
