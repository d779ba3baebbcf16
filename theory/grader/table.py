"""The graded set: one row per graded function, with what it must return and how it agrees.

:data:`GRADED` is the table the grader, the starter templates and the book read. A row has
the function's name (it must be exported from ``reference``), a line saying what it returns,
an output validator (which turns what came back from the sandbox into the reference's own
type, or raises :class:`~theory.registry.TheoremViolation` saying what is wrong), and an
agreement check with its Hypothesis strategy. The theorems that judge a row come from the
registry: every theorem that uses the function, and only graded functions, joins the row.
Hints, shown under a failed check, are keyed by "function:check id" or by check id.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from hypothesis import assume
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import reference as ref
from reference import ControlResult, PlanningResult, PredictionResult, TabularMDP
from reference.envs import TabularEnv

from .. import strategies as sts
from .._judging import fmt, optimal_actions_violations, tolerance, value_scale
from .._judging import sup as _sup
from ..registry import Theorem, TheoremViolation, all_theorems, is_contract
from .sandbox import Returned

__all__ = [
    "GradedFunction",
    "GRADED",
    "HINTS",
    "SANDBOX_HINTS",
    "array_output",
    "values_output",
    "q_output",
    "policy_output",
    "planning_output",
    "score_output",
    "backup_output",
    "action_output",
    "search_root",
    "selected",
]


# ---------------------------------------------------------------------------- validators
def _real_array(value: Any, what: str) -> np.ndarray:
    if isinstance(value, Returned):
        raise TheoremViolation(f"{what} is {value.type_name}, not an array")
    if value is None:
        raise TheoremViolation(f"{what} is None (did the function forget to return?)")
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError):
        raise TheoremViolation(
            f"{what} is not an array of numbers: {value!r}"
        ) from None
    if arr.dtype.kind not in "iuf":
        raise TheoremViolation(f"{what} must hold real numbers, got dtype {arr.dtype}")
    return arr


def _finite(arr: np.ndarray, what: str) -> np.ndarray:
    if not np.all(np.isfinite(arr)):
        idx = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        raise TheoremViolation(f"{what} is not finite at index {idx}: {fmt(arr)}")
    return arr


def array_output(value: Any, args: dict[str, Any], what: str) -> np.ndarray:
    """A finite real array (or number): the output of a graded function of arrays.

    Its shape is judged by the agreement check, which compares it with the reference's."""
    return _finite(np.asarray(_real_array(value, what), dtype=float), what)


def values_output(value: Any, mdp: TabularMDP, what: str) -> np.ndarray:
    """A value function: real numbers, shape (S,), finite."""
    arr = _real_array(value, what)
    if arr.shape != (mdp.n_states,):
        raise TheoremViolation(
            f"{what} has shape {arr.shape}, expected (S,) = ({mdp.n_states},)"
        )
    return _finite(arr.astype(float), what)


def q_output(value: Any, mdp: TabularMDP, what: str) -> np.ndarray:
    """An action-value function: real numbers, shape (S, A), finite."""
    arr = _real_array(value, what)
    shape = (mdp.n_states, mdp.n_actions)
    if arr.shape != shape:
        raise TheoremViolation(
            f"{what} has shape {arr.shape}, expected (S, A) = {shape}"
        )
    return _finite(arr.astype(float), what)


def policy_output(value: Any, mdp: TabularMDP, what: str) -> np.ndarray:
    """A deterministic policy: integers in 0..A-1, shape (S,)."""
    arr = _real_array(value, what)
    if arr.dtype.kind not in "iu":
        raise TheoremViolation(
            f"{what} has dtype {arr.dtype}; a deterministic policy is an integer array "
            "(np.argmax returns one; np.zeros(S, dtype=int) makes one)"
        )
    if arr.shape != (mdp.n_states,):
        raise TheoremViolation(
            f"{what} has shape {arr.shape}, expected (S,) = ({mdp.n_states},)"
        )
    bad = np.flatnonzero((arr < 0) | (arr >= mdp.n_actions))
    if bad.size:
        raise TheoremViolation(
            f"{what}[{int(bad[0])}] = {int(arr[bad[0]])} is not an action in 0..{mdp.n_actions - 1}"
        )
    return arr.astype(np.int64)


def planning_output(value: Any, mdp: TabularMDP, what: str) -> PlanningResult:
    """A PlanningResult (or look-alike) with V (S,), policy (S,) ints, Q (S, A), iterations."""
    if not isinstance(value, Returned) or value.type_name.startswith("<"):
        kind = (
            value.type_name.strip("<>")
            if isinstance(value, Returned)
            else f"a {type(value).__name__}"
        )
        raise TheoremViolation(
            f"{what} is {kind}; expected a PlanningResult(V=..., policy=..., Q=..., iterations=...)"
        )
    missing = [f for f in ("V", "policy", "Q", "iterations") if f not in value.fields]
    if missing:
        raise TheoremViolation(
            f"{what} ({value.type_name}) has no {', '.join(missing)}"
        )
    V = values_output(value.fields["V"], mdp, f"{what}.V")
    policy = policy_output(value.fields["policy"], mdp, f"{what}.policy")
    Q = q_output(value.fields["Q"], mdp, f"{what}.Q")
    iterations = value.fields["iterations"]
    if type(iterations) is not int or iterations < 0:
        raise TheoremViolation(
            f"{what}.iterations must be a nonnegative int, got {iterations!r}"
        )
    residuals = value.fields.get("residuals")
    res = (
        np.asarray(residuals, dtype=float)
        if isinstance(residuals, np.ndarray)
        else np.empty(0)
    )
    return PlanningResult(V=V, policy=policy, Q=Q, iterations=iterations, residuals=res)


Validator = Callable[
    [Any, Any, str], Any
]  # (value, the MDP or the named arguments, what)


# ---------------------------------------------------------------------------- agreement checks
def _close(got: np.ndarray, want: np.ndarray, tol: float, what: str) -> None:
    err = _sup(got - want)
    if err > tol:
        idx = tuple(
            int(i)
            for i in np.unravel_index(int(np.argmax(np.abs(got - want))), want.shape)
        )
        raise TheoremViolation(
            f"{what}: expected (the reference) {fmt(want)}, got {fmt(got)}; they differ by "
            f"{err:.3g} at index {idx} (tolerance {tol:.3g})"
        )


def _any_mdp() -> st.SearchStrategy[TabularMDP]:
    return st.one_of(sts.mdps(absorbing=True), sts.mdps(ties=True), sts.episodic_mdps())


def _planning_mdp() -> st.SearchStrategy[TabularMDP]:
    return st.one_of(
        sts.mdps(ties=True, absorbing=True),
        sts.mdps(gamma=st.floats(0.9, 0.99)),
        sts.episodic_mdps(),
    )


@st.composite
def _mdp_values(
    draw: Any, with_policy: bool = False, ties: bool = False
) -> dict[str, Any]:
    mdp = draw(sts.mdps(ties=True, absorbing=True) if ties else _any_mdp())
    ex: dict[str, Any] = {"mdp": mdp, "V": draw(sts.value_functions(mdp.n_states))}
    if with_policy:
        ex["policy"] = draw(sts.policies(mdp))
    return ex


@st.composite
def _mdp_policy(draw: Any) -> dict[str, Any]:
    mdp = draw(_any_mdp())
    return {"mdp": mdp, "policy": draw(sts.policies(mdp))}


@st.composite
def _mdp_policy_tol_v0(draw: Any) -> dict[str, Any]:
    mdp = draw(sts.mdps(gamma=sts.gammas(0.95), absorbing=draw(st.booleans())))
    ex: dict[str, Any] = {"mdp": mdp, "policy": draw(sts.policies(mdp))}
    ex["tol"] = draw(st.floats(1e-6, 0.1)) * (1.0 + value_scale(mdp))
    ex["V0"] = draw(st.one_of(st.none(), sts.value_functions(mdp.n_states)))
    return ex


@st.composite
def _planning_tol_v0(draw: Any) -> dict[str, Any]:
    mdp = draw(_planning_mdp())
    # A coarse tolerance, relative to the scale of the values: the stopping rule and the
    # policy read off the last sweep both matter then.
    tol = draw(st.floats(1e-3, 0.5)) * (1.0 + value_scale(mdp))
    V0 = draw(st.one_of(st.none(), sts.value_functions(mdp.n_states)))
    if V0 is not None and mdp.gamma == 1.0:
        # Under gamma = 1 a terminal state keeps whatever value V0 gives it (T maps V(s) to
        # 0 + V(s) there), so V* is the limit only from a V0 that is 0 on terminal states.
        V0 = np.where(mdp.absorbing_states(), 0.0, V0)
    return {"mdp": mdp, "tol": tol, "V0": V0}


@st.composite
def _planning_policy0(draw: Any) -> dict[str, Any]:
    mdp = draw(_planning_mdp())
    return {
        "mdp": mdp,
        "policy0": draw(st.one_of(st.none(), sts.deterministic_policies(mdp))),
    }


def _backup_tol(want: np.ndarray) -> float:
    return 1e-9 * (1.0 + _sup(want))


def _agree_q_from_v(ex: dict[str, Any], impl: Any) -> None:
    mdp, V = ex["mdp"], ex["V"]
    want = ref.q_from_v(mdp, V)
    _close(impl.q_from_v(mdp, V.copy()), want, _backup_tol(want), "q_from_v(mdp, V)")


def _agree_optimality_backup(ex: dict[str, Any], impl: Any) -> None:
    mdp, V = ex["mdp"], ex["V"]
    want = ref.bellman_optimality_backup(mdp, V)
    got = impl.bellman_optimality_backup(mdp, V.copy())
    _close(got, want, _backup_tol(want), "bellman_optimality_backup(mdp, V)")


def _agree_expectation_backup(ex: dict[str, Any], impl: Any) -> None:
    mdp, V, pi = ex["mdp"], ex["V"], ex["policy"]
    want = ref.bellman_expectation_backup(mdp, V, pi)
    got = impl.bellman_expectation_backup(mdp, V.copy(), pi.copy())
    _close(got, want, _backup_tol(want), "bellman_expectation_backup(mdp, V, policy)")


def _greedy_ok(
    mdp: TabularMDP, policy: np.ndarray, Q: np.ndarray, tol: float, what: str
) -> None:
    bad = optimal_actions_violations(mdp, policy, Q, tol)
    if bad.size:
        s = int(bad[0])
        raise TheoremViolation(
            f"{what} takes action {policy[s]} in state {s}, but Q({s}, .) = {fmt(Q[s])}: "
            f"the best is {Q[s].max():.6g}, action {policy[s]} gets {Q[s, policy[s]]:.6g} "
            f"(any action within {tol:.3g} of the best counts as greedy)"
        )


def _agree_greedy(ex: dict[str, Any], impl: Any) -> None:
    mdp, V = ex["mdp"], ex["V"]
    Q = ref.q_from_v(mdp, V)
    policy = impl.greedy_policy(mdp, V.copy())
    _greedy_ok(mdp, policy, Q, _backup_tol(Q), "greedy_policy(mdp, V)")


def _agree_policy_evaluation(ex: dict[str, Any], impl: Any) -> None:
    mdp, pi = ex["mdp"], ex["policy"]
    want = ref.policy_evaluation(mdp, pi)
    _close(
        impl.policy_evaluation(mdp, pi.copy()),
        want,
        tolerance(mdp),
        "policy_evaluation(mdp, policy)",
    )


def _agree_iterative(ex: dict[str, Any], impl: Any) -> None:
    mdp, pi, tol, V0 = ex["mdp"], ex["policy"], ex["tol"], ex["V0"]
    want = ref.policy_evaluation(mdp, pi)
    kwargs: dict[str, Any] = {"tol": tol}
    if V0 is not None:
        kwargs["V0"] = V0.copy()
    got = impl.iterative_policy_evaluation(mdp, pi.copy(), **kwargs)
    _close(
        got,
        want,
        tol * (1 + 1e-9) + 1e-12,
        "iterative_policy_evaluation(mdp, policy, tol=tol, ...)",
    )


