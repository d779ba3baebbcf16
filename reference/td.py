"""Temporal-difference targets, errors, returns and eligibility traces (pure functions of arrays).

Conventions (rlax's): a transition is (s_tm1, a_tm1, r_t, discount_t, s_t). ``v_tm1`` is the
value of the state the update is about, ``r_t`` the reward received on leaving it, ``v_t``
or ``q_t`` the value(s) of the state it led to, and ``discount_t`` the discount applied to
them. For a trajectory of T transitions, ``r_t[i]``, ``discount_t[i]`` and ``v_t[i]`` belong
to the i-th transition: R_{i+1}, gamma_{i+1} and V(S_{i+1}) in Sutton & Barto's indexing.

**Episode ends.** ``discount_t = gamma * (1 - terminated)``: on the transition that enters a
terminal state, ``discount_t = 0``, so the target is the reward alone and whatever ``v_t``
holds for the terminal state (an untrained entry, a stale estimate) is multiplied by zero.
This is how every function here avoids the classic bug of bootstrapping from a terminal
state at the end of an episode. A time-limit truncation is not a termination: it keeps
``discount_t = gamma`` and bootstraps.

Sources: Sutton & Barto (2018), chapters 5 (Monte Carlo), 6 (TD(0), SARSA, Expected SARSA,
Q-learning, Double Q-learning), 7 (n-step returns) and 12 (lambda-returns, eligibility
traces); van Hasselt (2010), "Double Q-learning"; CS229 notes (TD learning and Q-learning).
"""

from __future__ import annotations

import numbers
from typing import Any

import numpy as np

__all__ = [
    "td_target",
    "td_error",
    "discounted_returns",
    "n_step_return",
    "lambda_returns",
    "sarsa_td_error",
    "expected_sarsa_target",
    "expected_sarsa_td_error",
    "q_learning_td_error",
    "double_q_learning_td_error",
    "accumulating_trace",
    "replacing_trace",
    "max_estimate",
    "double_max_estimate",
]


def _real(x: Any, name: str) -> np.ndarray:
    if isinstance(x, np.ndarray) and x.dtype == np.float64:
        return x  # the common case, without copying
    if isinstance(x, (float, int, np.floating, np.integer)) and not isinstance(
        x, (bool, np.bool_)
    ):
        return np.float64(x)  # type: ignore[return-value]
    arr = np.asarray(x)
    if arr.dtype.kind not in "fiu":
        raise ValueError(f"{name} must be real numbers, got dtype {arr.dtype}")
    return arr.astype(float, copy=False)


def _sequence(
    r_t: Any, discount_t: Any, v_t: Any | None = None
) -> tuple[np.ndarray, ...]:
    """The 1-D trajectory arrays (r_t, discount_t[, v_t]) of one length T >= 1, checked."""
    r = _real(r_t, "r_t")
    d = _real(discount_t, "discount_t")
    if r.ndim != 1 or r.size == 0:
        raise ValueError(
            f"r_t must be a non-empty 1-D array (one reward per transition), got shape {r.shape}"
        )
    if d.shape != r.shape:
        raise ValueError(
            f"discount_t must have the shape of r_t {r.shape}, got {d.shape}"
        )
    if np.any((d < 0) | (d > 1)) or not np.all(np.isfinite(d)):
        i = int(np.flatnonzero(~((d >= 0) & (d <= 1)))[0])
        raise ValueError(f"discount_t[{i}] = {float(d[i])!r} is not in [0, 1]")
    if v_t is None:
        return r, d
    v = _real(v_t, "v_t")
    if v.shape != r.shape:
        raise ValueError(f"v_t must have the shape of r_t {r.shape}, got {v.shape}")
    return r, d, v


def _lambda(lambda_: Any, shape: tuple[int, ...]) -> np.ndarray:
    lam = _real(lambda_, "lambda_")
    if lam.ndim not in (0, len(shape)) or (lam.ndim and lam.shape != shape):
        raise ValueError(
            f"lambda_ must be a scalar or have shape {shape}, got {lam.shape}"
        )
    if np.any((lam < 0) | (lam > 1)) or not np.all(np.isfinite(lam)):
        raise ValueError(f"lambda_ must be in [0, 1], got {lambda_!r}")
    return np.broadcast_to(lam, shape)


