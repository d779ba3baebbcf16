"""The contracts of reference/continuous.py and reference/features.py that no theorem judges.

Input checks (each bad entry placed after a good one, so that the index a message names is
the offending one, not the first), error messages, documented defaults, frozen results, the
edges of the valid ranges, and a few degenerate inputs. Written for the survivors of
``make mutate`` against the theorems (issue 16): each test below asserts the exact
behaviour that one or more planted one-line changes would break.
"""

from __future__ import annotations

import dataclasses
import re
from unittest import mock

import numpy as np
import pytest

import reference as ref
from reference import continuous as cont


def _msg(text: str) -> str:
    """An exact message, as a regular expression that matches it from the start."""
    return "^" + re.escape(text) + "$"


# ---------------------------------------------------------------------------- discount factors
def test_continuous_gamma_is_in_zero_one_half_open() -> None:
    v_next = np.zeros((2, 1, 1))
    # the edge gamma = 0 is accepted (the module docstring: "gamma in [0, 1)")
    np.testing.assert_array_equal(ref.fitted_vi_targets(np.ones(2), v_next, 0.0), 1.0)
    for g in (1.0, 1.5, -0.25):
        with pytest.raises(ValueError, match=r"gamma must be in \[0, 1\) for a cont"):
            ref.fitted_vi_targets(np.ones(2), v_next, g)


def test_discounted_lqr_gamma_is_in_zero_one_closed_at_one() -> None:
    A, B, Q, R = np.array([[0.5]]), np.eye(1), np.eye(1), np.eye(1)
    P, K = ref.discounted_lqr(A, B, Q, R, 1.0)  # gamma = 1 is allowed: (0, 1]
    assert np.all(np.isfinite(P)) and np.all(np.isfinite(K))
    for g in (0.0, -0.5, 1.5):
        with pytest.raises(ValueError, match=r"gamma must be in \(0, 1\], got"):
            ref.discounted_lqr(A, B, Q, R, g)


# ---------------------------------------------------------------------------- boxes and grids
@pytest.mark.parametrize(
    ("low", "high"), [([0.0, 0.0], [1.0]), ([0.0], [1.0, 1.0]), ([], [])]
)
def test_low_and_high_must_have_one_shape(low, high) -> None:
    with pytest.raises(ValueError, match="low and high must have the same shape"):
        ref.grid_points(low, high, 3)


@pytest.mark.parametrize(
    ("low", "high", "message"),
    [
        ([0, 2, 0, 5], [1, 1, 1, 5], "low = 2.0 >= high = 1.0"),  # <, then ==
        ([0, 1, 0, 5], [1, 1, 1, 4], "low = 1.0 >= high = 1.0"),  # ==, then <
        ([0, 1], [1, 1], "low = 1.0 >= high = 1.0"),  # == alone
        ([0, 2], [1, 1], "low = 2.0 >= high = 1.0"),  # < alone
    ],
)
def test_an_empty_box_names_its_first_empty_dimension(low, high, message) -> None:
    lo, hi = np.array(low, dtype=float), np.array(high, dtype=float)
    with pytest.raises(ValueError) as info:
        ref.grid_points(lo, hi, 3)
    text = str(info.value).replace("np.float64(", "").replace(")", "")
    assert text == f"the box is empty in dimension 1: {message}"


@pytest.mark.parametrize("resolution", [1, [3, 1], 3.0, [3.0, 3.0]])
def test_resolution_must_be_integers_of_at_least_two(resolution) -> None:
    with pytest.raises(ValueError, match="resolution must be integers >= 2"):
        ref.grid_points([0.0, 0.0], [1.0, 1.0], resolution)


def test_resolution_two_is_the_smallest_grid() -> None:
    np.testing.assert_array_equal(ref.grid_points([0.0], [1.0], 2), [[0.0], [1.0]])


@pytest.mark.parametrize("columns", [1, 3])
def test_states_must_have_the_box_dimension(columns) -> None:
    with pytest.raises(
        ValueError, match=_msg(f"states must have shape (n, 2), got (3, {columns})")
    ):
        ref.interpolation_weights(np.zeros((3, columns)), [0, 0], [1, 1], 3)