def _consistent(mdp: TabularMDP, res: PlanningResult, name: str) -> None:
    """What every planner's result must satisfy: Q = q_from_v(V), a greedy policy of V."""
    Q_V = ref.q_from_v(mdp, res.V)
    _close(
        res.Q,
        Q_V,
        _backup_tol(Q_V),
        f"{name}(...).Q against q_from_v(mdp, {name}(...).V)",
    )
    _greedy_ok(
        mdp,
        res.policy,
        Q_V,
        1e-9 * (1.0 + _sup(Q_V)),
        f"{name}(...).policy (greedy for its own V)",
    )
    if res.iterations < 1:
        raise TheoremViolation(
            f"{name}(...).iterations = {res.iterations}, but at least one iteration is needed"
        )


def _agree_value_iteration(ex: dict[str, Any], impl: Any) -> None:
    mdp, tol, V0 = ex["mdp"], ex["tol"], ex["V0"]
    kwargs: dict[str, Any] = {"tol": tol}
    if V0 is not None:
        kwargs["V0"] = V0.copy()
    res = impl.value_iteration(mdp, **kwargs)
    star = ref.policy_iteration(mdp)
    slack = tolerance(mdp, 1e-9)
    _close(res.V, star.V, tol + slack, "value_iteration(mdp, tol=tol).V against V*")
    V_pi = ref.policy_evaluation(mdp, res.policy)
    loss = star.V - V_pi
    if np.max(loss) > tol + slack:
        s = int(np.argmax(loss))
        raise TheoremViolation(
            f"value_iteration's policy {fmt(res.policy)} loses {loss[s]:.6g} > tol = {tol:.6g} in state {s}: "
            f"V^pi({s}) = {V_pi[s]:.6g}, V*({s}) = {star.V[s]:.6g}"
        )
    _consistent(mdp, res, "value_iteration")


def _agree_policy_iteration(ex: dict[str, Any], impl: Any) -> None:
    mdp, policy0 = ex["mdp"], ex["policy0"]
    kwargs = {} if policy0 is None else {"policy0": policy0.copy()}
    res = impl.policy_iteration(mdp, **kwargs)
    star = ref.linear_programming(mdp)
    tol = tolerance(mdp, 1e-6)
    _greedy_ok(
        mdp, res.policy, star.Q, tol, "policy_iteration(mdp).policy (against Q*)"
    )
    _close(res.V, star.V, tol, "policy_iteration(mdp).V against V*")
    _close(
        res.V,
        ref.policy_evaluation(mdp, res.policy),
        tol,
        "policy_iteration(mdp).V against V^pi of its policy",
    )
    _consistent(mdp, res, "policy_iteration")


def _agree_linear_programming(ex: dict[str, Any], impl: Any) -> None:
    mdp = ex["mdp"]
    res = impl.linear_programming(mdp)
    star = ref.policy_iteration(mdp)
    tol = tolerance(mdp, 1e-6)
    _close(res.V, star.V, tol, "linear_programming(mdp).V against V*")
    _greedy_ok(
        mdp, res.policy, star.Q, tol, "linear_programming(mdp).policy (against Q*)"
    )
    Q_V = ref.q_from_v(mdp, res.V)
    _close(res.Q, Q_V, tol, "linear_programming(mdp).Q against q_from_v(mdp, V)")


#: The whole learning algorithms of the graded set (reference/learning.py), in table order.
LEARNING_LOOPS = (
    "mc_prediction",
    "td0_prediction",
    "td_lambda_prediction",
    "sarsa",
    "q_learning",
    "double_q_learning",
)
_CONTROL_LOOPS = ("sarsa", "q_learning", "double_q_learning")


# ---------------------------------------------------------------------------- functions of arrays
def _agree_arrays(name: str) -> Any:
    """Agreement with the reference for a function of arrays: same shape, values within
    1e-9 (1 + |value|) elementwise, on the example's keyword arguments."""

    def check(ex: dict[str, Any], impl: Any) -> None:
        want = np.asarray(getattr(ref, name)(**ex), dtype=float)
        got = np.asarray(
            getattr(impl, name)(
                **{
                    k: np.copy(v) if isinstance(v, np.ndarray) else v
                    for k, v in ex.items()
                }
            )
        )
        if got.shape != want.shape:
            raise TheoremViolation(
                f"{name} returned shape {got.shape}, expected {want.shape}"
            )
        bad = np.abs(got - want) > 1e-9 * (1.0 + np.abs(want))
        if np.any(bad):
            i = tuple(int(j) for j in np.argwhere(bad)[0])
            raise TheoremViolation(
                f"{name} returned {fmt(got)}, expected {fmt(want)} (first difference at {i})"
            )

    return check


_reals = st.floats(-10.0, 10.0, width=32)
# 0 ends the episode
_discounts = st.one_of(st.just(0.0), st.floats(0.0, 1.0, width=32))


@st.composite
def _trajectory(
    draw: Any, with_v_tm1: bool = False, with_v_t: bool = True
) -> dict[str, Any]:
    T = draw(st.integers(1, 8))
    ex: dict[str, Any] = {}
    if with_v_tm1:
        ex["v_tm1"] = draw(hnp.arrays(np.float64, (T,), elements=_reals))
    ex["r_t"] = draw(hnp.arrays(np.float64, (T,), elements=_reals))
    ex["discount_t"] = draw(hnp.arrays(np.float64, (T,), elements=_discounts))
    if with_v_t:
        ex["v_t"] = draw(hnp.arrays(np.float64, (T,), elements=_reals))
    return ex


@st.composite
def _transition(draw: Any, sarsa: bool = False) -> dict[str, Any]:
    A = draw(st.integers(1, 4))
    ex: dict[str, Any] = {
        "q_tm1": draw(hnp.arrays(np.float64, (A,), elements=_reals)),
        "a_tm1": draw(st.integers(0, A - 1)),
        "r_t": draw(_reals),
        "discount_t": draw(_discounts),
        "q_t": draw(hnp.arrays(np.float64, (A,), elements=_reals)),
    }
    if sarsa:
        ex["a_t"] = draw(st.integers(0, A - 1))
    return ex


@st.composite
def _expected_sarsa(draw: Any) -> dict[str, Any]:
    A = draw(st.integers(1, 4))
    w = (
        draw(hnp.arrays(np.float64, (A,), elements=st.floats(0.0, 1.0, width=32)))
        + np.eye(A)[draw(st.integers(0, A - 1))]
    )
    return {
        "r_t": draw(_reals),
        "discount_t": draw(_discounts),
        "q_t": draw(hnp.arrays(np.float64, (A,), elements=_reals)),
        "probs_t": w / w.sum(),
    }


def _with(strategy: Any, **extra: Any) -> Any:
    return st.builds(
        lambda ex, more: {**ex, **more}, strategy, st.fixed_dictionaries(extra)
    )


def _action_values() -> Any:
    return st.integers(1, 5).flatmap(
        lambda A: hnp.arrays(np.float64, (A,), elements=_reals)
    )


def _array_row(
    name: str, returns: str, statement: str, strategy: Any
) -> GradedFunction:
    return GradedFunction(
        name,
        returns,
        array_output,
        _agreement(name, statement, _agree_arrays(name), strategy),
    )


def _array_rows() -> list[GradedFunction]:
    """The graded functions of arrays: TD targets and errors, returns, action selection, updates."""
    return [
        _array_row(
            "td_target",
            "r_t + discount_t v_t, an array like r_t",
            r"`td_target` equals $r_t + \gamma_t v_t$ elementwise "
            r"(with $\gamma_t = 0$ on the last step of an episode).",
            _trajectory(),
        ),
        _array_row(
            "td_error",
            "delta_t, an array like r_t",
            r"`td_error` equals $\delta_t = r_t + \gamma_t v_t - v_{t-1}$ elementwise.",
            _trajectory(with_v_tm1=True),
        ),
        _array_row(
            "q_learning_td_error",
            "the TD error, a number",
            r"`q_learning_td_error` equals $r_t + \gamma_t \max_a q_t(a) - q_{t-1}(a_{t-1})$.",
            _transition(),
        ),
        _array_row(
            "sarsa_td_error",
            "the TD error, a number",
            r"`sarsa_td_error` equals $r_t + \gamma_t q_t(a_t) - q_{t-1}(a_{t-1})$.",
            _transition(sarsa=True),
        ),
        _array_row(
            "expected_sarsa_target",
            "the target, a number",
            r"`expected_sarsa_target` equals $r_t + \gamma_t \sum_a \pi(a \mid s_t) q_t(a)$.",
            _expected_sarsa(),
        ),
        _array_row(
            "discounted_returns",
            "G_i for every step, an array like r_t",
            r"`discounted_returns` equals $G_i = r_i + \gamma_i G_{i+1}$ from $G_T = v_T$.",
            _with(_trajectory(with_v_t=False), v_T=_reals),
        ),
        _array_row(
            "n_step_return",
            "G_{i:i+n} for every step, an array like r_t",
            r"`n_step_return` equals the $n$-step return of every step, bootstrapping from $v_t$ "
            r"after $n$ steps and truncated at the end of the trajectory.",
            _with(_trajectory(), n=st.integers(1, 10)),
        ),
        _array_row(
            "lambda_returns",
            "G^lambda_i for every step, an array like r_t",
            r"`lambda_returns` equals "
            r"$G^\lambda_i = r_i + \gamma_i[(1-\lambda) v_i + \lambda G^\lambda_{i+1}]$.",
            _with(_trajectory(), lambda_=st.floats(0.0, 1.0)),
        ),
        _array_row(
            "epsilon_greedy_probs",
            "pi(a), an array like q",
            r"`epsilon_greedy_probs(q, epsilon)` equals $(1-\varepsilon)$ greedy "
            r"(ties split evenly) $+ \varepsilon/|A|$.",
            st.fixed_dictionaries(
                {"q": _action_values(), "epsilon": st.floats(0.0, 1.0)}
            ),
        ),
        _array_row(
            "softmax_probs",
            "pi(a), an array like q",
            r"`softmax_probs(q, tau)` equals $e^{q(a)/\tau} / \sum_b e^{q(b)/\tau}$.",
            st.fixed_dictionaries(
                {"q": _action_values(), "tau": st.floats(0.05, 100.0)}
            ),
        ),
        _array_row(
            "sample_average_update",
            "Q_{n+1}, a number or array like q_n",
            r"`sample_average_update(q_n, n, r_n)` equals $Q_n + (R_n - Q_n)/n$.",
            st.fixed_dictionaries(
                {"q_n": _reals, "n": st.integers(1, 1000), "r_n": _reals}
            ),
        ),
        _array_row(
            "constant_step_update",
            "Q_{n+1}, a number or array like q_n",
            r"`constant_step_update(q_n, r_n, alpha)` equals $Q_n + \alpha (R_n - Q_n)$.",
            st.fixed_dictionaries(
                {
                    "q_n": _reals,
                    "r_n": _reals,
                    "alpha": st.floats(0.0, 1.0, exclude_min=True),
                }
            ),
        ),
    ]


# ---------------------------------------------------------------------------- policy gradients
@st.composite
def _logits(draw: Any) -> np.ndarray:
    shape = (draw(st.integers(1, 4)), draw(st.integers(1, 4)))
    arr: np.ndarray = draw(hnp.arrays(np.float64, shape, elements=_reals))
    return arr


@st.composite
def _score_args(draw: Any) -> dict[str, Any]:
    theta = draw(_logits())
    S, A = theta.shape
    return {
        "theta": theta,
        "s": draw(st.integers(0, S - 1)),
        "a": draw(st.integers(0, A - 1)),
    }


@st.composite
def _episode_steps(draw: Any, T: int) -> tuple[np.ndarray, np.ndarray]:
    """terminated and episode_end flags for T steps: an end is a termination or a truncation."""
    end = draw(hnp.arrays(np.bool_, (T,)))
    terminated = end & draw(hnp.arrays(np.bool_, (T,)))
    return terminated, end


@st.composite
def _reward_to_go_args(draw: Any) -> dict[str, Any]:
    T = draw(st.integers(1, 8))
    _, end = draw(_episode_steps(T))
    return {
        "rewards": draw(hnp.arrays(np.float64, (T,), elements=_reals)),
        "gamma": draw(_discounts),
        "episode_end": end,
    }


