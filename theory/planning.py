"""Theorems of dynamic programming on tabular MDPs (the notes' sections 1 and 2).

Every check below raises TheoremViolation when its statement is false for ``impl``;
``tests/test_checks_can_fail.py`` shows each one catching a plausible bug.

The expected answers never come from ``reference``: a check judges the functions it names
through ``impl`` and compares them with the independent oracles of :mod:`theory.oracles`
(V^pi by a dense ``numpy.linalg.solve`` of (I - gamma P_pi) V = R_pi, Q^pi from its own
linear system, V* and Q* by brute force over every deterministic policy), with closed forms
(sympy), or with the theorem's own inequality. So a bug in shared reference code (a backup,
the policy evaluation that policy iteration calls, the linear program) cannot make the
oracle wrong along with the function under test.

Tie rules: the greedy-policy checks here accept any action within tolerance of the best,
because the grader judges students' functions by them and a student may break ties in any
way. The tie rules the reference documents (``greedy_policy``: the lowest action;
``policy_iteration``: an action changes only when another is strictly better) are checked
on the reference itself by ``tests/test_planning_contracts.py``, as are the undiscounted
MDPs with improper policies, on which ``policy_evaluation`` must raise a clear
``ValueError``. The refusals of invalid input are theorems of their own, the input
contracts of :mod:`theory.contracts`, which the grader applies only when asked.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import sympy
from hypothesis import strategies as st

import reference as ref

from . import oracles as orc
from . import strategies as sts
from . import symbolic
from ._judging import (
    call,
    fmt,
    int_policy,
    matrix,
    optimal_actions_violations,
    stops_at_first_below,
    tolerance,
    value_scale,
    vector,
)
from ._judging import sup as _sup
from .registry import TheoremViolation, theorem

NOTES = "CS229 lecture notes, Part XIII (Reinforcement learning and control)"


# ---------------------------------------------------------------------------- strategies
@st.composite
def _mdp_and_two_values(
    draw: Any, with_policy: bool = False, ordered: bool = False
) -> dict[str, Any]:
    mdp = draw(
        st.one_of(
            sts.mdps(gamma=st.floats(0.0, 1.0)),
            sts.mdps(absorbing=True, absorbing_rewards=True, ties=True),
        )
    )
    V = draw(sts.value_functions(mdp.n_states))
    if ordered:
        U = V + np.abs(draw(sts.value_functions(mdp.n_states)))
    else:
        U = draw(sts.value_functions(mdp.n_states))
    ex: dict[str, Any] = {"mdp": mdp, "V": V, "U": U}
    if with_policy:
        ex["policy"] = draw(sts.policies(mdp))
    return ex


@st.composite
def _mdp_and_policy(
    draw: Any, gamma_max: float = 0.99, episodic: bool = False
) -> dict[str, Any]:
    """An MDP (some with absorbing states that keep a nonzero reward; undiscounted episodic
    ones if ``episodic``) and a policy."""
    choices = [
        sts.mdps(gamma=sts.gammas(gamma_max)),
        sts.mdps(gamma=sts.gammas(gamma_max), absorbing=True, absorbing_rewards=True),
    ]
    if episodic:
        choices.append(sts.episodic_mdps())
    mdp = draw(st.one_of(*choices))
    return {"mdp": mdp, "policy": draw(sts.policies(mdp))}


@st.composite
def _mdp_and_starts(draw: Any) -> dict[str, Any]:
    mdp = draw(sts.mdps(gamma=sts.gammas(0.95)))
    return {
        "mdp": mdp,
        "V0": draw(sts.value_functions(mdp.n_states)),
        "V1": draw(sts.value_functions(mdp.n_states)),
    }


@st.composite
def _mdp_and_epsilon(draw: Any) -> dict[str, Any]:
    gamma = st.floats(0.0, 0.995)
    mdp = draw(
        st.one_of(
            sts.mdps(gamma=gamma),
            sts.mdps(gamma=gamma, absorbing=True, absorbing_rewards=True),
        )
    )
    # epsilon relative to the scale of the values, so that a stopping rule that is off by
    # the factor (1 - gamma) / (2 gamma), or by 2, is caught.
    rel = draw(st.floats(1e-4, 0.3))
    return {
        "mdp": mdp,
        "epsilon": rel * (1.0 + value_scale(mdp)),
        # the planner called without tol, judged at its documented default
        "default_tol": draw(st.booleans()),
    }


def _any_planning_mdp() -> st.SearchStrategy[dict[str, Any]]:
    """Discounted MDPs with ties and absorbing states (terminal, or earning forever), nearly
    undiscounted ones, and undiscounted episodic ones."""
    return st.one_of(
        sts.mdps(ties=True, absorbing=True, absorbing_rewards=True).map(
            lambda m: {"mdp": m}
        ),
        sts.mdps(gamma=st.floats(0.9, 0.999)).map(lambda m: {"mdp": m}),
        sts.episodic_mdps().map(lambda m: {"mdp": m}),
    )


#: The contraction checks draw gamma in [0, 1]; their fixed-point part needs the oracle's
#: solve of (I - gamma P_pi) V = R_pi, which float64 can do (to 1e-12 relative) up to here.
#: Beyond it the system is nearly singular (at gamma = 1 - 2^-53 LU meets a zero pivot).
_GAMMA_SOLVABLE = 1.0 - 1e-9


# ---------------------------------------------------------------------------- contraction
@theorem(
    id="bellman-contraction",
    title="The Bellman optimality backup is a contraction with fixed point V*",
    statement=r"""