def test_nearest_vertex_refuses_a_box_of_subnormal_spacing() -> None:
    """For high = 5 * 2^-1074 and k = 5 the spacing is 2^-1074 and the upper corner rounded
    to 5 spacings, one past the last vertex; for high = 2^-1074 and k = 3 the spacing is 0.
    Both boxes are refused (_box), so the vertex index needs no clip onto 0..k-1."""
    for hi, k in [(5 * 2.0**-1074, 5), (2.0**-1074, 3)]:
        with pytest.raises(ValueError, match="the grid spacing in dimension 0 is"):
            ref.nearest_vertex([[hi]], [0.0], [hi], k)


def test_the_first_dimension_of_bad_spacing_is_named() -> None:
    """Kills `[-1]` for `[0]` in _box's spacing check: dimension 1 has spacing 0 (2^-1074
    over 2 intervals rounds to 0) and dimension 2 an infinite one (high - low overflows),
    and the message names dimension 1."""
    low, high = [0.0, 0.0, -1.7e308], [1.0, 2.0**-1074, 1.7e308]
    with pytest.raises(ValueError, match="the grid spacing in dimension 1 is 0.0"):
        ref.grid_points(low, high, 3)


# ---------------------------------------------------------------------------- sparse assembly
def _recorded_assemble(S: int, A: int, rows: list[int]) -> tuple:
    """Run _assemble on an (S, A) reward that takes no memory, with the sparse constructor
    and the MDP replaced by recorders: returns the (rows, cols) arrays it built P from."""
    R = np.broadcast_to(np.zeros(1), (S, A))
    with (
        mock.patch.object(cont.sp, "csr_array") as csr,
        mock.patch.object(cont, "TabularMDP"),
    ):
        cont._assemble(
            np.array(rows, dtype=np.int64),
            np.zeros(len(rows), dtype=np.int64),
            np.ones(len(rows)),
            R,
            0.9,
            S,
        )
    ((_, (r, c)),), _ = csr.call_args
    return r, c


def test_row_indices_beyond_int32_are_kept_exact() -> None:
    # S A = 2^31 + 2 rows: the row index 2^31 + 1 does not fit in int32
    r, _ = _recorded_assemble(2**30 + 1, 2, [0, 2**31 + 1])
    assert r.dtype == np.int64
    np.testing.assert_array_equal(r, [0, 2**31 + 1])


@pytest.mark.parametrize(("S", "A"), [(2**30, 1), (2**11, 3)])
def test_indices_are_int32_below_two_to_the_31_rows(S, A) -> None:
    # "int32 indices halve the index memory" (_assemble), the 4 bytes per index that
    # discretization_cost counts; S^A >= 2^31 here, S A < 2^31
    r, c = _recorded_assemble(S, A, [0, S * A - 1])
    assert r.dtype == np.int32 and c.dtype == np.int32
    np.testing.assert_array_equal(r, [0, S * A - 1])


# ---------------------------------------------------------------------------- discretization
def _still(X, a, m, rng):
    return np.repeat(np.asarray(X)[:, None, :], m, axis=1)


def test_discretize_by_sampling_needs_a_sample() -> None:
    args = (lambda X, a: np.zeros(len(X)), [0.0], [1.0], 3, 1, 0.9)
    with pytest.raises(ValueError, match=_msg("n_samples must be >= 1, got 0")):
        ref.discretize_by_sampling(_still, *args, 0, np.random.default_rng(0))
    mdp = ref.discretize_by_sampling(_still, *args, 1, np.random.default_rng(0))
    np.testing.assert_array_equal(mdp.dense_P()[:, 0], np.eye(3))


@pytest.mark.parametrize("extra", [-1, 1])
def test_discretize_by_sampling_checks_the_simulators_shape(extra) -> None:
    def sample_next(X, a, m, rng):
        return _still(
            X, a, m + extra * (a == 1), rng
        )  # action 1 returns m -/+ 1 samples

    with pytest.raises(
        ValueError,
        match=re.escape("sample_next(X, 1, 2, rng) must have shape (3, 2, 1)"),
    ):
        ref.discretize_by_sampling(
            sample_next, lambda X, a: np.zeros(len(X)), [0.0], [1.0], 3, 2, 0.9, 2,
            np.random.default_rng(0),
        )  # fmt: skip