@st.composite
def _reinforce_args(draw: Any) -> dict[str, Any]:
    T = draw(st.integers(1, 8))
    ex = {
        "log_probs": draw(
            hnp.arrays(np.float64, (T,), elements=st.floats(-10.0, 0.0, width=32))
        ),
        "returns": draw(hnp.arrays(np.float64, (T,), elements=_reals)),
    }
    if draw(st.booleans()):
        ex["baseline"] = draw(hnp.arrays(np.float64, (T,), elements=_reals))
    return ex


@st.composite
def _gae_args(draw: Any) -> dict[str, Any]:
    T = draw(st.integers(1, 8))
    terminated, end = draw(_episode_steps(T))
    return {
        "rewards": draw(hnp.arrays(np.float64, (T,), elements=_reals)),
        "values": draw(hnp.arrays(np.float64, (T,), elements=_reals)),
        "next_values": draw(hnp.arrays(np.float64, (T,), elements=_reals)),
        "terminated": terminated,
        "episode_end": end,
        "gamma": draw(_discounts),
        "lam": draw(st.one_of(st.sampled_from([0.0, 1.0]), st.floats(0.0, 1.0))),
    }


@st.composite
def _ppo_args(draw: Any) -> dict[str, Any]:
    n = draw(st.integers(1, 8))
    return {
        "ratio": draw(hnp.arrays(np.float64, (n,), elements=st.floats(0.0, 3.0))),
        "advantages": draw(hnp.arrays(np.float64, (n,), elements=_reals)),
        "epsilon": draw(st.one_of(st.just(0.2), st.floats(0.0, 0.9))),
    }


@st.composite
def _kl_args(draw: Any) -> dict[str, Any]:
    p = draw(_logits())
    return {
        "p_logits": p,
        "q_logits": draw(hnp.arrays(np.float64, p.shape, elements=_reals)),
    }


def _policy_gradient_rows() -> list[GradedFunction]:
    """The graded functions of policy-gradient methods: the softmax policy and its score,
    returns, the REINFORCE loss, GAE, PPO's clipped objective and the categorical KL."""
    return [
        _array_row(
            "softmax_policy",
            "pi, an (S, A) array whose rows are distributions",
            r"`softmax_policy(theta)` equals $\pi(a \mid s) = e^{\theta_{sa}} / \sum_b e^{\theta_{sb}}$.",
            _logits().map(lambda theta: {"theta": theta}),
        ),
        _array_row(
            "softmax_score",
            "grad_theta log pi(a|s), an (S, A) array",
            r"`softmax_score(theta, s, a)` is zero outside row $s$, and row $s$ is "
            r"$e_a - \pi(\cdot \mid s)$.",
            _score_args(),
        ),
        _array_row(
            "reward_to_go",
            "G_t for every step, an array like rewards",
            r"`reward_to_go` equals $G_t = r_t + \gamma G_{t+1}$ within an episode, with "
            r"$G_t = r_t$ at every episode end.",
            _reward_to_go_args(),
        ),
        _array_row(
            "reinforce_loss",
            "the loss, a number",
            r"`reinforce_loss` equals $-\frac1T \sum_t \log \pi(a_t \mid s_t) (G_t - b_t)$ "
            r"($b = 0$ when no baseline is given).",
            _reinforce_args(),
        ),
        _array_row(
            "gae",
            "the advantages A_t, an array like rewards",
            r"`gae` equals $A_t = \delta_t + \gamma\lambda(1 - \text{end}_t) A_{t+1}$ with "
            r"$\delta_t = r_t + \gamma (1 - \text{terminated}_t) V(s_{t+1}) - V(s_t)$.",
            _gae_args(),
        ),
        _array_row(
            "ppo_clip_objective",
            "min(r A, clip(r, 1 - eps, 1 + eps) A) per sample, an array like ratio",
            r"`ppo_clip_objective` equals $\min(rA, \operatorname{clip}(r, 1-\epsilon, 1+\epsilon) A)$ "
            r"elementwise.",
            _ppo_args(),
        ),
        _array_row(
            "categorical_kl",
            "KL(p || q) over the last axis, an array of shape p_logits.shape[:-1]",
            r"`categorical_kl` equals $\sum_a p(a) (\log p(a) - \log q(a))$ for "
            r"$p, q$ the softmax of the logits.",
            _kl_args(),
        ),
    ]


# ---------------------------------------------------------------------------- continuous control
_log_stds = st.floats(-3.0, 2.0, width=32)


@st.composite
def _gaussian_args(
    draw: Any, point: str | None = "x", bound: float = 10.0
) -> dict[str, Any]:
    shape = draw(st.sampled_from([(1,), (3,), (2, 2), (3, 1)]))
    ex: dict[str, Any] = {}
    if point:
        ex[point] = draw(
            hnp.arrays(np.float64, shape, elements=st.floats(-bound, bound, width=32))
        )
    ex["mean"] = draw(hnp.arrays(np.float64, shape, elements=_reals))
    ex["log_std"] = draw(hnp.arrays(np.float64, shape, elements=_log_stds))
    return ex


@st.composite
def _gaussian_kl_args(draw: Any) -> dict[str, Any]:
    p = draw(_gaussian_args(point=None))
    shape = p["mean"].shape
    return {
        "mean_p": p["mean"],
        "log_std_p": p["log_std"],
        "mean_q": draw(hnp.arrays(np.float64, shape, elements=_reals)),
        "log_std_q": draw(hnp.arrays(np.float64, shape, elements=_log_stds)),
    }


def _continuous_control_rows() -> list[GradedFunction]:
    """The graded functions of continuous control: Gaussian and squashed-Gaussian policies,
    the Gaussian KL and entropy, and the soft maximum."""
    return [
        _array_row(
            "gaussian_log_prob",
            "log N(x; mean, diag exp(log_std)^2) summed over the last axis",
            r"`gaussian_log_prob` equals $\sum_i -\frac{(x_i - \mu_i)^2}{2\sigma_i^2} - \log\sigma_i "
            r"- \frac12\log 2\pi$ over the last axis.",
            _gaussian_args(),
        ),
        _array_row(
            "gaussian_score",
            "(d/d mean, d/d log_std) of the log-density, two arrays like x",
            r"`gaussian_score` returns $(z/\sigma, z^2 - 1)$ with $z = (x - \mu)/\sigma$, per coordinate.",
            _gaussian_args(),
        ),
        _array_row(
            "tanh_gaussian_log_prob",
            "log pi(tanh(u)) summed over the last axis",
            r"`tanh_gaussian_log_prob(u, mean, log_std)` equals the Gaussian log-density of $u$ minus "
            r"$\sum_i \log(1 - \tanh^2 u_i)$, computed stably.",
            _gaussian_args(point="u", bound=20.0),
        ),
        _array_row(
            "gaussian_kl",
            "KL(p || q) summed over the last axis",
            r"`gaussian_kl` equals $\sum_i \log\frac{\sigma_{q,i}}{\sigma_{p,i}} + "
            r"\frac{\sigma_{p,i}^2 + (\mu_{p,i} - \mu_{q,i})^2}{2\sigma_{q,i}^2} - \frac12$.",
            _gaussian_kl_args(),
        ),
        _array_row(
            "gaussian_entropy",
            "the entropy, summed over the last axis",
            r"`gaussian_entropy(log_std)` equals $\sum_i \log\sigma_i + \frac12(1 + \log 2\pi)$.",
            _gaussian_args(point=None).map(lambda ex: {"log_std": ex["log_std"]}),
        ),
        _array_row(
            "soft_value",
            "alpha logsumexp(q / alpha) over the last axis",
            r"`soft_value(q, alpha)` equals $\alpha \log \sum_a e^{q(a)/\alpha}$ over the last axis.",
            st.fixed_dictionaries(
                {
                    "q": _logits(),
                    "alpha": st.one_of(st.just(1.0), st.floats(0.01, 100.0)),
                }
            ),
        ),
    ]


# ---------------------------------------------------------------------------- Monte Carlo tree search
def score_output(value: Any, args: dict[str, Any], what: str) -> float:
    """A selection score: one real number, +inf allowed (UCB1's untried child), never NaN."""
    arr = _real_array(value, what)
    if arr.shape != ():
        raise TheoremViolation(
            f"{what} has shape {arr.shape}; a score is one number (a float)"
        )
    score = float(arr)
    if np.isnan(score):
        raise TheoremViolation(f"{what} is nan")
    return score


def backup_output(
    value: Any, args: dict[str, Any], what: str
) -> tuple[list[float], list[int]]:
    """A backed-up path: (values, counts), two sequences as long as the path; the counts integers."""
    n_edges = len(args["q"])
    if (
        isinstance(value, Returned)
        or not isinstance(value, (tuple, list))
        or len(value) != 2
    ):
        kind = (
            value.type_name.strip("<>")
            if isinstance(value, Returned)
            else f"{fmt(value)}"
        )
        raise TheoremViolation(
            f"{what} is {kind}; expected a pair (values, counts) of lists"
        )
    q = _finite(
        np.asarray(_real_array(value[0], f"{what}[0] (the values)"), dtype=float),
        f"{what}[0]",
    )
    n = _real_array(value[1], f"{what}[1] (the counts)")
    for arr, part in ((q, "[0] (the values)"), (n, "[1] (the counts)")):
        if arr.shape != (n_edges,):
            raise TheoremViolation(
                f"{what}{part} has shape {arr.shape}, expected one entry per edge of the path: ({n_edges},)"
            )
    if n.dtype.kind not in "iu" and not np.all(np.isfinite(n) & (n == np.round(n))):
        raise TheoremViolation(
            f"{what}[1] (the counts) must be whole numbers, got {fmt(n)}"
        )
    return [float(x) for x in q], [int(x) for x in n]


def action_output(value: Any, args: dict[str, Any], what: str) -> int:
    """A move: an int, one of the root's children's actions."""
    root = args.get("root")
    actions = sorted(getattr(root, "children", {}))
    if (
        isinstance(value, Returned)
        or isinstance(value, (bool, np.bool_))
        or value is None
    ):
        kind = (
            value.type_name.strip("<>") if isinstance(value, Returned) else repr(value)
        )
        raise TheoremViolation(f"{what} is {kind}, not an action (an int)")
    arr = _real_array(value, what)
    if arr.shape != () or arr.dtype.kind not in "iu":
        raise TheoremViolation(f"{what} is {fmt(arr)}, not an action (an int)")
    if int(arr) not in actions:
        raise TheoremViolation(
            f"{what} is {int(arr)}, not one of the root's moves {actions}"
        )
    return int(arr)


def _agree_score(name: str) -> Any:
    """Agreement of a selection score with the reference's: within 1e-9 (1 + |score|), and
    +inf exactly where the reference's is +inf (an untried child under UCB1)."""

    def check(ex: dict[str, Any], impl: Any) -> None:
        want = float(getattr(ref, name)(**ex))
        got = float(getattr(impl, name)(**ex))
        if math.isinf(want) or math.isinf(got):
            ok = got == want
        else:
            ok = abs(got - want) <= 1e-9 * (1.0 + abs(want))
        if not ok:
            args = ", ".join(f"{k}={v!r}" for k, v in ex.items())
            raise TheoremViolation(
                f"{name}({args}) returned {got!r}, expected (the reference) {want!r}"
            )

    return check


_counts = st.one_of(st.integers(0, 3), st.integers(0, 100), st.integers(0, 10**9))


@st.composite
def _selection_score_args(draw: Any, prior: bool) -> dict[str, Any]:
    """(q, [prior,] N(s), N(s, a)[, c]) with 0 <= N(s, a) <= N(s): unvisited children, an
    unvisited parent, N(s) = 1 (ln 1 = 0), equal counts and counts up to 10^9."""
    n_parent = draw(_counts)
    n_child = draw(st.one_of(st.just(0), st.just(n_parent), st.integers(0, n_parent)))
    ex: dict[str, Any] = {
        "q": draw(st.one_of(st.sampled_from([-1.0, 0.0, 1.0]), st.floats(-1.0, 1.0)))
    }
    if prior:
        ex["prior"] = draw(st.one_of(st.sampled_from([0.0, 1.0]), st.floats(0.0, 1.0)))
    ex["n_parent"], ex["n_child"] = n_parent, n_child
    if draw(st.booleans()):
        ex["c"] = draw(st.one_of(st.just(0.0), st.floats(0.0, 5.0)))
    return ex


