"""The input contract of the Bellman operators: value functions and policies."""

from __future__ import annotations

from typing import Any

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from .. import strategies as sts
from .._judging import refuses
from ..registry import theorem
from ._common import two_places

SOURCE = (
    "DESIGN.md, the data model: anything invalid raises ValueError naming what is wrong "
    "and where; CS229 lecture notes, Part XIII section 1 (V and pi on the states)"
)


@st.composite
def _bellman_inputs(draw: Any) -> dict[str, Any]:
    mdp = draw(sts.mdps(min_states=2, min_actions=2))
    S, A = mdp.n_states, mdp.n_actions
    return {
        "mdp": mdp,
        "V": draw(sts.value_functions(S)),
        "pi_det": draw(sts.deterministic_policies(mdp)),
        "pi_sto": draw(sts.stochastic_policies(mdp)),
        "where": draw(two_places(S)),
        # actions out of range: A or more, or negative
        "bad_actions": draw(
            st.tuples(
                st.one_of(st.integers(A, A + 3), st.integers(-3, -1)),
                st.one_of(st.integers(A, A + 3), st.integers(-3, -1)),
            )
        ),
        "bad_value": draw(st.sampled_from([np.nan, np.inf, -np.inf])),
        "bad_probability": draw(st.sampled_from([-0.25, np.nan, np.inf])),
        "column": draw(st.integers(0, A - 1)),
        "row_excess": draw(st.sampled_from([0.5, -0.5, 1e-6])),
        "length": draw(st.sampled_from([S - 1, S + 1])),
        "bad_dtype": draw(st.sampled_from([np.float64, np.bool_])),
        "bad_ndim": draw(hnp.array_shapes(min_dims=3, max_dims=3, max_side=2)),
    }


@theorem(
    id="bellman-inputs-refused",
    title="The Bellman backups refuse invalid value functions and policies",
    statement=r"""
A value function is a finite vector $V \in \mathbb{R}^S$; a policy is either a vector of
actions $\pi(s) \in \{0, \dots, A - 1\}$ (an integer array of shape $(S,)$) or a matrix
of distributions, $\pi(a \mid s) \ge 0$ with $\sum_a \pi(a \mid s) = 1$ for every $s$
(a float array of shape $(S, A)$). Given anything else, $Q = R + \gamma P V$
(`q_from_v`) and $T^\pi V$ (`bellman_expectation_backup`) raise `ValueError`, and the
message names the argument ($V$ or `policy`) and, when entries are bad, the first of them:
of two non-finite values $V(i)$ and $V(j)$, $i < j$, it names `V[i]`; of two states
whose actions are out of range, whose probabilities are negative or not finite (even in
a row that sums to 1), or whose row does not sum to 1, it names `policy[i]`.
""",
    source=SOURCE,
    uses=("q_from_v", "bellman_expectation_backup"),
    strategy=_bellman_inputs(),
    chapter="contracts",
)
def check_bellman_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    mdp, V, (i, j) = ex["mdp"], ex["V"], ex["where"]
    S, A = mdp.n_states, mdp.n_actions
    backup = "bellman_expectation_backup"

    V_bad = V.copy()
    V_bad[[i, j]] = ex["bad_value"]
    what = f"V with V[{i}] = V[{j}] = {ex['bad_value']}"
    refuses(impl, "q_from_v", mdp, V_bad, what=what, naming=(f"V[{i}]",))
    refuses(impl, backup, mdp, V_bad, ex["pi_det"], what=what, naming=(f"V[{i}]",))
    what = f"V of length {ex['length']} for S = {S}"
    refuses(impl, "q_from_v", mdp, np.zeros(ex["length"]), what=what, naming=("V",))

    pi = ex["pi_det"].copy()
    pi[[i, j]] = ex["bad_actions"]
    what = f"a policy with actions {pi.tolist()} for A = {A}"
    refuses(impl, backup, mdp, V, pi, what=what, naming=(f"policy[{i}]",))
    for bad, what in [
        (ex["pi_det"].astype(ex["bad_dtype"]), f"a {ex['bad_dtype'].__name__} policy"),
        (np.zeros(ex["length"], dtype=np.int64), f"a policy of length {ex['length']}"),
        (np.zeros((S, A), dtype=np.int64), "an integer (S, A) policy"),
        (np.full((S, A + 1), 1.0 / (A + 1)), f"a policy of shape {(S, A + 1)}"),
        (np.full((S + 1, A), 1.0 / A), f"a policy of shape {(S + 1, A)}"),
        (np.full((S, A - 1), 1.0 / (A - 1)), f"a policy of shape {(S, A - 1)}"),
        (np.full((S - 1, A), 1.0 / A), f"a policy of shape {(S - 1, A)}"),
        (np.array(0), "a 0-d policy"),
        (np.full(ex["bad_ndim"], 0.5), f"a policy of shape {ex['bad_ndim']}"),
    ]:
        refuses(impl, backup, mdp, V, bad, what=what, naming=("policy",))

    c, d = ex["column"], (ex["column"] + 1) % A
    pi = ex["pi_sto"].copy()
    if i > 0:  # a valid row with zeros before the bad ones
        pi[0] = np.eye(A)[c]
    pi[[i, j], c] = ex["bad_probability"]
    what = f"a policy with pi({c}|{i}) = pi({c}|{j}) = {ex['bad_probability']}"
    refuses(impl, backup, mdp, V, pi, what=what, naming=(f"policy[{i}]",))
    # a negative probability in a row that still sums to 1
    pi = ex["pi_sto"].copy()
    pi[[i, j]] = 0.0
    pi[[i, j], c], pi[[i, j], d] = -0.25, 1.25
    what = f"a policy with pi({c}|{i}) = pi({c}|{j}) = -0.25, rows summing to 1"
    refuses(impl, backup, mdp, V, pi, what=what, naming=(f"policy[{i}]",))
    pi = ex["pi_sto"].copy()
    pi[[i, j], c] += ex["row_excess"]
    pi = np.clip(pi, 0.0, None)
    if abs(pi[i].sum() - 1.0) > 1e-7 and abs(pi[j].sum() - 1.0) > 1e-7:
        what = f"a policy whose rows {i} and {j} sum to {pi[i].sum()} and {pi[j].sum()}"
        refuses(impl, backup, mdp, V, pi, what=what, naming=(f"policy[{i}]",))
