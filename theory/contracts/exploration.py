"""The input contract of action selection: greedy, epsilon-greedy, softmax, UCB, sampling."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from hypothesis import strategies as st

from .._judging import refuses
from ..registry import theorem
from ._common import two_places

SOURCE = (
    "DESIGN.md, the data model: anything invalid raises ValueError naming what is wrong "
    "and where; CS229 notes, exploration vs exploitation; Sutton & Barto (2018), "
    "sections 2.2, 2.7 and 2.8"
)


@st.composite
def _selection_inputs(draw: Any) -> dict[str, Any]:
    batch = draw(st.sampled_from([(), (1,), (3,), (2, 2)]))
    A = draw(st.integers(2, 5))
    shape = (*batch, A)
    size = int(np.prod(shape))
    q = np.array(
        draw(
            st.lists(
                st.floats(-5.0, 5.0, allow_subnormal=False),
                min_size=size,
                max_size=size,
            )
        )
    ).reshape(shape)
    weights = np.array(
        draw(
            st.lists(
                st.floats(0.0, 1.0, allow_subnormal=False), min_size=size, max_size=size
            )
        )
    ).reshape(shape)
    weights[..., 0] += 0.5  # every row has some mass
    return {
        "q": q,
        "probs": weights / weights.sum(axis=-1, keepdims=True),
        "counts": np.array(
            draw(st.lists(st.integers(0, 9), min_size=size, max_size=size))
        ).reshape(shape),
        "where": draw(two_places(A)),
        "row_excess": draw(st.sampled_from([0.5, -0.5, 1e-6, -1e-6])),
        "seed": draw(st.integers(0, 2**32 - 1)),
    }


#: Probabilities that are not numbers in [0, 1].
NOT_PROBABILITIES: tuple[Any, ...] = (-0.5, 1.5, -1e-9, True, "0.5", math.nan)
#: Temperatures that are not positive numbers.
NOT_TEMPERATURES: tuple[Any, ...] = (0.0, -0.5, True, "1.0", math.nan)


def _bad_q(q: np.ndarray, where: tuple[int, int]) -> list[tuple[Any, str]]:
    """Value arrays with no axis of actions, NaN entries or entries that are not numbers."""
    nan_q = q.copy()
    nan_q[..., list(where)] = math.nan
    return [
        (np.array(1.0), "a 0-d q"),
        (np.zeros((3, 0)), "q of shape (3, 0)"),
        (np.zeros(0), "q of shape (0,)"),
        (nan_q, f"q with NaN at actions {where}"),
        (np.array(["a", "b"]), "q of strings"),
    ]


@theorem(
    id="action-selection-inputs-refused",
    title="Greedy, epsilon-greedy and softmax selection and sampling refuse invalid input",
    statement=r"""
Action values $q \in \mathbb{R}^{\dots \times A}$ have a last axis of $A \ge 1$ actions
and no NaN; $\epsilon$ is a number in $[0, 1]$; a temperature $\tau$ a number $> 0$; a
distribution $p$ has a last axis of entries $p_a \ge 0$ with $\sum_a p_a = 1$. Given
anything else, `greedy_probs`, `epsilon_greedy_probs`, `softmax_probs`,
`epsilon_greedy` and `sample` raise `ValueError` naming the argument: `q` (0-d, no
actions, NaN, not numbers; infinite, for softmax), `epsilon` ($\epsilon < 0$,
$\epsilon > 1$, NaN, a bool, a string), `tau` ($\tau \le 0$, NaN, a bool, a string),
`probs` (0-d, a negative entry, a row whose sum is not 1). The boundaries
$\epsilon \in \{0, 1\}$ and any $\tau > 0$ are accepted, and so are distributions of
one or more dimensions.
""",
    source=SOURCE + ", equations (2.10) and (13.2)",
    uses=(
        "greedy_probs",
        "epsilon_greedy_probs",
        "softmax_probs",
        "epsilon_greedy",
        "sample",
    ),
    strategy=_selection_inputs(),
    chapter="contracts",
)
def check_action_selection_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    q, p, where = ex["q"], ex["probs"], ex["where"]
    rng = np.random.default_rng(ex["seed"])

    for bad, what in _bad_q(q, where):
        refuses(impl, "greedy_probs", bad, what=what, naming=("q",))
        refuses(impl, "epsilon_greedy_probs", bad, 0.1, what=what, naming=("q",))
        refuses(impl, "softmax_probs", bad, 1.0, what=what, naming=("q",))
        refuses(impl, "epsilon_greedy", bad, 0.1, rng, what=what, naming=("q",))
    inf_q = q.copy()
    inf_q[..., list(where)] = math.inf
    what = f"q with infinities at actions {where}"
    refuses(impl, "softmax_probs", inf_q, 1.0, what=what, naming=("q",))

    for eps in NOT_PROBABILITIES:
        what = f"epsilon = {eps!r}"
        refuses(impl, "epsilon_greedy_probs", q, eps, what=what, naming=("epsilon",))
        refuses(impl, "epsilon_greedy", q, eps, rng, what=what, naming=("epsilon",))
    for eps in (0.0, 1.0, 0, 1):
        impl.epsilon_greedy_probs(q, eps)
        impl.epsilon_greedy(q, eps, rng)
    for tau in NOT_TEMPERATURES:
        what = f"tau = {tau!r}"
        refuses(impl, "softmax_probs", q, tau, what=what, naming=("tau",))
    for tau in (0.5, 1e-3, 2.0):
        impl.softmax_probs(q, tau)

    for bad, what in [
        (np.array(1.0), "0-d probs"),
        (np.array(0.5), "0-d probs"),
    ]:
        refuses(impl, "sample", bad, rng, what=what, naming=("probs",))
    i, j = where
    neg = p.copy()
    neg[..., i] = -0.25
    neg[..., j] = 0.0
    neg[..., j] = 1.0 - neg.sum(axis=-1)  # rows still sum to 1
    what = f"probs with a negative entry at action {i}"
    refuses(impl, "sample", neg, rng, what=what, naming=("probs",))
    big_neg = neg.copy()
    big_neg[..., i] = -2.0
    big_neg[..., j] += 1.75
    what = f"probs with an entry -2 at action {i}"
    refuses(impl, "sample", big_neg, rng, what=what, naming=("probs",))
    for excess in sorted({ex["row_excess"], 0.5, -0.5}):
        off = p.copy()
        off[..., 0] += excess
        what = f"probs whose rows sum to 1 + {excess}"
        refuses(impl, "sample", off, rng, what=what, naming=("probs",))
    impl.sample(p, rng)  # distributions of any dimension >= 1 are valid
    impl.sample(p.reshape(-1, p.shape[-1])[0], rng)


@st.composite
def _ucb_inputs(draw: Any) -> dict[str, Any]:
    ex = draw(_selection_inputs())
    ex["t"] = draw(st.integers(1, 50))
    return ex


@theorem(
    id="ucb-scores-inputs-refused",
    title="The UCB scores refuse invalid counts, plays and confidence weights",
    statement=r"""