@st.composite
def _backup_args(draw: Any) -> dict[str, Any]:
    """A path of 1..6 edges: values, counts (fresh edges, large counts), movers (one player,
    alternating, or any), and a return to player 0."""
    k = draw(st.integers(1, 6))
    kind = draw(st.sampled_from(["one player", "alternating", "any"]))
    if kind == "one player":
        movers = [0] * k
    elif kind == "alternating":
        movers = [i % 2 for i in range(k)]
    else:
        movers = draw(st.lists(st.integers(0, 1), min_size=k, max_size=k))
    return {
        "q": draw(st.lists(st.floats(-1.0, 1.0), min_size=k, max_size=k)),
        "n": draw(st.lists(_counts, min_size=k, max_size=k)),
        "movers": movers,
        "g": draw(st.one_of(st.sampled_from([-1.0, 0.0, 1.0]), st.floats(-1.0, 1.0))),
    }


def _agree_backup(ex: dict[str, Any], impl: Any) -> None:
    want_q, want_n = ref.mcts_backup(**ex)
    got_q, got_n = impl.mcts_backup(ex["q"], ex["n"], ex["movers"], ex["g"])
    what = f"mcts_backup(q, n, movers, g={ex['g']!r})"
    if got_n != want_n:
        raise TheoremViolation(
            f"{what} returned counts {got_n}, expected (the reference) {want_n}"
        )
    for i, (got, want) in enumerate(zip(got_q, want_q, strict=True)):
        if abs(got - want) > 1e-9 * (1.0 + abs(want)):
            side = "g" if ex["movers"][i] == 0 else "-g (the mover is player 1)"
            raise TheoremViolation(
                f"{what} returned values {fmt(got_q)}, expected (the reference) {fmt(want_q)}: edge {i} "
                f"(N = {ex['n'][i]}, Q = {ex['q'][i]!r}, mover {ex['movers'][i]}) must move to the mean "
                f"with the return {side}, got {got!r}, expected {want!r}"
            )


def search_root(actions: list[int], N: list[int], Q: list[float]) -> ref.Node:
    """A searched root (reference.Node) whose children ``actions`` have counts N and values Q;
    the root's own N is the simulations through it (sum N, plus the one that expanded it)."""
    root = ref.Node.__new__(ref.Node)
    root.state, root.to_play, root.mover, root.terminal = (), 0, None, False
    root.N, root.Q, root.prior, root.untried, root.expanded = (
        int(sum(N)) + 1,
        0.0,
        1.0,
        [],
        True,
    )
    root.children = {}
    for a, n, q in zip(actions, N, Q, strict=True):
        kid = ref.Node.__new__(ref.Node)
        kid.state, kid.to_play, kid.mover, kid.terminal = (a,), 1, 0, False
        kid.N, kid.Q, kid.prior, kid.untried, kid.expanded = (
            int(n),
            float(q),
            1.0 / len(actions),
            [],
            False,
        )
        kid.children = {}
        root.children[a] = kid
    return root


_QUARTERS = st.sampled_from([-1.0, -0.5, -0.25, 0.0, 0.25, 0.5, 1.0])


@st.composite
def _best_action_args(draw: Any) -> dict[str, Any]:
    """A root with 1..6 children (actions not always 0..k-1), some unvisited, with ties in N
    and in Q common, counts up to 10^9; the rule given or left to its default."""
    k = draw(st.integers(1, 6))
    actions = sorted(draw(st.sets(st.integers(0, 9), min_size=k, max_size=k)))
    N = draw(
        st.lists(
            st.one_of(st.integers(0, 3), st.integers(0, 10**9)), min_size=k, max_size=k
        )
    )
    if max(N) == 0:
        N[draw(st.integers(0, k - 1))] = draw(st.integers(1, 5))
    Q = draw(
        st.lists(st.one_of(_QUARTERS, st.floats(-1.0, 1.0)), min_size=k, max_size=k)
    )
    ex: dict[str, Any] = {"actions": actions, "N": N, "Q": Q}
    rule = draw(st.sampled_from([None, "visits", "value"]))
    if rule is not None:
        ex["rule"] = rule
    ex["seed"] = draw(st.integers(0, 2**32 - 1))
    return ex


def _agree_best_action(ex: dict[str, Any], impl: Any) -> None:
    actions, N, Q = ex["actions"], ex["N"], ex["Q"]
    rule = ex.get("rule", "visits")
    kwargs = {"rule": ex["rule"]} if "rule" in ex else {}
    got = impl.best_action(
        search_root(actions, N, Q), np.random.default_rng(ex["seed"]), **kwargs
    )
    if rule == "visits":
        best = [a for a, n in zip(actions, N, strict=True) if n == max(N)]
        why = f"the most visited (N = {max(N)})"
    else:
        top = max(q for q, n in zip(Q, N, strict=True) if n > 0)
        best = [
            a
            for a, q, n in zip(actions, Q, N, strict=True)
            if n > 0 and q >= top - 1e-12
        ]
        why = f"the visited ones of highest Q ({top!r}); an unvisited child's Q means nothing"
    if got not in best:
        stats = ", ".join(
            f"{a}: N = {n}, Q = {q!r}" for a, n, q in zip(actions, N, Q, strict=True)
        )
        call = f"best_action(root, rng{', rule=' + repr(ex['rule']) if 'rule' in ex else ''})"
        raise TheoremViolation(
            f"{call} chose {got}; the root's children are {{{stats}}}, and with rule={rule!r} the "
            f"move is one of {best}, {why} (ties: any of them)"
        )


@st.composite
def _hoeffding_args(draw: Any) -> dict[str, Any]:
    ex: dict[str, Any] = {
        "n": draw(
            st.one_of(
                st.integers(1, 10**6),
                hnp.arrays(np.int64, (3,), elements=st.integers(1, 1000)),
            )
        ),
        "epsilon": draw(st.one_of(st.just(0.0), st.floats(0.0, 3.0))),
    }
    if draw(st.booleans()):
        ex["low"] = draw(st.floats(-3.0, 3.0))
        ex["high"] = ex["low"] + draw(st.floats(0.1, 4.0))
    return ex


# ---------------------------------------------------------------------------- continuous states
@st.composite
def _residual_args(draw: Any) -> dict[str, Any]:
    n, d = draw(st.integers(2, 8)), draw(st.integers(1, 3))
    return {
        "residuals": draw(hnp.arrays(np.float64, (n, d), elements=_reals)),
        "n_params": draw(st.integers(0, n - 1)),
    }


@st.composite
def _fitted_vi_args(draw: Any) -> dict[str, Any]:
    n, A, k = draw(st.integers(1, 4)), draw(st.integers(1, 3)), draw(st.integers(1, 4))
    r_shape = draw(st.sampled_from([(n,), (n, A)]))
    return {
        "r_s": draw(hnp.arrays(np.float64, r_shape, elements=_tied_reals)),
        "v_next": draw(hnp.arrays(np.float64, (n, A, k), elements=_tied_reals)),
        "gamma": draw(st.one_of(st.just(0.0), st.floats(0.0, 0.999))),  # gamma < 1 here
    }


@st.composite
def _chain_args(draw: Any) -> dict[str, Any]:
    S = draw(st.integers(1, 5))
    w = draw(hnp.arrays(np.float64, (S, S), elements=st.floats(0.05, 1.0)))
    return {
        "P": w / w.sum(axis=1, keepdims=True)
    }  # positive rows: an irreducible chain


def _continuous_state_rows() -> list[GradedFunction]:
    """The graded functions of continuous states and linear function approximation: the
    model's noise covariance, fitted value iteration's targets, a chain's stationary
    distribution. The first two are judged by agreement alone: their theorems also run
    functions that are not graded (the model fit, the whole fitted value iteration)."""
    return [
        _array_row(
            "noise_covariance",
            "Sigma = E^T E / (n - p), a (d, d) array",
            r"`noise_covariance(residuals, n_params)` equals $E^\top E / (n - p)$ for the $n \times d$ "
            r"residuals $E$ and $p$ fitted coefficients per output.",
            _residual_args(),
        ),
        _array_row(
            "fitted_vi_targets",
            "y^(i) = max_a [R + gamma mean_j V(s'_j)], an array of shape (n,)",
            r"`fitted_vi_targets(r_s, v_next, gamma)` equals $y^{(i)} = \max_a [R(s^{(i)}, a) + "
            r"\gamma \frac1k \sum_j V(s'_j)]$, with $R(s^{(i)})$ for every action when `r_s` is 1-D.",
            _fitted_vi_args(),
        ),
        _array_row(
            "stationary_distribution",
            "d with d^T P = d^T and sum d = 1, an array of shape (S,)",
            r"`stationary_distribution(P)` equals the $d$ with $d^\top P = d^\top$, $\sum_s d(s) = 1$ "
            r"(an irreducible chain has exactly one).",
            _chain_args(),
        ),
    ]


# ---------------------------------------------------------------------------- deep Q-learning
#: Values with ties: a few levels, so that argmax ties (Double DQN's lowest-action rule) occur.
_tied_reals = st.one_of(st.sampled_from([-1.0, 0.0, 1.0]), _reals)


@st.composite
def _dqn_batch(draw: Any, double: bool = False) -> dict[str, Any]:
    B, A = draw(st.integers(1, 5)), draw(st.integers(1, 4))
    ex: dict[str, Any] = {
        "r_t": draw(hnp.arrays(np.float64, (B,), elements=_reals)),
        "discount_t": draw(hnp.arrays(np.float64, (B,), elements=_discounts)),
    }
    values = hnp.arrays(np.float64, (B, A), elements=_tied_reals)
    if double:
        ex["q_t_target"], ex["q_t_online"] = draw(values), draw(values)
        # half the time the online values rank the actions in reverse, so that the two
        # networks choose different actions (a submission that lets the target network
        # choose is plain DQN, and agrees with Double DQN wherever the choices agree)
        if A > 1 and draw(st.booleans()):
            ex["q_t_online"] = -ex["q_t_target"]
    else:
        ex["q_t"] = draw(values)
    return ex


@st.composite
def _huber_args(draw: Any) -> dict[str, Any]:
    shape = draw(st.sampled_from([(1,), (4,), (2, 3)]))
    deltas = hnp.arrays(np.float64, shape, elements=st.floats(-5.0, 5.0, width=32))
    ex: dict[str, Any] = {"delta": draw(deltas)}
    if draw(st.booleans()):
        ex["kappa"] = draw(st.floats(0.1, 3.0))
    return ex


@st.composite
def _dueling_args(draw: Any) -> dict[str, Any]:
    B, A = draw(st.integers(1, 4)), draw(st.integers(1, 4))
    ex: dict[str, Any] = {
        "v": draw(hnp.arrays(np.float64, (B,), elements=_reals)),
        "adv": draw(hnp.arrays(np.float64, (B, A), elements=_tied_reals)),
    }
    if draw(st.booleans()):
        ex["aggregator"] = draw(st.sampled_from(["mean", "max"]))
    return ex


@st.composite
def _target_update_args(draw: Any, hard: bool = False) -> dict[str, Any]:
    shape = draw(st.sampled_from([(1,), (3,), (2, 2)]))
    ex: dict[str, Any] = {
        "target": draw(hnp.arrays(np.float64, shape, elements=_reals)),
        "online": draw(hnp.arrays(np.float64, shape, elements=_reals)),
    }
    if hard:
        ex["period"] = draw(st.integers(1, 5))
        ex["step"] = draw(st.integers(0, 12))
    else:
        ex["tau"] = draw(
            st.one_of(st.sampled_from([0.0, 1.0, 0.005]), st.floats(0.0, 1.0))
        )
    return ex


def _distribution(draw: Any, shape: tuple[int, ...]) -> np.ndarray:
    w = draw(hnp.arrays(np.float64, shape, elements=st.floats(0.0, 1.0, width=32)))
    one_hot = np.arange(shape[-1]) == draw(st.integers(0, shape[-1] - 1))
    # an all-zero row gets one atom
    w = w + (w.sum(axis=-1, keepdims=True) == 0) * one_hot
    out: np.ndarray = w / w.sum(axis=-1, keepdims=True)
    return out


