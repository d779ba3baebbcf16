"""The input contract of the TD targets, errors, returns and eligibility traces."""

from __future__ import annotations

from typing import Any

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from .._judging import accepts, refuses
from ..registry import TheoremViolation, theorem
from ._common import float_arrays, two_places

SOURCE = (
    "DESIGN.md, the data model: anything invalid raises ValueError naming what is wrong "
    "and where; Sutton & Barto (2018), sections 6.1-6.7 (TD(0), SARSA, Expected SARSA, "
    "Q-learning, Double Q-learning), 7.1 (n-step returns) and 12.1-12.3 (lambda-returns, "
    "eligibility traces); CS229 lecture notes (TD learning and Q-learning)"
)

#: Entries no discount or trace parameter may hold: below 0, above 1, not finite.
OUTSIDE_UNIT = (-0.5, 1.5, np.nan, np.inf, -np.inf)


# ---------------------------------------------------------------- returns and targets
@st.composite
def _trajectories(draw: Any) -> dict[str, Any]:
    T = draw(st.integers(3, 7))
    return {
        "r": draw(float_arrays((T,))),
        "d": draw(
            hnp.arrays(
                np.float64,
                (T,),
                elements=st.sampled_from([0.0, 1.0]) | st.floats(0.0, 1.0, width=32),
            )
        ),
        "v": draw(float_arrays((T,))),
        "where": draw(two_places(T)),
        "n": draw(st.integers(1, T + 1)),
        "lam": draw(st.floats(0.0, 1.0, width=32)),
        "lams": draw(
            hnp.arrays(np.float64, (T,), elements=st.floats(0.0, 1.0, width=32))
        ),
    }


