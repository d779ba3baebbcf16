"""Continuous-state MDPs: discretization, model learning, fitted value iteration.

The notes (CS229 lecture notes, Part XIII section 4, "Continuous state MDPs") give three
ways to act in an MDP whose state s lives in R^d: discretize the state space and plan in
the resulting finite MDP (section 4.1), learn a model s_{t+1} = A s_t + B a_t (+ noise) of
the dynamics from trajectories (section 4.2.1), and approximate the value function by
fitted value iteration, V(s) = theta^T phi(s) (section 4.2.2). This module has all three,
plus the two facts that explain when the third one works: an averager (a non-expansive
approximator) keeps value iteration a gamma-contraction (Gordon 1995), linear regression
need not (Tsitsiklis and Van Roy 1996).

States are arrays of shape (n, d), one row per state; ``low`` and ``high`` (d,) bound the
box of a grid; actions are indices 0..A-1 unless stated otherwise.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg
import scipy.sparse as sp

from ._validate import real_array as _real
from .mdp import TabularMDP

__all__ = [
    "grid_points",
    "interpolation_weights",
    "nearest_vertex",
    "discretize_by_interpolation",
    "discretize_by_sampling",
    "interpolate_values",
    "grid_policy",
    "discretization_cost",
    "transitions_from_trajectories",
    "fit_linear_model",
    "fit_feature_model",
    "noise_covariance",
    "sample_linear_model",
    "discounted_lqr",
    "quadratic_features",
    "quadratic_form",
    "fitted_vi_targets",
    "fit_values",
    "FittedVIResult",
    "fitted_value_iteration",
    "greedy_actions",
    "fitted_q_iteration",
    "lqr_fitted_value_iteration",
    "kernel_weights",
    "nearest_neighbour_weights",
    "averager_backup",
    "averager_value_iteration",
]

Dynamics = Callable[[np.ndarray, int], np.ndarray]


# ---------------------------------------------------------------------------- validation


def _gamma(gamma: Any) -> float:
    g = float(gamma)
    if not 0.0 <= g < 1.0:
        raise ValueError(
            f"gamma must be in [0, 1) for a continuous-state MDP, got {gamma!r}"
        )
    return g


def _box(
    low: Any, high: Any, resolution: Any
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    lo = _real(low, "low", 1)
    hi = _real(high, "high", 1)
    if lo.shape != hi.shape or lo.size == 0:
        raise ValueError(
            f"low and high must have the same shape (d,), got {lo.shape} and {hi.shape}"
        )
    if np.any(hi <= lo):
        i = int(np.flatnonzero(hi <= lo)[0])
        raise ValueError(
            f"the box is empty in dimension {i}: low = {lo[i]!r} >= high = {hi[i]!r}"
        )
    res = np.broadcast_to(np.asarray(resolution), lo.shape)
    if not np.issubdtype(res.dtype, np.integer) or np.any(res < 2):
        raise ValueError(
            f"resolution must be integers >= 2 (vertices per dimension), got {resolution!r}"
        )
    with np.errstate(over="ignore"):
        spacing = (hi - lo) / (res - 1)
    bad = ~(np.isfinite(spacing) & (spacing >= np.finfo(float).tiny))
    if np.any(bad):  # a subnormal or infinite spacing makes the weights negative or NaN
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"the grid spacing in dimension {i} is {float(spacing[i])!r}: (high - low) / "
            "(resolution - 1) must be a finite normal float"
        )
    return lo, hi, res.astype(np.int64)


def _states(x: Any, d: int, name: str = "states") -> np.ndarray:
    arr = _real(x, name, 2)
    if arr.shape[1] != d:
        raise ValueError(f"{name} must have shape (n, {d}), got {arr.shape}")
    return arr


# ---------------------------------------------------------------------------- discretization
def grid_points(low: Any, high: Any, resolution: Any) -> np.ndarray:
    """The vertices of a regular grid over the box [low, high], shape (prod(resolution), d).

    Vertex ``i`` has multi-index ``np.unravel_index(i, resolution)`` (C order: the last
    dimension varies fastest). CS229 notes, Part XIII section 4.1 (discretization).
    """
    lo, hi, res = _box(low, high, resolution)
    axes = [np.linspace(lo[i], hi[i], res[i]) for i in range(lo.size)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, lo.size)


def interpolation_weights(
    states: Any, low: Any, high: Any, resolution: Any
) -> tuple[np.ndarray, np.ndarray]:
    """Multilinear interpolation: the 2^d vertices around each state and their weights.

    For a state s in the cell with lower corner index c and fractional position
    u = (s - x_c) / h in [0, 1]^d, vertex c + b (b in {0, 1}^d) gets weight
    prod_i u_i^{b_i} (1 - u_i)^{1 - b_i}; the weights are non-negative, sum to 1, and
    reproduce s: sum_b w_b x_{c+b} = s. Returns ``(index, weight)``, both (n, 2^d).
    Departure: states outside the box are first clipped onto it (the grid knows nothing
    beyond its box). Munos and Moore (2002), section 3; Gordon (1995).
    """
    lo, hi, res = _box(low, high, resolution)
    s = _states(states, lo.size)
    d = lo.size
    h = (hi - lo) / (res - 1)
    z = (np.clip(s, lo, hi) - lo) / h
    c = np.minimum(np.floor(z).astype(np.int64), res - 2)
    u = z - c
    # (2^d, d)
    corners = np.array(list(itertools.product((0, 1), repeat=d)), dtype=np.int64)
    idx = np.ravel_multi_index(
        tuple((c[:, None, :] + corners[None]).transpose(2, 0, 1)), tuple(res)
    )
    w = np.prod(
        np.where(corners[None] == 1, u[:, None, :], 1.0 - u[:, None, :]), axis=2
    )
    return idx, w


def nearest_vertex(states: Any, low: Any, high: Any, resolution: Any) -> np.ndarray:
    """Index of the grid vertex nearest to each state (states clipped onto the box), shape (n,)."""
    lo, hi, res = _box(low, high, resolution)
    s = _states(states, lo.size)
    h = (hi - lo) / (res - 1)
    # the spacing h is a normal float (_box), so (hi - lo) / h is k - 1 to a few ulps
    c = np.rint((np.clip(s, lo, hi) - lo) / h).astype(np.int64)
    return np.ravel_multi_index(tuple(c.T), tuple(res))


def _assemble(
    rows: np.ndarray,
    cols: np.ndarray,
    vals: np.ndarray,
    R: np.ndarray,
    gamma: float,
    n_states: int,
) -> TabularMDP:
    S, A = R.shape
    # int32 indices halve the index memory
    index = np.int32 if S * A < 2**31 else np.int64
    P = sp.csr_array(
        (vals, (rows.astype(index), cols.astype(index))), shape=(S * A, n_states)
    )
    return TabularMDP(P, R, gamma)


def discretize_by_interpolation(
    dynamics: Dynamics,
    reward: Callable[[np.ndarray, int], np.ndarray],
    low: Any,
    high: Any,
    resolution: Any,
    n_actions: int,
    gamma: float,
    terminal: Callable[[np.ndarray], np.ndarray] | None = None,
) -> TabularMDP:
    """A known deterministic dynamics s' = f(s, a) on a grid, as a sparse TabularMDP.

    P_{x a}(x_j) = w_j(f(x, a)): from each vertex x the successor f(x, a) is spread over the
    2^d vertices of its cell with the multilinear weights of :func:`interpolation_weights`;
    R(x, a) = reward(x, a). With ``terminal`` (a mask function on states), the MDP has one
    more state, index prod(resolution), absorbing with zero reward, which the successors
    with terminal(f(x, a)) enter instead, and terminal vertices step into it too.
    Munos and Moore (2002); Kushner and Dupuis (2001) (Markov chain approximation).
    Checked by ``discretization-converges``.
    """
    lo, hi, res = _box(low, high, resolution)
    g = _gamma(gamma)
    X = grid_points(lo, hi, res)
    N = X.shape[0]
    A = int(n_actions)
    S = N + (terminal is not None)
    R = np.zeros((S, A))
    rows, cols, vals = [], [], []
    end = (
        np.zeros(N, dtype=bool)
        if terminal is None
        else np.asarray(terminal(X), dtype=bool)
    )
    for a in range(A):
        Y = _states(dynamics(X, a), lo.size, f"dynamics(X, {a})")
        R[:N, a] = np.where(end, 0.0, _real(reward(X, a), f"reward(X, {a})", 1))
        idx, w = interpolation_weights(Y, lo, hi, res)
        into_end = (
            end.copy()
            if terminal is None
            else end | np.asarray(terminal(Y), dtype=bool)
        )
        r = np.repeat(np.arange(N) * A + a, idx.shape[1])
        keep = ~np.repeat(into_end, idx.shape[1])
        rows += [r[keep], np.flatnonzero(into_end) * A + a]
        cols += [idx.ravel()[keep], np.full(int(into_end.sum()), N)]
        vals += [w.ravel()[keep], np.ones(int(into_end.sum()))]
    if terminal is not None:
        rows.append(N * A + np.arange(A))
        cols.append(np.full(A, N))
        vals.append(np.ones(A))
    return _assemble(
        np.concatenate(rows), np.concatenate(cols), np.concatenate(vals), R, g, S
    )


def discretize_by_sampling(
    sample_next: Callable[[np.ndarray, int, int, np.random.Generator], np.ndarray],
    reward: Callable[[np.ndarray, int], np.ndarray],
    low: Any,
    high: Any,
    resolution: Any,
    n_actions: int,
    gamma: float,
    n_samples: int,
    rng: np.random.Generator,
    terminal: Callable[[np.ndarray], np.ndarray] | None = None,
) -> TabularMDP:
    """A simulator on a grid, as a sparse TabularMDP with estimated transition probabilities.

    P_{x a}(x_j) = (1/m) #{i : nearest_vertex(s'_i) = x_j}, s'_1..s'_m drawn from the
    simulator at (x, a): the notes' discretization, with each vertex standing for its
    cell, and P_sa estimated by the frequencies of m = ``n_samples`` simulated moves
    (CS229 notes, Part XIII sections 4.1 and 4.2). ``sample_next(X, a, m, rng)`` returns
    (N, m, d) next states. ``terminal`` as in :func:`discretize_by_interpolation`.
    """
    lo, hi, res = _box(low, high, resolution)
    g = _gamma(gamma)
    if int(n_samples) < 1:
        raise ValueError(f"n_samples must be >= 1, got {n_samples!r}")
    m = int(n_samples)
    X = grid_points(lo, hi, res)
    N, d = X.shape
    A = int(n_actions)
    S = N + (terminal is not None)
    R = np.zeros((S, A))
    end = (
        np.zeros(N, dtype=bool)
        if terminal is None
        else np.asarray(terminal(X), dtype=bool)
    )
    rows, cols, vals = [], [], []
    for a in range(A):
        Y = _real(sample_next(X, a, m, rng), f"sample_next(X, {a})", 3)
        if Y.shape != (N, m, d):
            raise ValueError(
                f"sample_next(X, {a}, {m}, rng) must have shape {(N, m, d)}, got {Y.shape}"
            )
        R[:N, a] = np.where(end, 0.0, _real(reward(X, a), f"reward(X, {a})", 1))
        flat = Y.reshape(-1, d)
        j = nearest_vertex(flat, lo, hi, res)
        if terminal is not None:
            j = np.where(
                np.asarray(terminal(flat), dtype=bool) | np.repeat(end, m), N, j
            )
        rows.append(np.repeat(np.arange(N) * A + a, m))
        cols.append(j)
        vals.append(np.full(N * m, 1.0 / m))
    if terminal is not None:
        rows.append(N * A + np.arange(A))
        cols.append(np.full(A, N))
        vals.append(np.ones(A))
    return _assemble(
        np.concatenate(rows), np.concatenate(cols), np.concatenate(vals), R, g, S
    )


def interpolate_values(
    V: Any, states: Any, low: Any, high: Any, resolution: Any
) -> np.ndarray:
    """V(s) = sum_j w_j(s) V(x_j): the grid's values read back at continuous states, shape (n,).

    ``V`` holds one value per vertex (extra entries, such as a terminal state's, are
    ignored).
    """
    idx, w = interpolation_weights(states, low, high, resolution)
    v = _real(V, "V", 1)
    n_vertices = int(np.prod(_box(low, high, resolution)[2]))
    if v.size < n_vertices:
        raise ValueError(
            f"V must have at least {n_vertices} entries (one per vertex), got {v.size}"
        )
    return np.einsum("nk,nk->n", w, v[idx])


def grid_policy(
    policy: Any, states: Any, low: Any, high: Any, resolution: Any
) -> np.ndarray:
    """The discretized policy mapped back to continuous states: pi(s) = pi(nearest vertex of s)."""
    pi = np.asarray(policy)
    if pi.ndim != 1 or not np.issubdtype(pi.dtype, np.integer):
        raise ValueError(
            f"policy must be a 1-D integer array, got dtype {pi.dtype} and shape {pi.shape}"
        )
    return pi[nearest_vertex(states, low, high, resolution)]


def discretization_cost(
    resolution: int, dim: int, n_actions: int, successors: int | None = None
) -> dict[str, int]:
    """How big the discretized MDP is: states k^d, and the bytes of its transition model.

    ``states`` = k^d; ``dense_bytes`` = 8 S A S for an (S, A, S) float64 array;
    ``sparse_bytes`` = 12 nnz + 4 (S A + 1) for a CSR matrix with float64 data and int32
    indices, where nnz = S A times ``successors`` per row (2^d for multilinear
    interpolation, the default). The curse of dimensionality (Bellman 1957; CS229 notes,
    Part XIII section 4.1): both grow exponentially in d.
    """
    k, d, A = int(resolution), int(dim), int(n_actions)
    if k < 2 or d < 1 or A < 1:
        raise ValueError(
            f"need resolution >= 2, dim >= 1, n_actions >= 1, got {resolution}, {dim}, {n_actions}"
        )
    S = k**d
    nnz = S * A * (2**d if successors is None else int(successors))
    return {
        "states": S,
        "nonzeros": nnz,
        "dense_bytes": 8 * S * A * S,
        "sparse_bytes": 12 * nnz + 4 * (S * A + 1),
    }


# ---------------------------------------------------------------------------- model learning
def transitions_from_trajectories(
    states: list[Any], actions: list[Any]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stack trajectories s_0, a_0, s_1, ..., s_T into (s_t, a_t, s_{t+1}) arrays.

    ``states[i]`` has shape (T_i + 1, d), ``actions[i]`` shape (T_i, m) (or (T_i,) for scalar
    actions). The notes' m trials of T steps each (CS229 notes, Part XIII section 4.2.1).
    """
    if len(states) != len(actions) or not states:
        raise ValueError(
            f"need one action sequence per trajectory, got {len(states)} and {len(actions)}"
        )
    S_t, A_t, S_tp1 = [], [], []
    for i, (s, a) in enumerate(zip(states, actions, strict=True)):
        s = _real(s, f"states[{i}]", 2)
        a = _real(a, f"actions[{i}]")
        a = a[:, None] if a.ndim == 1 else a
        if a.shape[0] != s.shape[0] - 1:
            raise ValueError(
                f"trajectory {i}: {s.shape[0]} states need {s.shape[0] - 1} actions, got {a.shape[0]}"
            )
        S_t.append(s[:-1])
        A_t.append(a)
        S_tp1.append(s[1:])
    return np.concatenate(S_t), np.concatenate(A_t), np.concatenate(S_tp1)