@st.composite
def _projection_args(draw: Any) -> dict[str, Any]:
    B, K = draw(st.integers(1, 4)), draw(st.integers(2, 7))
    v_min = draw(st.sampled_from([-10.0, -1.0, 0.0]))
    v_max = v_min + draw(st.sampled_from([1.0, 5.0, 20.0]))
    return {
        "z": np.linspace(v_min, v_max, K),
        "p_t": _distribution(draw, (B, K)),
        "r_t": draw(
            hnp.arrays(np.float64, (B,), elements=st.floats(-15.0, 15.0, width=32))
        ),
        "discount_t": draw(hnp.arrays(np.float64, (B,), elements=_discounts)),
    }


@st.composite
def _n_step_args(draw: Any) -> dict[str, Any]:
    T, A = draw(st.integers(1, 8)), draw(st.integers(1, 3))
    terminated, end = draw(_episode_steps(T))
    return {
        "r_t": draw(hnp.arrays(np.float64, (T,), elements=_reals)),
        "terminated_t": terminated,
        "truncated_t": end & ~terminated,
        "q_next_t": draw(hnp.arrays(np.float64, (T, A), elements=_reals)),
        "gamma": draw(
            st.one_of(st.sampled_from([0.0, 0.5, 0.9, 1.0]), st.floats(0.0, 1.0))
        ),
        "n": draw(st.integers(1, 5)),
    }


@st.composite
def _per_args(draw: Any, weights: bool = False) -> dict[str, Any]:
    N = draw(st.integers(1, 8))
    if weights:
        w = draw(hnp.arrays(np.float64, (N,), elements=st.floats(0.01, 1.0)))
        beta = draw(st.one_of(st.sampled_from([0.0, 0.4, 1.0]), st.floats(0.0, 1.0)))
        return {"probs": w / w.sum(), "beta": beta}
    return {
        "priorities": draw(
            hnp.arrays(np.float64, (N,), elements=st.floats(1e-3, 100.0))
        ),
        "alpha": draw(st.one_of(st.sampled_from([0.0, 0.6, 1.0]), st.floats(0.0, 1.0))),
    }


@st.composite
def _linear_step_args(draw: Any) -> dict[str, Any]:
    d, A, B = draw(st.integers(1, 4)), draw(st.integers(1, 3)), draw(st.integers(1, 4))
    feats = hnp.arrays(np.float64, (B, d), elements=st.floats(-2.0, 2.0, width=32))
    return {
        "theta": draw(hnp.arrays(np.float64, (d, A), elements=_reals)),
        "theta_target": draw(hnp.arrays(np.float64, (d, A), elements=_reals)),
        "phi_tm1": draw(feats),
        "a_tm1": draw(hnp.arrays(np.int64, (B,), elements=st.integers(0, A - 1))),
        "r_t": draw(hnp.arrays(np.float64, (B,), elements=_reals)),
        "discount_t": draw(hnp.arrays(np.float64, (B,), elements=_discounts)),
        "phi_t": draw(feats),
        "alpha": draw(st.sampled_from([1.0, 0.5, 0.1])),
        "double": draw(st.booleans()),
        "kappa": draw(st.sampled_from([None, 1.0, 0.5])),
        "weights": draw(
            st.one_of(
                st.none(),
                hnp.arrays(np.float64, (B,), elements=st.floats(0.0, 2.0, width=32)),
            )
        ),
    }


def _deep_q_rows() -> list[GradedFunction]:
    """The graded functions of deep Q-learning: the DQN and Double DQN targets, the Huber loss
    and its gradient, the dueling aggregation, the target-network updates, the C51 projection,
    the multi-step targets and prioritized replay's probabilities and weights."""
    return [
        _array_row(
            "dqn_targets",
            "y = r_t + discount_t max_a q_t(a), an array of shape (B,)",
            r"`dqn_targets` equals $y = r_t + \gamma_t \max_a Q(s_t, a; \theta^-)$ per row "
            r"($\gamma_t = 0$ at a terminal transition: no bootstrap).",
            _dqn_batch(),
        ),
        _array_row(
            "double_dqn_targets",
            "y = r_t + discount_t q_t_target(argmax_a q_t_online(a)), an array of shape (B,)",
            r"`double_dqn_targets` equals $r_t + \gamma_t Q(s_t, \arg\max_a Q(s_t, a; \theta); "
            r"\theta^-)$ per row: the online values choose, the target values evaluate; ties go "
            r"to the lowest action.",
            _dqn_batch(double=True),
        ),
        _array_row(
            "huber_loss",
            "the Huber loss of each delta, an array like delta",
            r"`huber_loss(delta, kappa)` equals $\delta^2/2$ for $|\delta| \le \kappa$ and "
            r"$\kappa(|\delta| - \kappa/2)$ beyond, elementwise ($\kappa = 1$ by default).",
            _huber_args(),
        ),
        _array_row(
            "huber_grad",
            "clip(delta, -kappa, kappa), an array like delta",
            r"`huber_grad(delta, kappa)` equals $\operatorname{clip}(\delta, -\kappa, \kappa)$ elementwise.",
            _huber_args(),
        ),
        _array_row(
            "linear_dqn_step",
            "the new theta, an array of shape theta.shape",
            r"`linear_dqn_step(theta, theta_target, phi_tm1, a_tm1, r_t, discount_t, phi_t, alpha)` "
            r"equals $\theta + \frac{\alpha}{B}\sum_b w_b\,\ell'(\delta_b)\,\phi_{t-1,b}\,e_{a_b}^\top$ "
            r"with $\delta_b = y_b - \phi_{t-1,b}^\top\theta_{\cdot a_b}$, the targets $y_b$ from "
            r"`theta_target` (Double DQN's with `double=True`), $\ell' = \delta$ or "
            r"$\operatorname{clip}(\delta, -\kappa, \kappa)$ with `kappa`, and $w$ = `weights` (default 1).",
            _linear_step_args(),
        ),
        _array_row(
            "dueling_q",
            "Q, an array of shape adv.shape",
            r"`dueling_q(v, adv, aggregator)` equals $V + A - \frac1{|A|}\sum_{b} A(b)$ "
            r'(`"mean"`, the default) or $V + A - \max_{b} A(b)$ (`"max"`), per row.',
            _dueling_args(),
        ),
        _array_row(
            "polyak_update",
            "(1 - tau) target + tau online, an array like target",
            r"`polyak_update(target, online, tau)` equals $(1 - \tau)\theta^- + \tau\theta$.",
            _target_update_args(),
        ),
        _array_row(
            "hard_update",
            "online when step % period == 0, else target (a copy), an array like target",
            r"`hard_update(target, online, step, period)` equals $\theta$ when $C$ = `period` "
            r"divides `step` and $\theta^-$ otherwise.",
            _target_update_args(hard=True),
        ),
        _array_row(
            "categorical_projection",
            "the projected probabilities, an array of shape p_t.shape",
            r"`categorical_projection(z, p_t, r_t, discount_t)` equals "
            r"$\sum_j [1 - |\operatorname{clip}(r + \gamma z_j, V_{\min}, V_{\max}) - z_i| / \Delta z]_0^1 "
            r"p_j$ for each atom $z_i$ (C51's projection, Bellemare et al. 2017).",
            _projection_args(),
        ),
        _array_row(
            "n_step_targets",
            "the n-step targets y_i, an array of shape (T,)",
            r"`n_step_targets` equals $\sum_{k < m_i} \gamma^k r_{i+k} + \gamma^{m_i}"
            r"(1 - \text{terminated}) \max_a Q(s'_{i + m_i - 1}, a)$, with a window of $m_i \le n$ "
            r"steps that stops at the end of the episode.",
            _n_step_args(),
        ),
        _array_row(
            "per_probabilities",
            "P(i) = p_i^alpha / sum_k p_k^alpha, an array like priorities",
            r"`per_probabilities(priorities, alpha)` equals $p_i^\alpha / \sum_k p_k^\alpha$.",
            _per_args(),
        ),
        _array_row(
            "per_weights",
            "w_i = (N P(i))^-beta / max_k (N P(k))^-beta, an array like probs",
            r"`per_weights(probs, beta)` equals $(N P(i))^{-\beta} / \max_k (N P(k))^{-\beta}$.",
            _per_args(weights=True),
        ),
    ]


def _mcts_rows() -> list[GradedFunction]:
    """The graded functions of Monte Carlo tree search: UCB1 and PUCT's scores, the backup and
    the move chosen after a search (and Hoeffding's bound, which UCB1's theorem uses). The
    theorems that need a whole search (uct_search, puct_search) do not judge these rows:
    ``mcts_backup``, ``puct_score`` and ``best_action`` are judged by agreement alone."""
    return [
        _array_row(
            "hoeffding_bound",
            "exp(-2 n epsilon^2 / (high - low)^2), an array like n and epsilon",
            r"`hoeffding_bound(n, epsilon, low, high)` equals $e^{-2 n \varepsilon^2 / (b - a)^2}$.",
            _hoeffding_args(),
        ),
        GradedFunction(
            "ucb1_score",
            "Q + c sqrt(ln N(s) / N(s, a)), a float (+inf when N(s, a) = 0)",
            score_output,
            _agreement(
                "ucb1_score",
                r"`ucb1_score(q, n_parent, n_child, c)` equals $Q + c\sqrt{\ln N(s) / N(s, a)}$ "
                r"within $10^{-9}(1 + |\text{score}|)$, and $+\infty$ for an unvisited child "
                r"($N(s, a) = 0$, also when $N(s) = 0$), for counts up to $10^9$.",
                _agree_score("ucb1_score"),
                _selection_score_args(prior=False),
            ),
        ),
        GradedFunction(
            "puct_score",
            "Q + c P sqrt(N(s)) / (1 + N(s, a)), a float",
            score_output,
            _agreement(
                "puct_score",
                r"`puct_score(q, prior, n_parent, n_child, c)` equals "
                r"$Q + c P(s, a) \sqrt{N(s)} / (1 + N(s, a))$ within $10^{-9}(1 + |\text{score}|)$: "
                r"finite for an unvisited child. Judged by agreement alone: its theorem "
                r"(`puct-with-exact-values`) runs a whole search.",
                _agree_score("puct_score"),
                _selection_score_args(prior=True),
            ),
        ),
        GradedFunction(
            "mcts_backup",
            "(values, counts): the path's new Q and N, two lists as long as q",
            backup_output,
            _agreement(
                "mcts_backup",
                r"`mcts_backup(q, n, movers, g)` returns $N_i + 1$ and $Q_i + (G_i - Q_i)/(N_i + 1)$ "
                r"for every edge, with $G_i = g$ when player 0 chose the edge and $-g$ when player 1 "
                r"did (within $10^{-9}(1 + |Q|)$), for fresh edges ($N = 0$) and counts up to $10^9$, "
                r"without modifying its inputs. Judged by agreement alone: its theorem "
                r"(`mcts-backup-is-mean`) runs a whole search.",
                _agree_backup,
                _backup_args(),
            ),
        ),
        GradedFunction(
            "best_action",
            "the move to play, an int: one of root.children",
            action_output,
            _agreement(
                "best_action",
                r"`best_action(root, rng, rule)` returns a most visited child of the root "
                r'(`rule="visits"`, the default) or a visited child of highest $Q$ '
                r'(`rule="value"`), any of tied children, on roots of 1 to 6 children with '
                r"unvisited ones, ties and counts up to $10^9$. Judged by agreement alone: its "
                r"theorems (`uct-finds-minimax`, `puct-with-exact-values`) run a whole search.",
                _agree_best_action,
                _best_action_args(),
            ),
        ),
    ]