def _select(q: np.ndarray, a: Any, name: str) -> np.ndarray:
    """q[..., a] for a batch of action-value rows q (..., A) and actions a (...)."""
    A = q.shape[-1]
    if (
        q.ndim == 1
        and isinstance(a, (int, np.integer))
        and not isinstance(a, (bool, np.bool_))
    ):
        if not 0 <= a < A:  # one row, one action: the common case of the episode loops
            raise ValueError(f"{name} = {a!r} is not an action in 0..{A - 1}")
        return q[a]
    idx = np.asarray(a)
    if idx.dtype.kind not in "iu":
        raise ValueError(f"{name} must be integer actions, got dtype {idx.dtype}")
    if idx.shape != q.shape[:-1]:
        raise ValueError(
            f"{name} must have shape {q.shape[:-1]} (one action per row of q), got {idx.shape}"
        )
    if np.any((idx < 0) | (idx >= A)):
        raise ValueError(f"{name} = {idx.tolist()!r} has actions outside 0..{A - 1}")
    return np.take_along_axis(q, idx[..., None], axis=-1)[..., 0]


def _rows(q: Any, name: str) -> np.ndarray:
    arr = _real(q, name)
    if arr.ndim == 0 or arr.shape[-1] == 0:
        raise ValueError(f"{name} needs a last axis of actions, got shape {arr.shape}")
    return arr


def td_target(r_t: Any, discount_t: Any, v_t: Any) -> np.ndarray:
    """The one-step TD target r_t + discount_t * v_t (Sutton & Barto 2018, equation (6.2)).

    Elementwise over arrays of any common shape. ``discount_t = 0`` on the transition into a
    terminal state (module docstring), so the target is then the reward alone. Checked by
    ``n-step-return-limits``, ``lambda-return-limits``.
    """
    return _real(r_t, "r_t") + _real(discount_t, "discount_t") * _real(v_t, "v_t")


def td_error(v_tm1: Any, r_t: Any, discount_t: Any, v_t: Any) -> np.ndarray:
    """delta_t = r_t + discount_t * v_t - v_tm1, the TD error.

    Sutton & Barto (2018), equation (6.5): delta_t = R_{t+1} + gamma V(S_{t+1}) - V(S_t);
    CS229 notes, TD(0): V(s) := V(s) + alpha (r + gamma V(s') - V(s)). With
    ``discount_t = 0`` at episode end the terminal state's value never enters. Elementwise.
    Checked by ``td-error-mean-zero``, ``forward-backward-equivalence``.
    """
    return td_target(r_t, discount_t, v_t) - _real(v_tm1, "v_tm1")


def discounted_returns(r_t: Any, discount_t: Any, v_T: float = 0.0) -> np.ndarray:
    """G_i = r_t[i] + discount_t[i] G_{i+1}, computed backward from G_T = v_T.

    The Monte Carlo return of every step of an episode: with v_T = 0 and the episode run to
    termination, G_i = R_{i+1} + gamma R_{i+2} + ... + gamma^{T-i-1} R_T (Sutton & Barto
    2018, equations (3.8)-(3.9); the backward loop of the first-visit MC algorithm of
    section 5.1). ``v_T`` bootstraps a truncated trajectory. Checked by
    ``n-step-return-limits``, ``lambda-return-limits``.
    """
    r, d = _sequence(r_t, discount_t)
    G = np.empty_like(r)
    g = float(v_T)
    for i in range(r.size - 1, -1, -1):  # the backward recursion is the definition
        g = r[i] + d[i] * g
        G[i] = g
    return G


def n_step_return(r_t: Any, discount_t: Any, v_t: Any, n: int) -> np.ndarray:
    """G_{i:i+n} = r_t[i] + d[i] r_t[i+1] + ... + (d[i]...d[i+n-2]) r_t[i+n-1] + (d[i]...d[i+n-1]) v_t[i+n-1].

    The n-step return of every step i of a trajectory of T transitions (Sutton & Barto 2018,
    equation (7.1), with gamma^k replaced by the product of the per-step discounts). Where
    fewer than n transitions remain (i + n > T), the sum stops at the last transition and
    bootstraps from ``v_t[T-1]``; at a terminal end ``discount_t[T-1] = 0``, so G_{i:i+n}
    is then the Monte Carlo return (S&B: G_{t:t+n} = G_t if t + n >= T). With n = 1 it is
    the TD(0) target. Checked by ``n-step-return-limits``, ``lambda-return-weights``.
    """
    r, d, v = _sequence(r_t, discount_t, v_t)
    if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 1:
        raise ValueError(f"n must be a positive integer, got {n!r}")
    T = r.size
    i = np.arange(T)
    end = np.minimum(i + int(n), T)  # one past the last transition summed
    G = v[end - 1]
    # fold the window backward, all i at once
    for k in range(min(int(n), T) - 1, -1, -1):
        j = np.minimum(i + k, T - 1)
        G = np.where(i + k < end, r[j] + d[j] * G, G)
    return G