def fit_linear_model(s_t: Any, a_t: Any, s_tp1: Any) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) = argmin sum_t ||s_{t+1} - (A s_t + B a_t)||^2, by ``numpy.linalg.lstsq``.

    The notes' model learning, CS229 lecture notes Part XIII section 4.2.1, equation
    argmin_{A,B} sum_i sum_t ||s_{t+1}^(i) - (A s_t^(i) + B a_t^(i))||_2^2. Checked by
    ``least-squares-model-recovery``.
    """
    s = _real(s_t, "s_t", 2)
    a = _real(a_t, "a_t")
    a = a[:, None] if a.ndim == 1 else a
    y = _real(s_tp1, "s_tp1", 2)
    if not (s.shape[0] == a.shape[0] == y.shape[0]) or y.shape[1] != s.shape[1]:
        raise ValueError(
            f"s_t {s.shape}, a_t {a.shape}, s_tp1 {y.shape} do not describe the same transitions"
        )
    X = np.hstack([s, a])
    W = np.linalg.lstsq(X, y, rcond=None)[0]  # (d + m, d): s_{t+1}^T = [s_t^T a_t^T] W
    d = s.shape[1]
    return W[:d].T.copy(), W[d:].T.copy()


def fit_feature_model(phi_sa: Any, s_tp1: Any) -> np.ndarray:
    """W = argmin sum_t ||s_{t+1} - W^T phi(s_t, a_t)||^2: a model nonlinear in (s, a), linear in W.

    The notes' remark that "one can also use other loss functions or features of the state
    and action" (CS229 notes, Part XIII section 4.2.1). Returns W of shape (p, d).
    """
    X = _real(phi_sa, "phi_sa", 2)
    y = _real(s_tp1, "s_tp1", 2)
    if X.shape[0] != y.shape[0]:
        raise ValueError(f"phi_sa has {X.shape[0]} rows, s_tp1 has {y.shape[0]}")
    return np.asarray(np.linalg.lstsq(X, y, rcond=None)[0])


def noise_covariance(residuals: Any, n_params: int) -> np.ndarray:
    """Sigma = E^T E / (n - p): the unbiased covariance of the residuals s_{t+1} - (A s_t + B a_t).

    The stochastic model s_{t+1} = A s_t + B a_t + eps_t, eps_t ~ N(0, Sigma), of the notes
    (CS229 notes, Part XIII section 4.2.1), with Sigma estimated from the fit's residuals;
    p is the number of fitted coefficients per output (d + m for (A, B)).
    """
    E = _real(residuals, "residuals", 2)
    n, p = E.shape[0], int(n_params)
    if n <= p:
        raise ValueError(
            f"need more residuals than fitted parameters, got n = {n} <= p = {p}"
        )
    return np.asarray(E.T @ E / (n - p))


def sample_linear_model(
    A: Any, B: Any, Sigma: Any, s: Any, a: Any, k: int, rng: np.random.Generator
) -> np.ndarray:
    """k draws of s' = A s + B a + eps, eps ~ N(0, Sigma), for each row of (s, a): shape (n, k, d)."""
    A_ = _real(A, "A", 2)
    B_ = _real(B, "B", 2)
    s_ = _states(s, A_.shape[1], "s")
    a_ = _real(a, "a")
    a_ = a_[:, None] if a_.ndim == 1 else a_
    mean = s_ @ A_.T + a_ @ B_.T
    eps = rng.multivariate_normal(
        np.zeros(A_.shape[0]), _real(Sigma, "Sigma", 2), size=(s_.shape[0], int(k))
    )
    return np.asarray(mean[:, None, :] + eps)