# ---------------------------------------------------------------------------- whole algorithms
def _episode_counts(
    value: Returned, n: int, what: str
) -> tuple[np.ndarray, np.ndarray]:
    returns = _finite(
        np.asarray(
            _real_array(value.fields.get("episode_returns"), f"{what}.episode_returns"),
            dtype=float,
        ),
        f"{what}.episode_returns",
    )
    lengths = _real_array(
        value.fields.get("episode_lengths"), f"{what}.episode_lengths"
    )
    for arr, field_name in ((returns, "episode_returns"), (lengths, "episode_lengths")):
        if arr.shape != (n,):
            raise TheoremViolation(
                f"{what}.{field_name} has shape {arr.shape}, expected (n_episodes,) = ({n},)"
            )
    if lengths.size and (lengths.dtype.kind not in "iu" or np.any(lengths < 1)):
        raise TheoremViolation(
            f"{what}.episode_lengths must be positive integers (steps per episode), got {fmt(lengths)}"
        )
    return returns, lengths.astype(np.int64)


def _result_fields(
    value: Any, what: str, kind: str, needed: tuple[str, ...]
) -> Returned:
    if not isinstance(value, Returned) or value.type_name.startswith("<"):
        got = (
            value.type_name.strip("<>")
            if isinstance(value, Returned)
            else f"a {type(value).__name__}"
        )
        raise TheoremViolation(
            f"{what} is {got}; expected a {kind}({', '.join(needed)}, ...)"
        )
    missing = [f for f in needed if f not in value.fields]
    if missing:
        raise TheoremViolation(
            f"{what} ({value.type_name}) has no {', '.join(missing)}"
        )
    return value


def control_output(value: Any, args: dict[str, Any], what: str) -> ControlResult:
    """A ControlResult (or look-alike): Q (S, A) finite, and one return and length per episode."""
    env, n = args["env"], int(args["n_episodes"])
    S, A = int(env.observation_space.n), int(env.action_space.n)
    fields = _result_fields(
        value, what, "ControlResult", ("Q", "episode_returns", "episode_lengths")
    )
    Q = _real_array(fields.fields["Q"], f"{what}.Q")
    if Q.shape != (S, A):
        raise TheoremViolation(
            f"{what}.Q has shape {Q.shape}, expected (S, A) = {(S, A)}"
        )
    returns, lengths = _episode_counts(fields, n, what)
    firsts = fields.fields.get("initial_actions")
    first = (
        np.asarray(firsts, dtype=np.int64)
        if isinstance(firsts, np.ndarray) and firsts.shape == (n,)
        else np.full(n, -1)
    )
    return ControlResult(_finite(Q.astype(float), f"{what}.Q"), returns, lengths, first)


def prediction_output(value: Any, args: dict[str, Any], what: str) -> PredictionResult:
    """A PredictionResult (or look-alike): V (S,) finite, its history, one return and length per episode."""
    env, n = args["env"], int(args["n_episodes"])
    S = int(env.observation_space.n)
    fields = _result_fields(
        value, what, "PredictionResult", ("V", "episode_returns", "episode_lengths")
    )
    V = _finite(
        np.asarray(_real_array(fields.fields["V"], f"{what}.V"), dtype=float),
        f"{what}.V",
    )
    if V.shape != (S,):
        raise TheoremViolation(f"{what}.V has shape {V.shape}, expected (S,) = ({S},)")
    history = fields.fields.get("history")
    hist = (
        np.asarray(history, dtype=float)
        if isinstance(history, np.ndarray)
        else np.empty((0, S))
    )
    if hist.shape != (n + 1, S):
        raise TheoremViolation(
            f"{what}.history has shape {hist.shape}, expected (n_episodes + 1, S) = ({n + 1}, {S})"
        )
    returns, lengths = _episode_counts(fields, n, what)
    return PredictionResult(V, hist, returns, lengths)


@st.composite
def _episodes(draw: Any, control: bool, lambda_: bool = False) -> dict[str, Any]:
    """A small episodic MDP as the arrays of a TabularEnv, a seed, step sizes and a start."""
    mdp = draw(sts.episodic_mdps(max_states=4, sparse=st.just(False)))
    terminal = mdp.absorbing_states()
    assume(not terminal.all())
    S, A = mdp.n_states, mdp.n_actions
    ex: dict[str, Any] = {
        "P": mdp.dense_P(),
        "R_sas": np.repeat(np.asarray(mdp.R, dtype=float)[:, :, None], S, axis=2),
        "initial": np.where(terminal, 0.0, 1.0) / (S - terminal.sum()),
        "terminal": terminal,
        "gamma": mdp.gamma,
    }
    if not control:
        ex["policy"] = draw(sts.policies(mdp))
        if lambda_:
            ex["lambda_"] = draw(st.floats(0.0, 1.0))
    ex["n_episodes"] = draw(st.integers(0, 12))
    ex["seed"] = draw(st.integers(0, 2**32 - 1))
    ex["alpha"] = draw(st.floats(0.05, 1.0))
    if control:
        ex["epsilon"] = draw(st.floats(0.0, 1.0))
        ex["Q0"] = draw(hnp.arrays(np.float64, (S, A), elements=_reals))
    else:
        ex["V0"] = draw(hnp.arrays(np.float64, (S,), elements=_reals))
    return ex


def _agree_episodes(name: str) -> Any:
    """The contract every learning loop keeps, whatever its random draws: the same seed gives
    the same result; a terminal state's value is never updated (an episode ends on entering
    it, so no update starts there); no episode, no change."""
    control = name in _CONTROL_LOOPS

    def check(ex: dict[str, Any], impl: Any) -> None:
        def run(policy: Any = None, epsilon: Any = None) -> Any:
            env = TabularEnv(
                ex["P"], ex["R_sas"], ex["initial"], ex["terminal"], ex["gamma"]
            )
            rng = np.random.default_rng(ex["seed"])
            if control:
                eps = ex["epsilon"] if epsilon is None else epsilon
                return getattr(impl, name)(
                    env,
                    ex["n_episodes"],
                    rng,
                    alpha=ex["alpha"],
                    epsilon=eps,
                    Q0=ex["Q0"].copy(),
                )
            pi = (ex["policy"] if policy is None else policy).copy()
            head = (env, pi) + ((ex["lambda_"],) if "lambda_" in ex else ())
            return getattr(impl, name)(
                *head, ex["n_episodes"], rng, alpha=ex["alpha"], V0=ex["V0"].copy()
            )

        table, start = ("Q", ex["Q0"]) if control else ("V", ex["V0"])
        first, second = run(), run()
        # Random numbers drawn elsewhere than from rng change a result only where the agent's
        # choices are random: with a deterministic policy (or epsilon = 0) they would go
        # unseen, so the same seed is also tried with a policy that randomizes every choice.
        S, A = ex["R_sas"].shape[:2]
        pairs = [(first, second)]
        if A > 1 and not control and np.ndim(ex["policy"]) == 1:
            uniform = np.full((S, A), 1.0 / A)
            pairs.append((run(policy=uniform), run(policy=uniform)))
        if A > 1 and control and ex["epsilon"] == 0:
            pairs.append((run(epsilon=1.0), run(epsilon=1.0)))
        for one, other in pairs:
            got, again = getattr(one, table), getattr(other, table)
            same = np.array_equal(got, again) and np.array_equal(
                one.episode_returns, other.episode_returns
            )
            if not same:
                raise TheoremViolation(
                    f"{name} gave two results for the same seed: {table} = {fmt(got)}, then {fmt(again)}; "
                    "draw every random number from the rng argument"
                )
        got = getattr(first, table)
        differs = np.any(got != start, axis=1) if control else got != start
        changed = np.flatnonzero(ex["terminal"] & differs)
        if changed.size:
            s = int(changed[0])
            raise TheoremViolation(
                f"{name} changed {table} of the terminal state {s} from {fmt(start[s])} to {fmt(got[s])}: "
                "an episode ends on entering a terminal state, so no update starts there"
            )
        if ex["n_episodes"] == 0 and not np.array_equal(got, start):
            raise TheoremViolation(
                f"{name} with n_episodes = 0 returned {table} = {fmt(got)}, not its start {fmt(start)}"
            )
        if not control:
            history = first.history
            if not (
                np.array_equal(history[0], start) and np.array_equal(history[-1], got)
            ):
                raise TheoremViolation(
                    f"{name}(...).history must start at V0 and end at V: history[0] = {fmt(history[0])}, "
                    f"history[-1] = {fmt(history[-1])}, V = {fmt(got)}"
                )

    return check


_CONTRACT = (
    r"On small episodic MDPs, from any start `{start}` and with any step size, `{name}` returns the "
    r"same result for the same seed (every random number comes from `rng`), never changes the value "
    r"of a terminal state (no update starts there), returns `{start}` unchanged when `n_episodes = 0`, "
    r"and one return and length per episode."
)


def _learning_rows() -> list[GradedFunction]:
    """The whole learning algorithms: graded by the registry's theorems that run them."""
    rows = []
    for name in LEARNING_LOOPS:
        control = name in _CONTROL_LOOPS
        returns = (
            "a ControlResult(Q, episode_returns, episode_lengths, initial_actions)"
            if control
            else "a PredictionResult(V, history, episode_returns, episode_lengths)"
        )
        statement = _CONTRACT.format(name=name, start="Q0" if control else "V0")
        strategy = _episodes(control=control, lambda_=name == "td_lambda_prediction")
        validate = control_output if control else prediction_output
        agreement = _agreement(name, statement, _agree_episodes(name), strategy)
        rows.append(GradedFunction(name, returns, validate, agreement))
    return rows


def _source_file(name: str) -> str:
    """The file of reference/ that defines ``reference.<name>``, e.g. reference/planning.py."""
    module: str = getattr(ref, name).__module__
    return module.replace(".", "/") + ".py"


def _agreement(name: str, statement: str, check: Any, strategy: Any) -> Theorem:
    return Theorem(
        id=f"{name.replace('_', '-')}-matches-reference",
        title=f"{name} agrees with the reference",
        statement=statement.strip(),
        source=f"the reference implementation, {_source_file(name)}",
        uses=(name,),
        check=check,
        strategy=strategy,
    )


# ---------------------------------------------------------------------------- the table
@dataclass(frozen=True)
class GradedFunction:
    """One row of the graded set."""

    name: str
    returns: str  # what the function must return, for the starter and the report
    validate: Validator
    agreement: Theorem
    hints: dict[str, str] = field(default_factory=dict)

    @property
    def reference(self) -> Callable[..., Any]:
        fn: Callable[..., Any] = getattr(ref, self.name)
        return fn

    def theorems(self, contracts: bool = False) -> list[Theorem]:
        """The registry's theorems that judge this function, in registry order.

        A theorem counts when it uses this function and every function it uses is graded:
        one that also judges, say, a discretization of a continuous state space belongs to
        the assignment that grades that discretization, and joins once it has a row. The
        input contracts (:func:`theory.registry.is_contract`) count only with ``contracts``:
        an assignment asks for the algorithm, and validating its input is a separate demand.
        """
        return [
            t
            for t in all_theorems()
            if self.name in t.uses
            and all(u in GRADED for u in t.uses)
            and (contracts or not is_contract(t))
        ]

    def checks(self, contracts: bool = False) -> list[Theorem]:
        return [*self.theorems(contracts), self.agreement]


def _row(
    name: str,
    returns: str,
    validate: Validator,
    statement: str,
    check: Any,
    strategy: Any,
) -> GradedFunction:
    return GradedFunction(
        name, returns, validate, _agreement(name, statement, check, strategy)
    )


