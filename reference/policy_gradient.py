"""On-policy policy gradients: the softmax policy and its score, REINFORCE, baselines, GAE,
PPO's clipped objective, and the exact tabular machinery of the policy gradient theorem,
the performance difference lemma and TRPO (pure numpy functions of arrays).

Conventions are those of :mod:`reference.td`: a stream of T steps with rewards ``r_t``,
``terminated[t]`` True when s_{t+1} is terminal (no bootstrap) and ``episode_end[t]`` True
when the episode ends after step t, by termination or by a time-limit truncation (a
truncated step still bootstraps from the value of its final observation).

Tabular policies are arrays ``pi`` of shape (S, A) whose rows are distributions; the softmax
(tabular, "direct logit") parameterization is pi(a|s) = exp(theta[s, a]) / sum_b exp(theta[s, b]).

Sources: Williams (1992), "Simple statistical gradient-following algorithms for
connectionist reinforcement learning" (REINFORCE); Sutton, McAllester, Singh and Mansour
(2000), "Policy gradient methods for reinforcement learning with function approximation"
(the policy gradient theorem, Theorem 1); Greensmith, Bartlett and Baxter (2004), "Variance
reduction techniques for gradient estimates in reinforcement learning"; Kakade and Langford
(2002), "Approximately optimal approximate reinforcement learning" (Lemma 6.1); Schulman et
al. (2015), "Trust region policy optimization" (Theorem 1, Appendix C); Schulman et al.
(2016), "High-dimensional continuous control using generalized advantage estimation"
(equations (11)-(16)); Schulman et al. (2017), "Proximal policy optimization algorithms"
(equation (7)); Sutton & Barto (2018), chapter 13.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.special import logsumexp

from ._validate import real_array
from .bellman import policy_matrix, q_from_v
from .mdp import ROW_SUM_TOL, TabularMDP
from .planning import markov_chain, policy_evaluation

__all__ = [
    "softmax_policy",
    "softmax_score",
    "reward_to_go",
    "reinforce_loss",
    "optimal_constant_baseline",
    "gae",
    "ppo_clip_objective",
    "categorical_kl",
    "discounted_visitation",
    "policy_value",
    "policy_q",
    "exact_policy_gradient",
    "surrogate_advantage",
    "conjugate_gradient_step",
]


def _logits(theta: Any, name: str = "theta") -> np.ndarray:
    """theta as a float (S, A) array with S >= 1 and A >= 1, or a ValueError."""
    t = real_array(theta, name, ndim=2)
    if t.shape[0] == 0 or t.shape[1] == 0:
        raise ValueError(f"{name} must have shape (S, A), S, A >= 1, got {t.shape}")
    return t


def _log_softmax(x: np.ndarray) -> np.ndarray:
    """log softmax over the last axis: z - logsumexp(z), z = x - max(x).

    Shifting by the maximum first keeps the precision of rows of huge logits: the
    logsumexp of (-1e300, -1e300) rounds to -1e300 itself, while the shifted row (0, 0)
    gives -log 2.
    """
    z = x - np.max(x, axis=-1, keepdims=True)
    return z - logsumexp(z, axis=-1, keepdims=True)


def softmax_policy(theta: Any) -> np.ndarray:
    """pi(a|s) = exp(theta[s, a]) / sum_b exp(theta[s, b]): the tabular softmax, (S, A).

    Sutton & Barto (2018), equation (13.2) (soft-max in action preferences). Computed as
    exp of the log-softmax of each row shifted by its maximum, which neither overflows
    for huge logits nor loses the rows whose logits are all very negative.
    """
    return np.exp(_log_softmax(_logits(theta)))


def softmax_score(theta: Any, s: int, a: int) -> np.ndarray:
    """grad_theta log pi(a|s) for the tabular softmax policy: an (S, A) array.

    d log pi(a|s) / d theta[s', b] = 1{s' = s} (1{b = a} - pi(b|s)) (Sutton & Barto
    2018, exercise 13.3; Williams 1992): row s is onehot(a) - pi(.|s), the
    other rows are 0. Its pi(.|s)-expectation is zero, which is why baselines leave the
    gradient unbiased.
    """
    t = _logits(theta)
    S, A = t.shape
    for name, value, n in (("s", s, S), ("a", a, A)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise ValueError(f"{name} must be an integer index, got {value!r}")
        if not 0 <= int(value) < n:
            raise ValueError(f"{name} = {int(value)} is out of range [0, {n})")
    pi_s = np.exp(_log_softmax(t[s]))
    g = np.zeros_like(t)
    g[s] = -pi_s
    g[s, a] += 1.0
    return g


# ---------------------------------------------------------------------------- returns
def _flags(x: Any, name: str, T: int) -> np.ndarray:
    """A boolean array of shape (T,), or a ValueError (0/1 integers are accepted)."""
    arr = np.asarray(x)
    if arr.shape != (T,):
        raise ValueError(f"{name} must have shape ({T},), got {arr.shape}")
    if arr.dtype != np.bool_:
        if not np.issubdtype(arr.dtype, np.integer) or np.any((arr != 0) & (arr != 1)):
            raise ValueError(f"{name} must hold booleans (or 0/1), not {arr.dtype}")
    return arr.astype(bool)


def _unit(x: Any, name: str) -> float:
    """A number in [0, 1], or a ValueError."""
    if isinstance(x, bool) or not isinstance(x, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a number in [0, 1], got {x!r}")
    v = float(x)
    if not 0.0 <= v <= 1.0:  # also rejects NaN
        raise ValueError(f"{name} must be in [0, 1], got {v!r}")
    return v


def reward_to_go(rewards: Any, gamma: float, episode_end: Any) -> np.ndarray:
    """G_t = sum_{k >= 0} gamma^k r_{t+k} up to the end of t's episode: shape (T,).

    The return from step t (Sutton & Barto 2018, equation (3.8)), computed backward as
    G_t = r_t + gamma (1 - episode_end_t) G_{t+1}, G_T = 0: the sum restarts after every
    step with ``episode_end[t]`` True, so nothing of one episode leaks into the previous
    one. It does not bootstrap: a truncated episode's return stops at the truncation
    (add gamma V(s_T) to its last reward to bootstrap, as :func:`gae` does with lambda =
    1). In REINFORCE (Williams 1992) the weight of grad log pi(a_t|s_t) is G_t, the
    "reward to go", which drops the rewards before t (they are independent of a_t, so
    their terms have mean zero). Checked by ``unbiased-baseline``, ``gae-limits``.
    """
    r = real_array(rewards, "rewards", ndim=1)
    g = _unit(gamma, "gamma")
    end = _flags(episode_end, "episode_end", r.size)
    G = np.empty_like(r)
    acc = 0.0
    for t in range(r.size - 1, -1, -1):
        acc = r[t] + (0.0 if end[t] else g * acc)
        G[t] = acc
    return G


def reinforce_loss(log_probs: Any, returns: Any, baseline: Any = None) -> float:
    """L = -(1/T) sum_t log pi(a_t|s_t) (G_t - b(s_t)): the REINFORCE surrogate loss.

    Its gradient -(1/T) sum_t grad log pi(a_t|s_t) (G_t - b(s_t)) is minus the REINFORCE
    estimate of grad J (Williams 1992, with the baseline b as the reinforcement
    baseline; Sutton & Barto 2018, section 13.4). ``returns`` and
    ``baseline`` (shape (T,), or None for b = 0) are constants: only ``log_probs``
    carries the gradient, so in autodiff code they are wrapped in a stop-gradient.
    Checked by ``unbiased-baseline``.
    """
    lp = real_array(log_probs, "log_probs", ndim=1)
    G = real_array(returns, "returns", ndim=1)
    if G.shape != lp.shape or lp.size == 0:
        shapes = f"{lp.shape} and {G.shape}"
        raise ValueError(f"log_probs and returns need one shape (T,), T > 0: {shapes}")
    b = np.zeros_like(G)
    if baseline is not None:
        b = real_array(baseline, "baseline", ndim=1)
    if b.shape != G.shape:
        raise ValueError(f"baseline must have the shape {G.shape}, not {b.shape}")
    return float(-np.mean(lp * (G - b)))


def optimal_constant_baseline(scores: Any, returns: Any, weights: Any = None) -> float:
    """b* = E[|g|^2 R] / E[|g|^2]: the constant baseline of least variance.

    For the whole-trajectory estimator (R(tau) - b) g(tau), g(tau) = sum_t grad log
    pi(a_t|s_t), the variance E|(R - b) g|^2 - |grad J|^2 is a parabola in b minimized
    at b* (Greensmith, Bartlett and Baxter 2004; Weaver and Tao 2001).
    ``scores`` is (N, d), one g(tau) per trajectory (flattened), ``returns`` (N,) the
    R(tau), and ``weights`` (N,) their probabilities (None: equal weights, the sample
    estimate). When every g is zero (A = 1, or a deterministic policy) every b has
    variance zero and 0 is returned. Checked by ``optimal-constant-baseline``.
    """
    g = real_array(scores, "scores")
    if g.ndim == 1:
        g = g[:, None]
    if g.ndim != 2 or g.shape[0] == 0:
        raise ValueError(f"scores must have shape (N, d), N >= 1: {np.shape(scores)}")
    R = real_array(returns, "returns", ndim=1)
    if R.shape != (g.shape[0],):
        raise ValueError(f"returns must have shape ({g.shape[0]},), got {R.shape}")
    if weights is None:
        w = np.full(R.shape, 1.0 / R.size)
    else:
        w = real_array(weights, "weights", ndim=1)
        if w.shape != R.shape or np.any(w < 0) or w.sum() <= 0:
            raise ValueError(f"weights must be {R.shape} non-negative numbers, sum > 0")
    sq = np.einsum("nd,nd->n", g, g)
    denominator = float(w @ sq)
    return 0.0 if denominator == 0.0 else float((w * sq) @ R) / denominator


def gae(
    rewards: Any,
    values: Any,
    next_values: Any,
    terminated: Any,
    episode_end: Any,
    gamma: float,
    lam: float,
) -> np.ndarray:
    """Generalized advantages A_t = sum_k (gamma lam)^k delta_{t+k}, within episodes.

    Schulman et al. (2016), equations (11)-(16), computed backward: delta_t = r_t +
    gamma (1 - terminated_t) V(s_{t+1}) - V(s_t), A_t = delta_t + gamma lam (1 -
    episode_end_t) A_{t+1}, A_T = 0, with ``values[t]`` = V(s_t) and ``next_values[t]``
    = V(s_{t+1}), the value of the next observation, which at a time-limit truncation is
    the final observation of the episode (``episode_end`` is terminated or truncated): a
    truncated step still bootstraps, and no advantage flows from one episode into the
    previous one. Departure from the paper, which writes one infinite trajectory:
    episode ends and truncation bootstrapping, as in rlax's
    ``truncated_generalized_advantage_estimation`` and CleanRL's PPO. lambda = 0 gives
    the TD error, lambda = 1 the Monte Carlo return minus V. Checked by ``gae-limits``.
    """
    r = real_array(rewards, "rewards", ndim=1)
    T = r.size
    v = real_array(values, "values", ndim=1)
    nv = real_array(next_values, "next_values", ndim=1)
    for name, arr in (("values", v), ("next_values", nv)):
        if arr.shape != (T,):
            raise ValueError(f"{name} must have shape ({T},), got {arr.shape}")
    term = _flags(terminated, "terminated", T)
    end = _flags(episode_end, "episode_end", T)
    if np.any(term & ~end):
        t = int(np.flatnonzero(term & ~end)[0])
        raise ValueError(f"step {t} is terminated, so episode_end[{t}] must be True")
    g, lm = _unit(gamma, "gamma"), _unit(lam, "lam")
    delta = r + g * np.where(term, 0.0, nv) - v
    A = np.empty_like(delta)
    acc = 0.0
    for t in range(T - 1, -1, -1):
        acc = delta[t] + (0.0 if end[t] else g * lm * acc)
        A[t] = acc
    return A


# ---------------------------------------------------------------------------- PPO, KL
def ppo_clip_objective(ratio: Any, advantages: Any, epsilon: float = 0.2) -> np.ndarray:
    """min(r A, clip(r, 1 - eps, 1 + eps) A) per sample: PPO's clipped surrogate.

    Schulman et al. (2017), equation (7), with r = pi_theta(a|s) / pi_theta_old(a|s) the
    probability ratio and A the advantage estimate; the objective is its mean over the
    samples (its negative is the loss). The minimum makes it a pessimistic bound on the
    unclipped r A: it ignores a change of r that would improve the objective beyond [1 -
    eps, 1 + eps], and keeps one that makes it worse. Checked by ``ppo-clip``.
    """
    r = real_array(ratio, "ratio")
    A = real_array(advantages, "advantages")
    if r.shape != A.shape:
        raise ValueError(f"ratio and advantages differ in shape: {r.shape}, {A.shape}")
    if np.any(r < 0):
        raise ValueError("ratio is a ratio of probabilities and must be >= 0")
    numbers = (int, float, np.integer, np.floating)
    if isinstance(epsilon, bool) or not isinstance(epsilon, numbers):
        raise ValueError(f"epsilon must be a number in [0, 1), got {epsilon!r}")
    eps = float(epsilon)
    if not 0.0 <= eps < 1.0:
        raise ValueError(f"epsilon must be in [0, 1), got {eps!r}")
    return np.minimum(r * A, np.clip(r, 1.0 - eps, 1.0 + eps) * A)


def categorical_kl(p_logits: Any, q_logits: Any) -> np.ndarray:
    """KL(p || q) = sum_a p(a) (log p(a) - log q(a)) over the last axis, from logits.

    p = softmax(p_logits), q = softmax(q_logits), with the log-probabilities computed as
    the shifted logits minus their logsumexp (never log of a rounded probability), and 0
    log 0 = 0. TRPO's constraint is its mean over states of KL(pi_old || pi_new)
    (Schulman et al. 2015, equation (12)). Checked by ``ppo-clip``.
    """
    lp = real_array(p_logits, "p_logits")
    lq = real_array(q_logits, "q_logits")
    if lp.shape != lq.shape or lp.ndim == 0 or lp.shape[-1] == 0:
        shapes = f"{lp.shape} and {lq.shape}"
        raise ValueError(f"p_logits, q_logits need one shape (..., A), A > 0: {shapes}")
    log_p, log_q = _log_softmax(lp), _log_softmax(lq)
    p = np.exp(log_p)
    terms = np.where(p > 0, p * (log_p - log_q), 0.0)
    return np.maximum(terms.sum(axis=-1), 0.0)


# ---------------------------------------------------------------------------- tabular, exact
def _discounted(mdp: TabularMDP) -> float:
    if not isinstance(mdp, TabularMDP):
        raise ValueError(f"mdp must be a TabularMDP, got {type(mdp).__name__}")
    if mdp.gamma >= 1.0:
        raise ValueError(f"the discounted visitation needs gamma < 1, got {mdp.gamma}")
    return mdp.gamma


def _start(mdp: TabularMDP, rho0: Any) -> np.ndarray:
    rho = real_array(rho0, "rho0", ndim=1)
    if rho.shape != (mdp.n_states,):
        raise ValueError(f"rho0 must have shape ({mdp.n_states},), got {rho.shape}")
    if np.any(rho < 0) or abs(float(rho.sum()) - 1.0) > ROW_SUM_TOL:
        raise ValueError(f"rho0 must be a distribution (>= 0, sum 1), got {rho}")
    return rho


def discounted_visitation(mdp: TabularMDP, pi: Any, rho0: Any) -> np.ndarray:
    """d^pi(s) = (1 - gamma) sum_t gamma^t Pr(s_t = s | s_0 ~ rho0, pi): (S,), sum 1.

    The solution of d = (1 - gamma) rho0 + gamma P_pi^T d, i.e. of the linear system (I
    - gamma P_pi)^T d = (1 - gamma) rho0. Normalized as in Kakade and Langford (2002)
    and Agarwal et al. (2021); Sutton et al. (2000) and Schulman et al. (2015) use the
    unnormalized rho_pi = d^pi / (1 - gamma). Requires gamma < 1. Checked by
    ``policy-gradient-theorem``, ``performance-difference``.
    """
    gamma = _discounted(mdp)
    rho = _start(mdp, rho0)
    P_pi, _ = markov_chain(mdp, policy_matrix(mdp, pi))
    S = mdp.n_states
    b = (1.0 - gamma) * rho
    if sp.issparse(P_pi):
        M = sp.csc_array(sp.identity(S, format="csc") - gamma * sp.csc_array(P_pi).T)
        d = np.atleast_1d(spla.spsolve(M, b))
    else:
        d = np.linalg.solve((np.eye(S) - gamma * P_pi).T, b)
    return np.asarray(d, dtype=float)


def policy_value(mdp: TabularMDP, pi: Any) -> np.ndarray:
    """V^pi (S,), the solution of (I - gamma P_pi) V = R_pi (:func:`policy_evaluation`).

    Checked by ``performance-difference``.
    """
    return policy_evaluation(mdp, pi)


def policy_q(mdp: TabularMDP, pi: Any) -> np.ndarray:
    """Q^pi(s, a) = R(s, a) + gamma sum_s' P_sa(s') V^pi(s'): (S, A) (:func:`q_from_v`).

    Checked by ``performance-difference``.
    """
    return q_from_v(mdp, policy_evaluation(mdp, pi))


def exact_policy_gradient(mdp: TabularMDP, theta: Any, rho0: Any) -> np.ndarray:
    """grad_theta J(theta), J = rho0^T V^{pi_theta}, for the tabular softmax: (S, A).

    The policy gradient theorem (Sutton et al. 2000, Theorem 1) with the normalized
    d^pi: grad J = (1 / (1 - gamma)) sum_s d^pi(s) sum_a pi(a|s) grad log pi(a|s)
    Q^pi(s, a). With the softmax score (row s is onehot(a) - pi(.|s)) the sum over a
    collapses to dJ / dtheta[s, a] = d^pi(s) pi(a|s) A^pi(s, a) / (1 - gamma), A^pi =
    Q^pi - V^pi (Agarwal et al. 2021, Lemma C.1). Checked by
    ``policy-gradient-theorem``.
    """
    t = _logits(theta)
    if t.shape != (mdp.n_states, mdp.n_actions):
        S, A = mdp.n_states, mdp.n_actions
        raise ValueError(f"theta must have shape (S, A) = ({S}, {A}), got {t.shape}")
    gamma = _discounted(mdp)
    pi = softmax_policy(t)
    d = discounted_visitation(mdp, pi, rho0)
    V = policy_evaluation(mdp, pi)
    advantage = q_from_v(mdp, V) - V[:, None]
    return d[:, None] * pi * advantage / (1.0 - gamma)


def surrogate_advantage(mdp: TabularMDP, pi_old: Any, pi_new: Any, rho0: Any) -> float:
    """L_pi(pi') - eta(pi) = (1 / (1 - gamma)) sum_s d^pi(s) sum_a pi'(a|s) A^pi(s, a).

    TRPO's local approximation (Schulman et al. 2015, equation (3); Kakade and Langford
    2002): the performance difference of :func:`discounted_visitation`'s lemma with the
    new policy's visitation d^pi' replaced by the old one's d^pi. It agrees with
    eta(pi') - eta(pi) to first order at pi' = pi. Checked by ``trpo-lower-bound``.
    """
    gamma = _discounted(mdp)
    p_old, p_new = policy_matrix(mdp, pi_old), policy_matrix(mdp, pi_new)
    d = discounted_visitation(mdp, p_old, rho0)
    V = policy_evaluation(mdp, p_old)
    advantage = q_from_v(mdp, V) - V[:, None]
    return float(d @ np.einsum("sa,sa->s", p_new, advantage)) / (1.0 - gamma)


def conjugate_gradient_step(
    fisher_vector_product: Callable[[np.ndarray], np.ndarray],
    g: Any,
    max_kl: float,
    rtol: float = 1e-10,
    maxiter: int | None = None,
) -> np.ndarray:
    """TRPO's step: F^{-1} g by conjugate gradient, scaled to (1/2) s^T F s = max_kl.

    Schulman et al. (2015), Appendix C: the natural gradient direction x solves F x = g
    with F the Fisher information (the Hessian of the mean KL), using only products F v
    (``fisher_vector_product``, wrapped in a ``scipy.sparse.linalg.LinearOperator`` and
    solved by ``scipy.sparse.linalg.cg``), and the step s = sqrt(2 delta / (g^T x)) x
    meets the quadratic approximation of the constraint KL <= delta with equality. TRPO
    then backtracks along s until the true KL and the surrogate improvement are
    acceptable. ``F`` must be symmetric positive definite (add damping to the product if
    it is only semidefinite). Checked by ``trpo-lower-bound``.
    """
    gv = real_array(g, "g", ndim=1)
    if gv.size == 0:
        raise ValueError("g must be a non-empty vector")
    numbers = (int, float, np.integer, np.floating)
    if isinstance(max_kl, bool) or not isinstance(max_kl, numbers):
        raise ValueError(f"max_kl must be a positive number, got {max_kl!r}")
    delta = float(max_kl)
    if not (np.isfinite(delta) and delta > 0):
        raise ValueError(f"max_kl must be a positive finite number, got {delta!r}")
    n = gv.size

    def matvec(v: np.ndarray) -> np.ndarray:
        return np.asarray(fisher_vector_product(np.ravel(v)), dtype=float)

    F = spla.LinearOperator((n, n), matvec=matvec)
    iterations = maxiter if maxiter is not None else 10 * n
    x, info = spla.cg(F, gv, rtol=rtol, atol=0.0, maxiter=iterations)
    if info != 0:
        raise ValueError(f"conjugate gradient did not converge (info = {info})")
    gx = float(gv @ x)
    if gx <= 0.0:
        if np.all(gv == 0):
            return np.zeros(n)
        raise ValueError(f"g^T F^-1 g = {gx!r} <= 0: F is not positive definite")
    return np.sqrt(2.0 * delta / gx) * x