def discounted_lqr(
    A: Any, B: Any, Q: Any, R: Any, gamma: float
) -> tuple[np.ndarray, np.ndarray]:
    """(P, K) of the discounted linear-quadratic regulator, by ``scipy.linalg.solve_discrete_are``.

    Minimize E sum_t gamma^t (s_t^T Q s_t + a_t^T R a_t) subject to s_{t+1} = A s_t + B a_t
    + w_t. The cost-to-go is s^T P s + gamma/(1 - gamma) tr(P Sigma_w) with
    P = Q + gamma A^T P A - gamma^2 A^T P B (R + gamma B^T P B)^{-1} B^T P A, and the
    optimal action a = -K s, K = gamma (R + gamma B^T P B)^{-1} B^T P A. The discount is
    folded into the dynamics (sqrt(gamma) A, sqrt(gamma) B) to use the undiscounted solver.
    Bertsekas (2017), section 3.1; CS229 lecture notes on LQR.
    """
    g = float(gamma)
    if not 0.0 < g <= 1.0:
        raise ValueError(f"gamma must be in (0, 1], got {gamma!r}")
    A_, B_, Q_, R_ = (
        _real(x, n, 2) for x, n in ((A, "A"), (B, "B"), (Q, "Q"), (R, "R"))
    )
    P = scipy.linalg.solve_discrete_are(np.sqrt(g) * A_, np.sqrt(g) * B_, Q_, R_)
    K = g * np.linalg.solve(R_ + g * B_.T @ P @ B_, B_.T @ P @ A_)
    return P, K


