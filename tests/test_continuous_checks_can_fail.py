"""Every check in theory.continuous can fail: each one catches a plausible bug.

The pattern of tests/test_checks_can_fail.py: each mutant is the reference with one
realistic mistake; ``run_theorem`` runs the theorem's check on it with a fixed seed, so the
outcome is deterministic; the test asserts that the check fails, that the counterexample
pasted back into Python fails again, and that the reference passes on it.
"""

from __future__ import annotations

from typing import Any
from unittest import mock

import numpy as np
import pytest
import scipy.linalg
from mutant_harness import assert_caught, edited, theorems_of

import reference as ref
from reference.continuous import (
    FittedVIResult,
    fit_values,
    fitted_vi_targets,
    quadratic_features,
    quadratic_form,
)


# ---------------------------------------------------------------- LQR fitted VI
def lqr_fvi_wrong_sign_action(
    A, B, Q, R, gamma, states, n_iterations, Sigma=None, theta0=None
):
    """BUG: the closed-form maximizer with the sign flipped (a = -a*), so y is not the max."""
    d = A.shape[0]
    W = np.zeros((d, d)) if Sigma is None else Sigma
    phi = quadratic_features(states)
    theta = np.zeros(phi.shape[1])
    thetas = [theta]
    for _ in range(n_iterations):
        M, c = quadratic_form(theta, d)
        a = -np.linalg.solve(R - gamma * B.T @ M @ B, gamma * B.T @ M @ A @ states.T).T
        x = states @ A.T + a @ B.T
        y = (
            -np.einsum("ni,ij,nj->n", states, Q, states)
            - np.einsum("ni,ij,nj->n", a, R, a)
            + gamma * (np.einsum("ni,ij,nj->n", x, M, x) + np.trace(M @ W) + c)
        )
        theta = fit_values(phi, y)
        thetas.append(theta)
    return FittedVIResult(theta, np.array(thetas))


def lqr_fvi_without_noise(
    A, B, Q, R, gamma, states, n_iterations, Sigma=None, theta0=None
):
    """BUG: plans as if the dynamics were deterministic (the tr(M Sigma) term dropped)."""
    return ref.lqr_fitted_value_iteration(
        A, B, Q, R, gamma, states, n_iterations, None, theta0
    )


def quadratic_form_not_halved(theta, d):
    """BUG: the off-diagonal coefficients put in both triangles without halving."""
    i, j = np.triu_indices(d)
    M = np.zeros((d, d))
    M[i, j] = theta[1:]
    M[j, i] = theta[1:]
    return M, float(theta[0])


# ---------------------------------------------------------------- model learning
def fit_ignoring_actions(s_t, a_t, s_tp1):
    """BUG: regresses s_{t+1} on s_t alone and reports B = 0."""
    W = np.linalg.lstsq(s_t, s_tp1, rcond=None)[0]
    return W.T, np.zeros((s_t.shape[1], np.atleast_2d(a_t.T).shape[0]))


def fit_shifted_by_one(s_t, a_t, s_tp1):
    """BUG: pairs each (s_t, a_t) with the next transition's target (an off-by-one)."""
    return ref.fit_linear_model(s_t[:-1], a_t[:-1], s_tp1[1:])


def noise_std_not_variance(residuals, n_params):
    """BUG: the residual standard deviation (square root) instead of the covariance."""
    return np.sqrt(np.abs(ref.noise_covariance(residuals, n_params)))


# ---------------------------------------------------------------- discretization
def discretize_to_nearest_vertex(
    dynamics, reward, low, high, resolution, n_actions, gamma, terminal=None
):
    """BUG: each successor is snapped to its nearest vertex instead of interpolated (error O(h))."""
    import scipy.sparse as sp

    X = ref.grid_points(low, high, resolution)
    N, A = X.shape[0], n_actions
    R = np.zeros((N, A))
    rows, cols = [], []
    for a in range(A):
        R[:, a] = reward(X, a)
        rows.append(np.arange(N) * A + a)
        cols.append(ref.nearest_vertex(dynamics(X, a), low, high, resolution))
    P = sp.csr_array(
        (np.ones(N * A), (np.concatenate(rows), np.concatenate(cols))), shape=(N * A, N)
    )
    return ref.TabularMDP(P, R, gamma)


def discretize_with_reversed_weights(
    dynamics, reward, low, high, resolution, n_actions, gamma, terminal=None
):
    """BUG: interpolation weights u and 1 - u swapped (mass on the far vertex)."""
    import scipy.sparse as sp

    X = ref.grid_points(low, high, resolution)
    N, A = X.shape[0], n_actions
    R = np.zeros((N, A))
    rows, cols, vals = [], [], []
    for a in range(A):
        R[:, a] = reward(X, a)
        idx, w = ref.interpolation_weights(dynamics(X, a), low, high, resolution)
        rows.append(np.repeat(np.arange(N) * A + a, idx.shape[1]))
        cols.append(idx.ravel())
        vals.append(w[:, ::-1].ravel())
    P = sp.csr_array(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
        shape=(N * A, N),
    )
    return ref.TabularMDP(P, R, gamma)


# ---------------------------------------------------------------- averagers
def kernel_weights_normalized_by_column(x, centers, bandwidth):
    """BUG: each kernel column normalized over the query points instead of each row over the centers."""
    K = np.exp(-((x[:, None, :] - centers[None]) ** 2).sum(axis=2) / (2 * bandwidth**2))
    return K / K.sum(axis=0, keepdims=True)