def test_interpolate_values_reads_one_value_per_vertex() -> None:
    # low 0, high 10, 3 vertices at 0, 5, 10: prod(high) = 10 is not the vertex count 3
    V = np.array([1.0, 3.0, 7.0])
    s = np.array([[2.5], [10.0]])
    np.testing.assert_allclose(
        ref.interpolate_values(V, s, [0.0], [10.0], 3), [2.0, 7.0]
    )
    # an extra entry (a terminal state's value) is ignored
    V4 = np.append(V, 100.0)
    np.testing.assert_allclose(
        ref.interpolate_values(V4, s, [0.0], [10.0], 3), [2.0, 7.0]
    )
    with pytest.raises(
        ValueError, match=_msg("V must have at least 3 entries (one per vertex), got 2")
    ):
        ref.interpolate_values(V[:2], s, [0.0], [10.0], 3)
    with pytest.raises(ValueError, match="V must have 1 dimensions"):
        ref.interpolate_values(V[None], s, [0.0], [10.0], 3)


def test_grid_policy_takes_a_one_dimensional_integer_policy() -> None:
    pi = np.array([2, 0, 1])
    np.testing.assert_array_equal(
        ref.grid_policy(pi, [[0.1], [0.6], [0.9]], [0.0], [1.0], 3), [2, 0, 1]
    )
    for bad in (pi[None], pi.astype(float), np.array(1)):
        with pytest.raises(ValueError, match="policy must be a 1-D integer array"):
            ref.grid_policy(bad, [[0.1]], [0.0], [1.0], 3)


@pytest.mark.parametrize("args", [(1, 1, 1), (2, 0, 1), (2, 1, 0)])
def test_discretization_cost_refuses_an_empty_grid(args) -> None:
    with pytest.raises(
        ValueError, match=r"need resolution >= 2, dim >= 1, n_actions >= 1, got"
    ):
        ref.discretization_cost(*args)


def test_discretization_cost_of_the_smallest_grid() -> None:
    assert ref.discretization_cost(2, 1, 1)["states"] == 2


# ---------------------------------------------------------------------------- model learning
def test_transitions_need_one_action_sequence_per_trajectory() -> None:
    s, a = np.zeros((3, 1)), np.zeros((2, 1))
    for states, actions in (([s, s], [a]), ([s], [a, a]), ([], [])):
        with pytest.raises(ValueError, match="need one action sequence per trajectory"):
            ref.transitions_from_trajectories(states, actions)


@pytest.mark.parametrize("n_actions", [2, 4])
def test_transitions_name_the_trajectory_with_the_wrong_action_count(n_actions) -> None:
    states = [np.zeros((3, 2)), np.zeros((4, 2))]
    actions = [np.zeros((2, 3)), np.zeros((n_actions, 3))]
    with pytest.raises(
        ValueError,
        match=_msg(f"trajectory 1: 4 states need 3 actions, got {n_actions}"),
    ):
        ref.transitions_from_trajectories(states, actions)


def test_one_dimensional_actions_are_one_column() -> None:
    rng = np.random.default_rng(0)
    s, a = rng.normal(size=(12, 2)), rng.normal(size=12)
    y = s @ np.array([[0.5, 0.1], [0.0, 0.9]]).T + np.outer(a, [1.0, -1.0])
    A1, B1 = ref.fit_linear_model(s, a, y)
    A2, B2 = ref.fit_linear_model(s, a[:, None], y)
    np.testing.assert_array_equal(A1, A2)
    np.testing.assert_array_equal(B1, B2)
    Sigma = np.eye(2)
    out1 = ref.sample_linear_model(
        A1, B1, Sigma, s[:3], a[:3], 4, np.random.default_rng(1)
    )
    out2 = ref.sample_linear_model(
        A1, B1, Sigma, s[:3], a[:3, None], 4, np.random.default_rng(1)
    )
    np.testing.assert_array_equal(out1, out2)