# ---------------------------------------------------------------------------- fitted VI
def quadratic_features(s: Any) -> np.ndarray:
    """phi(s) = (1, s_i s_j for i <= j): the features in which an LQR value function is linear.

    Shape (n, 1 + d(d+1)/2); see :func:`quadratic_form` for the inverse map.
    """
    x = _real(s, "s", 2)
    i, j = np.triu_indices(x.shape[1])
    return np.hstack([np.ones((x.shape[0], 1)), x[:, i] * x[:, j]])


def quadratic_form(theta: Any, d: int) -> tuple[np.ndarray, float]:
    """(M, c) with theta^T phi(s) = s^T M s + c for phi = :func:`quadratic_features`."""
    th = _real(theta, "theta", 1)
    i, j = np.triu_indices(int(d))
    if th.size != 1 + i.size:
        raise ValueError(
            f"theta must have 1 + d(d+1)/2 = {1 + i.size} entries, got {th.size}"
        )
    M = np.zeros((d, d))
    M[i, j] = th[1:]
    M = (M + M.T) / 2.0
    return M, float(th[0])


def fitted_vi_targets(r_s: Any, v_next: Any, gamma: float) -> np.ndarray:
    """y^(i) = max_a [R(s^(i)) + gamma (1/k) sum_j V(s'_j)], s'_1..s'_k ~ P_{s^(i) a}.

    ``r_s`` is (n,) (the notes' R(s)) or (n, A) (R(s, a)); ``v_next`` is (n, A, k), the
    values of the k sampled next states (zero for terminal ones). CS229 lecture notes,
    Part XIII section 4.2.2 (fitted value iteration, the inner loop).
    """
    v = _real(v_next, "v_next", 3)
    r = _real(r_s, "r_s")
    r = r[:, None] if r.ndim == 1 else r
    if r.shape[0] != v.shape[0] or r.shape[1] not in (1, v.shape[1]):
        raise ValueError(
            f"r_s of shape {np.shape(r_s)} does not match v_next of shape {v.shape}"
        )
    return np.asarray(np.max(r + _gamma(gamma) * v.mean(axis=2), axis=1))