def nn_weights_unnormalized(x, centers):
    """BUG: the k = 2 nearest neighbours each get weight 1 (a sum, not an average)."""
    order = np.argsort(((x[:, None, :] - centers[None]) ** 2).sum(axis=2), axis=1)[
        :, :2
    ]
    w = np.zeros((x.shape[0], centers.shape[0]))
    np.put_along_axis(w, order, 1.0, axis=1)
    return w


# ---------------------------------------------------------------- fitted VI divergence
def fvi_bootstrapping_from_s(
    states,
    n_actions,
    sample_next,
    reward,
    features,
    gamma,
    n_iterations,
    rng,
    k=1,
    theta0=None,
):
    """BUG: the target uses V(s) of the sampled state instead of V(s') of its successor."""
    phi = features(states)
    r = reward(states)
    theta = np.zeros(phi.shape[1]) if theta0 is None else np.array(theta0, dtype=float)
    thetas = [theta]
    for _ in range(n_iterations):
        v = np.repeat((phi @ theta)[:, None, None], n_actions, axis=1)
        theta = fit_values(phi, fitted_vi_targets(r, v, gamma))
        thetas.append(theta)
    return FittedVIResult(theta, np.array(thetas))


# ---------------------------------------------------------------- TD / LSTD
def lstd_transposed(phi_t, r_t, discount_t, phi_tp1, weights=None):
    """BUG: A = sum w (phi - gamma phi')  phi^T, the outer product the wrong way round."""
    w = np.full(phi_t.shape[0], 1.0 / phi_t.shape[0]) if weights is None else weights
    A = (phi_t - discount_t * phi_tp1).T @ (phi_t * w[:, None])
    return np.linalg.solve(A, (phi_t * w[:, None]).T @ r_t)


def lstd_undiscounted_bootstrap(phi_t, r_t, discount_t, phi_tp1, weights=None):
    """BUG: the discount applied twice (gamma^2 phi'), a common slip when folding gamma into phi'."""
    return ref.lstd(phi_t, r_t, np.asarray(discount_t) ** 2, phi_tp1, weights)


def td_update_gradient_through_target(
    theta, phi_t, r_t, discount_t, phi_tp1, alpha, weights=None
):
    """BUG: the step direction (phi - gamma phi') of the residual gradient, not the semi-gradient phi."""
    w = np.full(phi_t.shape[0], 1.0 / phi_t.shape[0]) if weights is None else weights
    delta = r_t + discount_t * (phi_tp1 @ theta) - phi_t @ theta
    return theta + alpha * ((phi_t - discount_t * phi_tp1).T @ (w * delta))


def td_update_wrong_sign(theta, phi_t, r_t, discount_t, phi_tp1, alpha, weights=None):
    """BUG: theta - alpha delta phi (descends the wrong way)."""
    return 2 * np.asarray(theta) - ref.batch_td0_update(
        theta, phi_t, r_t, discount_t, phi_tp1, alpha, weights
    )


def td_update_summed_not_averaged(
    theta, phi_t, r_t, discount_t, phi_tp1, alpha, weights=None
):
    """BUG: the batch increments summed (weights 1) where the step size is for their mean."""
    return ref.batch_td0_update(
        theta, phi_t, r_t, discount_t, phi_tp1, alpha, np.ones(np.shape(r_t))
    )


def lstd_terminal_bootstraps(phi_t, r_t, discount_t, phi_tp1, weights=None):
    """BUG: the successor's features taken as the state's own when they are zero (the terminal)."""
    phi_tp1 = np.asarray(phi_tp1, dtype=float)
    ended = ~phi_tp1.any(axis=1)
    phi_tp1 = np.where(ended[:, None], phi_t, phi_tp1)
    return ref.lstd(phi_t, r_t, discount_t, phi_tp1, weights)


# ---------------------------------------------------------------- discounted LQR
def lqr_gain_without_gamma(A, B, Q, R, gamma):
    """BUG: K = (R + gamma B^T P B)^-1 B^T P A, the factor gamma in front of the gain dropped."""
    P, _ = ref.discounted_lqr(A, B, Q, R, gamma)
    return P, np.linalg.solve(R + gamma * B.T @ P @ B, B.T @ P @ A)


def lqr_undiscounted_riccati(A, B, Q, R, gamma):
    """BUG: the Riccati equation of (A, B) solved, gamma used only in the gain."""
    P = scipy.linalg.solve_discrete_are(A, B, Q, R)
    return P, gamma * np.linalg.solve(R + gamma * B.T @ P @ B, B.T @ P @ A)


# ---------------------------------------------------------------- fitted VI on a finite MDP
def targets_averaged_over_actions(r_s, v_next, gamma):
    """BUG: y = mean_a [R + gamma mean_j V(s'_j)], the maximum over actions replaced by a mean."""
    r = np.asarray(r_s, dtype=float)
    r = r[:, None] if r.ndim == 1 else r
    return np.mean(r + gamma * np.asarray(v_next).mean(axis=2), axis=1)


def fvi_averaging_actions(
    states,
    n_actions,
    sample_next,
    reward,
    features,
    gamma,
    n_iterations,
    rng,
    k=1,
    theta0=None,
):
    """BUG: fitted value iteration whose targets average over the actions instead of maximizing."""
    phi = features(states)
    r = reward(states)
    nxt = [sample_next(states, a, k, rng) for a in range(n_actions)]
    theta = np.zeros(phi.shape[1]) if theta0 is None else np.array(theta0, dtype=float)
    thetas = [theta]
    for _ in range(n_iterations):
        v = np.stack(
            [
                np.where(
                    done,
                    0.0,
                    (features(s.reshape(-1, s.shape[2])) @ theta).reshape(done.shape),
                )
                for s, done in nxt
            ],
            axis=1,
        )
        theta = fit_values(phi, targets_averaged_over_actions(r, v, gamma))
        thetas.append(theta)
    return FittedVIResult(theta, np.array(thetas))