@theorem(
    id="td-returns-inputs-refused",
    title="The TD targets and returns refuse invalid trajectories",
    statement=r"""
A trajectory of $T \ge 1$ transitions is three real vectors of shape $(T,)$: the rewards
`r_t`, the discounts `discount_t` $\in [0, 1]^T$ and the next values `v_t`; a trace
parameter `lambda_` is a number in $[0, 1]$ or a vector of them of shape $(T,)$, and the
horizon of an $n$-step return is an integer $n \ge 1$. Given anything else, the Monte Carlo
returns $G_i = r_i + \gamma_i G_{i+1}$ (`discounted_returns`), the $n$-step returns
$G_{i:i+n}$ (`n_step_return`) and the $\lambda$-returns $G^\lambda_i$ (`lambda_returns`)
raise `ValueError`, and the message names the argument: for two discounts
$\gamma_i, \gamma_j \notin [0, 1]$ ($-0.5$, $1.5$ or not finite), $i < j$, whatever the
valid discounts before them ($0$, $1$ or between), it names `discount_t[i]`; for `r_t`
empty, 0-d or 2-d, or of booleans, complex numbers or a list of booleans, `r_t`; for
`discount_t` or `v_t` one entry too short or too long, or of booleans, that argument; for
$n \in \{0, -1, 2.0, \mathrm{True}\}$, `n`; for `lambda_` below 0, above 1, not finite,
`True`, of the wrong length or 2-d, `lambda_`. The elementwise target
$r_t + \gamma_t v_t$ (`td_target`) and error $r_t + \gamma_t v_t - v_{t-1}$ (`td_error`)
refuse booleans and complex numbers the same way, naming the argument. The boundary is
accepted: discounts and $\lambda$ of exactly $0$ and $1$, a per-step `lambda_`,
integer rewards, $n = 1$ and $n > T$; and without `v_T` the returns are those of
$v_T = 0$, an episode run to its end.
""",
    source=SOURCE,
    uses=(
        "td_target",
        "td_error",
        "discounted_returns",
        "n_step_return",
        "lambda_returns",
    ),
    strategy=_trajectories(),
    chapter="contracts",
)
def check_td_returns_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    r, d, v, (i, j), n = ex["r"], ex["d"], ex["v"], ex["where"], ex["n"]
    T = r.size
    lam, lams = ex["lam"], ex["lams"].copy()

    # the boundary is accepted
    d_edge = d.copy()
    d_edge[0], d_edge[-1] = 0.0, 1.0
    lams[0], lams[-1] = 0.0, 1.0
    what = f"discounts {d_edge.tolist()}"
    accepts(impl, "discounted_returns", r, d_edge, what=what)
    accepts(impl, "discounted_returns", r.astype(np.int64), d_edge, what="int rewards")
    for k in (1, n, T + 1):
        accepts(impl, "n_step_return", r, d_edge, v, k, what=f"{what} and n = {k}")
    for lam_ok in (0.0, 1.0, lam, lams):
        accepts(
            impl, "lambda_returns", r, d_edge, v, lam_ok, what=f"lambda_ = {lam_ok}"
        )
    accepts(impl, "td_target", r, d_edge, v, what=what)
    accepts(impl, "td_error", v, r, d_edge, v, what=what)
    G = np.asarray(accepts(impl, "discounted_returns", r, d, what=what), dtype=float)
    G_0 = np.asarray(
        accepts(impl, "discounted_returns", r, d, 0.0, what=what), dtype=float
    )
    if not np.array_equal(G, G_0):
        raise TheoremViolation(
            f"discounted_returns without v_T gave {G}, with v_T = 0 {G_0}: "
            "an episode run to its end bootstraps from nothing"
        )

    # discounts outside [0, 1]: the first of them is named
    for first, last in sorted({(i, j), (1, T - 1)}):
        for bad in OUTSIDE_UNIT:
            for before in (d, np.zeros(T), np.ones(T)):
                d_bad = before.copy()
                d_bad[[first, last]] = bad
                what = f"discount_t = {d_bad.tolist()}"
                naming = (f"discount_t[{first}]",)
                refuses(impl, "discounted_returns", r, d_bad, what=what, naming=naming)
                refuses(impl, "n_step_return", r, d_bad, v, n, what=what, naming=naming)
                refuses(
                    impl, "lambda_returns", r, d_bad, v, lam, what=what, naming=naming
                )

    # rewards that are not a non-empty vector of real numbers
    for r_bad, d_for, what in [
        (np.zeros(0), np.zeros(0), "empty r_t"),
        (np.float64(1.0), np.float64(0.5), "a 0-d r_t"),
        (np.zeros((T, 2)), np.full((T, 2), 0.5), "a 2-d r_t"),
        (np.zeros(T, dtype=bool), d, "boolean r_t"),
        ([True] * T, d, "r_t a list of booleans"),
        (r.astype(complex), d, "complex r_t"),
    ]:
        refuses(impl, "discounted_returns", r_bad, d_for, what=what, naming=("r_t",))
        refuses(
            impl, "n_step_return", r_bad, d_for, d_for, n, what=what, naming=("r_t",)
        )
        refuses(
            impl, "lambda_returns", r_bad, d_for, d_for, lam, what=what, naming=("r_t",)
        )

    # discount_t and v_t of the wrong length or type
    for length in (T - 1, T + 1):
        what = f"discount_t of length {length} for T = {T}"
        short = np.full(length, 0.5)
        refuses(impl, "discounted_returns", r, short, what=what, naming=("discount_t",))
        refuses(
            impl, "n_step_return", r, short, v, n, what=what, naming=("discount_t",)
        )
        what = f"v_t of length {length} for T = {T}"
        refuses(
            impl, "n_step_return", r, d, np.zeros(length), n, what=what, naming=("v_t",)
        )
        refuses(
            impl,
            "lambda_returns",
            r,
            d,
            np.zeros(length),
            lam,
            what=what,
            naming=("v_t",),
        )
    bools = np.ones(T, dtype=bool)
    what = "boolean discount_t"
    refuses(impl, "discounted_returns", r, bools, what=what, naming=("discount_t",))
    refuses(impl, "n_step_return", r, d, bools, n, what="boolean v_t", naming=("v_t",))

    # horizons that are not positive integers
    for n_bad in (0, -1, 2.0, True):
        refuses(
            impl, "n_step_return", r, d, v, n_bad, what=f"n = {n_bad!r}", naming=("n",)
        )

    # trace parameters outside [0, 1], of the wrong shape or type
    lam_bads: list[tuple[Any, str]] = [(x, f"lambda_ = {x}") for x in OUTSIDE_UNIT]
    for bad in (-0.5, 1.5, np.nan):
        per_step = ex["lams"].copy()
        per_step[[i, j]] = bad
        lam_bads.append((per_step, f"lambda_ = {per_step.tolist()}"))
    lam_bads += [
        (True, "lambda_ = True"),
        (np.full(T - 1, 0.5), f"lambda_ of length {T - 1} for T = {T}"),
        (np.full(T + 1, 0.5), f"lambda_ of length {T + 1} for T = {T}"),
        (np.full((T, 1), 0.5), f"lambda_ of shape {(T, 1)}"),
    ]
    for lam_bad, what in lam_bads:
        refuses(
            impl, "lambda_returns", r, d, v, lam_bad, what=what, naming=("lambda_",)
        )

    # the elementwise target and error refuse what is not real numbers
    for unreal, what in [(bools, "booleans"), (r.astype(complex), "complex numbers")]:
        refuses(impl, "td_target", unreal, d, v, what=f"r_t of {what}", naming=("r_t",))
        refuses(impl, "td_target", r, d, unreal, what=f"v_t of {what}", naming=("v_t",))
        refuses(
            impl,
            "td_error",
            unreal,
            r,
            d,
            v,
            what=f"v_tm1 of {what}",
            naming=("v_tm1",),
        )
    refuses(impl, "td_target", True, 0.5, 1.0, what="r_t = True", naming=("r_t",))