def fit_values(phi_s: Any, y: Any) -> np.ndarray:
    """theta = argmin_theta (1/2) sum_i (theta^T phi(s^(i)) - y^(i))^2, by ``numpy.linalg.lstsq``.

    The notes' supervised-learning step of fitted value iteration (Part XIII section 4.2.2).
    """
    X = _real(phi_s, "phi_s", 2)
    t = _real(y, "y", 1)
    if X.shape[0] != t.shape[0]:
        raise ValueError(f"phi_s has {X.shape[0]} rows, y has {t.shape[0]} entries")
    return np.asarray(np.linalg.lstsq(X, t, rcond=None)[0])


@dataclass(frozen=True)
class FittedVIResult:
    """``theta`` the final weights; ``thetas[k]`` the weights after iteration k (thetas[0] = theta0)."""

    theta: np.ndarray
    thetas: np.ndarray


SampleNext = Callable[
    [np.ndarray, int, int, np.random.Generator], tuple[np.ndarray, np.ndarray]
]


def _next_values(
    sample_next: SampleNext,
    features: Callable[[np.ndarray], np.ndarray],
    states: np.ndarray,
    n_actions: int,
    k: int,
    rng: np.random.Generator,
) -> list[tuple[np.ndarray, np.ndarray]]:
    """For each action: features of the k sampled next states (n k, p) and their (n, k) terminal mask."""
    out = []
    n, d = states.shape
    for a in range(n_actions):
        nxt, done = sample_next(states, a, k, rng)
        nxt = _real(nxt, f"sample_next(states, {a})", 3)
        if nxt.shape[:2] != (n, k):
            raise ValueError(
                f"sample_next(states, {a}, {k}, rng) must return (n, k, d) = ({n}, {k}, {d}) states"
            )
        # (n k, p): one BLAS product per use
        phi = _real(features(nxt.reshape(n * k, -1)), "features(s')", 2)
        out.append((phi, np.asarray(done, dtype=bool).reshape(n, k)))
    return out