def fvi_terminal_not_zeroed(
    states,
    n_actions,
    sample_next,
    reward,
    features,
    gamma,
    n_iterations,
    rng,
    k=1,
    theta0=None,
):
    """BUG: the terminal mask ignored: a terminal successor keeps its fitted value."""

    def no_terminals(s, a, k_, rng_):
        nxt, done = sample_next(s, a, k_, rng_)
        return nxt, np.zeros_like(done)

    return ref.fitted_value_iteration(
        states,
        n_actions,
        no_terminals,
        reward,
        features,
        gamma,
        n_iterations,
        rng,
        k,
        theta0,
    )


def fqi_mean_over_next_actions(
    phi_sa, r_t, phi_next, discount_t, n_iterations, theta0=None
):
    """BUG: fitted Q-iteration bootstrapping from the mean over a' (SARSA-like), not the max."""
    theta = (
        np.zeros(phi_sa.shape[1]) if theta0 is None else np.array(theta0, dtype=float)
    )
    thetas = [theta]
    for _ in range(n_iterations):
        theta = fit_values(phi_sa, r_t + discount_t * np.mean(phi_next @ theta, axis=1))
        thetas.append(theta)
    return FittedVIResult(theta, np.array(thetas))


def greedy_actions_last_tie(states, n_actions, sample_next, features, theta, rng, k=1):
    """BUG: ties go to the highest action (argmax over the reversed actions)."""
    q = np.stack(
        [
            np.where(
                done,
                0.0,
                (features(s.reshape(-1, s.shape[2])) @ theta).reshape(done.shape),
            ).mean(axis=1)
            for s, done in (sample_next(states, a, k, rng) for a in range(n_actions))
        ],
        axis=1,
    )
    return (n_actions - 1 - np.argmax(q[:, ::-1], axis=1)).astype(np.int64)


# ---------------------------------------------------------------- nearest vertex, noise covariance
def nearest_vertex_floor(states, low, high, resolution):
    """BUG: the vertex below (floor), not the nearest one (rint)."""
    lo, hi = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
    res = np.broadcast_to(np.asarray(resolution), lo.shape)
    h = (hi - lo) / (res - 1)
    c = np.clip(
        np.floor((np.clip(states, lo, hi) - lo) / h).astype(np.int64), 0, res - 1
    )
    return np.ravel_multi_index(tuple(c.T), tuple(res))


def noise_covariance_over_n(residuals, n_params):
    """BUG: E^T E / n, the maximum-likelihood (biased) estimate, for E^T E / (n - p)."""
    E = np.asarray(residuals, dtype=float)
    return E.T @ E / E.shape[0]


# ---------------------------------------------------------------- averagers
def kernel_bandwidth_not_squared(x, centers, bandwidth):
    """BUG: exp(-||x - c||^2 / (2 b)), the bandwidth not squared."""
    return ref.kernel_weights(x, centers, np.sqrt(bandwidth))


def averager_backup_mean_over_actions(v, r_s, w_next, gamma):
    """BUG: the backup averages over the actions instead of maximizing (still an averager)."""
    return targets_averaged_over_actions(r_s, np.asarray(w_next) @ np.asarray(v), gamma)


# ---------------------------------------------------------------- stationary distribution, tiles
def stationary_transposed(P):
    """BUG: solves P mu = mu, sum mu = 1 (P for P^T): a right eigenvector, the uniform distribution."""
    S = P.shape[0]
    lhs = np.vstack([P - np.eye(S), np.ones((1, S))])
    return np.linalg.lstsq(lhs, np.concatenate([np.zeros(S), [1.0]]), rcond=None)[0]


def tile_coding_clipped_to_k_tiles(s, low, high, tiles, n_tilings):
    """BUG: tile indices clipped to 0..k-1, so the extra tile of the shifted tilings is never used."""
    x, lo, hi = (
        np.asarray(s, dtype=float),
        np.asarray(low, dtype=float),
        np.asarray(high, dtype=float),
    )
    n, d = x.shape
    k, m = int(tiles), int(n_tilings)
    z = (np.clip(x, lo, hi) - lo) / ((hi - lo) / k)
    out = np.zeros((n, m * (k + 1) ** d))
    for i in range(m):
        c = np.minimum(
            np.floor(z + (i * (2 * np.arange(d) + 1) / m) % 1.0).astype(np.int64), k - 1
        )
        out[
            np.arange(n),
            i * (k + 1) ** d + np.ravel_multi_index(tuple(c.T), (k + 1,) * d),
        ] = 1.0
    return out


# ---------------------------------------------------------------- linear TD without gamma
def td0_update_without_gamma(theta, phi_t, r_t, discount_t, phi_tp1, alpha):
    """BUG: delta = r + theta^T phi' - theta^T phi, the discount dropped from the bootstrap."""
    return ref.td0_update(theta, phi_t, r_t, 1.0, phi_tp1, alpha)


def batch_td0_without_gamma(
    theta, phi_t, r_t, discount_t, phi_tp1, alpha, weights=None
):
    """BUG: the expected TD(0) step with the discount dropped (its fixed point is not LSTD's)."""
    return ref.batch_td0_update(theta, phi_t, r_t, 1.0, phi_tp1, alpha, weights)


def semi_gradient_td0_without_gamma(phi, r, discount, alpha, theta0=None):
    """BUG: bootstraps with 1{not terminal} theta^T phi', the discount used only as a terminal mask."""
    return ref.semi_gradient_td0(
        phi, r, (np.asarray(discount) > 0).astype(float), alpha, theta0
    )