# ---------------------------------------------------------------- action-value targets
@st.composite
def _action_values(draw: Any) -> dict[str, Any]:
    A = draw(st.integers(2, 4))
    B = draw(st.integers(2, 4))
    logits = draw(float_arrays((A,), 3.0))
    probs = np.exp(logits) / np.exp(logits).sum()
    return {
        "q0": draw(float_arrays((A,))),
        "q1": draw(float_arrays((A,))),
        "Q0": draw(float_arrays((B, A))),
        "Q1": draw(float_arrays((B, A))),
        "probs": probs,
        "actions": draw(hnp.arrays(np.int64, (B,), elements=st.integers(0, A - 1))),
        "r": draw(st.floats(-10.0, 10.0, width=32)),
        "d": draw(st.floats(0.0, 1.0, width=32)),
        "where": draw(two_places(B)),
        "zero": draw(st.integers(0, A - 1)),
    }


#: The TD errors that index a row of action values with the action taken, a_tm1.
ERRORS = (
    "sarsa_td_error",
    "expected_sarsa_td_error",
    "q_learning_td_error",
    "double_q_learning_td_error",
)


def _error_args(
    name: str, q_tm1: Any, a_tm1: Any, r: Any, d: Any, q_t: Any, extra: Any
) -> tuple[Any, ...]:
    """The arguments of the TD error ``name``: ``extra`` is a_t, probs_t or q_t_selector."""
    if name == "q_learning_td_error":
        return (q_tm1, a_tm1, r, d, q_t)
    return (q_tm1, a_tm1, r, d, q_t, extra)