def fitted_value_iteration(
    states: Any,
    n_actions: int,
    sample_next: SampleNext,
    reward: Callable[[np.ndarray], np.ndarray],
    features: Callable[[np.ndarray], np.ndarray],
    gamma: float,
    n_iterations: int,
    rng: np.random.Generator,
    k: int = 1,
    theta0: Any = None,
) -> FittedVIResult:
    """Fitted value iteration with V(s) = theta^T phi(s), as in the notes.

    1. Sample states s^(1), ..., s^(n) (given, ``states``); initialize theta := 0.
    2. Repeat: for i = 1..n and each action a, sample s'_1, ..., s'_k ~ P_{s^(i) a} from the
       model and set q(a) = R(s^(i)) + gamma (1/k) sum_j V(s'_j); y^(i) = max_a q(a); then
       theta := argmin_theta (1/2) sum_i (theta^T phi(s^(i)) - y^(i))^2.

    CS229 lecture notes, Part XIII section 4.2.2. ``sample_next(states, a, k, rng)`` returns
    ((n, k, d) next states, (n, k) terminal mask); terminal next states have V = 0 (the
    episode ends there). Departure: the next states are drawn once, before the loop, and
    reused in every iteration (the notes draw them afresh; with a deterministic model, k = 1,
    the two are the same), which makes each iteration a fixed map of theta. Checked by
    ``linear-fitted-vi-diverges``.
    """
    S = _real(states, "states", 2)
    g = _gamma(gamma)
    A, K = int(n_actions), int(k)
    if A < 1 or K < 1 or int(n_iterations) < 0:
        raise ValueError(
            f"need n_actions >= 1, k >= 1, n_iterations >= 0, got {n_actions}, {k}, {n_iterations}"
        )
    phi_s = _real(features(S), "features(states)", 2)
    r = _real(reward(S), "reward(states)", 1)
    nxt = _next_values(sample_next, features, S, A, K, rng)
    theta = (
        np.zeros(phi_s.shape[1])
        if theta0 is None
        else _real(theta0, "theta0", 1).copy()
    )
    thetas = [theta]
    # the design matrix never changes: fit_values(phi_s, y) = fit @ y
    fit = np.linalg.pinv(phi_s)
    for _ in range(int(n_iterations)):
        v_next = np.stack(
            [
                np.where(done, 0.0, (phi @ theta).reshape(done.shape))
                for phi, done in nxt
            ],
            axis=1,
        )
        y = fitted_vi_targets(r, v_next, g)
        theta = fit @ y
        thetas.append(theta)
    return FittedVIResult(theta, np.array(thetas))