# ---------------------------------------------------------------- the terminal sink
#: BUG (a survivor of make mutate): the sink's rows placed at N % A instead of N * A.
sink_rows_misplaced = edited(
    ref.discretize_by_interpolation,
    "rows.append(N * A + np.arange(A))",
    "rows.append(N % A + np.arange(A))",
)
#: BUG: terminal vertices keep their reward.
terminal_keeps_reward = edited(
    ref.discretize_by_interpolation,
    'R[:N, a] = np.where(end, 0.0, _real(reward(X, a), f"reward(X, {a})", 1))',
    'R[:N, a] = _real(reward(X, a), f"reward(X, {a})", 1)',
)
#: BUG: a terminal successor is interpolated like any other point, not sent to the sink.
successor_not_sunk = edited(
    ref.discretize_by_interpolation,
    "else end | np.asarray(terminal(Y), dtype=bool)",
    "else end",
)


#: BUG (a survivor of make mutate): int64 indices always (S A == 2^31 for S A < 2^31), twice
#: the index bytes the cost counts.
assemble_int64 = edited(
    ref.continuous._assemble,
    "index = np.int32 if S * A < 2**31 else np.int64",
    "index = np.int32 if S * A == 2**31 else np.int64",
)


def interpolation_int64(*args: Any, **kwargs: Any) -> Any:
    with mock.patch.object(ref.continuous, "_assemble", assemble_int64):
        return ref.discretize_by_interpolation(*args, **kwargs)


# ---------------------------------------------------------------- interpolation weights
#: BUG (a survivor of make mutate): the last cell's index capped at k - 1, not k - 2, so a
#: state on the upper face has corners off the grid.
weights_cell_off_the_grid = edited(
    ref.interpolation_weights,
    "c = np.minimum(np.floor(z).astype(np.int64), res - 2)",
    "c = np.minimum(np.floor(z).astype(np.int64), res - 1)",
)
#: BUG: the weights of the far corner and the near corner exchanged (u for 1 - u).
weights_flipped = edited(
    ref.interpolation_weights,
    "np.where(corners[None] == 1, u[:, None, :], 1.0 - u[:, None, :]), axis=2",
    "np.where(corners[None] == 1, 1.0 - u[:, None, :], u[:, None, :]), axis=2",
)
#: BUG: states outside the box not clipped first.
weights_unclipped = edited(
    ref.interpolation_weights, "z = (np.clip(s, lo, hi) - lo) / h", "z = (s - lo) / h"
)


# ---------------------------------------------------------------- linear TD(lambda), projection, polynomials
def td_lambda_without_lambda(phi, r, discount, alpha, lambda_, theta0=None):
    """BUG: the trace decays by gamma alone (lambda dropped)."""
    return ref.td_lambda(phi, r, discount, alpha, 1.0, theta0)


def td_lambda_trace_not_cut(phi, r, discount, alpha, lambda_, theta0=None):
    """BUG: the trace decays by lambda alone, not gamma_t lambda, so a terminal transition
    does not cut it and gamma is missing from its decay."""
    F = np.asarray(phi, dtype=float)
    g = np.asarray(discount, dtype=float)
    th = np.zeros(F.shape[1]) if theta0 is None else np.array(theta0, dtype=float)
    a = np.broadcast_to(np.asarray(alpha, dtype=float), g.shape)
    z, out = np.zeros(F.shape[1]), [th]
    for t in range(g.size):
        z = lambda_ * z + F[t]
        th = th + a[t] * (r[t] + g[t] * (th @ F[t + 1]) - th @ F[t]) * z
        out.append(th)
    return np.array(out)


def projection_unweighted(Phi, V, d):
    """BUG: the plain least-squares fit, d ignored."""
    F = np.asarray(Phi, dtype=float)
    return F @ np.linalg.lstsq(F, np.asarray(V, dtype=float), rcond=None)[0]


def projection_weights_not_rooted(Phi, V, d):
    """BUG: the rows scaled by d instead of sqrt(d), so it minimizes the D^2-norm."""
    F, w = np.asarray(Phi, dtype=float), np.asarray(d, dtype=float)
    theta = np.linalg.lstsq(F * w[:, None], np.asarray(V, dtype=float) * w, rcond=None)[
        0
    ]
    return F @ theta


def weighted_norm_squared(x, d):
    """BUG: ||x||_D^2, the square root forgotten."""
    return float(np.sum(np.asarray(d) * np.asarray(x) ** 2))


def polynomial_powers_only(s, degree):
    """BUG: the powers s_i^k of each coordinate, no cross terms (padded to the right count)."""
    x = np.asarray(s, dtype=float)
    cols = [np.ones(x.shape[0])]
    cols += [x[:, i] ** k for k in range(1, degree + 1) for i in range(x.shape[1])]
    full = ref.polynomial_features(x, degree)
    while len(cols) < full.shape[1]:
        cols.append(cols[-1])
    return np.stack(cols, axis=1)


def polynomial_constant_last(s, degree):
    """BUG: the constant column last."""
    full = ref.polynomial_features(s, degree)
    return np.roll(full, -1, axis=1)


