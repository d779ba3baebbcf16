"""Theorems of model-free tabular learning: returns, TD errors, traces, the learning loops
(TD(0), Monte Carlo, TD(lambda), Q-learning, SARSA, Double Q-learning), and the
maximization bias.

Every check raises TheoremViolation when its statement is false for ``impl``;
``tests/test_learning_checks_can_fail.py`` shows each one catching a plausible bug. The
checks of whole loops judge only what the loop returns (so that the grader can run it in
another process): their environments are built so that the result names the episodes the
loop experienced (see "whole algorithms" below). The statistical checks (``td0-converges``,
``mc-converges``, ``q-learning-converges``, ``sarsa-converges``, ``max-of-two-normals``,
``maximization-bias``) draw their randomness from a seed that is part of the example, so a
report is reproducible, and each states the probability, at most ``DELTA`` per example, with
which it could fail a correct implementation, whatever order that implementation draws its
random numbers in.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import sympy
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import reference as ref
from reference.envs import TabularEnv

from . import strategies as sts
from . import symbolic_learning
from ._judging import array, call, fmt, matrix, vector
from ._judging import sup as _sup
from .registry import TheoremViolation, theorem

__all__ = [
    "DELTA",
    "td0_error_bound",
    "mc_error_bound",
    "q_learning_error_bound",
    "sarsa_error_bound",
    "double_q_error_bound",
]

SB = "Sutton & Barto (2018)"
NOTES = "CS229 lecture notes (TD learning and Q-learning)"
#: The false-failure probability of each statistical check, per example.
DELTA = 1e-9


def _close(a: np.ndarray, b: np.ndarray, scale: float = 1.0) -> bool:
    return bool(np.all(np.abs(a - b) <= 1e-9 * (1.0 + scale)))


# ---------------------------------------------------------------------------- trajectories
@st.composite
def _trajectory(
    draw: Any, terminal: bool | None = None, min_length: int = 1
) -> dict[str, Any]:
    """One trajectory of T transitions: rewards, discounts gamma (0 on a terminating last
    step), the values v_t of the states reached, and a lambda."""
    T = draw(st.integers(min_length, 8))
    gamma = draw(st.floats(0.0, 1.0))
    ends = draw(st.booleans()) if terminal is None else terminal
    r = draw(hnp.arrays(np.float64, (T,), elements=st.floats(-10, 10, width=32)))
    v = draw(hnp.arrays(np.float64, (T,), elements=st.floats(-10, 10, width=32)))
    d = np.full(T, gamma)
    if ends:
        d[-1] = 0.0
    return {
        "r_t": r,
        "discount_t": d,
        "v_t": v,
        "lambda_": draw(st.floats(0.0, 1.0)),
        "n": draw(st.integers(0, 3)),
    }


def _oracle_n_step(r: np.ndarray, d: np.ndarray, v: np.ndarray, n: int) -> np.ndarray:
    """G_{i:i+n} by its definition, term by term."""
    T = r.size
    G = np.zeros(T)
    for i in range(T):
        end, weight = min(i + n, T), 1.0
        for k in range(i, end):
            G[i] += weight * r[k]
            weight *= d[k]
        G[i] += weight * v[end - 1]
    return G


@theorem(
    id="n-step-return-limits",
    title="The n-step return interpolates between TD(0) and Monte Carlo",
    statement=r"""
For a trajectory of $T$ transitions, the one-step return is the TD(0) target,
$G_{t:t+1} = R_{t+1} + \gamma V(S_{t+1})$, and for $n \ge T - t$ the $n$-step return
$G_{t:t+n} = R_{t+1} + \gamma R_{t+2} + \dots + \gamma^{n-1} R_{t+n} + \gamma^n V(S_{t+n})$
is the Monte Carlo return $G_t$ (bootstrapped from $V(S_T)$ only if the trajectory was
truncated; at a terminal end $\gamma_T = 0$).
""",
    source=f"{SB}, section 7.1, equation (7.1) and the remark that G_(t:t+n) = G_t for t + n >= T",
    uses=("n_step_return", "td_target", "discounted_returns"),
    strategy=_trajectory(),
    chapter="td-prediction",
)
def check_n_step_limits(ex: dict[str, Any], impl: Any) -> None:
    r, d, v = ex["r_t"], ex["discount_t"], ex["v_t"]
    T = r.size
    one = vector(
        call(impl, "n_step_return", r.copy(), d.copy(), v.copy(), 1),
        T,
        "n_step_return(n=1)",
    )
    target = vector(
        call(impl, "td_target", r.copy(), d.copy(), v.copy()), T, "td_target"
    )
    if not _close(target, r + d * v, _sup(v) + _sup(r)):
        raise TheoremViolation(
            f"td_target = {fmt(target)}, but r_t + discount_t v_t = {fmt(r + d * v)}"
        )
    if not _close(one, target, _sup(v) + _sup(r)):
        raise TheoremViolation(
            f"the 1-step return {fmt(one)} is not the TD(0) target {fmt(target)}"
        )
    n = T + ex["n"]
    long = vector(
        call(impl, "n_step_return", r.copy(), d.copy(), v.copy(), n),
        T,
        f"n_step_return(n={n})",
    )
    mc = vector(
        call(impl, "discounted_returns", r.copy(), d.copy(), float(v[-1])),
        T,
        "discounted_returns",
    )
    oracle = _oracle_n_step(r, d, v, n)
    scale = T * (_sup(v) + _sup(r))
    if not _close(mc, oracle, scale):
        raise TheoremViolation(
            f"discounted_returns = {fmt(mc)}, but the returns are {fmt(oracle)}"
        )
    if not _close(long, mc, scale):
        raise TheoremViolation(
            f"with n = {n} >= T = {T} the n-step return {fmt(long)} is not G_t = {fmt(mc)}"
        )


@theorem(
    id="lambda-return-limits",
    title="The lambda-return is the TD(0) target at 0 and the Monte Carlo return at 1",
    statement=r"""
The $\lambda$-return
$G^\lambda_t = R_{t+1} + \gamma\big[(1-\lambda) V(S_{t+1}) + \lambda G^\lambda_{t+1}\big]$
(with $G^\lambda_{T-1} = R_T + \gamma_T V(S_T)$) is the TD(0) target
$R_{t+1} + \gamma V(S_{t+1})$ for $\lambda = 0$ and the Monte Carlo return $G_t$ for
$\lambda = 1$.
""",
    source=f"{SB}, section 12.1, equation (12.3) and the remarks after it",
    uses=("lambda_returns", "td_target", "discounted_returns"),
    strategy=_trajectory(),
    chapter="td-prediction",
)
def check_lambda_limits(ex: dict[str, Any], impl: Any) -> None:
    r, d, v = ex["r_t"], ex["discount_t"], ex["v_t"]
    T = r.size
    scale = T * (_sup(v) + _sup(r))
    target = vector(
        call(impl, "td_target", r.copy(), d.copy(), v.copy()), T, "td_target"
    )
    if not _close(target, r + d * v, scale):
        raise TheoremViolation(
            f"td_target = {fmt(target)}, but r_t + discount_t v_t = {fmt(r + d * v)}"
        )
    zero = vector(
        call(impl, "lambda_returns", r.copy(), d.copy(), v.copy(), 0.0),
        T,
        "lambda_returns(0)",
    )
    if not _close(zero, target, scale):
        raise TheoremViolation(
            f"G^0 = {fmt(zero)} is not the TD(0) target {fmt(target)}"
        )
    mc = vector(
        call(impl, "discounted_returns", r.copy(), d.copy(), float(v[-1])),
        T,
        "discounted_returns",
    )
    oracle = _oracle_n_step(r, d, v, T)
    if not _close(mc, oracle, scale):
        raise TheoremViolation(
            f"discounted_returns = {fmt(mc)}, but the returns are {fmt(oracle)}"
        )
    one = vector(
        call(impl, "lambda_returns", r.copy(), d.copy(), v.copy(), 1.0),
        T,
        "lambda_returns(1)",
    )
    if not _close(one, mc, scale):
        raise TheoremViolation(
            f"G^1 = {fmt(one)} is not the Monte Carlo return {fmt(mc)}"
        )


@theorem(
    id="lambda-return-weights",
    title="The lambda-return averages the n-step returns with geometric weights",
    statement=r"""
For an episode that terminates at time $T$,
$G^\lambda_t = (1-\lambda) \sum_{n=1}^{T-t-1} \lambda^{n-1} G_{t:t+n} + \lambda^{T-t-1} G_t$:
the weights $(1-\lambda)\lambda^{n-1}$ on the $n$-step returns and $\lambda^{T-t-1}$ on the
Monte Carlo return sum to one.
""",
    source=f"{SB}, section 12.1, equations (12.2)-(12.3) and Figure 12.2",
    uses=("lambda_returns", "n_step_return"),
    strategy=_trajectory(terminal=True),
    chapter="td-prediction",
)
def check_lambda_weights(ex: dict[str, Any], impl: Any) -> None:
    r, d, v, lam = ex["r_t"], ex["discount_t"], ex["v_t"], ex["lambda_"]
    T = r.size
    G_lam = vector(
        call(impl, "lambda_returns", r.copy(), d.copy(), v.copy(), lam),
        T,
        "lambda_returns",
    )
    G_n = np.array(
        [
            vector(
                call(impl, "n_step_return", r.copy(), d.copy(), v.copy(), n),
                T,
                "n_step_return",
            )
            for n in range(1, T + 1)
        ]
    )  # G_n[n - 1, t] = G_{t:t+n}
    mix = np.zeros(T)
    for t in range(T):
        m = T - t  # the episode has m transitions left; G_{t:t+m} = G_t
        mix[t] = (1 - lam) * sum(
            lam ** (n - 1) * G_n[n - 1, t] for n in range(1, m)
        ) + lam ** (m - 1) * G_n[m - 1, t]
    if not _close(G_lam, mix, T * (_sup(v) + _sup(r))):
        raise TheoremViolation(
            f"G^lambda = {fmt(G_lam)}, but the weighted n-step returns give {fmt(mix)} (lambda = {lam})"
        )


@st.composite
def _states_trajectory(draw: Any) -> dict[str, Any]:
    ex = draw(_trajectory())
    S = draw(st.integers(1, 5))
    T = ex["r_t"].size
    ex["states"] = draw(hnp.arrays(np.int64, (T + 1,), elements=st.integers(0, S - 1)))
    ex["V"] = draw(hnp.arrays(np.float64, (S,), elements=st.floats(-10, 10, width=32)))
    ex["alpha"] = draw(st.floats(0.01, 1.0))
    ex["v_t"] = ex["V"][ex["states"][1:]]
    return ex


@theorem(
    id="forward-backward-equivalence",
    title="Offline TD(lambda) with accumulating traces equals the offline lambda-return algorithm",
    statement=r"""
Hold $V$ fixed over an episode $S_0, R_1, S_1, \dots, S_T$. The backward view accumulates
$\Delta_B(s) = \alpha \sum_t \delta_t e_t(s)$ with $\delta_t = R_{t+1} + \gamma V(S_{t+1}) - V(S_t)$
and the accumulating trace $e_t = \gamma\lambda e_{t-1} + \mathbb{1}\{S_t = s\}$, $e_{-1} = 0$;
the forward view $\Delta_F(s) = \alpha \sum_t \mathbb{1}\{S_t = s\}\,\big(G^\lambda_t - V(S_t)\big)$.
Then $\Delta_B(s) = \Delta_F(s)$ for every state $s$.
""",
    source=f"{SB}, sections 12.1-12.2; Sutton & Barto (1998), section 7.4, equation (7.13)",
    uses=("lambda_returns", "accumulating_trace", "td_error"),
    strategy=_states_trajectory(),
    chapter="td-prediction",
)
def check_forward_backward(ex: dict[str, Any], impl: Any) -> None:
    r, d, lam, V, states, alpha = (
        ex["r_t"],
        ex["discount_t"],
        ex["lambda_"],
        ex["V"],
        ex["states"],
        ex["alpha"],
    )
    S, T = V.size, r.size
    G = vector(
        call(impl, "lambda_returns", r.copy(), d.copy(), V[states[1:]], lam),
        T,
        "lambda_returns",
    )
    forward = np.zeros(S)
    np.add.at(forward, states[:-1], alpha * (G - V[states[:-1]]))
    e, backward = np.zeros(S), np.zeros(S)
    for t in range(T):
        decay = d[t - 1] if t > 0 else 1.0  # the discount of the step that led to S_t
        e = vector(
            call(impl, "accumulating_trace", e.copy(), int(states[t]), decay, lam),
            S,
            f"trace e_{t}",
        )
        delta = float(
            call(impl, "td_error", V[states[t]], r[t], d[t], V[states[t + 1]])
        )
        backward += alpha * delta * e
    if not _close(backward, forward, T * (_sup(V) + _sup(r))):
        raise TheoremViolation(
            f"offline TD(lambda) moves V by {fmt(backward)}, the lambda-return algorithm by {fmt(forward)}"
        )


@st.composite
def _visits(draw: Any) -> dict[str, Any]:
    """A sequence of visits x_0..x_{T-1} to the entries of a trace (states, or (state, action)
    pairs), the discount d_t of the step that led to x_t (0 where an episode starts), a
    lambda and a starting trace e_{-1} with entries in [0, 1]."""
    S = draw(st.integers(1, 4))
    A = draw(st.sampled_from([None, 1, 2, 3]))
    shape = (S,) if A is None else (S, A)
    T = draw(st.integers(1, 10))
    if A is None:
        visits: list[Any] = draw(
            st.lists(st.integers(0, S - 1), min_size=T, max_size=T)
        )
    else:
        visits = draw(
            st.lists(
                st.tuples(st.integers(0, S - 1), st.integers(0, A - 1)),
                min_size=T,
                max_size=T,
            )
        )
    gamma = draw(st.floats(0.0, 1.0))
    starts = draw(hnp.arrays(np.bool_, (T,)))
    return {
        "shape": shape,
        "visits": visits,
        "discount_t": np.where(starts, 0.0, gamma),
        "lambda_": draw(st.floats(0.0, 1.0)),
        "e0": draw(
            hnp.arrays(np.float64, shape, elements=st.floats(0.0, 1.0, width=32))
        ),
    }


@theorem(
    id="eligibility-traces-closed-form",
    title="An accumulating trace sums the decayed visits; a replacing trace keeps the last one",
    statement=r"""