def greedy_actions(
    states: Any,
    n_actions: int,
    sample_next: SampleNext,
    features: Callable[[np.ndarray], np.ndarray],
    theta: Any,
    rng: np.random.Generator,
    k: int = 1,
) -> np.ndarray:
    """pi(s) = argmax_a (1/k) sum_j V(s'_j), s'_j ~ P_sa: the greedy policy of a fitted V.

    The notes' policy for fitted value iteration, pi(s) = argmax_a E_{s' ~ P_sa}[V(s')]
    (CS229 lecture notes, Part XIII section 4.2.2; the reward R(s) does not depend on a).
    Terminal next states count V = 0. Ties go to the lowest action.
    """
    S = _real(states, "states", 2)
    th = _real(theta, "theta", 1)
    nxt = _next_values(sample_next, features, S, int(n_actions), int(k), rng)
    q = np.stack(
        [
            np.where(done, 0.0, (phi @ th).reshape(done.shape)).mean(axis=1)
            for phi, done in nxt
        ],
        axis=1,
    )
    return np.argmax(q, axis=1).astype(np.int64)


def fitted_q_iteration(
    phi_sa: Any,
    r_t: Any,
    phi_next: Any,
    discount_t: Any,
    n_iterations: int,
    theta0: Any = None,
) -> FittedVIResult:
    """Fitted Q-iteration with Q(s, a) = theta^T phi(s, a), on a fixed batch of transitions.

    theta_{k+1} = argmin_theta sum_t (theta^T phi(s_t, a_t) - y_t)^2 with
    y_t = r_t + discount_t max_a' theta_k^T phi(s_{t+1}, a'), where discount_t = gamma
    (0 when s_{t+1} is terminal). ``phi_sa`` is (n, p), ``phi_next`` is (n, A, p), the
    features of s_{t+1} with every action. Ernst, Geurts and Wehenkel (2005), with linear
    regression in place of their tree ensembles.
    """
    X = _real(phi_sa, "phi_sa", 2)
    r = _real(r_t, "r_t", 1)
    F = _real(phi_next, "phi_next", 3)
    disc = _real(discount_t, "discount_t", 1)
    n, p = X.shape
    if r.shape != (n,) or disc.shape != (n,) or F.shape[0] != n or F.shape[2] != p:
        raise ValueError(
            f"phi_sa {X.shape}, r_t {r.shape}, phi_next {F.shape}, discount_t {disc.shape} disagree"
        )
    if np.any((disc < 0) | (disc >= 1)):
        raise ValueError("discount_t must be in [0, 1)")
    theta = np.zeros(p) if theta0 is None else _real(theta0, "theta0", 1).copy()
    thetas = [theta]
    # the same least-squares problem every iteration: fit_values(X, y) = fit @ y
    fit = np.linalg.pinv(X)
    for _ in range(int(n_iterations)):
        y = r + disc * np.max(F @ theta, axis=1)
        theta = fit @ y
        thetas.append(theta)
    return FittedVIResult(theta, np.array(thetas))


def lqr_fitted_value_iteration(
    A: Any,
    B: Any,
    Q: Any,
    R: Any,
    gamma: float,
    states: Any,
    n_iterations: int,
    Sigma: Any = None,
    theta0: Any = None,
) -> FittedVIResult:
    """Fitted value iteration on a linear-quadratic problem, with quadratic features.

    Reward R(s, a) = -(s^T Q s + a^T R a), model s' = A s + B a + w, w ~ N(0, Sigma),
    V(s) = theta^T phi(s) with phi = :func:`quadratic_features`. Each iteration computes
    y^(i) = max_a [R(s^(i), a) + gamma E V(s')] at the sampled states and refits theta by
    least squares, as in :func:`fitted_value_iteration`. Departures, both exact because V is
    quadratic: the action maximization is over all of R^m, in closed form
    (a* = (R - gamma B^T M B)^{-1} gamma B^T M A s for V(s) = s^T M s + c), and the mean over
    k sampled next states is replaced by its expectation E V(s') = (As+Ba)^T M (As+Ba) +
    tr(M Sigma) + c. Checked by ``lqr-fitted-vi-riccati``.
    """
    A_, B_, Q_, R_ = (
        _real(x, n, 2) for x, n in ((A, "A"), (B, "B"), (Q, "Q"), (R, "R"))
    )
    d, m = B_.shape
    g = _gamma(gamma)
    S = _states(states, d)
    W = np.zeros((d, d)) if Sigma is None else _real(Sigma, "Sigma", 2)
    phi_s = quadratic_features(S)
    theta = (
        np.zeros(phi_s.shape[1])
        if theta0 is None
        else _real(theta0, "theta0", 1).copy()
    )
    thetas = [theta]
    for _ in range(int(n_iterations)):
        M, c = quadratic_form(theta, d)
        H = R_ - g * B_.T @ M @ B_
        if np.min(np.linalg.eigvalsh((H + H.T) / 2)) <= 0:
            raise ValueError(
                "R - gamma B^T M B is not positive definite: "
                "max_a is unbounded for this V"
            )
        a_star = np.linalg.solve(H, g * B_.T @ M @ A_ @ S.T).T  # (n, m)
        x = S @ A_.T + a_star @ B_.T
        y = (
            -np.einsum("ni,ij,nj->n", S, Q_, S)
            - np.einsum("ni,ij,nj->n", a_star, R_, a_star)
            + g * (np.einsum("ni,ij,nj->n", x, M, x) + np.trace(M @ W) + c)
        )
        theta = fit_values(phi_s, y)
        thetas.append(theta)
    return FittedVIResult(theta, np.array(thetas))