MUTANTS = [
    (
        "discretization-cost",
        "int64 indices",
        {"discretize_by_interpolation": interpolation_int64},
    ),
    (
        "interpolation-weights",
        "cell off the grid",
        {"interpolation_weights": weights_cell_off_the_grid},
    ),
    (
        "interpolation-weights",
        "weights flipped",
        {"interpolation_weights": weights_flipped},
    ),
    (
        "interpolation-weights",
        "not clipped",
        {"interpolation_weights": weights_unclipped},
    ),
    (
        "discretization-terminal-sink",
        "sink rows misplaced",
        {"discretize_by_interpolation": sink_rows_misplaced},
    ),
    (
        "discretization-terminal-sink",
        "terminal vertices keep their reward",
        {"discretize_by_interpolation": terminal_keeps_reward},
    ),
    (
        "discretization-terminal-sink",
        "terminal successors interpolated",
        {"discretize_by_interpolation": successor_not_sunk},
    ),
    (
        "linear-td-lambda-loop",
        "lambda dropped",
        {"td_lambda": td_lambda_without_lambda},
    ),
    (
        "linear-td-lambda-loop",
        "trace not cut, gamma missing",
        {"td_lambda": td_lambda_trace_not_cut},
    ),
    (
        "weighted-projection",
        "unweighted fit",
        {"weighted_projection": projection_unweighted},
    ),
    (
        "weighted-projection",
        "weights d, not sqrt(d)",
        {"weighted_projection": projection_weights_not_rooted},
    ),
    (
        "weighted-projection",
        "norm not rooted",
        {"weighted_norm": weighted_norm_squared},
    ),
    (
        "polynomial-features",
        "no cross terms",
        {"polynomial_features": polynomial_powers_only},
    ),
    (
        "polynomial-features",
        "constant last",
        {"polynomial_features": polynomial_constant_last},
    ),
    (
        "lqr-fitted-vi-riccati",
        "sign of the maximizer",
        {"lqr_fitted_value_iteration": lqr_fvi_wrong_sign_action},
    ),
    (
        "lqr-fitted-vi-riccati",
        "noise ignored",
        {"lqr_fitted_value_iteration": lqr_fvi_without_noise},
    ),
    (
        "lqr-fitted-vi-riccati",
        "off-diagonals doubled",
        {"quadratic_form": quadratic_form_not_halved},
    ),
    (
        "least-squares-model-recovery",
        "actions ignored",
        {"fit_linear_model": fit_ignoring_actions},
    ),
    (
        "least-squares-model-recovery",
        "off by one",
        {"fit_linear_model": fit_shifted_by_one},
    ),
    (
        "least-squares-model-recovery",
        "std for variance",
        {"noise_covariance": noise_std_not_variance},
    ),
    (
        "discretization-converges",
        "nearest vertex",
        {"discretize_by_interpolation": discretize_to_nearest_vertex},
    ),
    (
        "discretization-converges",
        "reversed weights",
        {"discretize_by_interpolation": discretize_with_reversed_weights},
    ),
    (
        "averager-fitted-vi-contraction",
        "column-normalized kernel",
        {"kernel_weights": kernel_weights_normalized_by_column},
    ),
    (
        "averager-fitted-vi-contraction",
        "unnormalized neighbours",
        {"nearest_neighbour_weights": nn_weights_unnormalized},
    ),
    (
        "linear-fitted-vi-diverges",
        "bootstraps from s",
        {"fitted_value_iteration": fvi_bootstrapping_from_s},
    ),
    ("td0-converges-to-lstd", "transposed A", {"lstd": lstd_transposed}),
    (
        "td0-converges-to-lstd",
        "residual gradient",
        {"batch_td0_update": td_update_gradient_through_target},
    ),
    ("td0-converges-to-lstd", "wrong sign", {"batch_td0_update": td_update_wrong_sign}),
    (
        "td-fixed-point-error-bound",
        "gamma squared",
        {"lstd": lstd_undiscounted_bootstrap},
    ),
    ("batch-td0-is-certainty-equivalence", "transposed A", {"lstd": lstd_transposed}),
    (
        "batch-td0-is-certainty-equivalence",
        "gamma squared",
        {"lstd": lstd_undiscounted_bootstrap},
    ),
    (
        "batch-td0-is-certainty-equivalence",
        "terminal bootstraps",
        {"lstd": lstd_terminal_bootstraps},
    ),
    (
        "batch-td0-is-certainty-equivalence",
        "wrong sign",
        {"batch_td0_update": td_update_wrong_sign},
    ),
    (
        "batch-td0-is-certainty-equivalence",
        "summed, not averaged",
        {"batch_td0_update": td_update_summed_not_averaged},
    ),
    ("td-fixed-point-error-bound", "transposed A", {"lstd": lstd_transposed}),
    (
        "discounted-lqr-riccati",
        "gain without gamma",
        {"discounted_lqr": lqr_gain_without_gamma},
    ),
    (
        "discounted-lqr-riccati",
        "undiscounted Riccati",
        {"discounted_lqr": lqr_undiscounted_riccati},
    ),
    (
        "fitted-vi-exact-on-finite-mdp",
        "targets averaged over actions",
        {"fitted_vi_targets": targets_averaged_over_actions},
    ),
    (
        "fitted-vi-exact-on-finite-mdp",
        "fitted VI averages actions",
        {"fitted_value_iteration": fvi_averaging_actions},
    ),
    (
        "fitted-vi-exact-on-finite-mdp",
        "terminal values kept",
        {"fitted_value_iteration": fvi_terminal_not_zeroed},
    ),
    (
        "fitted-vi-exact-on-finite-mdp",
        "FQI mean over a'",
        {"fitted_q_iteration": fqi_mean_over_next_actions},
    ),
    (
        "fitted-vi-exact-on-finite-mdp",
        "ties to the highest action",
        {"greedy_actions": greedy_actions_last_tie},
    ),
    ("nearest-vertex", "floor for rint", {"nearest_vertex": nearest_vertex_floor}),
    (
        "noise-covariance-unbiased",
        "denominator n",
        {"noise_covariance": noise_covariance_over_n},
    ),
    (
        "noise-covariance-unbiased",
        "off by one",
        {"fit_linear_model": fit_shifted_by_one},
    ),
    (
        "averager-fitted-vi-contraction",
        "bandwidth not squared",
        {"kernel_weights": kernel_bandwidth_not_squared},
    ),
    (
        "averager-fitted-vi-contraction",
        "mean over actions",
        {"averager_backup": averager_backup_mean_over_actions},
    ),
    (
        "stationary-distribution",
        "transposed",
        {"stationary_distribution": stationary_transposed},
    ),
    (
        "tile-coding-tiles",
        "indices clipped to k - 1",
        {"tile_coding": tile_coding_clipped_to_k_tiles},
    ),
    (
        "linear-td-fixed-point",
        "td0_update without gamma",
        {"td0_update": td0_update_without_gamma},
    ),
    (
        "linear-td-fixed-point",
        "batch update without gamma",
        {"batch_td0_update": batch_td0_without_gamma},
    ),
    (
        "linear-td-fixed-point",
        "semi-gradient TD(0) without gamma",
        {"semi_gradient_td0": semi_gradient_td0_without_gamma},
    ),
]