def lambda_returns(r_t: Any, discount_t: Any, v_t: Any, lambda_: Any) -> np.ndarray:
    """G^lambda_i = r_t[i] + discount_t[i] [(1 - lambda) v_t[i] + lambda G^lambda_{i+1}].

    The lambda-return of every step, computed backward from
    G^lambda_{T-1} = r_t[T-1] + discount_t[T-1] v_t[T-1] (Sutton & Barto 2018, equation (12.3)
    in its recursive form, as in rlax's ``lambda_returns``). For an episode that ends in a
    terminal state it equals S&B's (12.3),
    (1 - lambda) sum_{n=1}^{T-i-1} lambda^{n-1} G_{i:i+n} + lambda^{T-i-1} G_i;
    lambda = 0 gives the TD(0) targets, lambda = 1 the Monte Carlo returns. ``lambda_`` is a
    scalar or one value per step. Checked by ``lambda-return-limits``,
    ``lambda-return-weights``, ``forward-backward-equivalence``.
    """
    r, d, v = _sequence(r_t, discount_t, v_t)
    lam = _lambda(lambda_, r.shape)
    G = np.empty_like(r)
    g = v[-1]
    for i in range(r.size - 1, -1, -1):
        g = r[i] + d[i] * ((1.0 - lam[i]) * v[i] + lam[i] * g)
        G[i] = g
    return G


def sarsa_td_error(
    q_tm1: Any, a_tm1: Any, r_t: Any, discount_t: Any, q_t: Any, a_t: Any
) -> np.ndarray:
    """delta = r_t + discount_t q_t[a_t] - q_tm1[a_tm1], the SARSA TD error.

    Sutton & Barto (2018), equation (6.7): Q(S_t, A_t) += alpha [R_{t+1} + gamma
    Q(S_{t+1}, A_{t+1}) - Q(S_t, A_t)]. ``q_tm1``, ``q_t`` are rows of action values
    (..., A); the actions index their last axis. Checked by ``td-targets-are-backups``.
    """
    q0, q1 = _rows(q_tm1, "q_tm1"), _rows(q_t, "q_t")
    target = _real(r_t, "r_t") + _real(discount_t, "discount_t") * _select(
        q1, a_t, "a_t"
    )
    return target - _select(q0, a_tm1, "a_tm1")


def expected_sarsa_target(
    r_t: Any, discount_t: Any, q_t: Any, probs_t: Any
) -> np.ndarray:
    """r_t + discount_t sum_a pi(a | s_t) q_t[a], the Expected SARSA target.

    Sutton & Barto (2018), equation (6.9). ``probs_t`` (..., A) is pi(. | s_t), e.g.
    ``epsilon_greedy_probs(q_t, epsilon)`` for on-policy Expected SARSA; with the greedy
    distribution it is the Q-learning target. In expectation over s_t it is the Bellman
    expectation backup (T^pi Q)(s, a) (``td-targets-are-backups``).
    """
    q = _rows(q_t, "q_t")
    p = _real(probs_t, "probs_t")
    if p.shape != q.shape:
        raise ValueError(f"probs_t must have the shape of q_t {q.shape}, got {p.shape}")
    if np.any(p < 0) or np.any(np.abs(p.sum(axis=-1) - 1.0) > 1e-9):
        raise ValueError("probs_t must be probability distributions over the last axis")
    # sum_a p(a) q(a) over the actions with p(a) > 0 (one never taken may hold -inf)
    expected = np.where(p > 0, p * q, 0.0).sum(axis=-1)
    return _real(r_t, "r_t") + _real(discount_t, "discount_t") * expected


def expected_sarsa_td_error(
    q_tm1: Any, a_tm1: Any, r_t: Any, discount_t: Any, q_t: Any, probs_t: Any
) -> np.ndarray:
    """expected_sarsa_target(r_t, discount_t, q_t, probs_t) - q_tm1[a_tm1] (S&B 2018, (6.9))."""
    q0 = _rows(q_tm1, "q_tm1")
    return expected_sarsa_target(r_t, discount_t, q_t, probs_t) - _select(
        q0, a_tm1, "a_tm1"
    )


def q_learning_td_error(
    q_tm1: Any, a_tm1: Any, r_t: Any, discount_t: Any, q_t: Any
) -> np.ndarray:
    """delta = r_t + discount_t max_a q_t[a] - q_tm1[a_tm1], the Q-learning TD error.

    Watkins (1989); Sutton & Barto (2018), equation (6.8); CS229 notes (Q-learning):
    Q(s, a) := Q(s, a) + alpha (r + gamma max_a' Q(s', a') - Q(s, a)). Checked by
    ``td-targets-are-backups``, ``q-learning-converges``.
    """
    q0, q1 = _rows(q_tm1, "q_tm1"), _rows(q_t, "q_t")
    target = _real(r_t, "r_t") + _real(discount_t, "discount_t") * max_estimate(q1)
    return target - _select(q0, a_tm1, "a_tm1")