Let entry $x$ be visited at steps $k_1 < k_2 < \dots \le t$, let $d_j$ be the discount of the
step that led to step $j$ ($0$ where an episode starts) and write
$\beta_{k, t} = \prod_{j = k + 1}^{t} \lambda d_j$ for the decay from step $k$ to step $t$.
Run from a trace $e_{-1} \in [0, 1]$, the accumulating trace
$e_t = \lambda d_t e_{t-1} + \mathbb 1\{x_t = \cdot\}$ is
$e_t(x) = \beta_{-1, t}\, e_{-1}(x) + \sum_i \beta_{k_i, t}$ (every visit counts, decayed by the
steps since), and the replacing trace ($e_t = \lambda d_t e_{t-1}$, then $e_t(x_t) = 1$) is
$e_t(x) = \beta_{k, t}$ for the last visit $k$, or $\beta_{-1, t}\, e_{-1}(x)$ if $x$ has not
been visited: it never exceeds 1. So the two agree on entries visited at most once, and
they differ, once $\lambda d > 0$, on an entry visited again. The check runs both traces
step by step, on states and on (state, action) pairs, and compares every $e_t$ with the
products written out.
""",
    source=f"{SB}, equation (12.5) and section 12.3; Singh and Sutton (1996), section 2",
    uses=("accumulating_trace", "replacing_trace"),
    strategy=_visits(),
    chapter="td-prediction",
)
def check_eligibility_traces_closed_form(ex: dict[str, Any], impl: Any) -> None:
    shape, visits, d, lam = ex["shape"], ex["visits"], ex["discount_t"], ex["lambda_"]
    T = len(visits)
    for name in ("accumulating_trace", "replacing_trace"):
        e = ex["e0"].copy()
        for t in range(T):
            arg = e.copy()
            out = call(impl, name, arg, visits[t], float(d[t]), lam)
            if not np.array_equal(arg, e):
                raise TheoremViolation(
                    f"{name} modified its argument e_tm1 at step {t}"
                )
            e = array(out, shape, f"{name} at step {t}")
            expected = np.empty(shape)
            for x in np.ndindex(*shape):
                key = x[0] if len(shape) == 1 else x
                times = [k for k in range(t + 1) if visits[k] == key]
                decay = [float(np.prod(lam * d[k + 1 : t + 1])) for k in range(t + 1)]
                start = float(np.prod(lam * d[: t + 1])) * ex["e0"][x]
                if name == "accumulating_trace":
                    expected[x] = start + sum(decay[k] for k in times)
                else:
                    expected[x] = decay[times[-1]] if times else start
            if not _close(e, expected, float(t + 2)):
                raise TheoremViolation(
                    f"after the visits {visits[: t + 1]} (discounts {fmt(d[: t + 1])}, lambda = "
                    f"{lam!r}, from e = {fmt(ex['e0'])}) {name} gives {fmt(e)}, but the decayed "
                    f"visits give {fmt(expected)}"
                )


# ---------------------------------------------------------------------------- expectations
@st.composite
def _mdp_policy_values(draw: Any) -> dict[str, Any]:
    mdp = draw(st.one_of(sts.mdps(absorbing=True), sts.episodic_mdps()))
    pi = draw(sts.stochastic_policies(mdp))
    V = draw(st.one_of(st.none(), sts.value_functions(mdp.n_states, 10.0)))
    Q = draw(
        hnp.arrays(
            np.float64,
            (mdp.n_states, mdp.n_actions),
            elements=st.floats(-10, 10, width=32),
        )
    )
    return {"mdp": mdp, "policy": pi, "V": V, "Q": Q}


@theorem(
    id="td-error-mean-zero",
    title="The expected TD error is the Bellman residual, zero at the true values",
    statement=r"""
For every policy $\pi$ and value function $V$, the TD error
$\delta_t = R_{t+1} + \gamma V(S_{t+1}) - V(S_t)$ has conditional mean
$\mathbb{E}_\pi[\delta_t \mid S_t = s] = (T^\pi V)(s) - V(s)$; in particular
$\mathbb{E}_\pi[\delta_t \mid S_t = s] = 0$ for every $s$ exactly when $V = V^\pi$.
""",
    source=f"{SB}, equations (6.3)-(6.6); {NOTES}",
    uses=("td_error",),
    strategy=_mdp_policy_values(),
    chapter="td-prediction",
)
def check_td_error_mean(ex: dict[str, Any], impl: Any) -> None:
    mdp, pi = ex["mdp"], ex["policy"]
    S, A = mdp.n_states, mdp.n_actions
    V_pi = ref.policy_evaluation(mdp, pi)
    for name, V in (("V^pi", V_pi), ("V", ex["V"])):
        if V is None:
            continue
        shape = (S, A, S)
        v_tm1 = np.broadcast_to(V[:, None, None], shape).copy()
        r_t = np.broadcast_to(mdp.R[:, :, None], shape).copy()
        v_t = np.broadcast_to(V[None, None, :], shape).copy()
        delta = call(impl, "td_error", v_tm1, r_t, np.full(shape, mdp.gamma), v_t)
        delta = matrix(
            np.asarray(delta, dtype=float).reshape(S, -1), (S, A * S), "td_error"
        ).reshape(shape)
        mean = np.einsum("sa,sat,sat->s", pi, mdp.dense_P(), delta)
        residual = ref.bellman_expectation_backup(mdp, V, pi) - V
        if not _close(mean, residual, 10 * (_sup(V) + _sup(mdp.R))):
            raise TheoremViolation(
                f"at {name} = {fmt(V)}: E[delta | s] = {fmt(mean)}, but T^pi V - V = {fmt(residual)}"
            )


@theorem(
    id="td-targets-are-backups",
    title="SARSA, Expected SARSA and Q-learning targets are Bellman backups in expectation",
    statement=r"""