def test_sample_linear_model_refuses_a_scalar_action_array() -> None:
    with pytest.raises(ValueError):
        ref.sample_linear_model(
            np.eye(1), np.eye(1), np.eye(1), np.zeros((1, 1)), np.float64(1.0), 2,
            np.random.default_rng(0),
        )  # fmt: skip


@pytest.mark.parametrize(
    ("ds", "dy_rows", "dy_cols"),
    [(1, 0, 0), (-1, 0, 0), (0, -1, 0), (0, 1, 0), (0, 0, -1), (0, 0, 1)],
)
def test_fit_linear_model_checks_that_the_arrays_describe_the_same_transitions(
    ds, dy_rows, dy_cols
) -> None:
    n, d, m = 6, 2, 1
    s, a, y = np.ones((n + ds, d)), np.ones((n, m)), np.ones((n + dy_rows, d + dy_cols))
    with pytest.raises(ValueError, match="do not describe the same transitions"):
        ref.fit_linear_model(s, a, y)


@pytest.mark.parametrize(("rows", "targets"), [(5, 4), (4, 5)])
def test_fit_feature_model_needs_one_target_per_row(rows, targets) -> None:
    with pytest.raises(
        ValueError, match=_msg(f"phi_sa has {rows} rows, s_tp1 has {targets}")
    ):
        ref.fit_feature_model(np.ones((rows, 3)), np.ones((targets, 2)))


def test_noise_covariance_needs_more_residuals_than_parameters() -> None:
    E = np.arange(6.0).reshape(3, 2)
    for p in (3, 4):
        with pytest.raises(
            ValueError,
            match=_msg(
                f"need more residuals than fitted parameters, got n = 3 <= p = {p}"
            ),
        ):
            ref.noise_covariance(E, p)
    np.testing.assert_allclose(ref.noise_covariance(E, 2), E.T @ E)  # n - p = 1


# ---------------------------------------------------------------------------- fitted value iteration
def test_quadratic_form_checks_the_number_of_weights() -> None:
    for size in (3, 5):  # d = 2 needs 1 + 3 = 4
        with pytest.raises(
            ValueError,
            match=_msg(f"theta must have 1 + d(d+1)/2 = 4 entries, got {size}"),
        ):
            ref.quadratic_form(np.ones(size), 2)


def test_fitted_vi_targets_checks_the_rewards_shape() -> None:
    v_next = np.zeros((2, 3, 1))
    for r in (np.ones(1), np.ones(3), np.ones((1, 3)), np.ones((2, 2))):
        with pytest.raises(ValueError, match="does not match v_next of shape"):
            ref.fitted_vi_targets(r, v_next, 0.5)


def test_fit_values_needs_one_target_per_row() -> None:
    for rows, entries in ((5, 4), (4, 5)):
        with pytest.raises(
            ValueError, match=_msg(f"phi_s has {rows} rows, y has {entries} entries")
        ):
            ref.fit_values(np.ones((rows, 2)), np.ones(entries))


def test_fitted_vi_result_is_frozen() -> None:
    res = ref.FittedVIResult(np.zeros(2), np.zeros((1, 2)))
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.theta = np.ones(2)  # type: ignore[misc]


def _noisy_model(s, a, k, rng):
    """s' = s + a + noise (stochastic: k matters), never terminal."""
    s = np.asarray(s)
    nxt = s[:, None, :] + a + rng.normal(size=(s.shape[0], k, s.shape[1]))
    return nxt, np.zeros((s.shape[0], k), dtype=bool)


def _fvi(**kwargs):
    states = np.linspace(-1, 1, 6)[:, None] * np.ones((1, 2))
    args = dict(
        states=states,
        n_actions=2,
        sample_next=_noisy_model,
        reward=lambda s: -np.sum(np.asarray(s) ** 2, axis=1),
        features=ref.quadratic_features,
        gamma=0.9,
        n_iterations=3,
        rng=np.random.default_rng(7),
    )
    args.update(kwargs)
    return ref.fitted_value_iteration(**args)