def double_q_learning_td_error(
    q_tm1: Any, a_tm1: Any, r_t: Any, discount_t: Any, q_t_value: Any, q_t_selector: Any
) -> np.ndarray:
    """delta = r_t + discount_t q_t_value[argmax_a q_t_selector[a]] - q_tm1[a_tm1].

    Double Q-learning (van Hasselt 2010; Sutton & Barto 2018, equation (6.10)): to update
    Q_1, the action is selected by Q_1 (``q_tm1`` and ``q_t_selector`` come from Q_1) and
    evaluated by Q_2 (``q_t_value``), the double estimator of :func:`double_max_estimate`.
    Ties in the selector go to the lowest action. Its estimator is checked by
    ``maximization-bias``; with one table for both roles it is :func:`q_learning_td_error`.
    """
    q0 = _rows(q_tm1, "q_tm1")
    target = _real(r_t, "r_t") + _real(discount_t, "discount_t") * double_max_estimate(
        q_t_selector, q_t_value
    )
    return target - _select(q0, a_tm1, "a_tm1")


def _trace_args(
    e_tm1: Any, index: Any, discount_t: Any, lambda_: Any
) -> tuple[np.ndarray, Any, float]:
    e = _real(e_tm1, "e_tm1")
    if e.ndim == 0:
        raise ValueError(
            "e_tm1 must be an array of traces (one per state or state-action pair)"
        )
    key = tuple(int(i) for i in np.atleast_1d(index))
    if len(key) != e.ndim or any(
        not 0 <= k < n for k, n in zip(key, e.shape, strict=True)
    ):
        raise ValueError(
            f"index {index!r} is not an entry of traces of shape {e.shape}"
        )
    d, lam = float(discount_t), float(lambda_)
    if not (0.0 <= d <= 1.0 and 0.0 <= lam <= 1.0):
        raise ValueError(
            f"discount_t and lambda_ must be in [0, 1], got {discount_t!r} and {lambda_!r}"
        )
    return e, key, d * lam


def accumulating_trace(
    e_tm1: Any, index: Any, discount_t: Any, lambda_: Any
) -> np.ndarray:
    """e_t = gamma lambda e_{t-1} + 1{x = x_t}: the accumulating eligibility trace.

    Sutton & Barto (2018), equation (12.5) in the tabular case (the gradient of V(S_t) is the
    indicator of S_t); ``index`` is the state S_t (or the pair (S_t, A_t) for action values).
    Returns a new array; ``e_tm1`` is not modified. ``discount_t`` is the discount of the step
    that led here (gamma, or 0 right after an episode started). Checked by
    ``forward-backward-equivalence``.
    """
    e, key, decay = _trace_args(e_tm1, index, discount_t, lambda_)
    out = decay * e
    out[key] += 1.0
    return out


def replacing_trace(
    e_tm1: Any, index: Any, discount_t: Any, lambda_: Any
) -> np.ndarray:
    """e_t = gamma lambda e_{t-1}, then e_t(x_t) = 1: the replacing eligibility trace.

    Singh and Sutton (1996); Sutton & Barto (2018), section 12.3 (replacing traces, the
    tabular case of the dutch trace with alpha = 1). A state visited again has its trace
    reset to 1 instead of incremented, so no trace exceeds 1. Returns a new array.
    """
    e, key, decay = _trace_args(e_tm1, index, discount_t, lambda_)
    out = decay * e
    out[key] = 1.0
    return out


def max_estimate(q_hat: Any) -> np.ndarray:
    """max_a Qhat(a) over the last axis: the single estimator of max_a E[Qhat(a)].

    Biased upward: E[max_a Qhat(a)] >= max_a E[Qhat(a)] (Jensen), the maximization bias of
    Sutton & Barto (2018), section 6.7. Checked by ``max-of-two-normals``,
    ``maximization-bias``.
    """
    return np.max(_rows(q_hat, "q_hat"), axis=-1)


def double_max_estimate(q_selector: Any, q_value: Any) -> np.ndarray:
    """Qhat_2(argmax_a Qhat_1(a)): the double estimator of max_a E[Qhat(a)].

    The action is chosen by one estimate and valued by an independent one (van Hasselt
    2010; Sutton & Barto 2018, section 6.7); then E[Qhat_2(A*) | Qhat_1] = E[Qhat(A*)] <=
    max_a E[Qhat(a)], so it is not biased upward. Ties go to the lowest action. Both
    arguments are (..., A). Checked by ``maximization-bias``.
    """
    sel, val = _rows(q_selector, "q_selector"), _rows(q_value, "q_value")
    if sel.shape != val.shape:
        raise ValueError(
            f"q_selector and q_value must have one shape, got {sel.shape} and {val.shape}"
        )
    return _select(val, np.argmax(sel, axis=-1), "argmax")