The UCB score $q(a) + c \sqrt{\ln t / N(a)}$ needs action values $q$ as for greedy
selection, counts $N(a) \ge 0$ of the shape of $q$, a number of plays $t \ge 1$ and a
weight $c \ge 0$. Given anything else, `ucb_scores(q, counts, t, c)` raises
`ValueError` naming the argument: `q` (0-d, no actions, NaN), `counts` (one action
fewer or more, an entry $< 0$), `t` ($t < 1$), `c` ($c < 0$). The boundaries $N(a) = 0$,
$t = 1$ and $c = 0$ are accepted.
""",
    source=SOURCE + ", equation (2.10); Auer, Cesa-Bianchi and Fischer (2002)",
    uses=("ucb_scores",),
    strategy=_ucb_inputs(),
    chapter="contracts",
)
def check_ucb_scores_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    q, N, t, (i, j) = ex["q"], ex["counts"], ex["t"], ex["where"]
    ucb = "ucb_scores"
    for bad, what in _bad_q(q, (i, j))[:4]:
        refuses(impl, ucb, bad, np.zeros(np.shape(bad)), t, what=what, naming=("q",))
    A = q.shape[-1]
    for shape in [(*q.shape[:-1], A - 1), (*q.shape[:-1], A + 1), (*q.shape, 1)]:
        what = f"counts of shape {shape} for q of shape {q.shape}"
        refuses(impl, ucb, q, np.ones(shape), t, what=what, naming=("counts",))
    for value in (-0.5, -2.0):
        bad = N.astype(float)
        bad[..., [i, j]] = value
        what = f"counts with entries {value}"
        refuses(impl, ucb, q, bad, t, what=what, naming=("counts",))
    for bad_t in (0, 0.5, -1):
        refuses(impl, ucb, q, N, bad_t, what=f"t = {bad_t}", naming=("t",))
    for c in (-0.5, -2.0, math.nan):
        refuses(impl, ucb, q, N, t, c, what=f"c = {c}", naming=("c",))
    impl.ucb_scores(q, np.zeros(q.shape), 1, 0.0)  # N = 0, t = 1 and c = 0 are valid


@theorem(
    id="schedules-inputs-refused",
    title="The exploration schedules refuse a number of steps below 1 and an offset <= 0",
    statement=r"""
The linear schedule $t \mapsto s + (e - s) \min(t, T) / T$ needs $T \ge 1$ steps; the
inverse schedule $t \mapsto \min(1, c / (t + t_0))$ an offset $t_0 > 0$. Given
anything else, `linear_schedule(start, end, steps)` raises `ValueError` naming `steps`,
and `inverse_schedule(scale, offset)` naming `offset`; $T = 1$ and every $t_0 > 0$ are
accepted.
""",
    source=SOURCE
    + "; Singh, Jaakkola, Littman and Szepesvari (2000), GLIE exploration",
    uses=("linear_schedule", "inverse_schedule"),
    strategy=st.fixed_dictionaries(
        {
            "steps": st.integers(-5, 0),
            "offset": st.sampled_from([0.0, -0.5, -1.0, -3.0, math.nan]),
            "good_offset": st.floats(1e-3, 10.0),
        }
    ),
    chapter="contracts",
)
def check_schedules_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    for steps in sorted({ex["steps"], 0, -1}):
        what = f"steps = {steps}"
        refuses(impl, "linear_schedule", 1.0, 0.1, steps, what=what, naming=("steps",))
    impl.linear_schedule(1.0, 0.1, 1)  # one step is valid
    for offset in (ex["offset"], 0.0, -0.5):
        what = f"offset = {offset}"
        refuses(impl, "inverse_schedule", 1.0, offset, what=what, naming=("offset",))
    impl.inverse_schedule(1.0, ex["good_offset"])
    impl.inverse_schedule(1.0, 0.5)