@theorem(
    id="td-errors-inputs-refused",
    title="The TD errors of action values refuse invalid rows, actions and distributions",
    statement=r"""
The TD errors of action values read rows $q \in \mathbb{R}^{\dots \times A}$ (a last
axis of $A \ge 1$ actions) and actions $a \in \{0, \dots, A - 1\}$, one integer per row:
an integer for one row $q_{t-1} \in \mathbb{R}^A$, an integer array of shape $(B,)$ for
$B$ rows. Given anything else, the SARSA, Expected SARSA, Q-learning and Double
Q-learning TD errors (`sarsa_td_error`, `expected_sarsa_td_error`,
`q_learning_td_error`, `double_q_learning_td_error`) raise `ValueError` naming the
argument: for one row, an action $-1$, $A$ or $A + 1$, a boolean or a float names
`a_tm1` (and `a_t` in SARSA); for $B$ rows, actions with two entries in
$\{-1, A, A + 1\}$, one action too many or too few, or one integer for all rows, names
`a_tm1`; a 0-d
`q_tm1`, or one with no actions (shape $(0,)$ or $(B, 0)$), names `q_tm1`. The single
estimator $\max_a \hat Q(a)$ (`max_estimate`) names `q_hat` for the same rows; the
double estimator $\hat Q_2(\arg\max_a \hat Q_1(a))$ (`double_max_estimate`) names
`q_selector` and `q_value` when their shapes differ by an action. The Expected SARSA
target $r + \gamma \sum_a \pi(a \mid s') q(a)$ (`expected_sarsa_target`) names `probs_t`
when $\pi$ has one action too many or too few (its entries summing to 1), an entry
$\pi(a) < 0$ in a row summing to 1, or a row of nonnegative entries summing to $1.5$.
The boundary is accepted: every action $0, \dots, A - 1$ of one row, a valid action per
row of a batch, one row as a vector, and $q(a) = -\infty$ at an action of probability
$\pi(a) = 0$, where the target stays finite.
""",
    source=SOURCE,
    uses=(
        *ERRORS,
        "expected_sarsa_target",
        "max_estimate",
        "double_max_estimate",
    ),
    strategy=_action_values(),
    chapter="contracts",
)
def check_td_errors_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    q0, q1, Q0, Q1, probs = ex["q0"], ex["q1"], ex["Q0"], ex["Q1"], ex["probs"]
    r, d, actions, (i, j) = ex["r"], ex["d"], ex["actions"], ex["where"]
    B, A = Q0.shape
    probs_B = np.tile(probs, (B, 1))
    extra_1 = {
        "sarsa_td_error": 0,
        "expected_sarsa_td_error": probs,
        "double_q_learning_td_error": q0,
        "q_learning_td_error": None,
    }
    extra_B = {
        "sarsa_td_error": actions,
        "expected_sarsa_td_error": probs_B,
        "double_q_learning_td_error": Q0,
        "q_learning_td_error": None,
    }

    for name in ERRORS:
        # one row: every action is accepted, the others refused
        for a in range(A):
            args = _error_args(name, q0, a, r, d, q1, extra_1[name])
            accepts(impl, name, *args, what=f"one row of {A} actions and a_tm1 = {a}")
        for a_bad in (-1, A, A + 1, True, 1.0):
            args = _error_args(name, q0, a_bad, r, d, q1, extra_1[name])
            what = f"one row of {A} actions and a_tm1 = {a_bad!r}"
            refuses(impl, name, *args, what=what, naming=("a_tm1",))
        # a batch of rows: one valid action per row
        args = _error_args(name, Q0, actions, r, d, Q1, extra_B[name])
        accepts(impl, name, *args, what=f"{B} rows and actions {actions.tolist()}")
        outside = []
        for pair in ((-1, A), (-1, -1), (A, A), (A + 1, A + 1)):
            bad = actions.copy()
            bad[[i, j]] = pair
            outside.append((bad, f"actions {bad.tolist()} for A = {A}"))
        for a_bad, what in [
            *outside,
            (np.zeros(B + 1, dtype=np.int64), f"{B + 1} actions for {B} rows"),
            (np.zeros(B - 1, dtype=np.int64), f"{B - 1} actions for {B} rows"),
            (0, f"one action 0 for {B} rows"),
        ]:
            args = _error_args(name, Q0, a_bad, r, d, Q1, extra_B[name])
            refuses(impl, name, *args, what=what, naming=("a_tm1",))
        # rows with no actions
        for q_bad, what in [
            (np.float64(1.0), "a 0-d q_tm1"),
            (np.zeros(0), "q_tm1 of shape (0,)"),
            (np.zeros((B, 0)), f"q_tm1 of shape {(B, 0)}"),
        ]:
            args = _error_args(name, q_bad, 0, r, d, q1, extra_1[name])
            refuses(impl, name, *args, what=what, naming=("q_tm1",))

    # SARSA's next action is checked like the first
    for a_bad in (-1, A, True):
        what = f"one row of {A} actions and a_t = {a_bad!r}"
        refuses(
            impl, "sarsa_td_error", q0, 0, r, d, q1, a_bad, what=what, naming=("a_t",)
        )

    # the estimators of max_a E[Qhat(a)]
    accepts(impl, "max_estimate", q0, what="one row")
    accepts(impl, "max_estimate", Q0, what=f"rows of shape {Q0.shape}")
    accepts(impl, "max_estimate", Q0[None], what=f"rows of shape {Q0[None].shape}")
    for q_bad, what in [
        (np.float64(1.0), "a 0-d q_hat"),
        (np.zeros(0), "q_hat of shape (0,)"),
        (np.zeros((B, 0)), f"q_hat of shape {(B, 0)}"),
        (np.zeros((2, B, 0)), f"q_hat of shape {(2, B, 0)}"),
    ]:
        refuses(impl, "max_estimate", q_bad, what=what, naming=("q_hat",))
    accepts(impl, "double_max_estimate", Q0, Q1, what=f"two tables of shape {Q0.shape}")
    for sel, val in [(Q0, Q1[:, :-1]), (Q0[:, :-1], Q1)]:
        what = f"q_selector of shape {sel.shape} and q_value of shape {val.shape}"
        naming = ("q_selector", "q_value")
        refuses(impl, "double_max_estimate", sel, val, what=what, naming=naming)

    # the Expected SARSA target's distribution
    c = ex["zero"]
    p_zero = probs.copy()
    p_zero[c] = 0.0
    p_zero /= p_zero.sum()
    q_inf = q1.copy()
    q_inf[c] = -np.inf
    what = f"q_t[{c}] = -inf where probs_t[{c}] = 0"
    with np.errstate(invalid="ignore"):  # 0 * -inf, where it must not count
        out = accepts(impl, "expected_sarsa_target", r, d, q_inf, p_zero, what=what)
    if not np.all(np.isfinite(np.asarray(out, dtype=float))):
        raise TheoremViolation(
            f"expected_sarsa_target gave {out!r} for {what}: an action never taken "
            "must not enter the expectation"
        )
    p_neg = np.zeros(A)
    p_neg[0], p_neg[1] = 1.25, -0.25
    p_big = probs * 1.5
    short = probs[:-1] / probs[:-1].sum()
    rows_bad = probs_B.copy()
    rows_bad[[i, j]] = p_big
    for p_bad, q_for, what in [
        (short, q1, f"probs_t of length {A - 1} for {A} actions"),
        (np.append(probs, 0.0), q1, f"probs_t of length {A + 1} for {A} actions"),
        (p_neg, q1, f"probs_t = {p_neg.tolist()}"),
        (p_big, q1, f"probs_t summing to {p_big.sum()}"),
        (rows_bad, Q1, f"rows {i} and {j} of probs_t summing to {p_big.sum()}"),
    ]:
        refuses(
            impl,
            "expected_sarsa_target",
            r,
            d,
            q_for,
            p_bad,
            what=what,
            naming=("probs_t",),
        )