# ---------------------------------------------------------------- functions no other theorem calls
#: BUG (a survivor of make mutate): each sample weighs 1 + m, not 1/m.
sampling_probabilities_one_plus_m = edited(
    ref.discretize_by_sampling,
    "vals.append(np.full(N * m, 1.0 / m))",
    "vals.append(np.full(N * m, 1.0 + m))",
)


def sampling_floor_vertex(*args, **kwargs):
    """BUG: each sample counted at the vertex below it (floor), not the nearest one."""
    with mock.patch.object(ref.continuous, "nearest_vertex", nearest_vertex_floor):
        return ref.discretize_by_sampling(*args, **kwargs)


#: BUG: terminal vertices keep their reward (R not zeroed where the episode has ended).
sampling_terminal_keeps_reward = edited(
    ref.discretize_by_sampling,
    'R[:N, a] = np.where(end, 0.0, _real(reward(X, a), f"reward(X, {a})", 1))',
    'R[:N, a] = _real(reward(X, a), f"reward(X, {a})", 1)',
)


#: BUG (a survivor of make mutate): nnz = S // A * successors, the actions divided.
cost_states_over_actions = edited(
    ref.discretization_cost, "nnz = S * A * (", "nnz = S // A * ("
)


def cost_int64_indices(resolution, dim, n_actions, successors=None):
    """BUG: sparse bytes counted with int64 indices (16 nnz + 8 (S A + 1))."""
    out = ref.discretization_cost(resolution, dim, n_actions, successors)
    S, nnz = out["states"], out["nonzeros"]
    return {**out, "sparse_bytes": 16 * nnz + 8 * (S * n_actions + 1)}


def interpolation_to_nearest_vertex(
    dynamics, reward, low, high, resolution, n_actions, gamma, terminal=None
):
    """BUG: the successor put on its nearest vertex (one nonzero per row, not 2^d)."""
    return discretize_to_nearest_vertex(
        dynamics, reward, low, high, resolution, n_actions, gamma, terminal
    )


def transitions_actions_shifted(states, actions):
    """BUG: the actions misaligned by one step (a_{t-1} paired with s_t), np.roll of each sequence."""
    rolled = [np.roll(np.asarray(a), 1, axis=0) for a in actions]
    return ref.transitions_from_trajectories(states, rolled)


def transitions_across_trajectories(states, actions):
    """BUG: the trajectories concatenated first, so pairs cross from one into the next."""
    S = np.concatenate([np.asarray(s, dtype=float) for s in states])
    A = np.concatenate(
        [np.asarray(a, dtype=float).reshape(len(a), -1) for a in actions]
    )
    n = A.shape[0]
    return S[:n], A, S[1 : n + 1]


def feature_model_ridge(phi_sa, s_tp1):
    """BUG: ridge-regularized (X^T X + I)^-1 X^T Y, not least squares."""
    X, Y = np.asarray(phi_sa, dtype=float), np.asarray(s_tp1, dtype=float)
    return np.linalg.solve(X.T @ X + np.eye(X.shape[1]), X.T @ Y)


def sample_model_sigma_as_factor(A, B, Sigma, s, a, k, rng):
    """BUG: eps = Sigma z, Sigma used as its own square root (covariance Sigma^2)."""
    s, a = np.asarray(s, dtype=float), np.asarray(a, dtype=float)
    a = a[:, None] if a.ndim == 1 else a
    z = rng.normal(size=(s.shape[0], int(k), np.shape(A)[0]))
    return (s @ np.asarray(A).T + a @ np.asarray(B).T)[:, None, :] + z @ np.asarray(
        Sigma
    ).T


def sample_model_without_actions(A, B, Sigma, s, a, k, rng):
    """BUG: the mean A s, the action's term B a dropped."""
    return ref.sample_linear_model(
        A, np.zeros_like(np.asarray(B, dtype=float)), Sigma, s, a, k, rng
    )


def rbf_inverted_exponent(s, centers, width):
    """BUG: np.exp(-0.5 / (z**2).sum(...)), the squared distance inverted."""
    x, C = np.asarray(s, dtype=float), np.asarray(centers, dtype=float)
    z = (x[:, None, :] - C[None]) / np.broadcast_to(
        np.asarray(width, dtype=float), (x.shape[1],)
    )
    with np.errstate(divide="ignore"):
        return np.exp(-0.5 / (z**2).sum(axis=2))