#: The graded functions, in the order the report lists them.
GRADED: dict[str, GradedFunction] = {
    row.name: row
    for row in [
        _row(
            "q_from_v",
            "Q, a float array of shape (S, A)",
            q_output,
            r"For every MDP and $V$, `q_from_v(mdp, V)` is $R + \gamma P V$ within "
            r"$10^{-9}(1 + \max|Q|)$ in every entry.",
            _agree_q_from_v,
            _mdp_values(),
        ),
        _row(
            "bellman_optimality_backup",
            "T V, a float array of shape (S,)",
            values_output,
            r"For every MDP and $V$, the backup equals the reference's $T V$ within "
            r"$10^{-9}(1 + \max|TV|)$.",
            _agree_optimality_backup,
            _mdp_values(),
        ),
        _row(
            "bellman_expectation_backup",
            "T^pi V, a float array of shape (S,)",
            values_output,
            r"For every MDP, $V$ and policy (deterministic or stochastic), the backup equals the "
            r"reference's $T^\pi V$ within $10^{-9}(1 + \max|T^\pi V|)$.",
            _agree_expectation_backup,
            _mdp_values(with_policy=True),
        ),
        _row(
            "greedy_policy",
            "a deterministic policy, an integer array of shape (S,)",
            policy_output,
            r"Each action of `greedy_policy(mdp, V)` is within $10^{-9}(1 + \max|Q|)$ of "
            r"$\max_a Q(s, a)$ for $Q$ = `q_from_v(mdp, V)`: any tie-breaking is accepted.",
            _agree_greedy,
            _mdp_values(ties=True),
        ),
        _row(
            "policy_evaluation",
            "V^pi, a float array of shape (S,)",
            values_output,
            r"For every MDP (discounted, with terminal states, or episodic with $\gamma = 1$) and "
            r"policy, `policy_evaluation` equals the reference's $V^\pi$ within "
            r"$10^{-7}(1 + R_{\max}/(1-\gamma))$.",
            _agree_policy_evaluation,
            _mdp_policy(),
        ),
        _row(
            "iterative_policy_evaluation",
            "V, a float array of shape (S,) within tol of V^pi",
            values_output,
            r"From $V_0 = 0$ or a given `V0`, `iterative_policy_evaluation(mdp, policy, tol=tol)` "
            r"returns $V$ with $\|V - V^\pi\|_\infty \le \text{tol}$.",
            _agree_iterative,
            _mdp_policy_tol_v0(),
        ),
        _row(
            "value_iteration",
            "a PlanningResult(V, policy, Q, iterations)",
            planning_output,
            r"From $V_0 = 0$ or a given `V0`, `value_iteration(mdp, tol=tol)` returns $V$ within "
            r"tol of $V^*$ and a tol-optimal policy ($V^\pi \ge V^* - \text{tol}$); its policy is "
            r"greedy for its own $V$ (ties accepted), its $Q$ is `q_from_v(mdp, V)` and it counts "
            r"at least one sweep. Under $\gamma = 1$ the MDPs are episodic.",
            _agree_value_iteration,
            _planning_tol_v0(),
        ),
        _row(
            "policy_iteration",
            "a PlanningResult(V, policy, Q, iterations)",
            planning_output,
            r"From the default or a given `policy0`, `policy_iteration` returns an optimal policy "
            r"(each action within tolerance of $\max_a Q^*$; ties accepted), $V = V^\pi = V^*$, "
            r"$Q$ = `q_from_v(mdp, V)`, and counts at least one evaluation.",
            _agree_policy_iteration,
            _planning_policy0(),
        ),
        _row(
            "linear_programming",
            "a PlanningResult(V, policy, Q, iterations)",
            planning_output,
            r"`linear_programming(mdp)` returns $V^*$ within $10^{-6}(1 + R_{\max}/(1-\gamma))$, "
            r"an optimal policy (ties accepted) and $Q$ = `q_from_v(mdp, V)`.",
            _agree_linear_programming,
            _planning_mdp().map(lambda m: {"mdp": m}),
        ),
        *_array_rows(),
        *_learning_rows(),
        *_policy_gradient_rows(),
        *_continuous_control_rows(),
        *_continuous_state_rows(),
        *_mcts_rows(),
        *_deep_q_rows(),
    ]
}

#: Hints shown under a failed check, by "function:check id" or else by check id.
HINTS: dict[str, str] = {
    "td_target:td-target-matches-reference": "The target is r_t + discount_t * v_t elementwise; "
    "discount_t is 0 on the last step of an episode, so nothing is bootstrapped there.",
    "td_error:td-error-matches-reference": "delta_t = r_t + discount_t * v_t - v_tm1: use discount_t "
    "as given, including discount_t = 0 at the end of an episode (no bootstrapping past it).",
    "td_error:td-error-mean-zero": "delta_t = r_t + discount_t * v_t - v_tm1, with the discount on "
    "the next value only.",
    "n_step_return:n-step-return-limits": "Sum exactly n rewards (fewer at the end of the trajectory), "
    "each discounted by the product of the discounts before it, then bootstrap from v_t[i + n - 1].",
    "n_step_return:lambda-return-weights": "Check the number of rewards in G_{i:i+n}: n of them, then "
    "the bootstrap value.",
    "n_step_return:n-step-return-matches-reference": "G_{i:i+n} = r_i + d_i r_{i+1} + ... + "
    "(d_i ... d_{i+n-2}) r_{i+n-1} + (d_i ... d_{i+n-1}) v_{i+n-1}, truncated at the end.",
    "lambda_returns:lambda-returns-matches-reference": "Work backward: G_i = r_i + d_i [(1 - lambda) "
    "v_i + lambda G_{i+1}], starting from G_{T-1} = r_{T-1} + d_{T-1} v_{T-1}.",
    "epsilon_greedy_probs:epsilon-greedy-probs-matches-reference": "Split the greedy mass 1 - epsilon "
    "evenly among all maximizing actions, then add epsilon / |A| to every action.",
    "softmax_probs:softmax-probs-matches-reference": "exp(q / tau) normalized; subtract max(q) first "
    "so that large q / tau does not overflow.",
    "sample_average_update:incremental-mean": "Q_{n+1} = Q_n + (R_n - Q_n) / n, with n counting R_n "
    "itself: after the first reward, Q is that reward.",
    "sample_average_update:mcts-backup-incremental-mean": "The update must equal (N Q + r) / (N + 1) "
    "with N = n - 1 earlier rewards.",
    "sample_average_update:sample-average-update-matches-reference": "Q_{n+1} = Q_n + (R_n - Q_n) / n.",
    "constant_step_update:constant-step-update-matches-reference": "Q_{n+1} = Q_n + alpha (R_n - Q_n): "
    "alpha weighs the new reward.",
    "q_from_v:value-q-consistency": "Q(s, a) = R(s, a) + gamma sum_s' P_sa(s') V(s'): discount the "
    "expected next value, and sum over the next state s' (the last axis of P).",
    "greedy_policy:policy-improvement": "greedy_policy must pick, in every state, an action maximizing "
    "Q(s, a) = R(s, a) + gamma sum_s' P_sa(s') V(s') (a max over actions, axis=1).",
    "value_iteration:value-bound": "Value iteration's V must be close to V*, which is bounded by "
    "R_max / (1 - gamma).",
    "value_iteration:planners-agree": "value_iteration must return V* within tol and an optimal policy, "
    "also for gamma = 1 in episodic MDPs, where tol (1 - gamma) / (2 gamma) is 0: stop there on a "
    "small residual instead.",
    "bellman-contraction": "A backup that forgets gamma, sums or averages over actions instead of taking "
    "the max, or maximizes over the wrong axis is no gamma-contraction.",
    "bellman-expectation-contraction": "Weight Q(s, a) by pi(a|s) and discount the next values by gamma; "
    "a deterministic policy is an integer array, a stochastic one an (S, A) array of probabilities.",
    "bellman-monotonicity": "A larger V must never give a smaller backup: look for a sign error or a max "
    "over the wrong axis.",
    "value-iteration-rate": "Each sweep must shrink the distance to V* by the factor gamma: check that "
    "every state is backed up from the previous V with the discount applied.",
    "bellman-fixed-point": "Value iteration must converge to V* from any V0 (use the V0 argument) and stop "
    "only when the result is within tol.",
    "value-iteration-epsilon-optimal": "Stopping when ||V_{k+1} - V_k|| < tol is not enough: stop once "
    "it is below tol (1 - gamma) / (2 gamma), and read the policy off the V you return.",
    "policy-improvement": "greedy_policy must pick an action maximizing Q(s, a) = R(s, a) + gamma "
    "sum_s' P_sa(s') V(s'); policy_evaluation must return the exact V^pi.",
    "policy-iteration-optimal": "Evaluate the current policy exactly, switch an action only when another "
    "is strictly better (with a small margin, so that ties do not make it cycle), and stop when no state "
    "changes.",
    "planners-agree": "Every planner must return V* and an optimal policy, also for gamma = 1 in episodic "
    "MDPs (terminal states keep value 0).",
    "value-q-consistency": "V^pi solves (I - gamma P_pi) V = R_pi (np.linalg.solve); under gamma = 1 the "
    "terminal states have value 0 and are left out of the system.",
    "value-bound": "Discounted values can never exceed R_max / (1 - gamma) in absolute value.",
    "iterative-evaluation-accuracy": "Stop once gamma / (1 - gamma) ||V_{k+1} - V_k|| <= tol; a fixed "
    "number of sweeps, or the rule ||V_{k+1} - V_k|| <= tol, does not guarantee the accuracy.",
    "geometric-series-bound": "A one-state MDP earning r forever under discount gamma is worth "
    "r / (1 - gamma).",
    "two-state-closed-form": "Solve the Bellman equations exactly (np.linalg.solve), P_pi rows are the "
    "policy's transition probabilities.",
    "q-from-v-matches-reference": "Q(s, a) = R(s, a) + gamma sum_s' P_sa(s') V(s'); mdp.P_matrix @ V gives "
    "the sums for every (s, a) at once (reshape to (S, A)).",
    "bellman-optimality-backup-matches-reference": "Take the max over actions (axis=1 of Q), after "
    "discounting the next values, and do not update V while reading it.",
    "bellman-expectation-backup-matches-reference": "Average Q(s, .) under pi(.|s); read V only, never "
    "write it.",
    "greedy-policy-matches-reference": "argmax over actions (axis=1) of q_from_v(mdp, V); any best action "
    "is accepted.",
    "policy-evaluation-matches-reference": "Solve (I - gamma P_pi) V = R_pi; under gamma = 1 pin the "
    "terminal (absorbing, zero-reward) states to 0 and solve for the others.",
    "iterative-policy-evaluation-matches-reference": "Start from V0 when it is given, and stop only when the "
    "error bound gamma / (1 - gamma) ||V_{k+1} - V_k|| is at most tol.",
    "value-iteration-matches-reference": "Return the V of the last sweep with the policy and Q read off "
    "that same V, count the sweeps from 1, and use a stopping rule that guarantees tol.",
    "policy-iteration-matches-reference": "Return V = V^pi of the policy you return, its Q = q_from_v(mdp, "
    "V), start from policy0 when given (without modifying it), and count evaluations from 1.",
    "linear-programming-matches-reference": "minimize sum_s V(s) subject to V(s) >= R(s, a) + gamma "
    "sum_s' P_sa(s') V(s') for every (s, a) (scipy.optimize.linprog), then read off Q and the policy.",
}