For every MDP and all value functions $V, U$,
$\|T V - T U\|_\infty \le \gamma \|V - U\|_\infty$, where
$(T V)(s) = \max_a \big[R(s,a) + \gamma \sum_{s'} P_{sa}(s') V(s')\big]$; for $\gamma < 1$
its fixed point is the optimal value: $T V^* = V^*$ (the Bellman optimality equation).
""",
    source=f"{NOTES}, section 2 (why value iteration converges) and equation (2); Puterman (1994), "
    "Proposition 6.2.4 and Theorem 6.2.5; Sutton & Barto (2018), section 4.4, equation (4.1)",
    uses=("bellman_optimality_backup",),
    strategy=_mdp_and_two_values(),
    chapter="value-iteration",
)
def check_bellman_contraction(ex: dict[str, Any], impl: Any) -> None:
    """||T V - T U|| <= gamma ||V - U||, and T V* = V* for V* by brute force (the oracle),
    for gamma <= 1 - 1e-9 (see ``_GAMMA_SOLVABLE``)."""
    mdp, V, U = ex["mdp"], ex["V"], ex["U"]
    TV = vector(
        call(impl, "bellman_optimality_backup", mdp, V.copy()), mdp.n_states, "T V"
    )
    TU = vector(
        call(impl, "bellman_optimality_backup", mdp, U.copy()), mdp.n_states, "T U"
    )
    lhs, rhs = _sup(TV - TU), mdp.gamma * _sup(V - U)
    if lhs > rhs + 1e-9 * (1.0 + _sup(TV) + _sup(TU)):
        raise TheoremViolation(
            f"||TV - TU|| = {lhs:.6g} > gamma ||V - U|| = {rhs:.6g}; TV = {fmt(TV)}, TU = {fmt(TU)}"
        )
    if mdp.gamma <= _GAMMA_SOLVABLE:
        V_star, _ = orc.optimal(mdp)
        TV_star = vector(
            call(impl, "bellman_optimality_backup", mdp, V_star.copy()),
            mdp.n_states,
            "T V*",
        )
        _fixed_point(TV_star, V_star, "T V*", "V*", _sup(mdp.R))


def _fixed_point(
    TV: np.ndarray, V: np.ndarray, T_name: str, V_name: str, r_max: float
) -> None:
    """TV = V within 1e-9 (1 + |V| + R_max): V is the operator's fixed point."""
    gap = _sup(TV - V)
    if gap > 1e-9 * (1.0 + _sup(V) + r_max):
        s = int(np.argmax(np.abs(TV - V)))
        raise TheoremViolation(
            f"{V_name} = {fmt(V)} (exact, from the oracle) is not a fixed point: {T_name} = {fmt(TV)}, "
            f"||{T_name} - {V_name}|| = {gap:.6g}, at state {s}: {TV[s]:.9g} vs {V[s]:.9g}"
        )


@theorem(
    id="bellman-expectation-contraction",
    title="The Bellman expectation backup is a contraction with fixed point V^pi",
    statement=r"""
For every MDP, every policy $\pi$ (deterministic or stochastic) and all $V, U$,
$\|T^\pi V - T^\pi U\|_\infty \le \gamma \|V - U\|_\infty$, where
$(T^\pi V)(s) = \sum_a \pi(a \mid s)\big[R(s,a) + \gamma \sum_{s'} P_{sa}(s') V(s')\big]$;
for $\gamma < 1$ its fixed point is the value of the policy, $T^\pi V^\pi = V^\pi$, where
$V^\pi$ solves $(I - \gamma P_\pi) V = R_\pi$ (the notes' Bellman equations).
""",
    source=f"{NOTES}, section 1 (Bellman equations, equation (1)); Sutton & Barto (2018), section 4.1, "
    "equation (4.4); Puterman (1994), Proposition 6.2.4 and Theorem 6.1.1",
    uses=("bellman_expectation_backup",),
    strategy=_mdp_and_two_values(with_policy=True),
    chapter="value-iteration",
)
def check_expectation_contraction(ex: dict[str, Any], impl: Any) -> None:
    """||T^pi V - T^pi U|| <= gamma ||V - U||, and T^pi V^pi = V^pi for V^pi from the
    oracle's dense solve of (I - gamma P_pi) V = R_pi: a backup that applies gamma twice is
    still a monotone contraction, but not with this fixed point. The fixed point is checked
    for gamma <= 1 - 1e-9 (see ``_GAMMA_SOLVABLE``)."""
    mdp, V, U, pi = ex["mdp"], ex["V"], ex["U"], ex["policy"]
    name = "bellman_expectation_backup"
    TV = vector(call(impl, name, mdp, V.copy(), pi.copy()), mdp.n_states, "T^pi V")
    TU = vector(call(impl, name, mdp, U.copy(), pi.copy()), mdp.n_states, "T^pi U")
    lhs, rhs = _sup(TV - TU), mdp.gamma * _sup(V - U)
    if lhs > rhs + 1e-9 * (1.0 + _sup(TV) + _sup(TU)):
        raise TheoremViolation(
            f"||T^pi V - T^pi U|| = {lhs:.6g} > gamma ||V - U|| = {rhs:.6g}"
        )
    if mdp.gamma <= _GAMMA_SOLVABLE:
        V_pi = orc.evaluate(mdp, pi)
        TV_pi = vector(
            call(impl, name, mdp, V_pi.copy(), pi.copy()), mdp.n_states, "T^pi V^pi"
        )
        _fixed_point(TV_pi, V_pi, "T^pi V^pi", "V^pi", _sup(mdp.R))


@theorem(
    id="bellman-monotonicity",
    title="The Bellman backups are monotone",
    statement=r"""
If $V(s) \le U(s)$ for every state, then $(T V)(s) \le (T U)(s)$ and
$(T^\pi V)(s) \le (T^\pi U)(s)$ for every state and every policy $\pi$.
""",
    source="Puterman (1994), Lemma 6.1.2; Bertsekas and Tsitsiklis (1996), Lemma 2.1",
    uses=("bellman_optimality_backup", "bellman_expectation_backup"),
    strategy=_mdp_and_two_values(with_policy=True, ordered=True),
    chapter="value-iteration",
)
def check_monotonicity(ex: dict[str, Any], impl: Any) -> None:
    mdp, V, U, pi = ex["mdp"], ex["V"], ex["U"], ex["policy"]
    S = mdp.n_states
    slack = 1e-9 * (1.0 + _sup(V) + _sup(U) + _sup(mdp.R))
    TV = vector(call(impl, "bellman_optimality_backup", mdp, V.copy()), S, "T V")
    TU = vector(call(impl, "bellman_optimality_backup", mdp, U.copy()), S, "T U")
    bad = np.flatnonzero(TV > TU + slack)
    if bad.size:
        s = int(bad[0])
        raise TheoremViolation(
            f"V <= U but (T V)({s}) = {TV[s]:.6g} > (T U)({s}) = {TU[s]:.6g}"
        )
    name = "bellman_expectation_backup"
    TV = vector(call(impl, name, mdp, V.copy(), pi.copy()), S, "T^pi V")
    TU = vector(call(impl, name, mdp, U.copy(), pi.copy()), S, "T^pi U")
    bad = np.flatnonzero(TV > TU + slack)
    if bad.size:
        s = int(bad[0])
        raise TheoremViolation(
            f"V <= U but (T^pi V)({s}) = {TV[s]:.6g} > (T^pi U)({s}) = {TU[s]:.6g}"
        )


# ---------------------------------------------------------------------------- value iteration
@theorem(
    id="bellman-fixed-point",
    title="The optimal value is the unique fixed point, reached from any start",
    statement=r"""
For $\gamma < 1$, $T$ has exactly one fixed point $V^* = T V^*$, and value iteration
$V_{k+1} = T V_k$ converges to it from every initial $V_0$ (Banach's fixed-point theorem).
""",
    source=f"{NOTES}, section 2; Puterman (1994), Theorem 6.2.3; Sutton & Barto (2018), section 4.4",
    uses=("value_iteration",),
    strategy=_mdp_and_starts(),
    chapter="value-iteration",
)
def check_fixed_point(ex: dict[str, Any], impl: Any) -> None:
    """From V0 and V1, value_iteration(tol) ends within tol of V* (the brute-force oracle)
    at a V with ||T V - V|| <= 2 tol (T computed by the oracle)."""
    mdp = ex["mdp"]
    S, tol = mdp.n_states, tolerance(mdp, 1e-6)
    V_star, _ = orc.optimal(mdp)
    for name in ("V0", "V1"):
        res = call(impl, "value_iteration", mdp, tol=tol, V0=ex[name].copy())
        V = vector(res.V, S, f"value_iteration(mdp, V0={name}).V")
        err = _sup(V - V_star)
        if err > tol:
            raise TheoremViolation(
                f"from {name} = {fmt(ex[name])}, value iteration returned V = {fmt(V)}, "
                f"{err:.3g} from the fixed point V* = {fmt(V_star)} (tolerance {tol:.3g})"
            )
        residual = _sup(orc.action_values(mdp, V).max(axis=1) - V)
        if residual > 2 * tol:
            raise TheoremViolation(
                f"from {name}, V is not a fixed point: ||T V - V|| = {residual:.3g}"
            )


@theorem(
    id="value-iteration-rate",
    title="Value iteration converges geometrically",
    statement=r"""
For $V_k = T^k V_0$, $\|V_k - V^*\|_\infty \le \gamma^k \|V_0 - V^*\|_\infty$ for every
$k \ge 0$ and every $V_0$.
""",
    source=f"{NOTES}, section 2; Puterman (1994), Theorem 6.3.3; Sutton & Barto (2018), section 4.4",
    uses=("bellman_optimality_backup",),
    strategy=st.builds(
        lambda ex, k: {**ex, "k": k},
        _mdp_and_starts(),
        st.integers(1, 12),
    ),
    chapter="value-iteration",
)
def check_rate(ex: dict[str, Any], impl: Any) -> None:
    """||T^i V_0 - V*|| <= gamma^i ||V_0 - V*|| for i = 1..k, V* from the brute-force oracle."""
    mdp, V, k = ex["mdp"], ex["V0"].copy(), ex["k"]
    V_star, _ = orc.optimal(mdp)
    d0 = _sup(V - V_star)
    for i in range(1, k + 1):
        V = vector(
            call(impl, "bellman_optimality_backup", mdp, V), mdp.n_states, f"V_{i}"
        )
        bound = mdp.gamma**i * d0
        err = _sup(V - V_star)
        if err > bound + tolerance(mdp, 1e-9):
            raise TheoremViolation(
                f"||V_{i} - V*|| = {err:.6g} > gamma^{i} ||V_0 - V*|| = {bound:.6g} (gamma = {mdp.gamma})"
            )


@theorem(
    id="value-iteration-epsilon-optimal",
    title="The stopping rule returns an epsilon-optimal policy",
    statement=r"""
`value_iteration(mdp, tol=epsilon)` stops once
$\|V_{k+1} - V_k\|_\infty < \varepsilon (1-\gamma) / (2\gamma)$, at $V = V_{k+1}$ with
$\|V - V^*\|_\infty < \varepsilon / 2$, whose greedy policy $\pi$ is $\varepsilon$-optimal:
$V^\pi(s) \ge V^*(s) - \varepsilon$ for every state. The same holds for `value_iteration(mdp)` at
its default $\varepsilon = 10^{-8}$, and its `residuals` are $\|V_{k+1} - V_k\|_\infty$, one
per sweep, the last the first below the threshold.
""",
    source=f"Puterman (1994), Theorem 6.3.1; Williams and Baird (1993); {NOTES}, section 2",
    uses=("value_iteration",),
    strategy=_mdp_and_epsilon(),
    chapter="value-iteration",
)
def check_epsilon_optimal(ex: dict[str, Any], impl: Any) -> None:
    _check_epsilon_optimal_planner("value_iteration", ex, impl)


#: The documented default tolerances of the planners (their docstrings and signatures).
DEFAULT_TOL = {
    "value_iteration": 1e-8,
    "gauss_seidel_value_iteration": 1e-8,
    "modified_policy_iteration": 1e-8,
}


def _check_epsilon_optimal_planner(name: str, ex: dict[str, Any], impl: Any) -> None:
    """``name(mdp, tol=epsilon)`` returns V within epsilon / 2 of V* and an epsilon-optimal
    policy (Puterman 1994, Theorem 6.3.1), and so does ``name(mdp)`` for the documented
    default epsilon; the last residual it records is the one that met the stopping rule. V*
    comes from the brute-force oracle and V^pi from the oracle's dense solve, never from the
    reference's planners."""
    if ex.get("default_tol"):
        ex = {**ex, "epsilon": DEFAULT_TOL[name]}
        res = call(impl, name, ex["mdp"])
    else:
        res = call(impl, name, ex["mdp"], tol=ex["epsilon"])
    _check_stopping_residual(name, ex, res)
    _check_near_optimal(name, ex, res)


def _check_stopping_residual(name: str, ex: dict[str, Any], res: Any) -> None:
    """The last residual recorded is below the stopping threshold epsilon (1 - gamma) / (2 gamma)
    (or exactly 0); for value iteration, whose residuals are ||V_{k+1} - V_k|| of every
    sweep, it is the first one that is, and there is one per sweep."""
    mdp, eps = ex["mdp"], ex["epsilon"]
    g = mdp.gamma
    residuals = np.asarray(getattr(res, "residuals", []), dtype=float)
    if g == 0 or residuals.size == 0:
        return
    threshold = eps * (1 - g) / (2 * g)
    if not (residuals[-1] < threshold or residuals[-1] == 0.0):
        raise TheoremViolation(
            f"{name}(tol = {eps:.6g}) stopped with the residual {residuals[-1]:.6g}, which is not "
            f"below epsilon (1 - gamma) / (2 gamma) = {threshold:.6g} (gamma = {g})"
        )
    if name == "value_iteration":
        if not stops_at_first_below(residuals, threshold) or residuals.size != int(
            res.iterations
        ):
            raise TheoremViolation(
                f"value_iteration(tol = {eps:.6g}) made {res.iterations} sweeps with residuals "
                f"{fmt(residuals)}: one per sweep, stopping at the first below {threshold:.6g}"
            )
    if name == "gauss_seidel_value_iteration":
        _check_gauss_seidel_changes(mdp, res, residuals)


def _check_gauss_seidel_changes(mdp: Any, res: Any, residuals: np.ndarray) -> None:
    """Gauss-Seidel's residuals are one per sweep, each the sup-norm change of its in-place
    sweep from V = 0, replayed here on the dense P of the oracle. Both replay the same
    contraction, so they agree to rounding: 1e-9 relative to the value scale."""
    if residuals.size != int(res.iterations):
        raise TheoremViolation(
            f"gauss_seidel_value_iteration made {res.iterations} sweeps but recorded "
            f"{residuals.size} residuals: {fmt(residuals)}"
        )
    P, R, g = orc.transitions(mdp), mdp.R, mdp.gamma
    V = np.zeros(mdp.n_states)
    slack = tolerance(mdp, 1e-9)
    for k, recorded in enumerate(residuals):
        change = 0.0
        for s in range(mdp.n_states):
            best = float(np.max(R[s] + g * (P[s] @ V)))
            change = max(change, abs(best - V[s]))
            V[s] = best
        if abs(recorded - change) > slack:
            raise TheoremViolation(
                f"sweep {k} of gauss_seidel_value_iteration changed V by {change:.9g} "
                f"(sup norm, replayed from V = 0), but its residuals[{k}] = {recorded:.9g}"
            )


def _check_near_optimal(name: str, ex: dict[str, Any], res: Any) -> None:
    mdp, eps = ex["mdp"], ex["epsilon"]
    V = vector(res.V, mdp.n_states, f"{name}(...).V")
    policy = int_policy(res.policy, mdp, f"{name}(...).policy")
    V_star, _ = orc.optimal(mdp)
    slack = tolerance(mdp, 1e-9)
    err = _sup(V - V_star)
    if err > eps / 2 + slack:
        s = int(np.argmax(np.abs(V - V_star)))
        raise TheoremViolation(
            f"{name}: ||V - V*|| = {err:.6g} > epsilon / 2 = {eps / 2:.6g} (epsilon = {eps:.6g}, "
            f"gamma = {mdp.gamma}): V({s}) = {V[s]:.9g}, V*({s}) = {V_star[s]:.9g}"
        )
    V_pi = orc.evaluate(mdp, policy)
    loss = float(np.max(V_star - V_pi))
    if loss > eps + slack:
        s = int(np.argmax(V_star - V_pi))
        raise TheoremViolation(
            f"{name}: the returned policy loses {loss:.6g} > epsilon = {eps:.6g} at state {s}: "
            f"V^pi({s}) = {V_pi[s]:.6g}, V*({s}) = {V_star[s]:.6g} (gamma = {mdp.gamma})"
        )


@theorem(
    id="gauss-seidel-epsilon-optimal",
    title="Gauss-Seidel value iteration returns an epsilon-optimal policy",
    statement=r"""
Updating the states in place, each with the newest values, is a $\gamma$-contraction with
fixed point $V^*$; `gauss_seidel_value_iteration(mdp, tol=epsilon)`, certified by one
ordinary backup with $\|T V - V\|_\infty < \varepsilon (1-\gamma) / (2\gamma)$, returns $T V$
with $\|T V - V^*\|_\infty < \varepsilon / 2$ and a policy $\pi$ with
$V^\pi(s) \ge V^*(s) - \varepsilon$ for every state; so does the call with the default
$\varepsilon = 10^{-8}$. Its `residuals` are one per sweep, each the change
$\max_s |V_{\text{new}}(s) - V_{\text{old}}(s)|$ of that in-place sweep.
""",
    source="Puterman (1994), section 6.3.3 and Theorem 6.3.1; Sutton & Barto (2018), section 4.5",
    uses=("gauss_seidel_value_iteration",),
    strategy=_mdp_and_epsilon(),
    chapter="performance",
)
def check_gauss_seidel(ex: dict[str, Any], impl: Any) -> None:
    _check_epsilon_optimal_planner("gauss_seidel_value_iteration", ex, impl)


@theorem(
    id="modified-policy-iteration-epsilon-optimal",
    title="Modified policy iteration returns an epsilon-optimal policy",
    statement=r"""
Modified policy iteration, $\pi_{n+1} = \mathrm{greedy}(V_n)$,
$V_{n+1} = (T^{\pi_{n+1}})^m T V_n$, converges to $V^*$ for every $m \ge 0$, and
`modified_policy_iteration(mdp, tol=epsilon)`, stopping once
$\|T V_n - V_n\|_\infty < \varepsilon (1-\gamma) / (2\gamma)$, returns $V = T V_n$ with
$\|V - V^*\|_\infty < \varepsilon / 2$ and an $\varepsilon$-optimal policy; so does
`modified_policy_iteration(mdp)` at its default $\varepsilon = 10^{-8}$, and the last of its
`residuals` is the $\|T V_n - V_n\|_\infty$ that met the threshold.
""",
    source="Puterman (1994), section 6.5, Theorem 6.5.5; Sutton & Barto (2018), section 4.6",
    uses=("modified_policy_iteration",),
    strategy=_mdp_and_epsilon(),
    chapter="performance",
)
def check_modified_policy_iteration(ex: dict[str, Any], impl: Any) -> None:
    _check_epsilon_optimal_planner("modified_policy_iteration", ex, impl)


# ---------------------------------------------------------------------------- policy iteration
@theorem(
    id="policy-improvement",
    title="Policy improvement",
    statement=r"""
Let $\pi' (s) = \arg\max_a Q^\pi(s, a)$ be greedy with respect to $V^\pi$. Then for every
state $V^{\pi'}(s) \ge Q^\pi(s, \pi'(s)) \ge V^\pi(s)$.
""",
    source=f"{NOTES}, section 2 (policy iteration); Sutton & Barto (2018), section 4.2, "
    "equations (4.7)-(4.8)",
    uses=("policy_evaluation", "greedy_policy"),
    strategy=_mdp_and_policy(episodic=True),
    chapter="policy-iteration",
)
def check_policy_improvement(ex: dict[str, Any], impl: Any) -> None:
    """policy_evaluation(pi) is V^pi (the oracle's dense solve); greedy_policy(V^pi) maximizes
    Q^pi = R + gamma P V^pi (any maximizer within tolerance: ties may go either way); and
    policy_evaluation(pi') >= Q^pi(s, pi'(s)) >= V^pi(s)."""
    mdp, pi = ex["mdp"], ex["policy"]
    S, tol = mdp.n_states, tolerance(mdp)
    V_pi = orc.evaluate(mdp, pi)
    V = vector(
        call(impl, "policy_evaluation", mdp, pi.copy()), S, "policy_evaluation(mdp, pi)"
    )
    if _sup(V - V_pi) > tol:
        raise TheoremViolation(
            f"policy_evaluation(mdp, pi) = {fmt(V)} is not V^pi = {fmt(V_pi)} (the solution of "
            f"(I - gamma P_pi) V = R_pi): they differ by {_sup(V - V_pi):.3g} > {tol:.3g}"
        )
    new = int_policy(
        call(impl, "greedy_policy", mdp, V_pi.copy()), mdp, "greedy_policy(mdp, V^pi)"
    )
    Q = orc.action_values(mdp, V_pi)
    if np.any(Q[np.arange(S), new] < Q.max(axis=1) - tol):
        s = int(np.flatnonzero(Q[np.arange(S), new] < Q.max(axis=1) - tol)[0])
        raise TheoremViolation(
            f"greedy_policy picked action {new[s]} in state {s}, but Q^pi({s}, .) = {fmt(Q[s])}"
        )
    V_new = vector(
        call(impl, "policy_evaluation", mdp, new.copy()),
        S,
        "policy_evaluation(mdp, pi')",
    )
    lower = Q[np.arange(S), new]
    bad = np.flatnonzero((V_new < lower - tol) | (lower < V_pi - tol))
    if bad.size:
        s = int(bad[0])
        raise TheoremViolation(
            f"V^pi'({s}) = {V_new[s]:.6g} >= Q^pi({s}, pi'({s})) = {lower[s]:.6g} >= "
            f"V^pi({s}) = {V_pi[s]:.6g} fails"
        )


@theorem(
    id="policy-iteration-optimal",
    title="Policy iteration ends at an optimal policy, whatever the ties",
    statement=r"""
Policy iteration stops after finitely many improvements, at a deterministic policy $\pi$
with $V^\pi = V^*$: every action it takes is optimal,
$Q^*(s, \pi(s)) = \max_a Q^*(s, a)$, including in MDPs where several actions tie.
""",
    source=f"{NOTES}, section 2; Sutton & Barto (2018), section 4.3; Puterman (1994), Theorem 6.4.2",
    uses=("policy_iteration",),
    strategy=_any_planning_mdp(),
    chapter="policy-iteration",
)
def check_policy_iteration(ex: dict[str, Any], impl: Any) -> None:
    mdp = ex["mdp"]
    tol = tolerance(mdp, 1e-6)
    res = call(impl, "policy_iteration", mdp)
    policy = int_policy(res.policy, mdp, "policy_iteration(mdp).policy")
    V = vector(res.V, mdp.n_states, "policy_iteration(mdp).V")
    V_star, Q_star = orc.optimal(mdp)  # brute force over every deterministic policy
    bad = optimal_actions_violations(mdp, policy, Q_star, tol)
    if bad.size:
        s = int(bad[0])
        raise TheoremViolation(
            f"policy iteration chose action {policy[s]} in state {s}, but Q*({s}, .) = {fmt(Q_star[s])}"
        )
    if _sup(V - V_star) > tol:
        raise TheoremViolation(
            f"policy_iteration(mdp).V = {fmt(V)} but V* = {fmt(V_star)}"
        )


@theorem(
    id="planners-agree",
    title="Value iteration, policy iteration and linear programming agree",
    statement=r"""
Value iteration, policy iteration and the linear program
$\min \sum_s V(s)$ s.t. $V(s) \ge R(s,a) + \gamma \sum_{s'} P_{sa}(s') V(s')$ for all $(s, a)$
all return $V^*$, and each returned policy is optimal (tie-aware). This holds for
$\gamma < 1$ and for $\gamma = 1$ in episodic MDPs where every policy terminates.
""",
    source="Puterman (1994), sections 6.3, 6.4 and 6.9; Bertsekas and Tsitsiklis (1996), section 2.1",
    uses=("value_iteration", "policy_iteration", "linear_programming"),
    strategy=_any_planning_mdp(),
    chapter="policy-iteration",
)
def check_planners_agree(ex: dict[str, Any], impl: Any) -> None:
    mdp = ex["mdp"]
    tol = tolerance(mdp, 1e-6)
    results = {
        "value_iteration": call(impl, "value_iteration", mdp, tol=tol / 10),
        "policy_iteration": call(impl, "policy_iteration", mdp),
        "linear_programming": call(impl, "linear_programming", mdp),
    }
    # brute force, not one of the planners judged here
    V_star, Q_star = orc.optimal(mdp)
    for name, res in results.items():
        V = vector(res.V, mdp.n_states, f"{name}(mdp).V")
        if _sup(V - V_star) > tol:
            raise TheoremViolation(f"{name} gives V = {fmt(V)}, but V* = {fmt(V_star)}")
        policy = int_policy(res.policy, mdp, f"{name}(mdp).policy")
        bad = optimal_actions_violations(mdp, policy, Q_star, tol)
        if bad.size:
            s = int(bad[0])
            raise TheoremViolation(
                f"{name} chose action {policy[s]} in state {s}, but Q*({s}, .) = {fmt(Q_star[s])}"
            )


# ---------------------------------------------------------------------------- evaluation
@st.composite
def _mdp_policy_maybe_episodic(draw: Any) -> dict[str, Any]:
    mdp = draw(
        st.one_of(
            sts.mdps(absorbing=True),
            sts.episodic_mdps(),
            sts.mdps(absorbing=True, absorbing_rewards=True),
        )
    )
    return {"mdp": mdp, "policy": draw(sts.policies(mdp))}


@theorem(
    id="value-q-consistency",
    title="Values and action values determine each other",
    statement=r"""
For every policy $\pi$, with $Q^\pi$ the action-value function (the solution of
$Q^\pi(s,a) = R(s,a) + \gamma \sum_{s'} P_{sa}(s') \sum_{a'} \pi(a' \mid s') Q^\pi(s', a')$):
$V^\pi(s) = \sum_a \pi(a \mid s) Q^\pi(s, a)$ and
$Q^\pi(s, a) = R(s, a) + \gamma \sum_{s'} P_{sa}(s') V^\pi(s')$.
""",
    source=f"Sutton & Barto (2018), equations (3.12)-(3.14) and exercises 3.12-3.13; {NOTES}, section 1",
    uses=("policy_evaluation", "q_from_v"),
    strategy=_mdp_policy_maybe_episodic(),
    chapter="mdps",
)
def check_value_q(ex: dict[str, Any], impl: Any) -> None:
    mdp, policy = ex["mdp"], ex["policy"]
    S, A = mdp.n_states, mdp.n_actions
    pi = orc.policy_probabilities(mdp, policy)
    # its own (S*A)-dimensional linear system, not via V^pi
    Q_pi = orc.evaluate_q(mdp, policy)
    tol = tolerance(mdp)
    V = vector(
        call(impl, "policy_evaluation", mdp, policy.copy()),
        S,
        "policy_evaluation(mdp, pi)",
    )
    expected_V = np.einsum("sa,sa->s", pi, Q_pi)
    if _sup(V - expected_V) > tol:
        raise TheoremViolation(
            f"policy_evaluation gives V^pi = {fmt(V)}, but sum_a pi(a|s) Q^pi(s, a) = {fmt(expected_V)}"
        )
    Q = matrix(
        call(impl, "q_from_v", mdp, expected_V.copy()), (S, A), "q_from_v(mdp, V^pi)"
    )
    if _sup(Q - Q_pi) > tol:
        raise TheoremViolation(
            f"q_from_v(mdp, V^pi) = {fmt(Q)}, but Q^pi = {fmt(Q_pi)}"
        )


@theorem(
    id="value-bound",
    title="Discounted values are bounded",
    statement=r"""
For $\gamma < 1$ and every policy $\pi$, $|V^\pi(s)| \le R_{\max} / (1 - \gamma)$ and
$|V^*(s)| \le R_{\max} / (1 - \gamma)$, where $R_{\max} = \max_{s,a} |R(s, a)|$:
the geometric series $\sum_{t \ge 0} \gamma^t R_{\max}$.
""",
    source=f"{NOTES}, section 1; Sutton & Barto (2018), equation (3.10)",
    uses=("policy_evaluation", "value_iteration"),
    strategy=_mdp_and_policy(gamma_max=0.999),
    chapter="mdps",
)
def check_value_bound(ex: dict[str, Any], impl: Any) -> None:
    mdp, pi = ex["mdp"], ex["policy"]
    bound = value_scale(mdp)
    slack = tolerance(mdp, 1e-9)
    V = vector(call(impl, "policy_evaluation", mdp, pi.copy()), mdp.n_states, "V^pi")
    V_star = vector(
        call(impl, "value_iteration", mdp, tol=1e-6 * (1 + bound)).V, mdp.n_states, "V*"
    )
    for name, values in (("V^pi", V), ("V*", V_star)):
        if _sup(values) > bound + slack:
            raise TheoremViolation(
                f"|{name}| reaches {_sup(values):.6g} > R_max / (1 - gamma) = {bound:.6g}"
            )


@st.composite
def _mdp_policy_tol(draw: Any) -> dict[str, Any]:
    ex = draw(_mdp_and_policy(gamma_max=0.99))
    rel = draw(st.floats(1e-6, 0.1))
    ex["tol"] = rel * (1.0 + value_scale(ex["mdp"]))
    return ex


@theorem(
    id="iterative-evaluation-accuracy",
    title="Iterative policy evaluation stops within its tolerance",
    statement=r"""
Iterating $V_{k+1} = R_\pi + \gamma P_\pi V_k$ and stopping once
$\frac{\gamma}{1-\gamma}\|V_{k+1} - V_k\|_\infty \le \text{tol}$ gives
$\|V_{k+1} - V^\pi\|_\infty \le \text{tol}$.
""",
    source="Sutton & Barto (2018), section 4.1; Puterman (1994), Theorem 6.3.1 and Proposition 6.6.5",
    uses=("iterative_policy_evaluation",),
    strategy=_mdp_policy_tol(),
    chapter="mdps",
)
def check_iterative_evaluation(ex: dict[str, Any], impl: Any) -> None:
    mdp, pi, tol = ex["mdp"], ex["policy"], ex["tol"]
    V = vector(
        call(impl, "iterative_policy_evaluation", mdp, pi.copy(), tol=tol),
        mdp.n_states,
        "V",
    )
    V_pi = orc.evaluate(mdp, pi)  # dense solve of (I - gamma P_pi) V = R_pi
    err = _sup(V - V_pi)
    if err > tol * (1 + 1e-9) + 1e-12:
        raise TheoremViolation(f"||V - V^pi|| = {err:.6g} > tol = {tol:.6g}")


#: Reward scales of the Krylov check: subnormal, tiny, ordinary and huge. Unscaled, BiCGSTAB
#: declares a breakdown at 1.2e-38 (|<r_0, r_k>| < eps^2 is an absolute test), both solvers
#: see ||b||_2 underflow to 0 and return b near 1e-300, and overflow near 1e300.
KRYLOV_REWARD_SCALES = (5e-324, 1e-310, 1e-300, 1.2e-38, 1e-8, 10.0, 1e30, 1e300)


@st.composite
def _krylov_example(draw: Any) -> dict[str, Any]:
    scale = draw(st.sampled_from(KRYLOV_REWARD_SCALES))
    mdp = draw(
        st.one_of(
            sts.mdps(gamma=sts.gammas(0.999), reward_scale=scale, absorbing=True),
            sts.episodic_mdps(reward_scale=scale),
        )
    )
    return {
        "mdp": mdp,
        "policy": draw(sts.policies(mdp)),
        "solver": draw(st.sampled_from(["bicgstab", "gmres"])),
        # the default 1e-12 half of the time; 0.0, which no solver reaches, forces the fallback
        "rtol": draw(st.sampled_from([1e-12, 1e-12, 1e-9, 0.0])),
    }


def _expected_steps_bound(mdp: Any, P_pi: np.ndarray) -> float:
    """||M^-1||_inf for the system M V = R_pi that policy evaluation solves: 1 / (1 - gamma)
    for gamma < 1 (M = I - gamma P_pi, P_pi stochastic); under gamma = 1 (an episodic MDP,
    every policy proper) M = I - P_pi on the nonterminal states, and ||M^-1||_inf is the
    largest expected number of steps before termination, the solution t of M t = 1."""
    if mdp.gamma < 1.0:
        return 1.0 / (1.0 - mdp.gamma)
    live = ~orc.terminal_states(mdp)
    if not live.any():
        return 1.0
    M = np.eye(int(live.sum())) - P_pi[np.ix_(live, live)]
    return float(np.max(np.linalg.solve(M, np.ones(int(live.sum())))))


@theorem(
    id="krylov-evaluation-accuracy",
    title="Krylov policy evaluation solves the Bellman equations at every reward scale",
    statement=r"""
Let $M = I - \gamma P_\pi$ (under $\gamma = 1$, on the nonterminal states), so that $V^\pi$
solves $M V = R_\pi$, and let $\tau = \|M^{-1}\|_\infty$ ($= 1/(1-\gamma)$ for $\gamma < 1$;
the largest expected number of steps to termination for $\gamma = 1$). A Krylov solver that
stops at relative residual $\|M V - R_\pi\|_2 \le \rho \|R_\pi\|_2$ returns $V$ with
$\|V - V^\pi\|_\infty \le \tau \|M V - R_\pi\|_\infty \le \tau \sqrt{S}\, \rho\,
\|R_\pi\|_\infty$, whatever the scale of the rewards. `markov_chain` builds
$(P_\pi, R_\pi)$, and `policy_evaluation(..., solver="gmres" | "bicgstab", rtol=rho)` meets
the bound, plus the rounding of a backward-stable solve,
$\tau \cdot 64 S \epsilon (1 + 2\tau) \|R_\pi\|_\infty$ ($\epsilon = 2^{-52}$), for
$\|R_\pi\|_\infty$ from subnormal to $10^{300}$ and for $\rho = 0$ (which no solver reaches:
the solve falls back to a sparse LU factorization).
""",
    source=(
        "Saad (2003), Iterative Methods for Sparse Linear Systems, sections 6.5 (GMRES) and "
        "7.4 (BiCGSTAB); Golub & Van Loan (2013), sections 2.6 and 3.3 (the residual bound "
        "on the error, backward stability); Puterman (1994), section 6.1"
    ),
    uses=("markov_chain", "policy_evaluation"),
    strategy=_krylov_example(),
    chapter="performance",
)
def check_krylov_evaluation(ex: dict[str, Any], impl: Any) -> None:
    mdp, policy, solver, rho = ex["mdp"], ex["policy"], ex["solver"], ex["rtol"]
    S = mdp.n_states
    P_want, R_want = orc.chain(mdp, policy)
    P_got, R_got = call(impl, "markov_chain", mdp, policy.copy())
    P_got = matrix(
        P_got.toarray() if hasattr(P_got, "toarray") else P_got, (S, S), "P_pi"
    )
    R_got = vector(R_got, S, "R_pi")
    r_max = _sup(R_want)
    # the sums of at most A products each, computed in another order: a few ulps
    if _sup(P_got - P_want) > 1e-12 or _sup(R_got - R_want) > 1e-12 * r_max + 1e-320:
        raise TheoremViolation(
            f"markov_chain gives P_pi = {fmt(P_got)}, R_pi = {fmt(R_got)}, but "
            f"sum_a pi(a|s) P_sa = {fmt(P_want)}, sum_a pi(a|s) R(s, a) = {fmt(R_want)}"
        )
    V = vector(
        call(impl, "policy_evaluation", mdp, policy.copy(), solver=solver, rtol=rho),
        S,
        f"policy_evaluation(mdp, pi, solver={solver!r}, rtol={rho!r})",
    )
    V_pi = orc.evaluate(mdp, policy)  # dense solve
    tau = _expected_steps_bound(mdp, P_want)
    eps = 2.0**-52
    bound = tau * r_max * (np.sqrt(S) * rho + 64 * S * eps * (1 + 2 * tau)) + 1e-320
    err = _sup(V - V_pi)
    if not err <= bound:
        raise TheoremViolation(
            f"solver={solver!r}, rtol={rho!r}: ||V - V^pi||_inf = {err:.6g} > "
            f"tau sqrt(S) rho ||R_pi|| + rounding = {bound:.6g} (tau = {tau:.6g}); "
            f"V = {fmt(V)}, V^pi = {fmt(V_pi)}"
        )


# ---------------------------------------------------------------------------- symbolic
@st.composite
def _gamma_reward_and_absorbing(draw: Any) -> dict[str, Any]:
    g = draw(sts.gammas(0.999))
    ex: dict[str, Any] = {"gamma": g, "r_max": draw(st.floats(-100.0, 100.0, width=32))}
    ex["mdp"] = draw(sts.mdps(gamma=st.just(g), absorbing=True, absorbing_rewards=True))
    ex["policy"] = draw(sts.policies(ex["mdp"]))
    return ex


@theorem(
    id="geometric-series-bound",
    title="The geometric series of rewards, and its tightness",
    statement=r"""
$\sum_{t=0}^{\infty} \gamma^t R_{\max} = \dfrac{R_{\max}}{1-\gamma}$ for $0 \le \gamma < 1$
(derived by sympy), and the one-state MDP that earns $R_{\max}$ forever has exactly this
value, so the bound of `value-bound` is tight. So has every absorbing state of any MDP
($P_{sa}(s) = 1$ for every $a$), which earns its reward forever and is terminal only if
that reward is 0: $V^\pi(s) = \sum_a \pi(a \mid s) R(s, a) / (1 - \gamma)$.
""",
    source=f"{NOTES}, section 1; Sutton & Barto (2018), equation (3.10) and section 3.4 (absorbing states)",
    uses=("policy_evaluation",),
    strategy=_gamma_reward_and_absorbing(),
    chapter="mdps",
)
def check_geometric_series(ex: dict[str, Any], impl: Any) -> None:
    """The sympy sum, then V of the one-state MDP and of every absorbing state of ``mdp``
    against the closed form r / (1 - gamma) with r the reward the policy earns there."""
    series, closed = symbolic.geometric_series_bound()
    if sympy.simplify(series - closed) != 0:
        raise TheoremViolation(f"sympy sums the series to {series}, not {closed}")
    g, r = ex["gamma"], ex["r_max"]
    one = ref.TabularMDP(np.ones((1, 1, 1)), np.array([[r]]), g)
    V = vector(
        call(impl, "policy_evaluation", one, np.array([0])), 1, "policy_evaluation"
    )
    expected = float(closed.subs({symbolic.gamma: g, symbolic.r_max: r}))
    if abs(V[0] - expected) > 1e-9 * (1 + abs(expected)):
        raise TheoremViolation(
            f"the one-state MDP has V = {V[0]!r}, but R_max/(1-gamma) = {expected!r}"
        )
    mdp, policy = ex["mdp"], ex["policy"]
    S = mdp.n_states
    stays = np.all(orc.transitions(mdp)[np.arange(S), :, np.arange(S)] == 1.0, axis=1)
    if not stays.any():
        return
    V = vector(
        call(impl, "policy_evaluation", mdp, policy.copy()),
        S,
        "policy_evaluation(mdp, policy)",
    )
    R_pi = np.einsum("sa,sa->s", orc.policy_probabilities(mdp, policy), mdp.R)
    for s in np.flatnonzero(stays):
        want = float(closed.subs({symbolic.gamma: g, symbolic.r_max: float(R_pi[s])}))
        if abs(V[s] - want) > 1e-9 * (1 + abs(want)):
            raise TheoremViolation(
                f"state {s} is absorbing and earns R_pi({s}) = {R_pi[s]!r} forever, so V^pi({s}) = "
                f"R_pi({s}) / (1 - gamma) = {want!r}, but policy_evaluation gives {V[s]!r}"
            )


@theorem(
    id="two-state-closed-form",
    title="The values of a two-state chain in closed form",
    statement=r"""
For the two-state chain $P_\pi = \begin{pmatrix} 1-p & p \\ q & 1-q \end{pmatrix}$ with
rewards $(r_1, r_2)$,
$V^\pi_1 = \dfrac{r_1 (1 - \gamma (1 - q)) + \gamma p\, r_2}{(1-\gamma)(1 - \gamma(1 - p - q))}$,
and symmetrically for $V^\pi_2$: sympy solves the Bellman equations to this form, and
policy evaluation agrees with it.
""",
    source=f"{NOTES}, section 1 (solving the Bellman equations as linear equations)",
    uses=("policy_evaluation",),
    strategy=st.fixed_dictionaries(
        {
            "p": st.floats(0.0, 1.0),
            "q": st.floats(0.0, 1.0),
            "r1": st.floats(-10.0, 10.0, width=32),
            "r2": st.floats(-10.0, 10.0, width=32),
            "gamma": sts.gammas(0.99),
        }
    ),
    chapter="mdps",
)
def check_two_state(ex: dict[str, Any], impl: Any) -> None:
    for derived, printed in symbolic.two_state_mismatches():
        raise TheoremViolation(
            f"sympy derives {derived}, but the book prints {printed}"
        )
    p, q, g = ex["p"], ex["q"], ex["gamma"]
    P = np.array([[[1 - p, p]], [[q, 1 - q]]])
    mdp = ref.TabularMDP(P, np.array([[ex["r1"]], [ex["r2"]]]), g)
    V = vector(
        call(impl, "policy_evaluation", mdp, np.array([0, 0])), 2, "policy_evaluation"
    )
    closed_form = symbolic.two_state_numeric()
    expected = np.asarray(closed_form(p, q, ex["r1"], ex["r2"], g), dtype=float)
    if _sup(V - expected) > 1e-8 * (1 + _sup(expected)):
        raise TheoremViolation(
            f"policy_evaluation gives {fmt(V)}, the closed form gives {fmt(expected)}"
        )