def rbf_width_not_squared(s, centers, width):
    """BUG: exp(-||s - c||^2 / (2 sigma)), the width not squared."""
    return ref.rbf_features(s, centers, np.sqrt(np.asarray(width, dtype=float)))


def gmc_divides_by_features(phi, returns, alpha, theta0=None):
    """BUG: ... / F[t] for * F[t] in the update."""
    F, G = np.asarray(phi, dtype=float), np.asarray(returns, dtype=float)
    a = np.broadcast_to(np.asarray(alpha, dtype=float), G.shape)
    th = np.zeros(F.shape[1]) if theta0 is None else np.array(theta0, dtype=float)
    out = [th]
    with np.errstate(divide="ignore", invalid="ignore"):
        for t in range(G.size):
            th = th + a[t] * (G[t] - th @ F[t]) / F[t]
            out.append(th)
    return np.array(out)


#: BUG (a survivor of make mutate): the loop never runs, only theta_0 is returned.
gmc_loop_never_runs = edited(
    ref.gradient_monte_carlo, "for t in range(G.size):", "for t in []:"
)


def gmc_step_from_theta0(phi, returns, alpha, theta0=None):
    """BUG: every step's error measured with the initial weights (theta_0^T phi), not the current ones."""
    F, G = np.asarray(phi, dtype=float), np.asarray(returns, dtype=float)
    a = np.broadcast_to(np.asarray(alpha, dtype=float), G.shape)
    th0 = np.zeros(F.shape[1]) if theta0 is None else np.array(theta0, dtype=float)
    th, out = th0.copy(), [th0]
    for t in range(G.size):
        th = th + a[t] * (G[t] - th0 @ F[t]) * F[t]
        out.append(th)
    return np.array(out)


MUTANTS += [
    (
        "discretize-by-sampling-frequencies",
        "probabilities 1 + m",
        {"discretize_by_sampling": sampling_probabilities_one_plus_m},
    ),
    (
        "discretize-by-sampling-frequencies",
        "floor vertex",
        {"discretize_by_sampling": sampling_floor_vertex},
    ),
    (
        "discretize-by-sampling-frequencies",
        "terminal keeps reward",
        {"discretize_by_sampling": sampling_terminal_keeps_reward},
    ),
    (
        "discretization-cost",
        "S // A",
        {"discretization_cost": cost_states_over_actions},
    ),
    (
        "discretization-cost",
        "int64 indices",
        {"discretization_cost": cost_int64_indices},
    ),
    (
        "discretization-cost",
        "interpolation to the nearest vertex",
        {"discretize_by_interpolation": interpolation_to_nearest_vertex},
    ),
    (
        "feature-model-least-squares",
        "actions shifted",
        {"transitions_from_trajectories": transitions_actions_shifted},
    ),
    (
        "feature-model-least-squares",
        "pairs across trajectories",
        {"transitions_from_trajectories": transitions_across_trajectories},
    ),
    (
        "feature-model-least-squares",
        "ridge",
        {"fit_feature_model": feature_model_ridge},
    ),
    (
        "sample-linear-model-moments",
        "Sigma as its square root",
        {"sample_linear_model": sample_model_sigma_as_factor},
    ),
    (
        "sample-linear-model-moments",
        "actions dropped",
        {"sample_linear_model": sample_model_without_actions},
    ),
    ("rbf-features", "inverted exponent", {"rbf_features": rbf_inverted_exponent}),
    ("rbf-features", "width not squared", {"rbf_features": rbf_width_not_squared}),
    (
        "gradient-monte-carlo-sgd",
        "divides by phi",
        {"gradient_monte_carlo": gmc_divides_by_features},
    ),
    (
        "gradient-monte-carlo-sgd",
        "loop never runs",
        {"gradient_monte_carlo": gmc_loop_never_runs},
    ),
    (
        "gradient-monte-carlo-sgd",
        "error from theta_0",
        {"gradient_monte_carlo": gmc_step_from_theta0},
    ),
]


# ---------------------------------------------------------------- survivors of make mutate (issue 16)
#: BUG: the k sampled next states flattened to one column each, (n k, 1) whatever d is.
_next_values_one_column = edited(
    ref.continuous._next_values,
    'phi = _real(features(nxt.reshape(n * k, -1)), "features(s\')", 2)',
    'phi = _real(features(nxt.reshape(n * k, 1)), "features(s\')", 2)',
)


def fvi_next_states_one_column(*args: Any, **kwargs: Any) -> Any:
    with mock.patch.object(ref.continuous, "_next_values", _next_values_one_column):
        return ref.fitted_value_iteration(*args, **kwargs)


#: BUG: the default theta_0 sized by a third axis of the design matrix (IndexError).
fvi_default_theta_misshapen = edited(
    ref.fitted_value_iteration,
    "np.zeros(phi_s.shape[1])",
    "np.zeros(phi_s.shape[2])",
)
#: BUG: the default v_0 has one entry per sampled next state (k), not per sample state (n).
averager_default_v0_per_sample = edited(
    ref.averager_value_iteration,
    "v = np.zeros(W.shape[3])",
    "v = np.zeros(W.shape[2])",
)
#: BUG: a given theta_0 refused unless it is 2-D (so a start other than 0 is impossible).
lqr_fvi_theta0_two_dimensional = edited(
    ref.lqr_fitted_value_iteration,
    'else _real(theta0, "theta0", 1).copy()',
    'else _real(theta0, "theta0", 2).copy()',
)