HINTS.update(
    {
        "double_q_learning:double-q-two-estimators": "Flip a coin to pick the table Q_i to update, choose "
        "the "
        "next action by argmax of Q_i(s', .), and value it with the other table: Q_{1-i}(s', a*).",
        "q_learning:q-learning-converges": "When a step terminates the episode the target is the reward "
        "alone: never bootstrap from the terminal state's values. Use the step size the schedule gives "
        "for the number of earlier updates of (s, a).",
        "mc_prediction:mc-sample-average": "With first_visit=True update each state once per episode, with "
        "the return from its first visit; with first_visit=False at every visit.",
        "sarsa-converges": "Choose A' epsilon-greedily in S' before the update, use Q(S', A') in the target "
        "(the reward alone when the step terminates), and take A' as the next action.",
        "double-q-learning-converges": "Keep two tables, act epsilon-greedily in Q_1 + Q_2, and return their "
        "mean; the target of the table you update is valued by the other table.",
        "td0-converges": "V(s) <- V(s) + alpha (r + gamma V(s') - V(s)), with the reward alone as target on "
        "the terminating step, and the step size the schedule gives for the number of earlier updates of s.",
        "mc-converges": "The return G_t = r_{t+1} + gamma G_{t+1}, computed backward from the end of the "
        "episode (from 0 when it terminated); average the returns of each state.",
        "td-one-is-monte-carlo": "TD(lambda) decays the traces by gamma lambda before adding the current "
        "state's 1; with lambda = 1 and offline updates it is every-visit Monte Carlo.",
    }
)
HINTS.update(
    {
        "unbiased-baseline": "The score of a softmax policy is e_a - pi(.|s) in row s (zero elsewhere), "
        "so its mean under pi is 0; the REINFORCE loss is -mean(log_probs * (returns - baseline)); "
        "the reward-to-go restarts after every episode end.",
        "reward_to_go:gae-limits": "G_t = r_t + gamma G_{t+1} within an episode, and G_t = r_t at the last "
        "step of each episode (episode_end[t] True): no return runs on into the next episode.",
        "gae-limits": "delta_t = r_t + gamma (1 - terminated_t) next_values_t - values_t; A_t = delta_t + "
        "gamma lam (1 - episode_end_t) A_{t+1}: a truncated step still bootstraps from next_values_t, and "
        "no advantage flows back across an episode end.",
        "ppo-clip": "Clip the ratio r, not the advantage, and take the min of r A and "
        "clip(r, 1 - eps, 1 + eps) A: a pessimistic bound. KL(p || q) is weighted by "
        "p = softmax(p_logits), from log-softmax values.",
        "softmax-policy-matches-reference": "exp(theta) normalized over each row (the actions); subtract the "
        "row's max first so that large logits do not overflow.",
        "softmax-score-matches-reference": "grad_theta log pi(a|s) is zero outside row s, and row s is "
        "onehot(a) - pi(.|s).",
        "reward-to-go-matches-reference": "Work backward: G_t = r_t + gamma G_{t+1}, restarting from "
        "G_t = r_t at every episode end.",
        "reinforce-loss-matches-reference": "The loss is -mean(log_probs * (returns - baseline)), with "
        "baseline 0 when it is None.",
        "gae-matches-reference": "Work backward from the last step: the bootstrap is cut at terminations "
        "only, the recursion at every episode end.",
        "ppo-clip-objective-matches-reference": "min(ratio * A, clip(ratio, 1 - epsilon, 1 + epsilon) * A) "
        "elementwise.",
        "categorical-kl-matches-reference": "sum over the last axis of p (log p - log q), with log p and "
        "log q the log-softmax of the logits (scipy.special.log_softmax).",
    }
)
HINTS.update(
    {
        "score-function-mean-zero": "d/d mean of log N(x; mean, sigma^2) is (x - mean) / sigma^2 and d/d "
        "log_std is z^2 - 1; the squashed Gaussian's log-density is the Gaussian's of u minus "
        "sum log(1 - tanh(u)^2), a term free of the parameters.",
        "tanh-gaussian-density": "Subtract sum_i log(1 - tanh(u_i)^2), computed as 2 (log 2 - u - "
        "softplus(-2 u)) so that it stays finite for large |u| (1 - tanh(u)^2 rounds to 0 there).",
        "gaussian-kl": "KL(p || q) = sum_i log(sigma_q / sigma_p) + (sigma_p^2 + (mu_p - mu_q)^2) / "
        "(2 sigma_q^2) - 1/2; the entropy is sum_i log sigma_i + (1 + log 2 pi) / 2.",
        "gaussian-log-prob-matches-reference": "Sum over the last axis of -z^2 / 2 - log_std - "
        "log(2 pi) / 2, z = (x - mean) / exp(log_std).",
        "gaussian-score-matches-reference": "Return the pair (z / sigma, z^2 - 1), z = (x - mean) / sigma.",
        "tanh-gaussian-log-prob-matches-reference": "The Gaussian log-density of u minus "
        "sum log(1 - tanh(u)^2), the log-determinant of the Jacobian of tanh.",
        "gaussian-kl-matches-reference": "Sum over the last axis: log(sigma_q / sigma_p) + (sigma_p^2 + "
        "(mu_p - mu_q)^2) / (2 sigma_q^2) - 1/2.",
        "gaussian-entropy-matches-reference": "Sum over the last axis of log_std + (1 + log 2 pi) / 2.",
        "soft-value-matches-reference": "alpha * logsumexp(q / alpha) over the last axis: the factor alpha "
        "in front keeps the units of q.",
    }
)
HINTS.update(
    {
        "ucb1_score:ucb1-from-hoeffding": "The bonus is c sqrt(ln N(s) / N(s, a)): the log of the parent's "
        "count N(s) (n_parent), divided by the child's N(s, a) (n_child); an unvisited child "
        "(n_child = 0) scores math.inf, tested before any division.",
        "hoeffding_bound:ucb1-from-hoeffding": "exp(-2 n epsilon^2 / (high - low)^2): at epsilon = "
        "sqrt(2 ln t / n) on [0, 1] it is t^-4.",
        "hoeffding-inequality": "exp(-2 n epsilon^2 / (high - low)^2): n multiplies the exponent, and the "
        "width of the range is squared.",
        "hoeffding-bound-matches-reference": "np.exp(-2 * n * epsilon**2 / (high - low)**2), elementwise.",
        "ucb1-score-matches-reference": "Return math.inf when n_child = 0 (also when n_parent = 0), else "
        "q + c * math.sqrt(math.log(n_parent) / n_child): ln of the parent's count, not the child's.",
        "puct-score-matches-reference": "q + c * prior * math.sqrt(n_parent) / (1 + n_child): the 1 + "
        "N(s, a) keeps an unvisited child finite and makes every visit shrink its bonus.",
        "mcts-backup-matches-reference": "For each edge, G_i = g if movers[i] == 0 else -g (zero-sum: "
        "each edge's Q is the mean return to the player who chose it); N_i + 1 and "
        "Q_i + (G_i - Q_i) / (N_i + 1), in new lists.",
        "best-action-matches-reference": 'Compare rule with its values: rule == "visits" picks a child '
        'of largest N, rule == "value" one of largest Q among the visited children (N > 0); any '
        "tied child is accepted.",
    }
)
HINTS.update(
    {
        "dqn-is-q-learning": "With one-hot features theta is the table Q: one transition, theta_target = "
        "theta, must give Q[s, a] += alpha * (r + discount * max Q[s'] - Q[s, a]); on a batch, "
        "average the B updates (alpha / B each) computed from the same theta.",
        "dqn-converges-on-tabular": "The targets come from theta_target, not theta, and each sample's "
        "term is multiplied by its weight: (alpha / B) sum_b w_b delta_b phi_b e_(a_b).",
        "gradients-match-finite-differences": "The step is -alpha times the gradient of "
        "(1/B) sum_b w_b l(y_b - phi_b . theta[:, a_b]) with y held fixed: no gradient through "
        "the target, and Double DQN's action chosen by theta.",
        "linear-dqn-step-matches-reference": "theta + (alpha / B) phi_tm1.T @ C, where C[b, a_b] = "
        "w_b * delta_b (clipped to [-kappa, kappa] with kappa) and zero elsewhere.",
    }
)
HINTS.update(
    {
        "dqn_targets:double-dqn-reduces": "y = r_t + discount_t * q_t.max(axis=1): multiply by discount_t, "
        "which is 0 at a terminal transition (no bootstrap) and gamma otherwise.",
        "double_dqn_targets:double-dqn-reduces": "Choose a* = argmax of q_t_online (the first maximum on a "
        "tie) and value it with q_t_target: r_t + discount_t * q_t_target[row, a*].",
        "dqn-targets-matches-reference": "r_t + discount_t * max over the actions (axis 1) of q_t, one "
        "target per row.",
        "double-dqn-targets-matches-reference": "The online values choose (argmax of q_t_online, lowest "
        "action on a tie), the target values evaluate: r_t + discount_t * q_t_target[row, a*].",
        "huber-is-clipped-error": "0.5 delta^2 where |delta| <= kappa, kappa (|delta| - kappa / 2) beyond: "
        "the two pieces meet at |delta| = kappa, and the derivative is clip(delta, -kappa, kappa).",
        "huber-loss-matches-reference": "np.where(|delta| <= kappa, 0.5 delta^2, "
        "kappa (|delta| - 0.5 kappa)), elementwise, kappa = 1 by default.",
        "huber-grad-matches-reference": "np.clip(delta, -kappa, kappa), elementwise.",
        "dueling-identifiability": "Subtract the advantages' mean (aggregator 'mean') or max ('max') over "
        "the last axis before adding V: Q = V[..., None] + A - baseline.",
        "dueling-q-matches-reference": "v[..., None] + adv - adv.mean(axis=-1, keepdims=True) for 'mean', "
        "- adv.max(axis=-1, keepdims=True) for 'max'.",
        "target-updates": "polyak_update: (1 - tau) target + tau online (tau = 1 copies the online "
        "parameters); hard_update: online when step % period == 0, else target, as a copy.",
        "polyak-update-matches-reference": "(1 - tau) * target + tau * online.",
        "hard-update-matches-reference": "A copy of online when step % period == 0, else a copy of target.",
        "categorical-projection": "Clip each moved atom r + discount z_j to [z[0], z[-1]] before splitting "
        "its mass between its two neighbours: no mass may leave the support.",
        "categorical-projection-matches-reference": "Tz_j = clip(r + discount z_j, V_min, V_max); atom z_i "
        "receives sum_j max(0, 1 - |Tz_j - z_i| / dz) p_j.",
        "n-step-targets": "The window of step i stops at the end of its episode (a terminated or truncated "
        "step) and at n steps; bootstrap gamma^m max_a q_next_t[last] unless the last step terminated.",
        "n-step-targets-matches-reference": "sum_{k<m} gamma^k r_{i+k} + gamma^m (1 - terminated[last]) "
        "max_a q_next_t[last], with last = i + m - 1 and the window m cut at the episode's end.",
        "per-probabilities": "P(i) = p_i^alpha / sum_k p_k^alpha (compute it as exp(alpha log p) normalized "
        "so that large priorities cannot overflow).",
        "per-probabilities-matches-reference": "p**alpha / (p**alpha).sum().",
        "per-weights-unbiased": "w_i = (N P(i))^-beta divided by the largest such weight over all N items, "
        "so the weights only scale updates down.",
        "per-weights-matches-reference": "w = (N * probs) ** -beta; return w / w.max().",
    }
)
HINTS.update(
    {
        "noise-covariance-matches-reference": "E.T @ E / (n - p): divide by n - p, the residuals' degrees "
        "of freedom, not by n (that is the biased estimate).",
        "fitted-vi-targets-matches-reference": "Average the k sampled next values over the last axis, "
        "multiply by gamma, add R (broadcast over the actions when it is 1-D), then take the maximum "
        "over the actions (axis 1).",
        "stationary-distribution": "Solve d^T P = d^T together with sum d = 1: stack P.T - I and a row of "
        "ones and solve the least-squares system (np.linalg.lstsq), or take the eigenvector of P.T for "
        "eigenvalue 1 and normalize it.",
        "stationary-distribution-matches-reference": "d^T P = d^T and sum d = 1 (a left eigenvector of P "
        "for eigenvalue 1, normalized); not a column of P and not the right eigenvector.",
    }
)
for _name in LEARNING_LOOPS:
    HINTS[f"{_name.replace('_', '-')}-matches-reference"] = (
        "Draw every random number from the rng argument (no np.random.*, no random module), so the same "
        "seed gives the same result; never update the value of a terminal state; return the start values "
        "unchanged when n_episodes = 0, and one return and length per episode."
    )

SANDBOX_HINTS = {
    "timeout": "The function ran past the time limit: check its loop's stopping condition (does it "
    "ever hold, also for gamma = 1 and when actions tie?).",
    "crash": "The worker process running your code died: do not call os._exit or sys.exit, and do not "
    "use ctypes or anything else that can crash the interpreter.",
    "memory": "The function ran out of memory: the inputs are small, so look for an array whose size "
    "grows with the number of iterations.",
    "mutation": "Work on a copy (V = np.array(V0, dtype=float)) instead of modifying an argument in place.",
}


def selected(only: Iterable[str] | None) -> list[GradedFunction]:
    """The rows named by ``only`` in table order (every row when ``only`` is empty)."""
    if not only:
        return list(GRADED.values())
    names = list(dict.fromkeys(only))
    unknown = [n for n in names if n not in GRADED]
    if unknown:
        raise ValueError(
            f"not graded: {', '.join(unknown)}; graded functions: {', '.join(GRADED)}"
        )
    return [GRADED[n] for n in GRADED if n in names]