def test_fitted_value_iteration_defaults_k_one_and_theta_zero() -> None:
    # the signature's defaults k = 1 and theta0 = None, "initialize theta := 0" (docstring)
    default = _fvi()
    explicit = _fvi(k=1, theta0=np.zeros(4))
    np.testing.assert_array_equal(default.thetas, explicit.thetas)
    np.testing.assert_array_equal(default.thetas[0], 0.0)
    assert default.thetas.shape == (4, 4)
    np.testing.assert_array_equal(_fvi(n_iterations=0).thetas, np.zeros((1, 4)))


@pytest.mark.parametrize(
    ("n_actions", "k", "n_iterations"), [(0, 1, 1), (1, 0, 1), (1, 1, -1)]
)
def test_fitted_value_iteration_refuses_empty_loops(n_actions, k, n_iterations) -> None:
    with pytest.raises(ValueError, match=_msg(
        f"need n_actions >= 1, k >= 1, n_iterations >= 0, got {n_actions}, {k}, {n_iterations}"
    )):  # fmt: skip
        _fvi(n_actions=n_actions, k=k, n_iterations=n_iterations)


@pytest.mark.parametrize("extra", [-1, 1])
def test_fitted_value_iteration_checks_the_models_shape(extra) -> None:
    def model(s, a, k, rng):
        return _noisy_model(s, a, k + extra * (a == 1), rng)  # action 1 returns k -/+ 1

    with pytest.raises(
        ValueError,
        match=re.escape(
            "sample_next(states, 1, 2, rng) must return (n, k, d) = (6, 2, 2) states"
        ),
    ):
        _fvi(sample_next=model, k=2)


def test_greedy_actions_default_is_one_sample() -> None:
    states = np.linspace(-1, 1, 7)[:, None] * np.ones((1, 2))
    theta = np.array([0.0, -1.0, 0.3, -2.0])

    def run(**kwargs):
        return ref.greedy_actions(
            states, 3, _noisy_model, ref.quadratic_features, theta,
            np.random.default_rng(11), **kwargs,
        )  # fmt: skip

    np.testing.assert_array_equal(run(), run(k=1))


def _fqi_batch(n=4, p=3, A=2):
    rng = np.random.default_rng(3)
    return (
        rng.normal(size=(n, p)),
        rng.normal(size=n),
        rng.normal(size=(n, A, p)),
        np.full(n, 0.5),
    )


@pytest.mark.parametrize(
    "which",
    ["r+", "r-", "disc+", "disc-", "F rows+", "F rows-", "F features+", "F features-"],
)
def test_fitted_q_iteration_checks_that_the_shapes_agree(which) -> None:
    X, r, F, disc = _fqi_batch()
    if which.startswith("r"):
        r = np.ones(5) if which == "r+" else np.ones(3)
    elif which.startswith("disc"):
        disc = np.full(5, 0.5) if which == "disc+" else np.full(3, 0.5)
    elif which.startswith("F rows"):
        F = np.ones((5 if which.endswith("+") else 3, 2, 3))
    else:
        F = np.ones((4, 2, 4 if which.endswith("+") else 2))
    with pytest.raises(ValueError, match="disagree"):
        ref.fitted_q_iteration(X, r, F, disc, 2)


def test_fitted_q_iteration_discounts_are_in_zero_one_half_open() -> None:
    X, r, F, disc = _fqi_batch()
    for bad in (1.0, 1.5, -0.5):
        d = disc.copy()
        d[2] = bad
        with pytest.raises(ValueError, match=_msg("discount_t must be in [0, 1)")):
            ref.fitted_q_iteration(X, r, F, d, 2)
    d = disc.copy()
    d[2] = 0.0  # the edge 0 (a terminal transition) is accepted
    assert ref.fitted_q_iteration(X, r, F, d, 2).thetas.shape == (3, 3)


@pytest.mark.parametrize("R", [0.0, -0.5, -1.0])
def test_lqr_fitted_vi_refuses_a_maximization_without_a_maximum(R) -> None:
    # theta = 0 first: H = R - gamma B^T 0 B = R, positive definite only for R > 0
    with pytest.raises(
        ValueError, match="R - gamma B\\^T M B is not positive definite"
    ):
        ref.lqr_fitted_value_iteration(
            [[0.5]], [[1.0]], [[1.0]], [[R]], 0.9, [[1.0], [2.0], [-1.0]], 1
        )