# ---------------------------------------------------------------------------- averagers
def kernel_weights(x: Any, centers: Any, bandwidth: float) -> np.ndarray:
    """w_j(x) = K(x, c_j) / sum_l K(x, c_l), K(x, c) = exp(-||x - c||^2 / (2 b^2)): shape (n, m).

    Non-negative weights summing to 1 over the centers: an averager in Gordon's (1995)
    sense, so V(x) = sum_j w_j(x) v_j is a non-expansion of v in the sup norm.
    Computed with a log-sum-exp shift so that far-away points keep finite weights.
    """
    X = _real(x, "x", 2)
    C = _states(centers, X.shape[1], "centers")
    b = float(bandwidth)
    if not b > 0:
        raise ValueError(f"bandwidth must be positive, got {bandwidth!r}")
    logk = -((X[:, None, :] - C[None]) ** 2).sum(axis=2) / (2 * b * b)
    logk -= logk.max(axis=1, keepdims=True)
    w = np.exp(logk)
    return np.asarray(w / w.sum(axis=1, keepdims=True))


def nearest_neighbour_weights(x: Any, centers: Any) -> np.ndarray:
    """w_j(x) = 1{c_j is the center nearest to x} (ties to the lowest j): an averager, (n, m)."""
    X = _real(x, "x", 2)
    C = _states(centers, X.shape[1], "centers")
    j = np.argmin(((X[:, None, :] - C[None]) ** 2).sum(axis=2), axis=1)
    w = np.zeros((X.shape[0], C.shape[0]))
    w[np.arange(X.shape[0]), j] = 1.0
    return w


def averager_backup(v: Any, r_s: Any, w_next: Any, gamma: float) -> np.ndarray:
    """(T v)_i = max_a [R(s^(i)) + gamma (1/k) sum_j sum_l w_l(s'_{iaj}) v_l].

    The fitted value iteration backup at the sample states when V is an averager of the
    values v at those states: ``w_next`` (n, A, k, n) holds the weights of the k sampled
    next states of each (s^(i), a). Since the weights are non-negative and sum to 1, T is
    a gamma-contraction in the sup norm (Gordon 1995, Theorem 4.1). Checked by
    ``averager-fitted-vi-contraction``.
    """
    W = _real(w_next, "w_next", 4)
    vv = _real(v, "v", 1)
    if W.shape[3] != vv.shape[0]:
        raise ValueError(f"w_next averages {W.shape[3]} values, v has {vv.shape[0]}")
    return fitted_vi_targets(r_s, W @ vv, gamma)


def averager_value_iteration(
    r_s: Any, w_next: Any, gamma: float, n_iterations: int, v0: Any = None
) -> tuple[np.ndarray, np.ndarray]:
    """Iterate v_{k+1} = T v_k with :func:`averager_backup`; returns (v, ||v_{k+1} - v_k||_inf per step)."""
    W = _real(w_next, "w_next", 4)
    v = np.zeros(W.shape[3]) if v0 is None else _real(v0, "v0", 1).copy()
    residuals = []
    for _ in range(int(n_iterations)):
        v_new = averager_backup(v, r_s, W, gamma)
        residuals.append(float(np.max(np.abs(v_new - v), initial=0.0)))
        v = v_new
    return v, np.array(residuals)