def lqr_fvi_ignores_theta0(
    A, B, Q, R, gamma, states, n_iterations, Sigma=None, theta0=None
):
    """BUG: always starts from theta = 0 (theta0 dropped), though it reports theta_0."""
    res = ref.lqr_fitted_value_iteration(A, B, Q, R, gamma, states, n_iterations, Sigma)
    thetas = res.thetas.copy()
    if theta0 is not None:
        thetas[0] = theta0
    return FittedVIResult(res.theta, thetas)


#: BUG: V refused unless 2-D, so a vertex-value vector cannot be read back.
interpolate_values_two_dimensional = edited(
    ref.interpolate_values, 'v = _real(V, "V", 1)', 'v = _real(V, "V", 2)'
)


def interpolate_values_nearest_vertex(V, states, low, high, resolution):
    """BUG: the value of the nearest vertex, not the interpolation over the cell."""
    return np.asarray(V, dtype=float)[ref.nearest_vertex(states, low, high, resolution)]


#: BUG: (n,) actions not made a column (the test of ndim 1 written as ndim 0).
fit_linear_model_scalar_actions_refused = edited(
    ref.fit_linear_model,
    "a = a[:, None] if a.ndim == 1 else a",
    "a = a[:, None] if a.ndim == 0 else a",
)
#: BUG: the same in the sampler.
sample_model_scalar_actions_refused = edited(
    ref.sample_linear_model,
    "a_ = a_[:, None] if a_.ndim == 1 else a_",
    "a_ = a_[:, None] if a_.ndim == 0 else a_",
)
#: BUG: two sampled next states per action by default, not k = 1.
fvi_default_two_samples = edited(
    ref.fitted_value_iteration, "k: int = 1,", "k: int = 2,"
)
#: BUG: no sampled next state by default (the mean over none is nan).
greedy_default_no_samples = edited(ref.greedy_actions, "k: int = 1,", "k: int = 0,")
#: BUG (a survivor of make mutate): displacements 2 // j + 1 (numpy's 2 // 0 is 0, with a
#: warning), which are 1, 3 for d = 2 but 1, 3, 2 (not 1, 3, 5) for d = 3.
tile_coding_floor_divided_displacements = edited(
    ref.tile_coding, "disp = 2 * np.arange(d) + 1", "disp = 2 // np.arange(d) + 1"
)
#: BUG: the default theta_0 has one entry per visited state (T + 1), not per feature.
td0_default_theta_per_state = edited(
    ref.semi_gradient_td0,
    'th = np.zeros(F.shape[1]) if theta0 is None else _real(theta0, "theta0", 1).copy()',
    'th = np.zeros(F.shape[0]) if theta0 is None else _real(theta0, "theta0", 1).copy()',
)
#: BUG: the same in TD(lambda).
td_lambda_default_theta_per_state = edited(
    ref.td_lambda,
    'th = np.zeros(F.shape[1]) if theta0 is None else _real(theta0, "theta0", 1).copy()',
    'th = np.zeros(F.shape[0]) if theta0 is None else _real(theta0, "theta0", 1).copy()',
)

MUTANTS += [
    (
        "linear-td-fixed-point",
        "default theta_0 per state",
        {"semi_gradient_td0": td0_default_theta_per_state},
    ),
    (
        "linear-td-lambda-loop",
        "default theta_0 per state",
        {"td_lambda": td_lambda_default_theta_per_state},
    ),
    (
        "tile-coding-tiles",
        "displacements 2 // j + 1",
        {"tile_coding": tile_coding_floor_divided_displacements},
    ),
    (
        "interpolation-weights",
        "V must be 2-D",
        {"interpolate_values": interpolate_values_two_dimensional},
    ),
    (
        "interpolation-weights",
        "nearest-vertex values",
        {"interpolate_values": interpolate_values_nearest_vertex},
    ),
    (
        "least-squares-model-recovery",
        "(n,) actions refused",
        {"fit_linear_model": fit_linear_model_scalar_actions_refused},
    ),
    (
        "sample-linear-model-moments",
        "(n,) actions refused",
        {"sample_linear_model": sample_model_scalar_actions_refused},
    ),
    (
        "fitted-vi-exact-on-finite-mdp",
        "default k = 2",
        {"fitted_value_iteration": fvi_default_two_samples},
    ),
    (
        "fitted-vi-exact-on-finite-mdp",
        "greedy default k = 0",
        {"greedy_actions": greedy_default_no_samples},
    ),
    (
        "lqr-fitted-vi-riccati",
        "theta_0 must be 2-D",
        {"lqr_fitted_value_iteration": lqr_fvi_theta0_two_dimensional},
    ),
    (
        "lqr-fitted-vi-riccati",
        "theta_0 ignored",
        {"lqr_fitted_value_iteration": lqr_fvi_ignores_theta0},
    ),
    (
        "fitted-vi-exact-on-finite-mdp",
        "next states as one column",
        {"fitted_value_iteration": fvi_next_states_one_column},
    ),
    (
        "fitted-vi-exact-on-finite-mdp",
        "default theta_0 misshapen",
        {"fitted_value_iteration": fvi_default_theta_misshapen},
    ),
    (
        "averager-fitted-vi-contraction",
        "default v_0 of size k",
        {"averager_value_iteration": averager_default_v0_per_sample},
    ),
]


@pytest.mark.parametrize(
    ("theorem_id", "bug", "overrides"), MUTANTS, ids=[f"{t}:{b}" for t, b, _ in MUTANTS]
)
def test_check_catches_the_bug(
    theorem_id: str, bug: str, overrides: dict[str, Any]
) -> None:
    assert_caught(theorem_id, bug, overrides, max_examples=200)


def test_every_continuous_theorem_has_a_mutant() -> None:
    assert {t for t, _, _ in MUTANTS} == theorems_of("theory.continuous")