# ---------------------------------------------------------------------------- averagers
def test_kernel_bandwidth_must_be_positive() -> None:
    X = np.zeros((2, 1))
    for b in (0.0, -0.5):
        with pytest.raises(ValueError, match="bandwidth must be positive, got"):
            ref.kernel_weights(X, X, b)


def test_averager_backup_needs_one_value_per_averaged_state() -> None:
    W = np.full((2, 1, 1, 3), 1.0 / 3.0)
    for size in (2, 4):
        with pytest.raises(
            ValueError, match=_msg(f"w_next averages 3 values, v has {size}")
        ):
            ref.averager_backup(np.zeros(size), np.zeros(2), W, 0.5)


def test_averager_value_iteration_starts_at_zero_and_handles_no_states() -> None:
    W = np.full((2, 1, 1, 2), 0.5)
    r = np.array([1.0, 3.0])
    v, res = ref.averager_value_iteration(r, W, 0.5, 1)  # v0 = 0: T 0 = r
    np.testing.assert_allclose(v, r)
    np.testing.assert_allclose(res, [3.0])
    # no sample states: ||v_{k+1} - v_k||_inf over nothing is 0
    v, res = ref.averager_value_iteration(np.zeros(0), np.zeros((0, 1, 1, 0)), 0.5, 2)
    assert v.shape == (0,)
    np.testing.assert_array_equal(res, [0.0, 0.0])


# ============================================================================ reference/features.py
def _traj(T=3, p=2):
    rng = np.random.default_rng(5)
    return rng.normal(size=(T + 1, p)), rng.normal(size=T), np.full(T, 0.9)


def test_step_sizes_are_a_number_or_a_schedule_of_non_negative_entries() -> None:
    phi, r, disc = _traj()
    for alpha in (np.array([0.1, -0.5, 0.1]), -0.5):
        with pytest.raises(
            ValueError, match=_msg("step sizes alpha must be non-negative")
        ):
            ref.semi_gradient_td0(phi, r, disc, alpha)
    for size in (2, 4):
        message = _msg(f"alpha must be a number or have shape (3,), got ({size},)")
        with pytest.raises(ValueError, match=message):
            ref.semi_gradient_td0(phi, r, disc, np.full(size, 0.1))
    # the edge alpha = 0 is accepted and moves nothing
    np.testing.assert_array_equal(
        ref.semi_gradient_td0(phi, r, disc, 0.0), np.zeros((4, 2))
    )
    a = np.array([0.1, 0.2, 0.3])
    np.testing.assert_array_equal(
        ref.semi_gradient_td0(phi, r, disc, a),
        ref.semi_gradient_td0(phi, r, disc, list(a)),
    )


def test_trajectories_have_one_feature_row_more_than_rewards() -> None:
    phi, r, disc = _traj()
    for args in (
        (phi[:-1], r, disc),
        (phi, r, disc[:-1]),
        (phi, r, np.append(disc, 0.9)),
        (np.vstack([phi, phi[:1]]), r, disc),
    ):
        with pytest.raises(ValueError, match="must have one row more than r"):
            ref.semi_gradient_td0(*args, 0.1)


def test_trajectory_discounts_are_in_zero_one() -> None:
    phi, r, disc = _traj()
    for bad in (-0.1, 1.1):
        d = disc.copy()
        d[1] = bad
        with pytest.raises(ValueError, match=_msg("discount must be in [0, 1]")):
            ref.semi_gradient_td0(phi, r, d, 0.1)
    d = disc.copy()
    d[1], d[2] = 1.0, 0.0  # both edges are accepted
    assert ref.semi_gradient_td0(phi, r, d, 0.1).shape == (4, 2)


