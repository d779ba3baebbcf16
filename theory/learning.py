"""Theorems of model-free tabular learning: returns, TD errors, traces, convergence, and the
maximization bias.

Every check raises TheoremViolation when its statement is false for ``impl``;
``tests/test_learning_checks_can_fail.py`` shows each one catching a plausible bug. The
statistical checks (``td0-converges``, ``q-learning-converges``, ``max-of-two-normals``,
``maximization-bias``) draw their randomness from a seed that is part of the example, so a
report is reproducible, and each states the probability, at most ``DELTA`` per example, with
which it could fail a correct implementation.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import sympy
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import reference as ref
from reference.envs import TabularEnv

from . import strategies as sts
from . import symbolic_learning
from ._judging import call, fmt, matrix, vector
from .registry import TheoremViolation, theorem

__all__ = ["DELTA", "td0_error_bound", "q_learning_error_bound"]

SB = "Sutton & Barto (2018)"
NOTES = "CS229 lecture notes (TD learning and Q-learning)"
#: The false-failure probability of each statistical check, per example.
DELTA = 1e-9


def _sup(x: Any) -> float:
    return float(np.max(np.abs(x), initial=0.0))


def _close(a: np.ndarray, b: np.ndarray, scale: float = 1.0) -> bool:
    return bool(np.all(np.abs(a - b) <= 1e-9 * (1.0 + scale)))


# ---------------------------------------------------------------------------- trajectories
@st.composite
def _trajectory(draw: Any, terminal: bool | None = None, min_length: int = 1) -> dict[str, Any]:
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
    one = vector(call(impl, "n_step_return", r.copy(), d.copy(), v.copy(), 1), T, "n_step_return(n=1)")
    target = vector(call(impl, "td_target", r.copy(), d.copy(), v.copy()), T, "td_target")
    if not _close(target, r + d * v, _sup(v) + _sup(r)):
        raise TheoremViolation(f"td_target = {fmt(target)}, but r_t + discount_t v_t = {fmt(r + d * v)}")
    if not _close(one, target, _sup(v) + _sup(r)):
        raise TheoremViolation(f"the 1-step return {fmt(one)} is not the TD(0) target {fmt(target)}")
    n = T + ex["n"]
    long = vector(call(impl, "n_step_return", r.copy(), d.copy(), v.copy(), n), T, f"n_step_return(n={n})")
    mc = vector(call(impl, "discounted_returns", r.copy(), d.copy(), float(v[-1])), T, "discounted_returns")
    oracle = _oracle_n_step(r, d, v, n)
    scale = T * (_sup(v) + _sup(r))
    if not _close(mc, oracle, scale):
        raise TheoremViolation(f"discounted_returns = {fmt(mc)}, but the returns are {fmt(oracle)}")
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
    target = vector(call(impl, "td_target", r.copy(), d.copy(), v.copy()), T, "td_target")
    if not _close(target, r + d * v, scale):
        raise TheoremViolation(f"td_target = {fmt(target)}, but r_t + discount_t v_t = {fmt(r + d * v)}")
    zero = vector(call(impl, "lambda_returns", r.copy(), d.copy(), v.copy(), 0.0), T, "lambda_returns(0)")
    if not _close(zero, target, scale):
        raise TheoremViolation(f"G^0 = {fmt(zero)} is not the TD(0) target {fmt(target)}")
    mc = vector(call(impl, "discounted_returns", r.copy(), d.copy(), float(v[-1])), T, "discounted_returns")
    oracle = _oracle_n_step(r, d, v, T)
    if not _close(mc, oracle, scale):
        raise TheoremViolation(f"discounted_returns = {fmt(mc)}, but the returns are {fmt(oracle)}")
    one = vector(call(impl, "lambda_returns", r.copy(), d.copy(), v.copy(), 1.0), T, "lambda_returns(1)")
    if not _close(one, mc, scale):
        raise TheoremViolation(f"G^1 = {fmt(one)} is not the Monte Carlo return {fmt(mc)}")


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
    G_lam = vector(call(impl, "lambda_returns", r.copy(), d.copy(), v.copy(), lam), T, "lambda_returns")
    G_n = np.array(
        [
            vector(call(impl, "n_step_return", r.copy(), d.copy(), v.copy(), n), T, "n_step_return")
            for n in range(1, T + 1)
        ]
    )  # G_n[n - 1, t] = G_{t:t+n}
    mix = np.zeros(T)
    for t in range(T):
        m = T - t  # the episode has m transitions left; G_{t:t+m} = G_t
        mix[t] = (1 - lam) * sum(lam ** (n - 1) * G_n[n - 1, t] for n in range(1, m)) + lam ** (m - 1) * G_n[
            m - 1, t
        ]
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
    G = vector(call(impl, "lambda_returns", r.copy(), d.copy(), V[states[1:]], lam), T, "lambda_returns")
    forward = np.zeros(S)
    np.add.at(forward, states[:-1], alpha * (G - V[states[:-1]]))
    e, backward = np.zeros(S), np.zeros(S)
    for t in range(T):
        decay = d[t - 1] if t > 0 else 1.0  # the discount of the step that led to S_t
        e = vector(call(impl, "accumulating_trace", e.copy(), int(states[t]), decay, lam), S, f"trace e_{t}")
        delta = float(call(impl, "td_error", V[states[t]], r[t], d[t], V[states[t + 1]]))
        backward += alpha * delta * e
    if not _close(backward, forward, T * (_sup(V) + _sup(r))):
        raise TheoremViolation(
            f"offline TD(lambda) moves V by {fmt(backward)}, the lambda-return algorithm by {fmt(forward)}"
        )


# ---------------------------------------------------------------------------- expectations
@st.composite
def _mdp_policy_values(draw: Any) -> dict[str, Any]:
    mdp = draw(st.one_of(sts.mdps(absorbing=True), sts.episodic_mdps()))
    pi = draw(sts.stochastic_policies(mdp))
    V = draw(st.one_of(st.none(), sts.value_functions(mdp.n_states, 10.0)))
    Q = draw(hnp.arrays(np.float64, (mdp.n_states, mdp.n_actions), elements=st.floats(-10, 10, width=32)))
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
        delta = matrix(np.asarray(delta, dtype=float).reshape(S, -1), (S, A * S), "td_error").reshape(shape)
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

    es = call(impl, "expected_sarsa_target", r.copy(), d.copy(), q_next.copy(), probs.copy())
    es = np.asarray(es, dtype=float).reshape(shape)
    mean = np.einsum("sat,sat->sa", P, es)
    if not _close(mean, expected, tol):
        raise TheoremViolation(
            f"the Expected SARSA target has mean {fmt(mean)}, but T^pi Q = {fmt(expected)}"
        )

    q_tm1 = np.broadcast_to(Q[:, None, None, :], shape + (A,)).copy()
    a_tm1 = np.broadcast_to(np.arange(A)[None, :, None], shape).copy()
    ql = call(impl, "q_learning_td_error", q_tm1.copy(), a_tm1.copy(), r.copy(), d.copy(), q_next.copy())
    ql = np.asarray(ql, dtype=float).reshape(shape) + Q[:, :, None]
    mean = np.einsum("sat,sat->sa", P, ql)
    if not _close(mean, optimal, tol):
        raise TheoremViolation(f"the Q-learning target has mean {fmt(mean)}, but T Q = {fmt(optimal)}")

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
        raise TheoremViolation(f"the SARSA target has mean {fmt(mean)}, but T^pi Q = {fmt(expected)}")


# ---------------------------------------------------------------------------- convergence
class _Recorder(gym.Wrapper):
    """Passes everything through, and records each transition (s, a, r, s', terminated)."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.transitions: list[tuple[int, int, float, int, bool]] = []
        self._s = -1

    def reset(self, **kwargs: Any) -> Any:
        s, info = self.env.reset(**kwargs)
        self._s = int(s)
        return s, info

    def step(self, action: Any) -> Any:
        s_next, r, terminated, truncated, info = self.env.step(action)
        self.transitions.append((self._s, int(action), float(r), int(s_next), bool(terminated)))
        self._s = int(s_next)
        return s_next, r, terminated, truncated, info


def _radius(value_range: float, n: int, entries: int) -> float:
    """Anytime Hoeffding-Azuma radius: P(exists n: |mean of n differences| > radius) <= DELTA / entries,
    for martingale differences with conditional range ``value_range``, union over n with
    weights 1 / (n (n + 1))."""
    return value_range * float(np.sqrt(np.log(2.0 * entries * n * (n + 1) / DELTA) / (2.0 * n)))


def td0_error_bound(
    mdp: ref.TabularMDP, policy: np.ndarray, transitions: list[tuple[int, int, float, int, bool]]
) -> np.ndarray:
    """B(s) with P(|V(s) - V^pi(s)| <= B(s) for all s) >= 1 - DELTA after TD(0) with step size
    1/N(s) from V = 0 has made the recorded ``transitions``.

    With 1/N(s) step sizes, V(s) after n visits is the average of its n targets
    r_i + gamma V_{t_i}(s'_i), so V(s) - V^pi(s) = mean_i X_i + gamma mean_i (V_{t_i}(s'_i) -
    V^pi(s'_i)), where X_i = r_i + gamma V^pi(s'_i) - V^pi(s) are martingale differences with
    range at most the spread of r + gamma V^pi(s') over the outcomes of s. On the event
    (probability >= 1 - DELTA) that every running mean of the X_i stays within its anytime
    Hoeffding radius, induction over the recorded transitions gives |error| <= B.
    """
    S = mdp.n_states
    terminal = mdp.absorbing_states()
    V_pi = ref.policy_evaluation(mdp, policy)
    pi = ref.policy_matrix(mdp, policy)
    P = mdp.dense_P()
    outcome = mdp.R[:, :, None] + mdp.gamma * V_pi[None, None, :]
    reach = (pi[:, :, None] * P) > 0
    spread = np.array([np.ptp(outcome[s][reach[s]]) if reach[s].any() else 0.0 for s in range(S)])
    r_max = _sup(mdp.R)
    cap = 2 * r_max / (1 - mdp.gamma)
    entries = max(int((~terminal).sum()), 1)
    B = np.where(terminal, 0.0, np.abs(V_pi))
    n, total = np.zeros(S, dtype=np.int64), np.zeros(S)
    for s, _, _, s_next, done in transitions:
        n[s] += 1
        total[s] += 0.0 if done else B[s_next]
        B[s] = min(cap, _radius(spread[s], int(n[s]), entries) + mdp.gamma * total[s] / n[s])
    return B


def q_learning_error_bound(
    mdp: ref.TabularMDP,
    transitions: list[tuple[int, int, float, int, bool]],
    Q_star: np.ndarray | None = None,
) -> np.ndarray:
    """B(s, a) with P(|Q(s, a) - Q*(s, a)| <= B(s, a) for all (s, a)) >= 1 - DELTA after
    Q-learning with step size 1/N(s, a) from Q = 0 has made the recorded ``transitions``
    (any behaviour policy). ``Q_star`` defaults to policy iteration's.

    As in :func:`td0_error_bound`, with X_i = r_i + gamma V*(s'_i) - Q*(s, a) and
    |max_a' Q_t(s', a') - V*(s')| <= max_a' |Q_t(s', a') - Q*(s', a')|.
    """
    S, A = mdp.n_states, mdp.n_actions
    terminal = mdp.absorbing_states()
    if Q_star is None:
        Q_star = ref.policy_iteration(mdp).Q
    V_star = Q_star.max(axis=1)
    P = mdp.dense_P()
    spread = np.zeros((S, A))
    for s in range(S):
        for a in range(A):
            spread[s, a] = mdp.gamma * np.ptp(V_star[P[s, a] > 0])
    cap = 2 * _sup(mdp.R) / (1 - mdp.gamma)
    entries = max(int((~terminal).sum()) * A, 1)
    B = np.where(terminal[:, None], 0.0, np.abs(Q_star))
    n, total = np.zeros((S, A), dtype=np.int64), np.zeros((S, A))
    for s, a, _, s_next, done in transitions:
        n[s, a] += 1
        total[s, a] += 0.0 if done else B[s_next].max()
        B[s, a] = min(cap, _radius(spread[s, a], int(n[s, a]), entries) + mdp.gamma * total[s, a] / n[s, a])
    return B


@st.composite
def _small_episodic_env(draw: Any) -> dict[str, Any]:
    """A small random episodic MDP: 1-3 nonterminal states, one terminal state (the last),
    termination probability at least 0.3125 from every (s, a), rewards R(s, a) in [-1, 1],
    gamma in [0, 0.8], a uniform start over the nonterminal states, a policy, a seed."""
    K = draw(st.integers(1, 3))
    A = draw(st.integers(1, 3))
    S = K + 1
    P = draw(sts.transition_rows(S, A))
    stop = draw(hnp.arrays(np.float64, (S, A), elements=st.floats(0.3125, 1.0, width=32)))
    P = (1.0 - stop)[:, :, None] * P
    P[:, :, S - 1] += stop
    P[S - 1] = 0.0
    P[S - 1, :, S - 1] = 1.0
    R = draw(hnp.arrays(np.float64, (S, A), elements=st.floats(-1.0, 1.0, width=32)))
    R[S - 1] = 0.0
    gamma = draw(st.floats(0.0, 0.8))
    mdp = ref.TabularMDP(P, R, gamma)
    return {"mdp": mdp, "policy": draw(sts.stochastic_policies(mdp)), "seed": draw(st.integers(0, 2**32 - 1))}


def _env_of(mdp: ref.TabularMDP) -> TabularEnv:
    S = mdp.n_states
    terminal = mdp.absorbing_states()
    initial = np.where(terminal, 0.0, 1.0)
    R_sas = np.broadcast_to(mdp.R[:, :, None], (S, mdp.n_actions, S)).copy()
    return TabularEnv(mdp.P, R_sas, initial / initial.sum(), terminal, mdp.gamma)


#: Episodes run by the convergence checks (about 2.3 steps each).
CONVERGENCE_EPISODES = 300


@theorem(
    id="td0-converges",
    title="TD(0) with Robbins-Monro step sizes converges to the true values",
    statement=r"""
On small random episodic MDPs, TD(0) run from $V = 0$ with step sizes $\alpha = 1/N(s)$
($\sum_n \alpha_n = \infty$, $\sum_n \alpha_n^2 < \infty$) ends, with probability at least
$1 - 10^{-9}$, within the error bound $B(s)$ of `td0_error_bound` of $V^\pi$ at every state:
$|V(s) - V^\pi(s)| \le B(s)$, where $B(s) = O\big(\sqrt{\log N(s) / N(s)}\big)$ shrinks to $0$
as the visits grow, so $V \to V^\pi$. The check runs 300 episodes.
""",
    source=f"{SB}, section 6.1 and equation (2.7); Sutton (1988); Dayan (1992); "
    "the bound: Hoeffding (1963) and Azuma (1967), anytime by a union over n",
    uses=("td0_prediction",),
    strategy=_small_episodic_env(),
    chapter="td-prediction",
)
def check_td0_converges(ex: dict[str, Any], impl: Any) -> None:
    mdp, pi = ex["mdp"], ex["policy"]
    env = _Recorder(_env_of(mdp))
    rng = np.random.default_rng(ex["seed"])
    alpha = ref.inverse_schedule()
    res = call(
        impl, "td0_prediction", env, pi.copy(), CONVERGENCE_EPISODES, rng, alpha=alpha, gamma=mdp.gamma
    )
    V = vector(res.V, mdp.n_states, "td0_prediction(...).V")
    B = td0_error_bound(mdp, pi, env.transitions)
    err = np.abs(V - ref.policy_evaluation(mdp, pi))
    bad = np.flatnonzero(err > B + 1e-9)
    if bad.size:
        s = int(bad[0])
        raise TheoremViolation(
            f"after {CONVERGENCE_EPISODES} episodes V = {fmt(V)}: |V({s}) - V^pi({s})| = {err[s]:.4g} "
            f"exceeds the bound {B[s]:.4g} (false-failure probability <= {DELTA})"
        )


@st.composite
def _small_episodic_env_q(draw: Any) -> dict[str, Any]:
    ex = draw(_small_episodic_env())
    ex["epsilon"] = draw(st.floats(0.5, 1.0))
    return ex


@theorem(
    id="q-learning-converges",
    title="Q-learning with Robbins-Monro step sizes converges to the optimal action values",
    statement=r"""
On small random episodic MDPs, Q-learning run from $Q = 0$ with step sizes
$\alpha = 1/N(s, a)$ and an $\varepsilon$-greedy behaviour policy ($\varepsilon \ge 0.5$)
ends, with probability at least $1 - 10^{-9}$, within the error bound $B(s, a)$ of
`q_learning_error_bound` of $Q^*$: $|Q(s, a) - Q^*(s, a)| \le B(s, a)$, where
$B(s, a) = O\big(\sqrt{\log N(s,a) / N(s,a)}\big)$ once every action has been tried, so
$Q \to Q^*$. The check runs 300 episodes.
""",
    source=f"{SB}, section 6.5; Watkins and Dayan (1992); Jaakkola, Jordan and Singh (1994); {NOTES}",
    uses=("q_learning",),
    strategy=_small_episodic_env_q(),
    chapter="td-control",
)
def check_q_learning_converges(ex: dict[str, Any], impl: Any) -> None:
    mdp = ex["mdp"]
    env = _Recorder(_env_of(mdp))
    rng = np.random.default_rng(ex["seed"])
    res = call(
        impl,
        "q_learning",
        env,
        CONVERGENCE_EPISODES,
        rng,
        alpha=ref.inverse_schedule(),
        epsilon=ex["epsilon"],
        gamma=mdp.gamma,
    )
    Q = matrix(res.Q, (mdp.n_states, mdp.n_actions), "q_learning(...).Q")
    Q_star = ref.policy_iteration(mdp).Q
    B = q_learning_error_bound(mdp, env.transitions, Q_star)
    err = np.abs(Q - Q_star)
    bad = np.argwhere(err > B + 1e-9)
    if bad.size:
        s, a = (int(i) for i in bad[0])
        raise TheoremViolation(
            f"after {CONVERGENCE_EPISODES} episodes Q = {fmt(Q)}: |Q({s}, {a}) - Q*({s}, {a})| = "
            f"{err[s, a]:.4g} exceeds the bound {B[s, a]:.4g} (false-failure probability <= {DELTA})"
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
            raise TheoremViolation(f"sympy derives E[max(X1, X2)] = {derived}, not {closed}")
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
    return {"mu": mu, "tie": tie, "n": draw(st.integers(1, 4)), "seed": draw(st.integers(0, 2**32 - 1))}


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
    double = vector(call(impl, "double_max_estimate", Q1.copy(), Q2.copy()), M, "double_max_estimate").mean()
    # Given Q1, each Q2(argmax Q1) ~ N(mu_argmax, 1/n) independently: the average exceeds
    # max_a mu_a by t with probability at most exp(-t^2 n M / 2).
    t_double = float(np.sqrt(2 * np.log(1 / DELTA) / (n * M)))
    if double > best + t_double:
        raise TheoremViolation(
            f"the double estimator averages {double:.4f} > max_a mu_a = {best:.4f} (slack {t_double:.4f}); "
            f"mu = {fmt(mu)}"
        )