# ---------------------------------------------------------------- eligibility traces
@st.composite
def _traces(draw: Any) -> dict[str, Any]:
    S = draw(st.integers(2, 5))
    A = draw(st.integers(2, 3))
    return {
        "e": draw(hnp.arrays(np.float64, (S,), elements=st.floats(0.0, 3.0, width=32))),
        "E": draw(
            hnp.arrays(np.float64, (S, A), elements=st.floats(0.0, 3.0, width=32))
        ),
        "s": draw(st.integers(0, S - 1)),
        "a": draw(st.integers(0, A - 1)),
        "d": draw(st.floats(0.0, 1.0, width=32)),
        "lam": draw(st.floats(0.0, 1.0, width=32)),
    }


@theorem(
    id="eligibility-trace-inputs-refused",
    title="The eligibility traces refuse invalid traces, entries and decay parameters",
    statement=r"""
A trace $e_{t-1}$ is an array of one entry per state (shape $(S,)$) or per state-action
pair (shape $(S, A)$); the entry visited is an index with one coordinate per axis, each in
range; the decay $\gamma \lambda$ has $\gamma, \lambda \in [0, 1]$. Given anything else,
the accumulating trace $e_t = \gamma \lambda e_{t-1} + \mathbf{1}\{x = x_t\}$
(`accumulating_trace`) and the replacing trace (`replacing_trace`) raise `ValueError`
naming the argument: a 0-d trace names `e_tm1`; an index with a coordinate $-1$, $S$ or
$S + 1$,
or one coordinate too many or too few, names `index`; `discount_t` $\notin [0, 1]$
($-0.5$, $1.5$, NaN) names `discount_t`, and `lambda_` $\notin [0, 1]$ names `lambda_`.
The boundary is accepted: states $0$ and $S - 1$, and $\gamma, \lambda \in \{0, 1\}$.
""",
    source=SOURCE,
    uses=("accumulating_trace", "replacing_trace"),
    strategy=_traces(),
    chapter="contracts",
)
def check_eligibility_trace_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    e, E, s, a, d, lam = ex["e"], ex["E"], ex["s"], ex["a"], ex["d"], ex["lam"]
    S = e.size
    for name in ("accumulating_trace", "replacing_trace"):
        for index in (0, S - 1, s):
            for d_ok, lam_ok in [(d, lam), (0.0, 1.0), (1.0, 0.0), (1.0, 1.0)]:
                what = f"index {index}, discount_t = {d_ok}, lambda_ = {lam_ok}"
                accepts(impl, name, e, index, d_ok, lam_ok, what=what)
        accepts(impl, name, E, (s, a), d, lam, what=f"index {(s, a)} of {E.shape}")
        what = "a 0-d trace"
        refuses(impl, name, np.float64(1.0), 0, d, lam, what=what, naming=("e_tm1",))
        for trace, index in [
            (e, -1),
            (e, S),
            (e, S + 1),
            (e, (s, 0)),
            (E, s),
            (E, (s, a, 0)),
            (E, (-1, a)),
            (E, (S, a)),
        ]:
            what = f"index {index!r} of a trace of shape {trace.shape}"
            refuses(impl, name, trace, index, d, lam, what=what, naming=("index",))
        for bad in (-0.5, 1.5, np.nan):
            what = f"discount_t = {bad}"
            refuses(impl, name, e, s, bad, lam, what=what, naming=("discount_t",))
            what = f"lambda_ = {bad}"
            refuses(impl, name, e, s, d, bad, what=what, naming=("lambda_",))