def test_theta0_defaults_to_zero() -> None:
    phi, r, disc = _traj()
    zero = np.zeros(2)
    np.testing.assert_array_equal(
        ref.semi_gradient_td0(phi, r, disc, 0.1),
        ref.semi_gradient_td0(phi, r, disc, 0.1, zero),
    )
    np.testing.assert_array_equal(
        ref.td_lambda(phi, r, disc, 0.1, 0.5),
        ref.td_lambda(phi, r, disc, 0.1, 0.5, zero),
    )
    G = np.array([1.0, -2.0, 0.5])
    np.testing.assert_array_equal(
        ref.gradient_monte_carlo(phi[:3], G, 0.1),
        ref.gradient_monte_carlo(phi[:3], G, 0.1, zero),
    )


def test_td_lambda_is_in_zero_one() -> None:
    phi, r, disc = _traj()
    for lam in (-0.1, 1.1):
        with pytest.raises(ValueError, match="lambda_ must be in \\[0, 1\\], got"):
            ref.td_lambda(phi, r, disc, 0.1, lam)
    for lam in (0.0, 1.0):  # the edges are accepted
        assert ref.td_lambda(phi, r, disc, 0.1, lam).shape == (4, 2)


def test_gradient_monte_carlo_needs_one_return_per_row() -> None:
    phi, _, _ = _traj()
    for size in (3, 5):
        message = _msg(f"returns must have shape (4,), got ({size},)")
        with pytest.raises(ValueError, match=message):
            ref.gradient_monte_carlo(phi, np.ones(size), 0.1)


def test_polynomial_degree_is_non_negative() -> None:
    with pytest.raises(ValueError, match="degree must be >= 0, got -1"):
        ref.polynomial_features(np.ones((2, 2)), -1)
    np.testing.assert_array_equal(
        ref.polynomial_features(np.ones((2, 2)), 0), np.ones((2, 1))
    )


def test_rbf_centers_and_widths_are_checked() -> None:
    s = np.zeros((3, 2))  # 3 states of dimension 2: the message names the dimension
    for C, width in ((np.zeros((3, 1)), 1.0), (np.zeros((3, 3)), 1.0),
                     (np.zeros((3, 2)), [1.0, 0.0]), (np.zeros((3, 2)), [1.0, -1.0]),
                     (np.zeros((3, 2)), 0.0)):  # fmt: skip
        with pytest.raises(
            ValueError, match=re.escape("centers must be (m, 2) and width positive")
        ):
            ref.rbf_features(s, C, width)


@pytest.mark.parametrize(
    ("tiles", "n_tilings", "low", "high"),
    [
        (0, 1, [0.0, 0.0], [1.0, 1.0]),
        (1, 0, [0.0, 0.0], [1.0, 1.0]),
        (2, 2, [0.0], [1.0, 1.0]),
        (2, 2, [0.0, 0.0, 0.0], [1.0, 1.0]),
        (2, 2, [0.0, 0.0], [1.0]),
        (2, 2, [0.0, 0.0], [1.0, 1.0, 1.0]),
        (2, 2, [0.0, 1.0], [1.0, 1.0]),
        (2, 2, [0.0, 2.0], [1.0, 1.0]),
    ],
)
def test_tile_coding_refuses_an_empty_tiling(tiles, n_tilings, low, high) -> None:
    with pytest.raises(
        ValueError, match="need tiles >= 1, n_tilings >= 1 and a non-empty box"
    ):
        ref.tile_coding(np.zeros((2, 2)), low, high, tiles, n_tilings)


def test_one_tile_and_one_tiling_is_the_smallest_tile_coding() -> None:
    phi = ref.tile_coding(np.array([[0.2], [0.9]]), [0.0], [1.0], 1, 1)
    np.testing.assert_array_equal(phi, [[1.0, 0.0], [1.0, 0.0]])


def _batch(n=4, p=2):
    rng = np.random.default_rng(8)
    return rng.normal(size=(n, p)), rng.normal(size=n), 0.9, rng.normal(size=(n, p))