For every $Q$ and policy $\pi$, averaging over $S' \sim P_{sa}$ (and, for SARSA,
$A' \sim \pi(\cdot \mid S')$):
the SARSA target $R + \gamma Q(S', A')$ and the Expected SARSA target
$R + \gamma \sum_{a'} \pi(a' \mid S') Q(S', a')$ both have mean
$(T^\pi Q)(s, a) = R(s, a) + \gamma \sum_{s'} P_{sa}(s') \sum_{a'} \pi(a' \mid s') Q(s', a')$,
and the Q-learning target $R + \gamma \max_{a'} Q(S', a')$ has mean
$(T Q)(s, a) = R(s, a) + \gamma \sum_{s'} P_{sa}(s') \max_{a'} Q(s', a')$.
""",
    source=f"{SB}, sections 6.4-6.6, equations (6.7)-(6.9); van Seijen et al. (2009)",
    uses=("expected_sarsa_target", "sarsa_td_error", "q_learning_td_error"),
    strategy=_mdp_policy_values(),
    chapter="td-control",
)
def check_td_targets(ex: dict[str, Any], impl: Any) -> None:
    mdp, pi, Q = ex["mdp"], ex["policy"], ex["Q"]
    S, A = mdp.n_states, mdp.n_actions
    P = mdp.dense_P()
    expected = ref.q_from_v(mdp, np.einsum("sa,sa->s", pi, Q))
    optimal = ref.q_from_v(mdp, Q.max(axis=1))
    shape = (S, A, S)
    r = np.broadcast_to(mdp.R[:, :, None], shape).copy()
    d = np.full(shape, mdp.gamma)
    q_next = np.broadcast_to(Q[None, None, :, :], shape + (A,)).copy()
    probs = np.broadcast_to(pi[None, None, :, :], shape + (A,)).copy()
    tol = 10 * (_sup(Q) + _sup(mdp.R))

    es = call(
        impl, "expected_sarsa_target", r.copy(), d.copy(), q_next.copy(), probs.copy()
    )
    es = np.asarray(es, dtype=float).reshape(shape)
    mean = np.einsum("sat,sat->sa", P, es)
    if not _close(mean, expected, tol):
        raise TheoremViolation(
            f"the Expected SARSA target has mean {fmt(mean)}, but T^pi Q = {fmt(expected)}"
        )

    q_tm1 = np.broadcast_to(Q[:, None, None, :], shape + (A,)).copy()
    a_tm1 = np.broadcast_to(np.arange(A)[None, :, None], shape).copy()
    ql = call(
        impl,
        "q_learning_td_error",
        q_tm1.copy(),
        a_tm1.copy(),
        r.copy(),
        d.copy(),
        q_next.copy(),
    )
    ql = np.asarray(ql, dtype=float).reshape(shape) + Q[:, :, None]
    mean = np.einsum("sat,sat->sa", P, ql)
    if not _close(mean, optimal, tol):
        raise TheoremViolation(
            f"the Q-learning target has mean {fmt(mean)}, but T Q = {fmt(optimal)}"
        )

    shape4 = shape + (A,)  # (s, a, s', a')
    a_t = np.broadcast_to(np.arange(A)[None, None, None, :], shape4).copy()
    sa = call(
        impl,
        "sarsa_td_error",
        np.broadcast_to(Q[:, None, None, None, :], shape4 + (A,)).copy(),
        np.broadcast_to(np.arange(A)[None, :, None, None], shape4).copy(),
        np.broadcast_to(mdp.R[:, :, None, None], shape4).copy(),
        np.full(shape4, mdp.gamma),
        np.broadcast_to(Q[None, None, :, None, :], shape4 + (A,)).copy(),
        a_t,
    )
    sa = np.asarray(sa, dtype=float).reshape(shape4) + Q[:, :, None, None]
    mean = np.einsum("sat,tb,satb->sa", P, pi, sa)
    if not _close(mean, expected, tol):
        raise TheoremViolation(
            f"the SARSA target has mean {fmt(mean)}, but T^pi Q = {fmt(expected)}"
        )


@theorem(
    id="expected-sarsa-and-double-q-td-errors",
    title="Expected SARSA's and Double Q-learning's TD errors are their targets minus Q(s, a)",
    statement=r"""
For every $Q$ and policy $\pi$, averaging over $S' \sim P_{sa}$: the Expected SARSA TD error
plus $Q(s, a)$ has mean $(T^\pi Q)(s, a)$, and Double Q-learning's target
$R + \gamma Q_2(S', \arg\max_{a'} Q(S', a'))$, with a second table $Q_2$ valuing the action
that $Q$ selects (ties to the lowest action), has mean
$R(s, a) + \gamma \sum_{s'} P_{sa}(s') Q_2(s', a^*(s'))$; with $Q_2 = Q$ it is Q-learning's,
$(T Q)(s, a)$.
""",
    source=f"{SB}, sections 6.6-6.7, equations (6.9)-(6.10); van Hasselt (2010)",
    uses=("expected_sarsa_td_error", "double_q_learning_td_error"),
    strategy=_mdp_policy_values(),
    chapter="td-control",
)
def check_expected_sarsa_and_double_q_td_errors(ex: dict[str, Any], impl: Any) -> None:
    mdp, pi, Q = ex["mdp"], ex["policy"], ex["Q"]
    S, A = mdp.n_states, mdp.n_actions
    P = mdp.dense_P()
    expected = ref.q_from_v(mdp, np.einsum("sa,sa->s", pi, Q))
    shape = (S, A, S)
    r = np.broadcast_to(mdp.R[:, :, None], shape).copy()
    d = np.full(shape, mdp.gamma)
    q_next = np.broadcast_to(Q[None, None, :, :], shape + (A,)).copy()
    probs = np.broadcast_to(pi[None, None, :, :], shape + (A,)).copy()
    a_tm1 = np.broadcast_to(np.arange(A)[None, :, None], shape).copy()
    tol = 10 * (_sup(Q) + _sup(mdp.R))
    q_tm1 = np.broadcast_to(Q[:, None, None, :], shape + (A,)).copy()
    es_error = call(
        impl, "expected_sarsa_td_error", q_tm1.copy(), a_tm1.copy(), r.copy(), d.copy(),
        q_next.copy(), probs.copy(),
    )  # fmt: skip
    es_error = np.asarray(es_error, dtype=float).reshape(shape) + Q[:, :, None]
    mean = np.einsum("sat,sat->sa", P, es_error)
    if not _close(mean, expected, tol):
        raise TheoremViolation(
            f"the Expected SARSA TD error plus Q has mean {fmt(mean)}, but T^pi Q = {fmt(expected)}"
        )

    # a second table, and ties: Q rounded to halves has tied actions in most examples
    Q1 = np.round(2 * Q) / 2
    Q2 = np.roll(Q, 1, axis=1) - 1.0
    best = np.array(
        [np.flatnonzero(row == row.max())[0] for row in Q1]
    )  # lowest maximizer
    want = mdp.R + mdp.gamma * np.einsum("sat,t->sa", P, Q2[np.arange(S), best])
    for value, target_of, label in (
        (Q2, want, "Q_2"),
        (Q1, ref.q_from_v(mdp, Q1.max(axis=1)), "Q"),
    ):
        dq = call(
            impl, "double_q_learning_td_error",
            np.broadcast_to(Q1[:, None, None, :], shape + (A,)).copy(), a_tm1.copy(),
            r.copy(), d.copy(),
            np.broadcast_to(value[None, None, :, :], shape + (A,)).copy(),
            np.broadcast_to(Q1[None, None, :, :], shape + (A,)).copy(),
        )  # fmt: skip
        dq = np.asarray(dq, dtype=float).reshape(shape) + Q1[:, :, None]
        mean = np.einsum("sat,sat->sa", P, dq)
        if not _close(mean, target_of, tol):
            raise TheoremViolation(
                f"with the selector Q = {fmt(Q1)} and the evaluator {label} = {fmt(value)}, the "
                f"Double Q-learning target has mean {fmt(mean)}, but it should be {fmt(target_of)}"
            )


# ---------------------------------------------------------------------------- whole algorithms
# The loops of reference/learning.py are judged through what they return, never through a
# wrapper around the environment, so that the same check grades a function that runs in
# another process (the grader's sandbox, which receives a plain TabularEnv and sends back
# only the result). The environments are built so that the result says what happened:
#
# - on a *ladder* (prediction), the length of an episode alone determines its states and
#   rewards (the episode climbs one step at a time and the top step loops);
# - on a *chain* (control), the rewards carry tags in their low-order bits (multiples of
#   2^-13 below the coarse rewards, multiples of 1/8), so the sum of an episode's rewards,
#   which is exact in floating point, determines its actions and its terminal state.
#
# So a check knows exactly the episodes the implementation experienced, whatever order it
# drew its random numbers in, and judges its estimate on those episodes: by an exact
# identity, or by an error bound computed from them.

#: Episodes run by the convergence checks (about 2 steps each).
CONVERGENCE_EPISODES = 300
#: The smallest probability with which a step of a ladder ends the episode.
LADDER_STOP = 0.3125
#: A chain's rewards are multiples of TAG (2^-13): coarse multiples of 1/8 plus a tag below 1/8.
TAG = 2.0**-13
_TAGS_PER_EIGHTH = 1024


def _field(res: Any, field: str, what: str) -> Any:
    try:
        return getattr(res, field)
    except AttributeError:
        raise TheoremViolation(
            f"{what} has no field {field!r}: it must return the result type"
        ) from None


def _lengths(res: Any, n: int, what: str) -> np.ndarray:
    arr = vector(_field(res, "episode_lengths", what), n, f"{what}.episode_lengths")
    if np.any(arr != np.round(arr)) or np.any(arr < 1) or np.any(arr > 100_000):
        raise TheoremViolation(
            f"{what}.episode_lengths must be numbers of steps, got {fmt(arr)}"
        )
    return arr.astype(np.int64)


def _policy_values(env: TabularEnv, pi: np.ndarray, gamma: float) -> np.ndarray:
    """V^pi by a direct dense solve of (I - gamma P_pi) V = r_pi on the nonterminal states."""
    P, R, terminal = env.P, env.R_sas, env.terminal
    P_pi = np.einsum("sa,sat->st", pi, P)
    r_pi = np.einsum("sa,sat,sat->s", pi, P, R)
    idx = np.flatnonzero(~terminal)
    V = np.zeros(terminal.size)
    V[idx] = np.linalg.solve(
        np.eye(idx.size) - gamma * P_pi[np.ix_(idx, idx)], r_pi[idx]
    )
    return V


def _optimal_q(env: TabularEnv, gamma: float) -> np.ndarray:
    """Q* by value iteration, written out: Q = sum_s' P (R + gamma V), V = max_a Q, V = 0 at
    terminal states, until nothing changes (exactly so after K sweeps on a chain of K steps)."""
    P, R, terminal = env.P, env.R_sas, env.terminal
    V = np.zeros(terminal.size)
    for _ in range(100_000):
        Q = np.einsum("sat,sat->sa", P, R + gamma * V[None, None, :])
        V_new = np.where(terminal, 0.0, Q.max(axis=1))
        if np.max(np.abs(V_new - V)) <= 1e-15 * (1.0 + _sup(V)):
            break
        V = V_new
    return np.where(terminal[:, None], 0.0, Q)


def _policy_rows(policy: Any, S: int, A: int) -> np.ndarray:
    arr = np.asarray(policy)
    if arr.shape == (S,):
        pi = np.zeros((S, A))
        pi[np.arange(S), arr.astype(np.int64)] = 1.0
        return pi
    return np.asarray(arr, dtype=float)


def _td_spread(
    env: TabularEnv, pi: np.ndarray, V: np.ndarray, gamma: float
) -> np.ndarray:
    """The width of the range of the TD(0) target R + gamma V(S') at each state under pi."""
    reach = (pi[:, :, None] * env.P) > 0
    outcome = env.R_sas + gamma * V[None, None, :]
    return np.array(
        [np.ptp(outcome[s][reach[s]]) if reach[s].any() else 0.0 for s in range(V.size)]
    )


def _value_cap(rewards: np.ndarray, initial: np.ndarray, gamma: float) -> float:
    """A bound on every estimate a 1/N-averaging loop ever holds: its targets R + gamma X
    stay within M = max(max |initial|, R_max / (1 - gamma)) when X does (infinite at gamma = 1)."""
    if gamma >= 1.0:
        return float("inf")
    return max(_sup(initial), _sup(rewards) / (1.0 - gamma))


def _radius(value_range: float, n: int, entries: int, delta: float = DELTA) -> float:
    """Anytime Hoeffding-Azuma radius: P(exists n: |mean of n differences| > radius) <= delta / entries,
    for martingale differences with conditional range ``value_range``, union over n with
    weights 1 / (n (n + 1))."""
    return value_range * float(
        np.sqrt(np.log(2.0 * entries * n * (n + 1) / delta) / (2.0 * n))
    )


Transition = tuple[int, int, float, int, bool]


def td0_error_bound(
    env: TabularEnv, policy: Any, transitions: list[Transition], V0: Any = None
) -> np.ndarray:
    """B(s) with P(|V(s) - V^pi(s)| <= B(s) for all s) >= 1 - DELTA after TD(0) with step size
    1/N(s) from ``V0`` (default 0) has made the ``transitions`` (s, a, r, s', terminated) in
    ``env`` under ``policy``.

    With 1/N(s) step sizes the first update replaces V0(s), and V(s) after n visits is the
    average of its n targets r_i + gamma V_{t_i}(s'_i) (0 for s'_i terminal), so
    V(s) - V^pi(s) = mean_i X_i + gamma mean_i (V_{t_i}(s'_i) - V^pi(s'_i)), where
    X_i = r_i + gamma V^pi(s'_i) - V^pi(s) are martingale differences with range at most the
    spread of r + gamma V^pi(s') over the outcomes of s. On the event (probability >= 1 - DELTA)
    that every running mean of the X_i stays within its anytime Hoeffding radius, induction
    over the transitions gives |error| <= B, starting from B = |V0 - V^pi|.
    """
    S, A = env.P.shape[:2]
    terminal, g = env.terminal, float(env.gamma)
    pi = _policy_rows(policy, S, A)
    V_pi = _policy_values(env, pi, g)
    V0 = np.zeros(S) if V0 is None else np.asarray(V0, dtype=float)
    spread = _td_spread(env, pi, V_pi, g)
    reach = (pi[:, :, None] * env.P > 0) & ~terminal[:, None, None]
    cap = _value_cap(env.R_sas[reach], V0[~terminal], g) + np.abs(V_pi)
    entries = max(int((~terminal).sum()), 1)
    B = np.where(terminal, 0.0, np.abs(V0 - V_pi))
    n, total = np.zeros(S, dtype=np.int64), np.zeros(S)
    for s, _, _, s_next, done in transitions:
        n[s] += 1
        total[s] += 0.0 if done else B[s_next]
        B[s] = min(cap[s], _radius(spread[s], int(n[s]), entries) + g * total[s] / n[s])
    return B


def mc_error_bound(
    env: TabularEnv,
    policy: Any,
    episodes: list[tuple[np.ndarray, np.ndarray]],
    first_visit: bool = True,
    delta: float = DELTA,
) -> np.ndarray:
    """B(s) with P(|V(s) - V^pi(s)| <= B(s) for every visited s) >= 1 - delta after Monte
    Carlo prediction with step size 1/N(s) has seen the ``episodes`` (states S_0..S_T,
    rewards R_1..R_T) of ``env`` under ``policy``; B = inf at states never visited.

    V(s) is then the average of the returns G_t of its n updates (the first visit of each
    episode, or every visit). By telescoping, sum_t (G_t - V^pi(s)) = sum_u c_u delta_u with
    the TD errors delta_u = R_{u+1} + gamma V^pi(S_{u+1}) - V^pi(S_u) of V^pi, which given the
    past have mean 0 and range at most w = max_s spread(s), and the weights
    c_u = sum_{updated t <= u, same episode} gamma^(u-t), known before delta_u is drawn. The
    self-normalized bound for martingales (Abbasi-Yadkori, Pal and Szepesvari 2011,
    Theorem 1, scalar case with rho = 1 and (w/2)-sub-Gaussian increments, Hoeffding's lemma)
    gives, for all times at once, |sum| <= (w/2) sqrt(2 (1 + sum c^2) log(sqrt(1 + sum c^2) / delta'))
    with delta' = delta / (number of nonterminal states); B is that divided by n.
    """
    S, A = env.P.shape[:2]
    terminal, g = env.terminal, float(env.gamma)
    pi = _policy_rows(policy, S, A)
    V_pi = _policy_values(env, pi, g)
    w = float(np.max(_td_spread(env, pi, V_pi, g)[~terminal], initial=0.0))
    sum_c2, count = np.zeros(S), np.zeros(S)
    for states, rewards in episodes:
        c, seen = np.zeros(S), np.zeros(S, dtype=bool)  # c_u for every state at once
        for s in states[: len(rewards)]:
            c *= g
            if not (first_visit and seen[s]):
                c[s] += 1.0
                count[s] += 1.0
            seen[s] = True
            sum_c2 += c * c
    entries = max(int((~terminal).sum()), 1)
    v = 1.0 + sum_c2
    radius = (
        (w / 2.0)
        * np.sqrt(2.0 * v * np.log(np.sqrt(v) * entries / delta))
        / np.maximum(count, 1.0)
    )
    return np.where(count > 0, radius, np.inf)


def _control_bound(
    env: TabularEnv, transitions: list[Transition], Q0: Any, sarsa: bool
) -> np.ndarray:
    S, A = env.P.shape[:2]
    terminal, g = env.terminal, float(env.gamma)
    Q_star = _optimal_q(env, g)
    V_star = Q_star.max(axis=1)
    gap = V_star[:, None] - Q_star
    outcome = env.R_sas + g * V_star[None, None, :]
    spread = np.zeros((S, A))
    for x in np.flatnonzero(~terminal):
        for b in range(A):
            spread[x, b] = np.ptp(outcome[x, b][env.P[x, b] > 0])
    Q0 = np.zeros((S, A)) if Q0 is None else np.asarray(Q0, dtype=float)
    reach = (env.P > 0) & ~terminal[:, None, None]
    cap = _value_cap(env.R_sas[reach], Q0[~terminal], g) + np.abs(Q_star)
    entries = max(int((~terminal).sum()) * A, 1)
    B = np.where(terminal[:, None], 0.0, np.abs(Q0 - Q_star))
    n, total = np.zeros((S, A), dtype=np.int64), np.zeros((S, A))
    for i, (s, a, _, s_next, done) in enumerate(transitions):
        n[s, a] += 1
        if not done and sarsa:
            s2, a2 = transitions[i + 1][:2]
            if s2 != s_next:
                raise ValueError(
                    "SARSA's transitions must be consecutive: the next one starts in s'"
                )
            total[s, a] += B[s2, a2] + gap[s2, a2]
        elif not done:
            total[s, a] += B[s_next].max()
        B[s, a] = min(
            cap[s, a],
            _radius(spread[s, a], int(n[s, a]), entries) + g * total[s, a] / n[s, a],
        )
    return B


def double_q_error_bound(
    env: TabularEnv, transitions: list[Transition], Q0: Any = None
) -> np.ndarray:
    """B(s, a) with P(|Q(s, a) - Q*(s, a)| <= B(s, a) for all (s, a)) >= 1 - DELTA after Double
    Q-learning with step sizes 1/N_i(s, a) (each table counts its own updates) from ``Q0``
    has made the ``transitions`` in ``env``; Q = (Q_1 + Q_2) / 2.

    Which table each step updated is not known, only that a fair coin chose it. So (event 1,
    probability >= 1 - DELTA / 2, Hoeffding with a union over n and the entries) after n
    visits of (s, a) each table has made at least l(n) = n/2 - sqrt(n log(2 E n (n+1) / delta) / 2)
    of the updates; and (event 2, as in :func:`td0_error_bound`, for each table) the running
    means of its X_i = r_i + gamma V*(s'_i) - Q*(s, a) stay within the anytime radius. A
    table's update of (s, a) bootstraps from Q_o(s', b) with b = argmax Q_i(s', .), whose
    error from V*(s') is at most D(s', b) + gap(s', b) <= 2 max_b D(s', b) + D(s', a*) when both
    tables are within D of Q* at s' (a* optimal). So with c_j that bound at the j-th visit,
    both tables stay within D(s, a) = radius(l(n)) + gamma (the mean of the l(n) largest c_j)
    (a table's m >= l(n) updates average at most that), by induction over the transitions.
    """
    S, A = env.P.shape[:2]
    terminal, g = env.terminal, float(env.gamma)
    Q_star = _optimal_q(env, g)
    best = Q_star.argmax(axis=1)
    outcome = env.R_sas + g * Q_star.max(axis=1)[None, None, :]
    spread = np.zeros((S, A))
    for x in np.flatnonzero(~terminal):
        for b in range(A):
            spread[x, b] = np.ptp(outcome[x, b][env.P[x, b] > 0])
    Q0 = np.zeros((S, A)) if Q0 is None else np.asarray(Q0, dtype=float)
    reach = (env.P > 0) & ~terminal[:, None, None]
    cap = _value_cap(env.R_sas[reach], Q0[~terminal], g) + np.abs(Q_star)
    entries = max(int((~terminal).sum()) * A, 1)
    D = np.where(terminal[:, None], 0.0, np.abs(Q0 - Q_star))
    c: dict[tuple[int, int], list[float]] = {}
    for s, a, _, s_next, done in transitions:
        history = c.setdefault((s, a), [])
        history.append(
            0.0
            if done
            else 2.0 * float(D[s_next].max()) + float(D[s_next, best[s_next]])
        )
        n = len(history)
        low = int(
            np.ceil(
                n / 2 - np.sqrt(n * np.log(4.0 * entries * n * (n + 1) / DELTA) / 2)
            )
        )
        if low < 1:
            D[s, a] = cap[s, a]
            continue
        top = np.partition(np.asarray(history), n - low)[
            n - low :
        ]  # the low largest c_j
        D[s, a] = min(
            cap[s, a],
            _radius(spread[s, a], low, 2 * entries, DELTA / 2) + g * float(top.mean()),
        )
    return D


def q_learning_error_bound(
    env: TabularEnv, transitions: list[Transition], Q0: Any = None
) -> np.ndarray:
    """B(s, a) with P(|Q(s, a) - Q*(s, a)| <= B(s, a) for all (s, a)) >= 1 - DELTA after
    Q-learning with step size 1/N(s, a) from ``Q0`` (default 0) has made the ``transitions``
    in ``env`` (any behaviour policy). Q* is value iteration's, written out.

    As in :func:`td0_error_bound`, with X_i = r_i + gamma V*(s'_i) - Q*(s, a), whose range is
    the spread of r + gamma V*(s') over the outcomes of (s, a), and
    |max_a' Q_t(s', a') - V*(s')| <= max_a' |Q_t(s', a') - Q*(s', a')|.
    """
    return _control_bound(env, transitions, Q0, sarsa=False)


def sarsa_error_bound(
    env: TabularEnv, transitions: list[Transition], Q0: Any = None
) -> np.ndarray:
    """B(s, a) with P(|Q(s, a) - Q*(s, a)| <= B(s, a) for all (s, a)) >= 1 - DELTA after SARSA
    with step size 1/N(s, a) from ``Q0`` has made the consecutive ``transitions`` in ``env``.

    As for Q-learning, except that SARSA's target bootstraps from Q_t(s', a') for the action
    a' it takes next, and |Q_t(s', a') - V*(s')| <= |Q_t(s', a') - Q*(s', a')| + gap(s', a')
    with the gap V*(s') - Q*(s', a') >= 0 of that action: the recursion adds the average gap
    of the next actions, which tends to 0 under GLIE exploration (Singh et al. 2000).
    """
    return _control_bound(env, transitions, Q0, sarsa=True)


# ---------------------------------------------------------------------------- ladders (prediction)
@st.composite
def _ladder(draw: Any, gamma: st.SearchStrategy[float] | None = None) -> dict[str, Any]:
    """A random ladder: K = 1..3 steps at the states ``labels[0..K-1]`` and a terminal state
    ``labels[K]`` (random indices). Episodes start on step 0; from step i, action a ends the
    episode with probability ``stop[i, a]`` >= 0.3125 and reward ``r_stop[i]``, and else
    climbs to step i + 1 with reward ``r_next[i]`` (the top step, K - 1, stays where it is).
    So an episode of length T visits steps 0, 1, ..., K-1, K-1, ..., and its length tells its
    states and rewards. Also a stochastic policy, gamma, initial values ``V0`` (at least 1 in
    magnitude at the terminal state, where no correct loop ever reads them) and a seed."""
    K = draw(st.integers(1, 3))
    A = draw(st.integers(1, 3))
    S = K + 1
    W = draw(hnp.arrays(np.float64, (S, A), elements=st.floats(0.0, 1.0, width=32)))
    W[
        np.arange(S), draw(hnp.arrays(np.int64, (S,), elements=st.integers(0, A - 1)))
    ] += 1.0
    labels = np.array(draw(st.permutations(range(S))), dtype=np.int64)
    V0 = draw(hnp.arrays(np.float64, (S,), elements=st.floats(-2.0, 2.0, width=32)))
    V0[labels[K]] = draw(st.sampled_from([-1.0, 1.0])) * draw(
        st.floats(1.0, 10.0, width=32)
    )
    return {
        "stop": draw(
            hnp.arrays(
                np.float64, (K, A), elements=st.floats(LADDER_STOP, 1.0, width=32)
            )
        ),
        "r_next": draw(
            hnp.arrays(np.float64, (K,), elements=st.floats(-1.0, 1.0, width=32))
        ),
        "r_stop": draw(
            hnp.arrays(np.float64, (K,), elements=st.floats(-1.0, 1.0, width=32))
        ),
        "labels": labels,
        "policy": W / W.sum(axis=1, keepdims=True),
        "gamma": draw(st.floats(0.0, 0.9) if gamma is None else gamma),
        "V0": V0,
        "seed": draw(st.integers(0, 2**32 - 1)),
    }


def _ladder_env(ex: dict[str, Any], gamma: float | None = None) -> TabularEnv:
    stop, labels = ex["stop"], ex["labels"]
    K, A = stop.shape
    S, end = K + 1, int(labels[K])
    P, R = np.zeros((S, A, S)), np.zeros((S, A, S))
    for i in range(K):
        s, up = int(labels[i]), int(labels[min(i + 1, K - 1)])
        P[s, :, up] += 1.0 - stop[i]
        P[s, :, end] += stop[i]
        R[s, :, up] = ex["r_next"][i]
        R[s, :, end] = ex["r_stop"][i]
    P[end, :, end] = 1.0
    terminal = np.zeros(S, dtype=bool)
    terminal[end] = True
    initial = np.zeros(S)
    initial[labels[0]] = 1.0
    return TabularEnv(P, R, initial, terminal, ex["gamma"] if gamma is None else gamma)


def _ladder_episodes(
    ex: dict[str, Any], res: Any, n: int, what: str
) -> list[tuple[np.ndarray, np.ndarray]]:
    """The episodes (states S_0..S_T, rewards R_1..R_T) that ``res`` reports, read off its
    episode lengths; checked against its episode returns."""
    lengths = _lengths(res, n, what)
    returns = vector(_field(res, "episode_returns", what), n, f"{what}.episode_returns")
    stop, labels = ex["stop"], ex["labels"]
    K = stop.shape[0]
    climbs = (ex["policy"][labels[:K]] * (1.0 - stop)).sum(axis=1) > 0
    episodes = []
    for k, T in enumerate(lengths):
        step = np.minimum(np.arange(T + 1), K - 1)
        if not np.all(climbs[step[: T - 1]]):
            raise TheoremViolation(
                f"{what}.episode_lengths[{k}] = {T}, but no episode of this MDP under the policy lasts "
                f"{T} steps (step {int(step[np.argmin(climbs[step[: T - 1]])])} never continues)"
            )
        states = labels[step].copy()
        states[T] = labels[K]
        rewards = ex["r_next"][step[:T]].copy()
        rewards[T - 1] = ex["r_stop"][step[T - 1]]
        if abs(returns[k] - rewards.sum()) > 1e-9 * (1.0 + T):
            raise TheoremViolation(
                f"episode {k} lasted {T} steps, so its rewards sum to {rewards.sum():.9g}, but "
                f"{what}.episode_returns[{k}] = {returns[k]:.9g}"
            )
        episodes.append((states, rewards))
    return episodes


def _history(
    res: Any, n: int, S: int, what: str, V0: np.ndarray | None = None
) -> np.ndarray:
    """``res.history`` as (n + 1, S): its last row is ``res.V`` and, with ``V0``, its first is V0."""
    H = matrix(_field(res, "history", what), (n + 1, S), f"{what}.history")
    V = vector(_field(res, "V", what), S, f"{what}.V")
    if not _close(H[-1], V, _sup(V)):
        raise TheoremViolation(
            f"{what}.V = {fmt(V)} is not its last history row {fmt(H[-1])}"
        )
    if V0 is not None and not _close(H[0], V0, _sup(V0)):
        raise TheoremViolation(f"{what}.history[0] = {fmt(H[0])} is not V0 = {fmt(V0)}")
    return H


def _returns(rewards: np.ndarray, gamma: float) -> np.ndarray:
    """G_t = R_{t+1} + gamma G_{t+1}, G_T = 0: the returns of a terminated episode."""
    G, g = np.zeros(rewards.size), 0.0
    for t in range(rewards.size - 1, -1, -1):
        g = rewards[t] + gamma * g
        G[t] = g
    return G


@theorem(
    id="td0-converges",
    title="TD(0) with Robbins-Monro step sizes converges to the true values",
    statement=r"""
On small random episodic MDPs (ladders of 1-3 states whose top state loops, where each step
ends the episode with probability at least 0.3125), TD(0) run from arbitrary initial values
$V_0$ (arbitrary at the terminal state too: its value enters no target, since
$\gamma_t = 0$ on the step that ends the episode) with step sizes $\alpha = 1/N(s)$
($\sum_n \alpha_n = \infty$, $\sum_n \alpha_n^2 < \infty$) ends, with probability at least
$1 - 10^{-9}$, within the error bound $B(s)$ of `td0_error_bound` of $V^\pi$ at every state:
$|V(s) - V^\pi(s)| \le B(s)$, where $B(s) = O\big(\sqrt{\log N(s) / N(s)}\big)$ shrinks to $0$
as the visits grow, so $V \to V^\pi$. $V^\pi$ is the direct solve of
$(I - \gamma P_\pi) V = r_\pi$; $B$ is computed from the episodes the run reports (on a ladder,
an episode's length determines its states and rewards). The check runs 300 episodes.
""",
    source=f"{SB}, section 6.1 and equation (2.7); Sutton (1988); Dayan (1992); "
    "the bound: Hoeffding (1963) and Azuma (1967), anytime by a union over n",
    uses=("td0_prediction",),
    strategy=_ladder(),
    chapter="td-prediction",
)
def check_td0_converges(ex: dict[str, Any], impl: Any) -> None:
    env = _ladder_env(ex)
    S, n, pi = env.P.shape[0], CONVERGENCE_EPISODES, ex["policy"]
    res = call(
        impl,
        "td0_prediction",
        env,
        pi.copy(),
        n,
        np.random.default_rng(ex["seed"]),
        alpha=ref.inverse_schedule(),
        gamma=ex["gamma"],
        V0=ex["V0"].copy(),
    )
    V = vector(_field(res, "V", "td0_prediction(...)"), S, "td0_prediction(...).V")
    episodes = _ladder_episodes(ex, res, n, "td0_prediction(...)")
    transitions = [
        (
            int(states[t]),
            -1,
            float(rewards[t]),
            int(states[t + 1]),
            t == rewards.size - 1,
        )
        for states, rewards in episodes
        for t in range(rewards.size)
    ]
    B = td0_error_bound(env, pi, transitions, ex["V0"])
    err = np.where(env.terminal, 0.0, np.abs(V - _policy_values(env, pi, ex["gamma"])))
    bad = np.flatnonzero(err > B + 1e-9)
    if bad.size:
        s = int(bad[0])
        raise TheoremViolation(
            f"after {n} episodes V = {fmt(V)}: |V({s}) - V^pi({s})| = {err[s]:.4g} exceeds the bound "
            f"{B[s]:.4g} (false-failure probability <= {DELTA})"
        )


#: Episodes of the exact checks.
EXACT_EPISODES = 20


@theorem(
    id="mc-sample-average",
    title="Monte Carlo prediction with step size 1/N averages the first-visit or every-visit returns",
    statement=r"""
With step sizes $\alpha = 1/N(s)$, first-visit Monte Carlo prediction holds, after each
episode $k$, $V_k(s) = \frac{1}{n}\sum_{j=1}^{n} G^{(j)}$, the average of the returns
$G_t = R_{t+1} + \gamma G_{t+1}$ that followed the *first* visit to $s$ in each of the $n$
episodes so far that visited $s$ ($V_k(s) = V_0(s)$ while $n = 0$); every-visit Monte Carlo
holds the average of the returns after *every* visit. The check reads the episodes off the
result (on a ladder, whose top state loops, an episode's length determines it) and computes
both averages itself, after every episode.
""",
    source=f"{SB}, section 5.1 (first-visit and every-visit MC) and equation (2.3); "
    "Singh and Sutton (1996), section 2",
    uses=("mc_prediction",),
    strategy=_ladder(gamma=st.floats(0.0, 1.0)),
    chapter="td-prediction",
)
def check_mc_sample_average(ex: dict[str, Any], impl: Any) -> None:
    env = _ladder_env(ex)
    S, n, g = env.P.shape[0], EXACT_EPISODES, ex["gamma"]
    for first in (True, False):
        what = f"mc_prediction(..., first_visit={first})"
        res = call(
            impl,
            "mc_prediction",
            env,
            ex["policy"].copy(),
            n,
            np.random.default_rng([ex["seed"], int(first)]),
            first_visit=first,
            alpha=ref.inverse_schedule(),
            gamma=g,
            V0=ex["V0"].copy(),
        )
        H = _history(res, n, S, what)
        total, count = np.zeros(S), np.zeros(S)
        for k, (states, rewards) in enumerate(_ladder_episodes(ex, res, n, what)):
            G = _returns(rewards, g)
            for s in np.unique(states[:-1]):
                visits = np.flatnonzero(states[:-1] == s)
                chosen = visits[:1] if first else visits
                total[s] += G[chosen].sum()
                count[s] += chosen.size
            expected = np.where(count > 0, total / np.maximum(count, 1.0), ex["V0"])
            if not _close(H[k + 1], expected, _sup(expected) + _sup(ex["V0"])):
                kind = "first-visit" if first else "every-visit"
                raise TheoremViolation(
                    f"after episode {k} (states {states.tolist()}, returns {fmt(G)}) {what} holds "
                    f"V = {fmt(H[k + 1])}, but the averages of the {kind} returns are {fmt(expected)}"
                )


@st.composite
def _ladder_first_visit(draw: Any) -> dict[str, Any]:
    ex = draw(_ladder())
    ex["first_visit"] = draw(st.booleans())
    return ex


@theorem(
    id="mc-converges",
    title="First-visit and every-visit Monte Carlo converge to the true values",
    statement=r"""
On the small random ladders of `td0-converges`, first-visit and every-visit Monte Carlo
prediction with $\alpha = 1/N(s)$ end, with probability at least $1 - 10^{-9}$, within
$B(s)$ of $V^\pi$ at every visited state, where $B$ (`mc_error_bound`) follows from writing
$\sum_t (G_t - V^\pi(s))$ over the averaged visits as the martingale
$\sum_u c_u \delta_u$ of the TD errors $\delta_u = R_{u+1} + \gamma V^\pi(S_{u+1}) - V^\pi(S_u)$
of $V^\pi$ with predictable weights $c_u = \sum_{t \le u} \gamma^{u-t}$, and from the
self-normalized martingale bound; $B = O\big(\sqrt{\log n / n}\big)$ after $n$ averaged returns.
$V^\pi$ is the direct solve of $(I - \gamma P_\pi) V = r_\pi$. The check runs 300 episodes of
one of the two, drawn with the example.
""",
    source=f"{SB}, section 5.1; Singh and Sutton (1996) (every-visit MC is consistent); "
    "Abbasi-Yadkori, Pal and Szepesvari (2011), Theorem 1",
    uses=("mc_prediction",),
    strategy=_ladder_first_visit(),
    chapter="td-prediction",
)
def check_mc_converges(ex: dict[str, Any], impl: Any) -> None:
    env = _ladder_env(ex)
    S, n, pi, first = (
        env.P.shape[0],
        CONVERGENCE_EPISODES,
        ex["policy"],
        ex["first_visit"],
    )
    what = f"mc_prediction(..., first_visit={first})"
    res = call(
        impl,
        "mc_prediction",
        env,
        pi.copy(),
        n,
        np.random.default_rng(ex["seed"]),
        first_visit=first,
        alpha=ref.inverse_schedule(),
        gamma=ex["gamma"],
        V0=ex["V0"].copy(),
    )
    V = vector(_field(res, "V", what), S, f"{what}.V")
    V_pi = _policy_values(env, pi, ex["gamma"])
    B = mc_error_bound(env, pi, _ladder_episodes(ex, res, n, what), first)
    err = np.abs(V - V_pi)
    bad = np.flatnonzero(np.isfinite(B) & (err > B + 1e-9))
    if bad.size:
        s = int(bad[0])
        raise TheoremViolation(
            f"after {n} episodes {what} holds V = {fmt(V)}: |V({s}) - V^pi({s})| = {err[s]:.4g} "
            f"exceeds the bound {B[s]:.4g} (V^pi = {fmt(V_pi)}; false-failure probability <= {DELTA})"
        )


def _lambda_return_step(
    V: np.ndarray,
    states: np.ndarray,
    rewards: np.ndarray,
    gamma: float,
    lambda_: float,
    alpha: float,
    sequential: bool = False,
) -> np.ndarray:
    """V + alpha sum_t 1{S_t = s} (G^lambda_t - V(S_t)), the lambda-returns
    G^lambda_t = R_{t+1} + gamma [(1 - lambda) V(S_{t+1}) + lambda G^lambda_{t+1}] computed
    from V (the values at the start of the episode), with gamma_T = 0 on the last step; with
    ``sequential``, the updates V(S_t) <- V(S_t) + alpha (G^lambda_t - V(S_t)) one after the
    other, t = 0, 1, ..., each with the current V(S_t) (the same G^lambda_t)."""
    T = rewards.size
    G = np.zeros(T)
    for t in range(T - 1, -1, -1):
        if t == T - 1:
            G[t] = rewards[t]
        else:
            G[t] = rewards[t] + gamma * (
                (1.0 - lambda_) * V[states[t + 1]] + lambda_ * G[t + 1]
            )
    out = V.copy()
    if sequential:
        for t in range(T):
            out[states[t]] += alpha * (G[t] - out[states[t]])
    else:
        np.add.at(out, states[:-1], alpha * (G - V[states[:-1]]))
    return out


@st.composite
def _ladder_lambda(draw: Any) -> dict[str, Any]:
    ex = draw(_ladder(gamma=st.floats(0.0, 1.0)))
    ex["lambda_"] = draw(st.floats(0.0, 1.0))
    ex["alpha"] = draw(st.floats(0.01, 0.3))
    ex["n_episodes"] = draw(st.integers(1, 10))
    return ex


def _check_lambda_return_updates(
    ex: dict[str, Any], impl: Any, name: str, options: dict[str, Any]
) -> None:
    """Run the loop ``name`` on the example's ladder and compare every episode's change of V
    with the offline lambda-return update computed from the result's own values before it."""
    env = _ladder_env(ex)
    S, n, g, lam, alpha = (
        env.P.shape[0],
        ex["n_episodes"],
        ex["gamma"],
        ex["lambda_"],
        ex["alpha"],
    )
    what = f"{name}(..., {', '.join(f'{k}={v!r}' for k, v in options.items())})"
    res = call(
        impl,
        name,
        env,
        ex["policy"].copy(),
        lam,
        n,
        np.random.default_rng(ex["seed"]),
        alpha=alpha,
        gamma=g,
        V0=ex["V0"].copy(),
        **options,
    )
    H = _history(res, n, S, what, ex["V0"])
    sequential = bool(options.get("sequential", False))
    for k, (states, rewards) in enumerate(_ladder_episodes(ex, res, n, what)):
        expected = _lambda_return_step(H[k], states, rewards, g, lam, alpha, sequential)
        if not _close(
            H[k + 1], expected, (1.0 + alpha * rewards.size) * (_sup(H[k]) + 1.0)
        ):
            raise TheoremViolation(
                f"in episode {k} (states {states.tolist()}) {what} moves V from {fmt(H[k])} to "
                f"{fmt(H[k + 1])}, but the offline lambda-return update{'s' if sequential else ''} "
                f"give{'' if sequential else 's'} {fmt(expected)}"
            )


@theorem(
    id="offline-td-lambda-loop",
    title="Offline TD(lambda) with accumulating traces makes the updates of the offline lambda-return "
    "algorithm",
    statement=r"""
Run over whole episodes, offline TD($\lambda$) with accumulating traces (`td_lambda_prediction`
with `online=False`: $e \leftarrow \gamma\lambda e + \mathbb 1\{S_t = \cdot\}$,
$\Delta \mathrel{+}= \alpha \delta_t e$ with $V$ held fixed, $V \leftarrow V + \Delta$ at the end
of the episode) changes $V$, in every episode, by the update of the offline $\lambda$-return
algorithm,
$\Delta(s) = \alpha \sum_t \mathbb 1\{S_t = s\}\big(G^\lambda_t - V(S_t)\big)$, with the
$\lambda$-returns
$G^\lambda_t = R_{t+1} + \gamma_{t+1}\big[(1-\lambda) V(S_{t+1}) + \lambda G^\lambda_{t+1}\big]$
of the values $V$ at the start of the episode ($\gamma_T = 0$ at its end). The check reads
each episode off the result (a ladder, whose top state loops, so states recur) and computes
$V + \Delta$ from the result's own values before the episode.
""",
    source=f"{SB}, sections 12.1-12.2 and 12.4; Sutton & Barto (1998), section 7.4, equation (7.13)",
    uses=("td_lambda_prediction",),
    strategy=_ladder_lambda(),
    chapter="td-prediction",
)
def check_offline_td_lambda_loop(ex: dict[str, Any], impl: Any) -> None:
    _check_lambda_return_updates(
        ex, impl, "td_lambda_prediction", {"trace": "accumulating", "online": False}
    )


@st.composite
def _ladder_online(draw: Any) -> dict[str, Any]:
    ex = draw(_ladder_lambda())
    ex["trace"] = draw(st.sampled_from(["accumulating", "replacing"]))
    return ex


@theorem(
    id="online-td-lambda-loop",
    title="Online TD(lambda) updates V at every step with the TD error of the current values",
    statement=r"""
Online TD($\lambda$) (`td_lambda_prediction` with `online=True`) makes, at every step $t$ of
every episode, the update $e \leftarrow \gamma\lambda e + \mathbb 1\{S_t = \cdot\}$ (accumulating
traces; replacing traces set $e(S_t) = 1$ instead of adding 1),
$\delta_t = R_{t+1} + \gamma_{t+1} V(S_{t+1}) - V(S_t)$ with the values $V$ *as updated so far*
($\gamma_T = 0$ at the episode's end), and $V \leftarrow V + \alpha\,\delta_t e$, the trace
starting at 0 in each episode. The check reads each episode off the result (a ladder, whose
top state loops, so states recur and a trace matters) and replays these updates from the
result's own values before the episode.
""",
    source=f"{SB}, section 12.2 (semi-gradient TD(lambda), the box) and section 12.3 (replacing traces)",
    uses=("td_lambda_prediction",),
    strategy=_ladder_online(),
    chapter="td-prediction",
)
def check_online_td_lambda_loop(ex: dict[str, Any], impl: Any) -> None:
    env = _ladder_env(ex)
    S, n, g, lam, alpha = (
        env.P.shape[0], ex["n_episodes"], ex["gamma"], ex["lambda_"], ex["alpha"],
    )  # fmt: skip
    what = f"td_lambda_prediction(..., trace={ex['trace']!r}, online=True)"
    res = call(
        impl, "td_lambda_prediction", env, ex["policy"].copy(), lam, n,
        np.random.default_rng(ex["seed"]), alpha=alpha, gamma=g, V0=ex["V0"].copy(),
        trace=ex["trace"], online=True,
    )  # fmt: skip
    H = _history(res, n, S, what, ex["V0"])
    for k, (states, rewards) in enumerate(_ladder_episodes(ex, res, n, what)):
        V, e, T = H[k].copy(), np.zeros(S), rewards.size
        for t in range(T):
            e *= g * lam
            e[states[t]] = 1.0 if ex["trace"] == "replacing" else e[states[t]] + 1.0
            boot = 0.0 if t == T - 1 else g * V[states[t + 1]]
            V += alpha * (rewards[t] + boot - V[states[t]]) * e
        scale = (1.0 + alpha * T / (1.0 - g * lam + 1e-12)) * (_sup(H[k]) + 1.0)
        if not _close(H[k + 1], V, scale):
            raise TheoremViolation(
                f"in episode {k} (states {states.tolist()}) {what} moves V from {fmt(H[k])} to "
                f"{fmt(H[k + 1])}, but the online TD(lambda) updates give {fmt(V)}"
            )


@theorem(
    id="lambda-return-loop",
    title="The offline lambda-return algorithm makes the forward view's updates, summed or one by one",
    statement=r"""
Run over whole episodes, the offline $\lambda$-return algorithm in its summed form
(`lambda_return_prediction` with `sequential=False`) holds $V$ fixed during an episode and
then changes it, in every episode, by
$\Delta(s) = \alpha \sum_t \mathbb 1\{S_t = s\}\big(G^\lambda_t - V(S_t)\big)$, with the
$\lambda$-returns
$G^\lambda_t = R_{t+1} + \gamma_{t+1}\big[(1-\lambda) V(S_{t+1}) + \lambda G^\lambda_{t+1}\big]$
of the values $V$ at the start of the episode ($\gamma_T = 0$ at its end): the update that
offline TD($\lambda$) with accumulating traces makes (`offline-td-lambda-loop`). In its
sequential form (`sequential=True`) it makes, at the end of every episode, the updates
$V(S_t) \leftarrow V(S_t) + \alpha\big(G^\lambda_t - V(S_t)\big)$ for $t = 0, 1, \dots$ in
this order, each with the current $V(S_t)$ and the same $\lambda$-returns. The check reads
each episode off the result (a ladder, whose top state loops, so states recur) and computes
both updates from the result's own values before the episode.
""",
    source=f"Sutton & Barto (1998), section 7.4, equation (7.13); {SB}, sections 12.1 and 12.4",
    uses=("lambda_return_prediction",),
    strategy=_ladder_lambda(),
    chapter="td-prediction",
)
def check_lambda_return_loop(ex: dict[str, Any], impl: Any) -> None:
    for sequential in (False, True):
        _check_lambda_return_updates(
            ex, impl, "lambda_return_prediction", {"sequential": sequential}
        )


@theorem(
    id="td-one-is-monte-carlo",
    title="Offline TD(1) is every-visit Monte Carlo with accumulating traces, first-visit with replacing "
    "traces",
    statement=r"""
With $\lambda = 1$ and $V$ held fixed over an episode, TD with accumulating traces changes
$V(s)$ by $\alpha \sum_{t:\, S_t = s} (G_t - V(s))$, the every-visit Monte Carlo increment,
for every $\gamma$; with replacing traces ($e(S_t) \leftarrow 1$) and $\gamma = 1$ it changes
$V(s)$ by $\alpha (G_{t_1} - V(s))$, $t_1$ the first visit to $s$: the first-visit Monte Carlo
increment. (Between two visits $t_j < t_{j+1}$ a replacing trace telescopes the TD errors to
$R_{t_j+1} + \dots + R_{t_{j+1}} + V(s) - V(s)$, so the segments add up to $G_{t_1} - V(s)$.)
The check reads each episode off the result of `td_lambda_prediction` (`online=False`) on a
ladder whose top state loops, so a state recurs within an episode.
""",
    source="Singh and Sutton (1996), Theorems 4 and 5 (accumulate-trace TD(1) is every-visit MC, "
    f"replace-trace TD(1) is first-visit MC); {SB}, section 12.3",
    uses=("td_lambda_prediction",),
    strategy=_ladder_lambda(),
    chapter="td-prediction",
)
def check_td_one_is_monte_carlo(ex: dict[str, Any], impl: Any) -> None:
    S, n, alpha = ex["V0"].size, ex["n_episodes"], ex["alpha"]
    for j, (trace, g) in enumerate((("accumulating", ex["gamma"]), ("replacing", 1.0))):
        what = f"td_lambda_prediction(..., lambda_=1, trace={trace!r}, online=False, gamma={g})"
        res = call(
            impl,
            "td_lambda_prediction",
            _ladder_env(ex, g),
            ex["policy"].copy(),
            1.0,
            n,
            np.random.default_rng([ex["seed"], j]),
            trace=trace,
            online=False,
            alpha=alpha,
            gamma=g,
            V0=ex["V0"].copy(),
        )
        H = _history(res, n, S, what, ex["V0"])
        for k, (states, rewards) in enumerate(_ladder_episodes(ex, res, n, what)):
            G, visited = _returns(rewards, g), states[:-1]
            if trace == "replacing":
                first = np.array(
                    [np.flatnonzero(visited == s)[0] for s in np.unique(visited)]
                )
                G, visited = G[first], visited[first]
            expected = H[k].copy()
            np.add.at(expected, visited, alpha * (G - H[k][visited]))
            if not _close(
                H[k + 1], expected, (1.0 + alpha * rewards.size) * (_sup(H[k]) + 1.0)
            ):
                kind = "every-visit" if trace == "accumulating" else "first-visit"
                raise TheoremViolation(
                    f"in episode {k} (states {states.tolist()}) {what} moves V from {fmt(H[k])} to "
                    f"{fmt(H[k + 1])}, but the {kind} Monte Carlo increment gives {fmt(expected)}"
                )


@st.composite
def _ladder_n_step(draw: Any) -> dict[str, Any]:
    ex = draw(_ladder(gamma=st.floats(0.0, 1.0)))
    ex["n"] = draw(st.integers(1, 5))
    ex["alpha"] = draw(st.floats(0.01, 1.0))
    ex["n_episodes"] = draw(st.integers(1, 8))
    return ex


def _n_step_return(rewards: Any, gamma: float, tau: int, n: int, boot: float) -> float:
    """G_{tau:tau+n} = R_{tau+1} + ... + gamma^{h-1} R_{tau+h} (+ gamma^n ``boot`` if the window
    of h = min(n, T - tau) rewards ends before the episode does), by the sum written out."""
    T = len(rewards)
    h = min(n, T - tau)
    G = sum(gamma**i * rewards[tau + i] for i in range(h))
    return float(G + (gamma**n * boot if tau + n < T else 0.0))


@theorem(
    id="n-step-td-loop",
    title="n-step TD updates each visited state once, with its n-step return from the current values",
    statement=r"""
In every episode $S_0, R_1, \dots, S_T$, `n_step_td_prediction` with a constant step size
makes, for $\tau = 0, 1, \dots, T - 1$ in this order, the update
$V(S_\tau) \leftarrow V(S_\tau) + \alpha\,\big(G_{\tau:\tau+n} - V(S_\tau)\big)$ with
$G_{\tau:\tau+n} = \sum_{i=0}^{h-1} \gamma^i R_{\tau+i+1} + \gamma^n V(S_{\tau+n})$ (the
last term only if $\tau + n < T$), $h = \min(n, T - \tau)$, and $V$ the values as updated so
far: the update of $S_\tau$ is made once $R_{\tau+n}$ and $S_{\tau+n}$ are seen, after those
of $S_0, \dots, S_{\tau-1}$, and the last $\min(n, T)$ states of the episode are updated
with the returns that remain, which never bootstrap from the terminal state. $n = 1$ is
TD(0); $n \ge T$ is every-visit Monte Carlo with a constant step size. The check reads each
episode off the result (a ladder, whose top state loops, so states recur) and replays the
updates from the result's own values before the episode.
""",
    source=f'{SB}, section 7.1, equations (7.1)-(7.2) and the box "n-step TD for estimating V"',
    uses=("n_step_td_prediction",),
    strategy=_ladder_n_step(),
    chapter="td-prediction",
)
def check_n_step_td_loop(ex: dict[str, Any], impl: Any) -> None:
    env = _ladder_env(ex)
    S, n_ep, g, n, alpha = (
        env.P.shape[0], ex["n_episodes"], ex["gamma"], ex["n"], ex["alpha"],
    )  # fmt: skip
    what = f"n_step_td_prediction(..., n={n})"
    res = call(
        impl, "n_step_td_prediction", env, ex["policy"].copy(), n, n_ep,
        np.random.default_rng(ex["seed"]), alpha=alpha, gamma=g, V0=ex["V0"].copy(),
    )  # fmt: skip
    H = _history(res, n_ep, S, what, ex["V0"])
    for k, (states, rewards) in enumerate(_ladder_episodes(ex, res, n_ep, what)):
        V, T = H[k].copy(), rewards.size
        for tau in range(T):
            boot = V[states[tau + n]] if tau + n < T else 0.0
            G = _n_step_return(rewards.tolist(), g, tau, n, boot)
            V[states[tau]] += alpha * (G - V[states[tau]])
        if not _close(H[k + 1], V, (1.0 + T) * (_sup(H[k]) + 1.0)):
            raise TheoremViolation(
                f"in episode {k} (states {states.tolist()}) {what} moves V from {fmt(H[k])} to "
                f"{fmt(H[k + 1])}, but the n-step TD updates give {fmt(V)}"
            )


# ---------------------------------------------------------------------------- chains (control)
@st.composite
def _chain(draw: Any) -> dict[str, Any]:
    """A random chain: K = 1..3 steps at the states ``labels[0..K-1]`` and m = 1..2 terminal
    states ``labels[K:]`` (random indices). Episodes start on step 0; from step i, action a
    ends the episode with probability ``stop[i, a]`` (1 on the last step), in terminal state
    j with probability ``split[i, a, j]``, and else moves to step i + 1. The reward of each
    outcome o (0 = move on, 1 + j = end in terminal j) is ``eighths[i, a, o] / 8`` plus a tag
    below 1/8 that names (i, a, o), so an episode's length, first action and reward sum tell
    every transition it made. Also gamma, initial values ``Q0`` (at least 1 in magnitude at
    the terminal states, where no correct loop reads them), an exploration rate and a seed."""
    K = draw(st.integers(1, 3))
    A = draw(st.integers(1, 3))
    m = draw(st.integers(1, 2))
    S = K + m
    stop = draw(hnp.arrays(np.float64, (K, A), elements=st.floats(0.0, 1.0, width=32)))
    stop[K - 1] = 1.0
    labels = np.array(draw(st.permutations(range(S))), dtype=np.int64)
    Q0 = draw(hnp.arrays(np.float64, (S, A), elements=st.floats(-1.0, 1.0, width=32)))
    signs = draw(hnp.arrays(np.float64, (m, A), elements=st.sampled_from([-1.0, 1.0])))
    Q0[labels[K:]] = signs * draw(
        hnp.arrays(np.float64, (m, A), elements=st.floats(1.0, 10.0, width=32))
    )
    return {
        "stop": stop,
        "split": draw(sts.dirichlet_rows(K, A, m)),
        "eighths": draw(
            hnp.arrays(np.int64, (K, A, m + 1), elements=st.integers(-8, 8))
        ),
        "labels": labels,
        "gamma": draw(st.floats(0.0, 0.9)),
        "Q0": Q0,
        "epsilon": draw(st.floats(0.5, 1.0)),
        "seed": draw(st.integers(0, 2**32 - 1)),
    }


def _chain_rewards(ex: dict[str, Any]) -> np.ndarray:
    """R[i, a, o]: eighths[i, a, o] / 8 plus the tag d b^i 2^-13 with the digit d = a (m + 1) + o
    in base b = A (m + 1); the tags of an episode sum to less than b^3 2^-13 <= 729 / 8192 < 1/8."""
    K, A, m1 = ex["eighths"].shape
    digit = np.arange(A)[:, None] * m1 + np.arange(m1)[None, :]
    tags = digit[None, :, :] * float(A * m1) ** np.arange(K)[:, None, None] * TAG
    return ex["eighths"] / 8.0 + tags


def _chain_env(ex: dict[str, Any]) -> TabularEnv:
    stop, split, labels = ex["stop"], ex["split"], ex["labels"]
    K, A = stop.shape
    m = split.shape[2]
    S = K + m
    rew = _chain_rewards(ex)
    P, R = np.zeros((S, A, S)), np.zeros((S, A, S))
    for i in range(K):
        s = int(labels[i])
        if i < K - 1:
            P[s, :, labels[i + 1]] = 1.0 - stop[i]
            R[s, :, labels[i + 1]] = rew[i, :, 0]
        for j in range(m):
            P[s, :, labels[K + j]] += stop[i] * split[i, :, j]
            R[s, :, labels[K + j]] = rew[i, :, 1 + j]
    terminal = np.zeros(S, dtype=bool)
    terminal[labels[K:]] = True
    for t in labels[K:]:
        P[t, :, t] = 1.0
    initial = np.zeros(S)
    initial[labels[0]] = 1.0
    return TabularEnv(P, R, initial, terminal, ex["gamma"])


def _chain_transitions(
    ex: dict[str, Any], env: TabularEnv, res: Any, n: int, what: str
) -> list[Transition]:
    """The transitions (s, a, r, s', terminated) of the episodes ``res`` reports, read off
    their lengths, first actions and reward sums."""
    lengths = _lengths(res, n, what)
    returns = vector(_field(res, "episode_returns", what), n, f"{what}.episode_returns")
    firsts = vector(_field(res, "initial_actions", what), n, f"{what}.initial_actions")
    K, A, m1 = ex["eighths"].shape
    labels, base, rew = ex["labels"], A * m1, _chain_rewards(ex)
    out: list[Transition] = []
    for k, (T, G) in enumerate(zip(lengths, returns, strict=True)):
        units = float(G) / TAG
        q = int(np.round(units)) if abs(units) < 2.0**50 else 0
        tag = q % _TAGS_PER_EIGHTH
        problem = ""
        if T > K or abs(units - q) > 1e-6:
            problem = "it is not a sum of rewards of this MDP"
        elif tag >= base**T:
            problem = "its tag names more steps than it lasted"
        steps, coarse = [], 0
        for i in range(0 if problem else T):
            a, o = divmod(tag // base**i % base, m1)
            s = int(labels[i])
            s_next = int(labels[i + 1] if o == 0 else labels[K + o - 1])
            if (o == 0) != (i < T - 1) or env.P[s, a, s_next] <= 0:
                problem = f"its tag names step {i}, action {a}, outcome {o}, which cannot happen there"
                break
            steps.append((s, int(a), float(rew[i, a, o]), s_next, o > 0))
            coarse += int(ex["eighths"][i, a, o])
        if not problem and (q - tag) // _TAGS_PER_EIGHTH != coarse:
            problem = "its coarse part is not the sum of the rewards its tag names"
        if not problem and steps[0][1] != firsts[k]:
            problem = f"its first action is {steps[0][1]}, not initial_actions[{k}] = {firsts[k]:g}"
        if problem:
            raise TheoremViolation(
                f"{what} reports an episode {k} of {T} steps with the reward sum {G!r}, but {problem} "
                "(the rewards are tagged so that their sum names the episode)"
            )
        out.extend(steps)
    return out


def _check_control_bound(
    name: str,
    Q: np.ndarray,
    Q_star: np.ndarray,
    B: np.ndarray,
    terminal: np.ndarray,
    n: int,
) -> None:
    err = np.where(terminal[:, None], 0.0, np.abs(Q - Q_star))
    bad = np.argwhere(err > B + 1e-9)
    if bad.size:
        s, a = (int(i) for i in bad[0])
        raise TheoremViolation(
            f"after {n} episodes {name} gives Q = {fmt(Q)}: |Q({s}, {a}) - Q*({s}, {a})| = {err[s, a]:.4g} "
            f"exceeds the bound {B[s, a]:.4g} (Q* = {fmt(Q_star)}; false-failure probability <= {DELTA})"
        )


def _check_control_converges(
    ex: dict[str, Any],
    impl: Any,
    name: str,
    n: int,
    epsilon: Any,
    error_bound: Any,
    replay: Any = None,
) -> None:
    """Run ``impl.<name>`` on a tagged chain for ``n`` episodes with step size 1/N(s, a), read
    its transitions back from the result, check that Q is ``replay(Q0, transitions, gamma)``
    (if given: the updates written out), and that |Q - Q*| <= ``error_bound(env, transitions, Q0)``."""
    env = _chain_env(ex)
    S, A = env.P.shape[:2]
    res = call(
        impl,
        name,
        env,
        n,
        np.random.default_rng(ex["seed"]),
        alpha=ref.inverse_schedule(),
        epsilon=epsilon,
        gamma=ex["gamma"],
        Q0=ex["Q0"].copy(),
    )
    Q = matrix(_field(res, "Q", f"{name}(...)"), (S, A), f"{name}(...).Q")
    transitions = _chain_transitions(ex, env, res, n, f"{name}(...)")
    if replay is not None:
        _check_replay(name, Q, replay(ex["Q0"], transitions, ex["gamma"]), transitions)
    B = error_bound(env, transitions, ex["Q0"])
    _check_control_bound(name, Q, _optimal_q(env, ex["gamma"]), B, env.terminal, n)


def _replay_one_step(
    Q0: np.ndarray, transitions: list[Transition], gamma: float, sarsa: bool
) -> np.ndarray:
    """Q after Q-learning's (or, with ``sarsa``, SARSA's) updates of the consecutive
    ``transitions``, written out, with step size 1/N(s, a): Q(s, a) += (target - Q(s, a)) / n
    at the n-th update of (s, a), target r (on the step that ends the episode), else
    r + gamma max_b Q(s', b) (SARSA: r + gamma Q(s', a') with a' the next step's action)."""
    Q, N = Q0.astype(float), np.zeros(Q0.shape)
    for i, (s, a, r, s_next, done) in enumerate(transitions):
        if done:
            target = r
        elif sarsa:
            target = r + gamma * Q[s_next, transitions[i + 1][1]]
        else:
            target = r + gamma * float(Q[s_next].max())
        N[s, a] += 1.0
        Q[s, a] += (target - Q[s, a]) / N[s, a]
    return Q


def _check_replay(
    name: str, Q: np.ndarray, want: np.ndarray, transitions: list[Transition]
) -> None:
    # each update is a convex combination of values bounded by the rewards and Q0, so the
    # rounding errors stay below 1e-9 (1 + the number of updates) times that scale
    if not _close(Q, want, (1.0 + len(transitions)) * (_sup(want) + 1.0)):
        raise TheoremViolation(
            f"after the transitions {transitions[-6:]} (the last of {len(transitions)}) {name} "
            f"gives Q = {fmt(Q)}, but its updates with step size 1/N(s, a), written out, give "
            f"{fmt(want)}"
        )


@theorem(
    id="q-learning-converges",
    title="Q-learning with Robbins-Monro step sizes converges to the optimal action values",
    statement=r"""
On small random episodic MDPs (chains of 1-3 states with random rewards and one or two
terminal states), Q-learning run from arbitrary $Q_0$ (arbitrary at the terminal states too:
they enter no target, since $\gamma_t = 0$ on the step that ends the episode) with step sizes
$\alpha = 1/N(s, a)$ and an $\varepsilon$-greedy behaviour policy ($\varepsilon \ge 0.5$)
ends, with probability at least $1 - 10^{-9}$, within the error bound $B(s, a)$ of
`q_learning_error_bound` of $Q^*$: $|Q(s, a) - Q^*(s, a)| \le B(s, a)$, where
$B(s, a) = O\big(\sqrt{\log N(s,a) / N(s,a)}\big)$ once every action has been tried, so
$Q \to Q^*$. $Q^*$ is value iteration, written out in the check; $B$ is computed from the
transitions the run made, which its result names (the rewards are tagged so that each
episode's reward sum identifies its actions and outcomes). The check runs 300 episodes, and
first replays their transitions with the update
$Q(S, A) \leftarrow Q(S, A) + \frac{1}{N(S, A)}\big(R + \gamma_t \max_a Q(S', a) - Q(S, A)\big)$
written out: the result must be exactly that $Q$.
""",
    source=f"{SB}, section 6.5; Watkins and Dayan (1992); Jaakkola, Jordan and Singh (1994); {NOTES}",
    uses=("q_learning",),
    strategy=_chain(),
    chapter="td-control",
)
def check_q_learning_converges(ex: dict[str, Any], impl: Any) -> None:
    _check_control_converges(
        ex,
        impl,
        "q_learning",
        CONVERGENCE_EPISODES,
        ex["epsilon"],
        q_learning_error_bound,
        lambda Q0, steps, g: _replay_one_step(Q0, steps, g, sarsa=False),
    )


@st.composite
def _chain_glie(draw: Any) -> dict[str, Any]:
    ex = draw(_chain())
    del ex["epsilon"]
    ex["epsilon_scale"] = draw(st.floats(1.0, 50.0, width=32))
    ex["epsilon_offset"] = draw(st.floats(1.0, 50.0, width=32))
    return ex


@theorem(
    id="sarsa-converges",
    title="SARSA with GLIE exploration and Robbins-Monro step sizes converges to the optimal action values",
    statement=r"""
On the small random chains of `q-learning-converges`, SARSA run from arbitrary $Q_0$ with
step sizes $\alpha = 1/N(s, a)$ and the GLIE exploration
$\varepsilon_k = \min(1, c / (k + k_0))$ in episode $k$ (`inverse_schedule(c, k_0)`: every
action is tried infinitely often, and the behaviour becomes greedy in the limit) ends, with
probability at least $1 - 10^{-9}$, within $B(s, a)$ (`sarsa_error_bound`) of $Q^*$: the
recursion of Q-learning's bound with the bootstrap error of $Q(S', A')$ bounded by
$B(S', A')$ plus the gap $V^*(S') - Q^*(S', A')$ of the action $A'$ taken, whose average
tends to $0$ under GLIE, so $Q \to Q^*$. The check runs 300 episodes, and first replays
their transitions with the update
$Q(S, A) \leftarrow Q(S, A) + \frac{1}{N(S, A)}\big(R + \gamma_t Q(S', A') - Q(S, A)\big)$,
$A'$ the action taken next, written out: the result must be exactly that $Q$.
""",
    source=f"{SB}, section 6.4, equation (6.7); Singh, Jaakkola, Littman and Szepesvari (2000), Theorem 1",
    uses=("sarsa",),
    strategy=_chain_glie(),
    chapter="td-control",
)
def check_sarsa_converges(ex: dict[str, Any], impl: Any) -> None:
    epsilon = ref.inverse_schedule(ex["epsilon_scale"], ex["epsilon_offset"])  # GLIE
    _check_control_converges(
        ex,
        impl,
        "sarsa",
        CONVERGENCE_EPISODES,
        epsilon,
        sarsa_error_bound,
        lambda Q0, steps, g: _replay_one_step(Q0, steps, g, sarsa=True),
    )


@st.composite
def _chain_n_step(draw: Any) -> dict[str, Any]:
    ex = draw(_chain())
    ex["n"] = draw(st.integers(1, 4))
    ex["alpha"] = draw(st.floats(0.01, 1.0))
    ex["n_episodes"] = draw(st.integers(1, 12))
    return ex


@theorem(
    id="n-step-sarsa-loop",
    title="n-step SARSA updates each pair once, with its n-step return from the current action values",
    statement=r"""
In every episode $S_0, A_0, R_1, S_1, A_1, \dots, S_T$, `n_step_sarsa` with a constant step
size makes, for $\tau = 0, 1, \dots, T - 1$ in this order, the update
$Q(S_\tau, A_\tau) \leftarrow Q(S_\tau, A_\tau) + \alpha\,\big(G_{\tau:\tau+n} - Q(S_\tau, A_\tau)\big)$
with
$G_{\tau:\tau+n} = \sum_{i=0}^{h-1} \gamma^i R_{\tau+i+1} + \gamma^n Q(S_{\tau+n}, A_{\tau+n})$
(the last term only if $\tau + n < T$), $h = \min(n, T - \tau)$, $A_{\tau+n}$ the action the
run takes there, and $Q$ the values as updated so far; the last pairs of the episode use the
returns that remain and never bootstrap from the terminal state. $n = 1$ is SARSA. The check
replays, on the tagged chains of `q-learning-converges`, the transitions the run made (its
rewards are tagged so that each episode's reward sum names them) and compares the final $Q$.
""",
    source=f'{SB}, section 7.2, equations (7.4)-(7.5) and the box "n-step Sarsa"',
    uses=("n_step_sarsa",),
    strategy=_chain_n_step(),
    chapter="td-control",
)
def check_n_step_sarsa_loop(ex: dict[str, Any], impl: Any) -> None:
    env = _chain_env(ex)
    S, A = env.P.shape[:2]
    n_ep, g, n, alpha = ex["n_episodes"], ex["gamma"], ex["n"], ex["alpha"]
    what = f"n_step_sarsa(..., n={n})"
    res = call(
        impl, "n_step_sarsa", env, n, n_ep, np.random.default_rng(ex["seed"]),
        alpha=alpha, epsilon=ex["epsilon"], gamma=g, Q0=ex["Q0"].copy(),
    )  # fmt: skip
    steps = _chain_transitions(ex, env, res, n_ep, what)
    lengths = _lengths(res, n_ep, what)
    Q, t0 = ex["Q0"].copy(), 0
    for T in lengths:
        episode = steps[t0 : t0 + int(T)]
        t0 += int(T)
        rewards = [r for _, _, r, _, _ in episode]
        for tau in range(len(episode)):
            if tau + n < len(episode):
                s_n, a_n = episode[tau + n][:2]
                boot = Q[s_n, a_n]
            else:
                boot = 0.0
            G = _n_step_return(rewards, g, tau, n, boot)
            s, a = episode[tau][:2]
            Q[s, a] += alpha * (G - Q[s, a])
    got = matrix(_field(res, "Q", what), (S, A), f"{what}.Q")
    if not _close(got, Q, (1.0 + t0) * (_sup(ex["Q0"]) + 1.0)):
        raise TheoremViolation(
            f"after the transitions {steps[-6:]} (the last of {t0}) {what} gives Q = {fmt(got)}, "
            f"but the n-step SARSA updates give {fmt(Q)}"
        )


@st.composite
def _chain_constant(draw: Any) -> dict[str, Any]:
    ex = draw(_chain())
    ex["epsilon"] = draw(st.floats(0.0, 1.0))
    ex["alpha"] = draw(st.floats(0.01, 1.0))
    ex["n_episodes"] = draw(st.integers(1, 12))
    return ex


@theorem(
    id="expected-sarsa-loop",
    title="Expected SARSA bootstraps from the mean of its own epsilon-greedy policy",
    statement=r"""
At every step $(S, A, R, S')$, `expected_sarsa` with constant $\alpha$ and $\varepsilon$ makes
$Q(S, A) \leftarrow Q(S, A) + \alpha\,\big(R + \gamma_t \sum_{a'} \pi(a' \mid S') Q(S', a') - Q(S, A)\big)$
with $\pi$ the $\varepsilon$-greedy policy of the current $Q$ (each of the $m$ maximizers
$(1 - \varepsilon)/m + \varepsilon/k$, every other action $\varepsilon/k$) and $\gamma_t = 0$ on
the step that ends the episode. At $\varepsilon = 0$ it is Q-learning with ties split evenly,
and at $\varepsilon = 1$ it bootstraps from the plain average of $Q(S', \cdot)$. The check
replays, on the tagged chains of `q-learning-converges`, the transitions the run made and
compares the final $Q$.
""",
    source=f"{SB}, section 6.6, equation (6.9); van Seijen, van Hasselt, Whiteson and Wiering (2009)",
    uses=("expected_sarsa",),
    strategy=_chain_constant(),
    chapter="td-control",
)
def check_expected_sarsa_loop(ex: dict[str, Any], impl: Any) -> None:
    env = _chain_env(ex)
    S, A = env.P.shape[:2]
    n_ep, g, eps, alpha = ex["n_episodes"], ex["gamma"], ex["epsilon"], ex["alpha"]
    what = f"expected_sarsa(..., epsilon={eps!r})"
    res = call(
        impl, "expected_sarsa", env, n_ep, np.random.default_rng(ex["seed"]),
        alpha=alpha, epsilon=eps, gamma=g, Q0=ex["Q0"].copy(),
    )  # fmt: skip
    steps = _chain_transitions(ex, env, res, n_ep, what)
    Q = ex["Q0"].copy()
    for s, a, r, s_next, terminated in steps:
        q = Q[s_next]
        best = q == q.max()
        pi = (1.0 - eps) * best / best.sum() + eps / A
        boot = 0.0 if terminated else g * float(pi @ q)
        Q[s, a] += alpha * (r + boot - Q[s, a])
    got = matrix(_field(res, "Q", what), (S, A), f"{what}.Q")
    if not _close(got, Q, (1.0 + len(steps)) * (_sup(ex["Q0"]) + 1.0)):
        raise TheoremViolation(
            f"after the transitions {steps[-6:]} (the last of {len(steps)}) {what} gives "
            f"Q = {fmt(got)}, but the Expected SARSA updates give {fmt(Q)}"
        )


# ---------------------------------------------------------------------------- maximization bias
#: Samples of the sampling checks.
MAX_SAMPLES = 100_000
REPLICATIONS = 20_000


@theorem(
    id="max-of-two-normals",
    title="The expected maximum of two standard normals",
    statement=r"""
For independent $X_1, X_2 \sim \mathcal N(0, 1)$,
$\mathbb E[\max(X_1, X_2)] = \dfrac{1}{\sqrt\pi} \approx 0.5642$ (derived by sympy, from the
density $2\varphi(x)\Phi(x)$ of the maximum and from $\max(x, y) = \frac{x+y}{2} + \frac{|x-y|}{2}$),
although $\max(\mathbb E X_1, \mathbb E X_2) = 0$: the smallest case of the maximization bias.
The average of the single estimator $\max_a \hat Q(a)$ over $10^5$ sampled pairs is within
$\sqrt{2 \ln(2/\delta) / 10^5}$ of $1/\sqrt\pi$, except with probability $\delta = 10^{-9}$.
""",
    source=f"{SB}, section 6.7 (maximization bias); Gaussian concentration of Lipschitz functions "
    "(Tsirelson, Ibragimov and Sudakov 1976)",
    uses=("max_estimate",),
    strategy=st.fixed_dictionaries({"seed": st.integers(0, 2**32 - 1)}),
    chapter="double-q",
)
def check_max_of_two_normals(ex: dict[str, Any], impl: Any) -> None:
    by_density, by_difference, closed = symbolic_learning.max_of_two_normals()
    for derived in (by_density, by_difference):
        if sympy.simplify(derived - closed) != 0:
            raise TheoremViolation(
                f"sympy derives E[max(X1, X2)] = {derived}, not {closed}"
            )
    X = np.random.default_rng(ex["seed"]).standard_normal((MAX_SAMPLES, 2))
    m = vector(call(impl, "max_estimate", X.copy()), MAX_SAMPLES, "max_estimate(X)")
    # The mean of the N maxima is a (1/sqrt N)-Lipschitz function of 2N standard normals, so
    # P(|mean - 1/sqrt(pi)| >= t) <= 2 exp(-N t^2 / 2).
    t = float(np.sqrt(2 * np.log(2 / DELTA) / MAX_SAMPLES))
    if abs(m.mean() - 1 / np.sqrt(np.pi)) > t:
        raise TheoremViolation(
            f"the mean of max(X1, X2) over {MAX_SAMPLES} pairs is {m.mean():.5f}, not 1/sqrt(pi) +- {t:.4f}"
        )


@st.composite
def _action_means(draw: Any) -> dict[str, Any]:
    A = draw(st.integers(2, 6))
    mu = draw(hnp.arrays(np.float64, (A,), elements=st.floats(-1.0, 1.0, width=32)))
    tie = draw(st.booleans())
    if tie:  # two actions share the largest mean
        best = int(np.argmax(mu))
        other = draw(st.integers(0, A - 2))
        mu[other if other < best else other + 1] = mu[best]
    return {
        "mu": mu,
        "tie": tie,
        "n": draw(st.integers(1, 4)),
        "seed": draw(st.integers(0, 2**32 - 1)),
    }


@theorem(
    id="maximization-bias",
    title="The single estimator of a maximum is biased upward, the double estimator is not",
    statement=r"""
Let $\hat Q(a)$ average $2n$ samples of $\mathcal N(\mu_a, 1)$, and $\hat Q_1(a), \hat Q_2(a)$
the averages of the first and the second $n$. The single estimator is biased upward,
$\mathbb E[\max_a \hat Q(a)] \ge \max_a \mu_a$, by at least $\frac{1}{\sqrt{2n\pi}}$ when two
actions share the largest mean; the double estimator is not:
$\mathbb E\big[\hat Q_2(\arg\max_a \hat Q_1(a))\big] \le \max_a \mu_a$. Checked on
$2 \times 10^4$ replications, with false-failure probability at most $2 \times 10^{-9}$.
""",
    source=f"{SB}, section 6.7; van Hasselt (2010), Lemma 1 and section 3; Smith and Winkler (2006)",
    uses=("max_estimate", "double_max_estimate"),
    strategy=_action_means(),
    chapter="double-q",
)
def check_maximization_bias(ex: dict[str, Any], impl: Any) -> None:
    mu, n, M = ex["mu"], ex["n"], REPLICATIONS
    A = mu.size
    X = mu + np.random.default_rng(ex["seed"]).standard_normal((M, 2, n, A))
    Q_all, Q1, Q2 = X.mean(axis=(1, 2)), X[:, 0].mean(axis=1), X[:, 1].mean(axis=1)
    best = float(mu.max())
    single = vector(call(impl, "max_estimate", Q_all.copy()), M, "max_estimate").mean()
    # max_a of the means is a (1/sqrt(2n))-Lipschitz function of the normals, so the average
    # over M replications is (1/sqrt(2nM))-Lipschitz: P(below its mean by t) <= exp(-t^2 nM).
    t_single = float(np.sqrt(np.log(1 / DELTA) / (n * M)))
    bias = 1 / np.sqrt(2 * n * np.pi) if ex["tie"] else 0.0
    if single < best + bias - t_single:
        raise TheoremViolation(
            f"the single estimator averages {single:.4f}, below max_a mu_a + bias = {best:.4f} + {bias:.4f} "
            f"(slack {t_single:.4f}); mu = {fmt(mu)}"
        )
    double = vector(
        call(impl, "double_max_estimate", Q1.copy(), Q2.copy()),
        M,
        "double_max_estimate",
    ).mean()
    # Given Q1, each Q2(argmax Q1) ~ N(mu_argmax, 1/n) independently: the average exceeds
    # max_a mu_a by t with probability at most exp(-t^2 n M / 2).
    t_double = float(np.sqrt(2 * np.log(1 / DELTA) / (n * M)))
    if double > best + t_double:
        raise TheoremViolation(
            f"the double estimator averages {double:.4f} > max_a mu_a = {best:.4f} (slack {t_double:.4f}); "
            f"mu = {fmt(mu)}"
        )


# ---------------------------------------------------------------------------- Double Q-learning
#: States of the maximization-bias MDP of the Double Q-learning check, laid out as
#: reference.envs.maximization_bias_mdp: 0 and 3 terminal, 1 = B, 2 = A (the start).
_HIGH, _B, _A, _LOW = 0, 1, 2, 3
#: At most this many steps are replayed under every sequence of coins (2^14 sequences).
DOUBLE_Q_STEPS = 14


@st.composite
def _bias_mdp(draw: Any) -> dict[str, Any]:
    """The maximization-bias MDP with M = 2..6 actions: from A, action 0 (left) leads to B and
    the others (right) end the episode, all with reward 0; action b of B ends it with reward
    mu_b + sigma (in state 0) or mu_b - sigma (in state 3), probability 1/2 each, where mu_b
    and sigma are ``mu`` and ``sigma`` eighths, plus a tag (2 b + o) 2^-13 that names the
    action b and the outcome o. Also a constant step size, an exploration rate, gamma, a
    number of episodes (at most 7: 14 steps), initial values Q0 (at least 1 in magnitude at
    the terminal states) and a seed."""
    M = draw(st.integers(2, 6))
    Q0 = draw(hnp.arrays(np.float64, (4, M), elements=st.floats(-1.0, 1.0, width=32)))
    signs = draw(hnp.arrays(np.float64, (2, M), elements=st.sampled_from([-1.0, 1.0])))
    Q0[[_HIGH, _LOW]] = signs * draw(
        hnp.arrays(np.float64, (2, M), elements=st.floats(1.0, 10.0, width=32))
    )
    # distinct, so that no argmax of B starts as a tie
    Q0[_B] += np.arange(M) + 1 * 2.0**-20
    return {
        "mu": draw(hnp.arrays(np.int64, (M,), elements=st.integers(-8, 8))),
        "sigma": draw(st.integers(1, 8)),
        "n_episodes": draw(st.integers(2, DOUBLE_Q_STEPS // 2)),
        "alpha": draw(st.floats(0.0625, 1.0, width=32)),
        "epsilon": draw(st.floats(0.0, 1.0, width=32)),
        "gamma": draw(st.floats(0.5, 1.0, width=32)),
        "Q0": Q0,
        "seed": draw(st.integers(0, 2**32 - 1)),
    }


def _bias_rewards(ex: dict[str, Any]) -> np.ndarray:
    """R[b, o] of B's action b with outcome o (0: + sigma, 1: - sigma), tagged (2 b + o) 2^-13."""
    mu, M = ex["mu"], ex["mu"].size
    coarse = (mu[:, None] + np.array([1, -1])[None, :] * ex["sigma"]) / 8.0
    return coarse + (2 * np.arange(M)[:, None] + np.arange(2)[None, :]) * TAG


def _bias_env(ex: dict[str, Any]) -> TabularEnv:
    M = ex["mu"].size
    P, R = np.zeros((4, M, 4)), np.zeros((4, M, 4))
    P[_A, 0, _B] = 1.0
    P[_A, 1:, _LOW] = 1.0
    P[_B, :, _HIGH] = P[_B, :, _LOW] = 0.5
    R[_B, :, _HIGH], R[_B, :, _LOW] = _bias_rewards(ex).T
    P[_HIGH, :, _HIGH] = P[_LOW, :, _LOW] = 1.0
    return TabularEnv(
        P, R, np.eye(4)[_A], np.array([True, False, False, True]), ex["gamma"]
    )


def _bias_steps(ex: dict[str, Any], res: Any, what: str) -> list[Transition]:
    """The steps (s, a, r, s', terminated) of the episodes ``res`` reports."""
    n = ex["n_episodes"]
    lengths = _lengths(res, n, what)
    returns = vector(_field(res, "episode_returns", what), n, f"{what}.episode_returns")
    firsts = vector(_field(res, "initial_actions", what), n, f"{what}.initial_actions")
    M, rew = ex["mu"].size, _bias_rewards(ex)
    steps: list[Transition] = []
    for k, (T, G, a) in enumerate(zip(lengths, returns, firsts, strict=True)):
        units = float(G) / TAG
        q = int(np.round(units)) if abs(units) < 2.0**50 else -1
        b, o = divmod(q % _TAGS_PER_EIGHTH, 2)
        if T == 1 and G == 0.0 and a == int(a) and 1 <= a < M:
            steps.append((_A, int(a), 0.0, _LOW, True))
        elif (
            T == 2
            and a == 0
            and abs(units - q) <= 1e-6
            and b < M
            and float(G) == rew[b, o]
        ):
            steps += [
                (_A, 0, 0.0, _B, False),
                (_B, int(b), float(rew[b, o]), (_HIGH, _LOW)[o], True),
            ]
        else:
            raise TheoremViolation(
                f"{what} reports an episode {k} of {T} steps from action {a:g} with the reward sum {G!r}, "
                "which no episode of this MDP has (its rewards are tagged so that the sum names the episode)"
            )
    return steps


def _double_q_replays(
    Q0: np.ndarray, steps: list[Transition], alpha: float, gamma: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Q_1 + Q_2) / 2 after Double Q-learning's updates of ``steps`` under every sequence of
    coins (bit t of c says which table step t updates), shape (2^n, S, A); for each
    sequence whether an argmax was a tie (within 1e-12), where an implementation may choose
    either action; and for each sequence whether every action taken was greedy in Q_1 + Q_2
    as the tables stood when it was chosen (within 1e-12: ties split evenly)."""
    n, (S, A) = len(steps), Q0.shape
    C = 1 << n
    coins = (np.arange(C)[:, None] >> np.arange(n)[None, :]) & 1
    Q = np.broadcast_to(Q0, (C, 2, S, A)).copy()
    rows, tie = np.arange(C), np.zeros(C, dtype=bool)
    greedy = np.ones(C, dtype=bool)
    for t, (s, a, r, s_next, done) in enumerate(steps):
        both = Q[:, 0, s] + Q[:, 1, s]  # (C, A): the behaviour's values in s
        top = both.max(axis=1)
        greedy &= both[:, a] >= top - 1e-12 * (1.0 + np.abs(top))
        i = coins[:, t]
        if done:
            target = np.full(C, r)
        else:
            select = Q[
                rows, i, s_next
            ]  # (C, A): the updated table chooses the action ...
            best = select.argmax(axis=1)
            top = select[rows, best]
            rest = np.where(
                np.arange(A)[None, :] == best[:, None], -np.inf, select
            ).max(axis=1)
            tie |= top - rest <= 1e-12 * (1.0 + np.abs(top))
            # ... and the other table values it
            target = r + gamma * Q[rows, 1 - i, s_next, best]
        Q[rows, i, s, a] += alpha * (target - Q[rows, i, s, a])
    return Q.mean(axis=1), tie, greedy


@theorem(
    id="double-q-two-estimators",
    title="Double Q-learning selects the bootstrap action with one table and values it with the other",
    statement=r"""
On the maximization-bias MDP (from $A$, *left* leads to $B$ and *right* ends the episode, both
with reward 0; each of the $M$ actions $b$ of $B$ ends it with reward $\mu_b + \sigma$ or
$\mu_b - \sigma$, probability $\frac12$ each), Double Q-learning with a constant step size
$\alpha$ returns $Q = \frac12 (Q_1 + Q_2)$ where, for some sequence of coins $i_t \in \{1, 2\}$,
step $t$ makes the update
$Q_{i}(S_t, A_t) \leftarrow Q_{i}(S_t, A_t) + \alpha\big[R_{t+1} +
\gamma_{t+1} Q_{3-i}\big(S_{t+1}, \arg\max_a Q_{i}(S_{t+1}, a)\big) - Q_{i}(S_t, A_t)\big]$,
$i = i_t$, $\gamma_{t+1} = 0$ on the step that ends the episode. Its bootstrap is the double
estimator, which is not biased upward, $\mathbb E[Q_{3-i}(S', \arg\max_a Q_i(S', a))] \le
\max_a \mathbb E[Q_{3-i}(S', a)]$, where the single estimator $\max_a Q_i(S', a)$ of
Q-learning is (the maximization bias). The check reads the episodes off the result (the
rewards are tagged so that each episode's reward sum names $B$'s action and outcome) and
replays them under all $2^n$ coin sequences of their $n \le 14$ steps. It runs twice: with
the example's $\varepsilon$, and greedily ($\varepsilon = 0$, from values that make *left*
greedy in $A$), where the coin sequence must also make every action $A_t$ greedy in
$Q_1 + Q_2$ as the tables stood when it was chosen: the behaviour policy is
$\varepsilon$-greedy in $Q_1 + Q_2$.
""",
    source=f"van Hasselt (2010), Algorithm 1 and Lemma 1; {SB}, section 6.7, equation (6.10), "
    "Example 6.7 and Figure 6.5",
    uses=("double_q_learning",),
    strategy=_bias_mdp(),
    chapter="double-q",
)
def check_double_q_two_estimators(ex: dict[str, Any], impl: Any) -> None:
    _check_double_q_run(ex, impl, ex["Q0"], ex["epsilon"])
    # Greedy (epsilon = 0), from values that make left A's greedy action: every episode that
    # goes left updates B and then bootstraps A from it, and every action must be greedy in
    # Q_1 + Q_2 as the tables stood (the behaviour policy of van Hasselt's Algorithm 1 and
    # S&B's box is epsilon-greedy in Q_1 + Q_2).
    Q0 = ex["Q0"].copy()
    Q0[_A, 0] = float(Q0[_A].max()) + 1.0
    _check_double_q_run(ex, impl, Q0, 0.0)


def _check_double_q_run(
    ex: dict[str, Any], impl: Any, Q0: np.ndarray, epsilon: float
) -> None:
    env = _bias_env(ex)
    M = Q0.shape[1]
    what = f"double_q_learning(..., epsilon={epsilon!r})"
    res = call(
        impl,
        "double_q_learning",
        env,
        ex["n_episodes"],
        np.random.default_rng(ex["seed"]),
        alpha=ex["alpha"],
        epsilon=epsilon,
        gamma=ex["gamma"],
        Q0=Q0.copy(),
    )
    Q = matrix(_field(res, "Q", what), (4, M), f"{what}.Q")
    steps = _bias_steps(ex, res, what)
    replays, tie, greedy = _double_q_replays(Q0, steps, ex["alpha"], ex["gamma"])
    distance = np.abs(replays - Q[None]).max(axis=(1, 2))
    match = distance <= 1e-9 * (1.0 + _sup(Q0) + _sup(env.R_sas))
    if epsilon == 0.0:
        match &= greedy
    if np.any(match) or np.any(tie):
        return  # some coin sequence gives Q (or a tie, which an implementation may break either way)
    c = int(
        np.argmin(np.where(greedy, distance, np.inf) if epsilon == 0.0 else distance)
    )
    acts = "" if epsilon else " with every action greedy in Q_1 + Q_2"
    raise TheoremViolation(
        f"no sequence of coins makes Double Q-learning's updates of the {len(steps)} steps {steps}"
        f"{acts} give {what}.Q = {fmt(Q)}; the closest, coins "
        f"{[(c >> t) & 1 for t in range(len(steps))]}, gives {fmt(replays[c])}"
        + ("" if greedy[c] else " (and acts non-greedily)")
    )


#: Episodes of ``double-q-learning-converges``: each table sees about half of the transitions.
DOUBLE_Q_EPISODES = 1000


@theorem(
    id="double-q-learning-converges",
    title="Double Q-learning with Robbins-Monro step sizes converges to the optimal action values",
    statement=r"""
On the small random chains of `q-learning-converges`, Double Q-learning run from arbitrary
$Q_0$ (arbitrary at the terminal states too) with step sizes $\alpha = 1/N_i(s, a)$ (each table
$Q_i$ counts its own updates) and an $\varepsilon$-greedy behaviour policy in $Q_1 + Q_2$
($\varepsilon \ge 0.5$) ends, with probability at least $1 - 10^{-9}$, with
$Q = \frac12(Q_1 + Q_2)$ within $B(s, a)$ (`double_q_error_bound`) of $Q^*$. The bound does not
know which table a fair coin chose at each step: after $n$ visits of $(s, a)$ each table has
made at least $n/2 - O(\sqrt{n \log n})$ of the updates, and the double estimator's bootstrap
$Q_{3-i}(S', \arg\max_a Q_i(S', a))$ is within $2 \max_b B(S', b) + B(S', a^*)$ of $V^*(S')$;
$B = O\big(\sqrt{\log N(s,a) / N(s,a)}\big)$, so $Q \to Q^*$. The check runs 1000 episodes.
""",
    source=f"van Hasselt (2010), Theorem 1; {SB}, section 6.7; the bound: Hoeffding (1963) and "
    "Azuma (1967), anytime by a union over n",
    uses=("double_q_learning",),
    strategy=_chain(),
    chapter="double-q",
)
def check_double_q_learning_converges(ex: dict[str, Any], impl: Any) -> None:
    _check_control_converges(
        ex,
        impl,
        "double_q_learning",
        DOUBLE_Q_EPISODES,
        ex["epsilon"],
        double_q_error_bound,
    )
