"""The input contract of the planners: tolerances, iteration caps, solvers, first policies."""

from __future__ import annotations

from typing import Any

import numpy as np
from hypothesis import strategies as st

from reference import TabularMDP

from .. import strategies as sts
from .._judging import accepts, refuses
from ..registry import theorem

SOURCE = (
    "DESIGN.md, the data model: anything invalid raises ValueError naming what is wrong "
    "and where; CS229 lecture notes, Part XIII section 2 (value and policy iteration)"
)

#: Tolerances that are not positive: zero, a negative one past -1, a negative one above it,
#: and NaN (``not tol > 0`` refuses it, ``tol <= 0`` would not).
BAD_TOLERANCES = (0.0, -0.5, -2.0, float("nan"))
#: Iteration caps that are not positive integers.
BAD_CAPS = (0, -1, 1.5, True)
#: Names that are not solvers, on both sides of "direct" in string order.
BAD_SOLVERS = ("cg", "lu")


@st.composite
def _planning_inputs(draw: Any) -> dict[str, Any]:
    mdp = draw(sts.mdps(min_states=2, gamma=st.floats(0.0, 0.99)))
    return {
        "mdp": mdp,
        "policy": draw(sts.deterministic_policies(mdp)),
        "tol": draw(st.sampled_from(BAD_TOLERANCES)),
        "cap": draw(st.sampled_from(BAD_CAPS)),
        "policy0_shape": draw(st.sampled_from([(), (mdp.n_states, 1)])),
    }


def _with_gamma(mdp: TabularMDP, gamma: float) -> TabularMDP:
    return TabularMDP(mdp.P, mdp.R, gamma)


@theorem(
    id="planning-inputs-refused",
    title="The planners refuse tolerances, caps and first policies that are not valid",
    statement=r"""
A stopping tolerance is a number $\epsilon > 0$; an iteration cap a positive integer
$K \ge 1$; `policy_iteration`'s first policy $\pi_0$ a deterministic policy, of shape $(S,)$. Given
$\epsilon \le 0$ or NaN, `value_iteration` and `iterative_policy_evaluation` raise
`ValueError` naming `tol`; given $K \in \{0, -1, 1.5, \text{True}\}$, `value_iteration`
names `max_iterations`; given $\pi_0$ of any other number of dimensions,
`policy_iteration` names `policy0`. The edge of each range is valid: $K = 1$ is
accepted where one step settles the answer (under $\gamma = 0$, one sweep of value
iteration, or one evaluation of policy iteration started from the policy greedy for $R$).
""",
    source=SOURCE,
    uses=("value_iteration", "iterative_policy_evaluation", "policy_iteration"),
    strategy=_planning_inputs(),
    chapter="contracts",
)
def check_planning_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    mdp, policy, tol, cap = ex["mdp"], ex["policy"], ex["tol"], ex["cap"]
    what = f"tol = {tol!r}"
    refuses(impl, "value_iteration", mdp, tol=tol, what=what, naming=("tol",))
    refuses(
        impl, "iterative_policy_evaluation", mdp, policy, tol=tol, what=what,
        naming=("tol",),
    )  # fmt: skip
    refuses(
        impl, "value_iteration", mdp, max_iterations=cap,
        what=f"max_iterations = {cap!r}", naming=("max_iterations",),
    )  # fmt: skip
    accepts(
        impl, "value_iteration", _with_gamma(mdp, 0.0), max_iterations=1,
        what="max_iterations = 1 under gamma = 0",
    )  # fmt: skip
    # under gamma = 0 the first policy greedy for R is optimal: one evaluation settles it
    greedy = np.argmax(mdp.R, axis=1)
    accepts(
        impl, "policy_iteration", _with_gamma(mdp, 0.0), policy0=greedy,
        max_iterations=1, what="max_iterations = 1 from the optimal policy, gamma = 0",
    )  # fmt: skip
    policy0 = np.zeros(ex["policy0_shape"], dtype=np.int64)
    refuses(
        impl, "policy_iteration", mdp, policy0=policy0,
        what=f"policy0 of shape {policy0.shape}", naming=("policy0",),
    )  # fmt: skip


@st.composite
def _partial_inputs(draw: Any) -> dict[str, Any]:
    mdp = draw(sts.mdps(min_states=2, gamma=st.floats(0.0, 0.99)))
    return {
        "mdp": mdp,
        "tol": draw(st.sampled_from(BAD_TOLERANCES)),
        "m": draw(st.sampled_from([-1, -3, 1.5, True])),
        "policy": draw(sts.deterministic_policies(mdp)),
    }


@theorem(
    id="planner-options-inputs-refused",
    title="The planners' options refuse what they cannot use",
    statement=r"""
Modified policy iteration (`modified_policy_iteration`, $m$ evaluation backups per
improvement) and Gauss-Seidel value iteration (`gauss_seidel_value_iteration`) stop by
Puterman's threshold $\epsilon (1 - \gamma) / (2 \gamma)$, which needs $\gamma < 1$ and
$\epsilon > 0$. Given $\gamma = 1$ they raise `ValueError` naming `gamma`; given
$\epsilon \le 0$ or NaN, naming `tol`; and `modified_policy_iteration` given an $m$ that
is not a nonnegative integer ($-1$, $1.5$, True) names `m`. The edge $m = 0$ (value
iteration) is valid. And `policy_evaluation`'s linear solver is one of `"direct"`,
`"gmres"`, `"bicgstab"`: given any other name it raises `ValueError` naming `solver`. (No
assignment asks for these options, so this theorem judges the reference, not students.)
""",
    source=SOURCE + "; Puterman (1994), sections 6.3 and 6.5",
    uses=(
        "modified_policy_iteration",
        "gauss_seidel_value_iteration",
        "policy_evaluation",
    ),
    strategy=_partial_inputs(),
    chapter="contracts",
)
def check_planner_options_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    mdp, tol, m = ex["mdp"], ex["tol"], ex["m"]
    for name in ("modified_policy_iteration", "gauss_seidel_value_iteration"):
        refuses(impl, name, _with_gamma(mdp, 1.0), what="gamma = 1", naming=("gamma",))
        refuses(impl, name, mdp, tol=tol, what=f"tol = {tol!r}", naming=("tol",))
    refuses(
        impl, "modified_policy_iteration", mdp, m=m, what=f"m = {m!r}", naming=("m",)
    )
    accepts(impl, "modified_policy_iteration", mdp, m=0, what="m = 0")
    for solver in BAD_SOLVERS:
        refuses(
            impl, "policy_evaluation", mdp, ex["policy"], solver=solver,
            what=f"solver = {solver!r}", naming=("solver",),
        )  # fmt: skip