@pytest.mark.parametrize("which", ["X1 rows", "X1 cols", "r+", "r-", "w+", "w-"])
def test_batches_check_their_shapes(which) -> None:
    X, r, g, X1 = _batch()
    w = np.full(4, 0.25)
    if which == "X1 rows":
        X1 = X1[:3]
    elif which == "X1 cols":
        X1 = np.ones((4, 3))
    elif which.startswith("r"):
        r = np.ones(5 if which == "r+" else 3)
    else:
        w = np.full(5 if which == "w+" else 3, 0.25)
    for f in (
        ref.lstd,
        lambda *a: ref.batch_td0_update(np.zeros(2), *a[:4], 0.1, a[4]),
    ):
        with pytest.raises(ValueError, match="disagree"):
            f(X, r, g, X1, w)


def test_batch_weights_are_non_negative_and_default_to_uniform() -> None:
    X, r, g, X1 = _batch()
    w = np.full(4, 0.25)
    bad = w.copy()
    bad[2] = -0.25
    with pytest.raises(ValueError, match=_msg("weights must be non-negative")):
        ref.lstd(X, r, g, X1, bad)
    zero = np.array([0.25, 0.25, 0.0, 0.5])  # a zero weight is allowed
    np.testing.assert_allclose(
        ref.lstd(X, r, g, X1, zero),
        ref.lstd(X[[0, 1, 3]], r[[0, 1, 3]], g, X1[[0, 1, 3]], zero[[0, 1, 3]]),
        rtol=1e-12,
    )
    np.testing.assert_array_equal(ref.lstd(X, r, g, X1), ref.lstd(X, r, g, X1, w))
    th = np.array([0.5, -1.0])
    np.testing.assert_allclose(
        ref.batch_td0_update(th, X, r, g, X1, 0.3),
        ref.batch_td0_update(th, X, r, g, X1, 0.3, w), rtol=0, atol=1e-15,
    )  # fmt: skip
    # one transition has weight 1
    np.testing.assert_allclose(
        ref.batch_td0_update(th, X[:1], r[:1], g, X1[:1], 0.3),
        ref.batch_td0_update(th, X[:1], r[:1], g, X1[:1], 0.3, [1.0]), rtol=0, atol=1e-15,
    )  # fmt: skip
    # no transitions: the expected step over nothing moves nothing
    np.testing.assert_array_equal(
        ref.batch_td0_update(
            th, np.zeros((0, 2)), np.zeros(0), g, np.zeros((0, 2)), 0.3
        ),
        th,
    )


def test_stationary_distribution_needs_a_stochastic_matrix() -> None:
    P = np.full((3, 3), 1.0 / 3.0)
    bad_sum = P.copy()
    bad_sum[1, 1] += 0.1
    negative = P.copy()
    negative[1] = [0.5, -0.1, 0.6]
    # not square (rows of probabilities all the same), rows not summing to 1, a negative entry
    for M in (np.full((2, 3), 1 / 3), np.full((3, 2), 0.5), bad_sum, negative):
        with pytest.raises(
            ValueError, match=_msg("P must be a square matrix of probability rows")
        ):
            ref.stationary_distribution(M)
    np.testing.assert_allclose(
        ref.stationary_distribution(P), np.full(3, 1 / 3), rtol=1e-12
    )


# ---------------------------------------------------------------- _box: the grid spacing
@pytest.mark.parametrize(
    "low, high, spacing",
    [
        ([0.0, 0.0, 0.0], [1.0, 1e-310, 1e-310], 5e-311),
        ([0.0, -1e308, -1e308], [1.0, 1e308, 1e308], np.inf),
    ],
    ids=["subnormal", "overflow"],
)
def test_a_grid_spacing_must_be_a_finite_normal_float(
    low: list, high: list, spacing: float
) -> None:
    """A box so narrow that (high - low) / (resolution - 1) is subnormal, or so wide that it
    overflows, is refused, naming the first bad dimension (1 of the bad 1 and 2): on the
    subnormal one interpolation_weights used to return negative weights."""
    message = (
        f"the grid spacing in dimension 1 is {spacing!r}: (high - low) / "
        "(resolution - 1) must be a finite normal float"
    )
    with pytest.raises(ValueError, match="^" + re.escape(message) + "$"):
        ref.grid_points(low, high, [3, 3, 3])
    tiny = np.finfo(float).tiny
    assert ref.grid_points([0.0], [2 * tiny], [3]).shape == (3, 1)  # spacing = tiny
