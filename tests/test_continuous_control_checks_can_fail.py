"""Every continuous-control theorem's check can fail: each one catches a plausible bug.

Each mutant is the reference with one realistic mistake of DDPG or SAC code: the classic
tanh-correction bugs (no Jacobian, the naive log(1 - tanh^2) that is -inf for large |u|, the
``+ 1e-6`` hack, the correction at the mean), score and KL slips, the deterministic policy
gradient without the discounted state distribution or with the Lyapunov equation's matrix
transposed, soft backups without the temperature or with the inverse temperature.
``assert_caught`` runs the check on it with a fixed seed, asserts that it fails, that the
counterexample it prints rebuilds an input on which the mutant fails again, and that the
reference passes on that input.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
import scipy.linalg
from mutant_harness import assert_caught, edited, theorems_of

import reference as ref
from reference import TabularMDP


def _f(x: Any) -> np.ndarray:
    return np.asarray(x, dtype=float)


# ---------------------------------------------------------------- score functions
def gaussian_score_without_minus_one(
    x: Any, mean: Any, log_std: Any
) -> tuple[np.ndarray, np.ndarray]:
    """BUG: d log pi / d log sigma = z^2, the -1 from the normalizer's log sigma forgotten."""
    g_mu, g_ls = ref.gaussian_score(x, mean, log_std)
    return g_mu, g_ls + 1.0


def gaussian_score_std_not_variance(
    x: Any, mean: Any, log_std: Any
) -> tuple[np.ndarray, np.ndarray]:
    """BUG: d log pi / d mu = (x - mu) / sigma (the sigma^2 of the denominator taken as sigma)."""
    g_mu, g_ls = ref.gaussian_score(x, mean, log_std)
    return g_mu * np.exp(_f(log_std)), g_ls


def softmax_score_without_pi(theta: Any, s: int, a: int) -> np.ndarray:
    """BUG: grad log pi(a|s) = onehot(a) in row s, the -pi(.|s) of the normalizer forgotten."""
    g = np.zeros(np.shape(theta))
    g[s, a] = 1.0
    return g


def gaussian_log_prob_log_variance(x: Any, mean: Any, log_std: Any) -> np.ndarray:
    """BUG: the normalizer subtracts log sigma^2 = 2 log_std instead of log sigma."""
    return ref.gaussian_log_prob(x, mean, log_std) - np.sum(
        np.broadcast_to(_f(log_std), np.shape(x)), axis=-1
    )


def tanh_log_prob_correction_at_mean(u: Any, mean: Any, log_std: Any) -> np.ndarray:
    """BUG: the tanh correction evaluated at the mean action tanh(mu), not at the sample."""
    uu = _f(u)
    return ref.gaussian_log_prob(uu, mean, log_std) - ref.tanh_log_det_jacobian(
        np.broadcast_to(_f(mean), uu.shape)
    )


# ---------------------------------------------------------------- the squashed density
def tanh_log_prob_without_jacobian(u: Any, mean: Any, log_std: Any) -> np.ndarray:
    """BUG: the Gaussian log-density of u used as the log-density of a = tanh(u)."""
    return ref.gaussian_log_prob(u, mean, log_std)


def tanh_log_prob_naive(u: Any, mean: Any, log_std: Any) -> np.ndarray:
    """BUG: log(1 - tanh(u)^2) as written: -inf once tanh(u) rounds to +-1 (|u| > 19)."""
    uu = _f(u)
    with np.errstate(divide="ignore"):
        return ref.gaussian_log_prob(uu, mean, log_std) - np.sum(
            np.log(1.0 - np.tanh(uu) ** 2), axis=-1
        )


def tanh_log_prob_epsilon(u: Any, mean: Any, log_std: Any) -> np.ndarray:
    """BUG: log(1 - tanh(u)^2 + 1e-6), the epsilon of many SAC implementations: finite, but
    wrong by about 2|u| - 15 nats at large |u|, and biased where tanh(u)^2 is near 1."""
    uu = _f(u)
    return ref.gaussian_log_prob(uu, mean, log_std) - np.sum(
        np.log(1.0 - np.tanh(uu) ** 2 + 1e-6), axis=-1
    )


def tanh_log_prob_jacobian_sign(u: Any, mean: Any, log_std: Any) -> np.ndarray:
    """BUG: the log-determinant added instead of subtracted."""
    uu = _f(u)
    return ref.gaussian_log_prob(uu, mean, log_std) + ref.tanh_log_det_jacobian(
        np.broadcast_to(uu, uu.shape)
    )


# ---------------------------------------------------------------- Gaussian KL
def gaussian_kl_reversed(
    mean_p: Any, log_std_p: Any, mean_q: Any, log_std_q: Any
) -> np.ndarray:
    """BUG: the arguments' roles swapped, KL(q || p) for KL(p || q)."""
    return ref.gaussian_kl(mean_q, log_std_q, mean_p, log_std_p)


def gaussian_kl_without_half(
    mean_p: Any, log_std_p: Any, mean_q: Any, log_std_q: Any
) -> np.ndarray:
    """BUG: the -1/2 per coordinate forgotten: KL(p || p) = d / 2."""
    return (
        ref.gaussian_kl(mean_p, log_std_p, mean_q, log_std_q)
        + 0.5 * np.shape(mean_p)[-1]
    )


def gaussian_entropy_without_e(log_std: Any) -> np.ndarray:
    """BUG: sum log sigma + log(2 pi) / 2, the differential entropy's 1/2 (the log e) forgotten."""
    return np.sum(_f(log_std) + 0.5 * np.log(2 * np.pi), axis=-1)


# ---------------------------------------------------------------- deterministic policy gradient
def dpg_at_the_start_states(
    A: Any, B: Any, Q: Any, R: Any, gamma: float, K: Any, Sigma0: Any
) -> np.ndarray:
    """BUG: the expectation over s_0 instead of the discounted state distribution rho^K."""
    d = np.shape(A)[0]
    H = ref.linear_policy_q(A, B, Q, R, gamma, K)
    return -2.0 * (H[d:, :d] + H[d:, d:] @ _f(K)) @ _f(Sigma0)


def dpg_critic_undiscounted(
    A: Any, B: Any, Q: Any, R: Any, gamma: float, K: Any, Sigma0: Any
) -> np.ndarray:
    """BUG: grad_a Q = -2 (R K + B^T P_K (A + B K)) s, the gamma of the next state's value dropped."""
    A_, B_, R_, K_ = _f(A), _f(B), _f(R), _f(K)
    P = ref.linear_policy_value(A, B, Q, R, gamma, K)
    Sigma = ref.discounted_state_covariance(A, B, gamma, K, Sigma0)
    return -2.0 * (R_ @ K_ + B_.T @ P @ (A_ + B_ @ K_)) @ Sigma


def linear_policy_value_transposed(
    A: Any, B: Any, Q: Any, R: Any, gamma: float, K: Any
) -> np.ndarray:
    """BUG: solve_discrete_lyapunov(a, q) solves X = a X a^T + q; passing A_K (not A_K^T)
    solves the covariance's equation, not the value's."""
    ref.linear_policy_value(A, B, Q, R, gamma, K)  # the same validation
    A_K = np.sqrt(gamma) * (_f(A) + _f(B) @ _f(K))
    return np.asarray(
        scipy.linalg.solve_discrete_lyapunov(A_K, _f(Q) + _f(K).T @ _f(R) @ _f(K))
    )


def linear_policy_value_without_action_cost(
    A: Any, B: Any, Q: Any, R: Any, gamma: float, K: Any
) -> np.ndarray:
    """BUG: the action cost a^T R a = s^T K^T R K s left out of the value."""
    return ref.linear_policy_value(A, B, Q, np.zeros_like(_f(R)), gamma, K)


# ---------------------------------------------------------------- maximum entropy
def soft_value_without_alpha(q: Any, alpha: float) -> np.ndarray:
    """BUG: log sum_a exp(Q / alpha), the factor alpha outside the log-sum-exp forgotten."""
    return (
        np.asarray(ref.soft_value(q, alpha) / alpha)
        if alpha > 0
        else ref.soft_value(q, alpha)
    )


def soft_backup_hard_max(mdp: TabularMDP, Q: Any, alpha: float) -> np.ndarray:
    """BUG: the hard Bellman backup, max_a' in place of the soft maximum."""
    return ref.q_from_v(mdp, _f(Q).max(axis=1))


def _soft_vi(
    soft_max: Callable[[np.ndarray, float], np.ndarray], max_sweeps: int = 1_000_000
) -> Callable[..., ref.SoftValueIterationResult]:
    """Soft value iteration with the reference's stopping rule and a given soft maximum."""

    def run(
        mdp: TabularMDP,
        alpha: float,
        tol: float = 1e-8,
        Q0: Any = None,
        max_iterations: int = 10**6,
    ) -> Any:
        g = mdp.gamma
        threshold = np.inf if g == 0 else tol * (1 - g) / (2 * g)
        Q = np.zeros((mdp.n_states, mdp.n_actions))
        residuals = []
        for _ in range(max_sweeps):
            Q_new = mdp.R + g * np.asarray(mdp.P_matrix @ soft_max(Q, alpha)).reshape(
                Q.shape
            )
            residuals.append(float(np.max(np.abs(Q_new - Q))))
            Q = Q_new
            if residuals[-1] < threshold:
                break
        V = soft_max(Q, alpha)
        return ref.SoftValueIterationResult(
            Q, V, ref.soft_greedy_policy(Q, alpha), len(residuals), np.array(residuals)
        )

    return run


def _log_mean_exp(q: np.ndarray, alpha: float) -> np.ndarray:
    """alpha log (1/A) sum_a exp(Q / alpha): the KL-to-uniform convention under the entropy's name."""
    return np.asarray(ref.soft_value(q, alpha) - alpha * np.log(q.shape[-1]))


def _inverse_temperature(q: np.ndarray, alpha: float) -> np.ndarray:
    """(1/alpha) log sum_a exp(alpha Q): alpha taken as the inverse temperature beta."""
    return (
        np.asarray(ref.soft_value(q, 1.0 / alpha))
        if alpha > 0
        else np.asarray(q.max(axis=-1))
    )


soft_vi_log_mean_exp = _soft_vi(_log_mean_exp)
soft_vi_log_mean_exp.__doc__ = (
    "BUG: soft value iteration with alpha log-MEAN-exp (V*_alpha < V*)."
)
soft_vi_inverse_temperature = _soft_vi(_inverse_temperature)
soft_vi_inverse_temperature.__doc__ = "BUG: alpha used as the inverse temperature."
soft_vi_fifty_sweeps = _soft_vi(lambda q, a: ref.soft_value(q, a), max_sweeps=50)
soft_vi_fifty_sweeps.__doc__ = (
    "BUG: a fixed 50 sweeps, whatever gamma: no fixed point for gamma near 1."
)


def soft_greedy_inverse_temperature(q: Any, alpha: float) -> np.ndarray:
    """BUG: softmax(alpha Q) for softmax(Q / alpha)."""
    return (
        ref.soft_greedy_policy(_f(q) * alpha, 1.0)
        if alpha > 0
        else ref.soft_greedy_policy(q, 0.0)
    )


def soft_evaluation_without_entropy(
    mdp: TabularMDP, policy: Any, alpha: float
) -> np.ndarray:
    """BUG: the ordinary value V^pi, the entropy bonus left out."""
    return ref.policy_evaluation(mdp, policy)


def soft_evaluation_entropy_sign(
    mdp: TabularMDP, policy: Any, alpha: float
) -> np.ndarray:
    """BUG: the reward R + alpha log pi (an entropy penalty) for R - alpha log pi."""
    return 2 * ref.policy_evaluation(mdp, policy) - ref.soft_policy_evaluation(
        mdp, policy, alpha
    )


#: BUG (a survivor of make mutate): the threshold tol (1 - g) - 2 g, negative, so soft value
#: iteration goes on until a sweep changes nothing at all.
soft_vi_negative_threshold = edited(
    ref.soft_value_iteration,
    "threshold = np.inf if g == 0.0 else tol * (1.0 - g) / (2.0 * g)",
    "threshold = np.inf if g == 0.0 else tol * (1.0 - g) - (2.0 * g)",
)
#: BUG: the threshold without its factor (1 - g) / (2 g): it stops too early for g > 1/3.
soft_vi_naive_threshold = edited(
    ref.soft_value_iteration,
    "threshold = np.inf if g == 0.0 else tol * (1.0 - g) / (2.0 * g)",
    "threshold = np.inf if g == 0.0 else tol",
)


MUTANTS = [
    (
        "soft-bellman-contraction",
        "threshold negative",
        {"soft_value_iteration": soft_vi_negative_threshold},
    ),
    (
        "soft-bellman-contraction",
        "naive threshold",
        {"soft_value_iteration": soft_vi_naive_threshold},
    ),
    (
        "score-function-mean-zero",
        "d/d log_std without the -1",
        {"gaussian_score": gaussian_score_without_minus_one},
    ),
    (
        "score-function-mean-zero",
        "d/d mu over sigma, not sigma^2",
        {"gaussian_score": gaussian_score_std_not_variance},
    ),
    (
        "score-function-mean-zero",
        "softmax score without -pi",
        {"softmax_score": softmax_score_without_pi},
    ),
    (
        "score-function-mean-zero",
        "log variance in the normalizer",
        {"gaussian_log_prob": gaussian_log_prob_log_variance},
    ),
    (
        "score-function-mean-zero",
        "tanh correction at the mean",
        {"tanh_gaussian_log_prob": tanh_log_prob_correction_at_mean},
    ),
    (
        "tanh-gaussian-density",
        "no Jacobian",
        {"tanh_gaussian_log_prob": tanh_log_prob_without_jacobian},
    ),
    (
        "tanh-gaussian-density",
        "naive log(1 - tanh^2)",
        {"tanh_gaussian_log_prob": tanh_log_prob_naive},
    ),
    (
        "tanh-gaussian-density",
        "the + 1e-6 hack",
        {"tanh_gaussian_log_prob": tanh_log_prob_epsilon},
    ),
    (
        "tanh-gaussian-density",
        "Jacobian of the wrong sign",
        {"tanh_gaussian_log_prob": tanh_log_prob_jacobian_sign},
    ),
    ("gaussian-kl", "KL(q || p)", {"gaussian_kl": gaussian_kl_reversed}),
    ("gaussian-kl", "without the -1/2", {"gaussian_kl": gaussian_kl_without_half}),
    (
        "gaussian-kl",
        "entropy without the 1/2",
        {"gaussian_entropy": gaussian_entropy_without_e},
    ),
    (
        "deterministic-policy-gradient",
        "start states for rho^K",
        {"deterministic_policy_gradient": dpg_at_the_start_states},
    ),
    (
        "deterministic-policy-gradient",
        "critic without the discount",
        {"deterministic_policy_gradient": dpg_critic_undiscounted},
    ),
    (
        "deterministic-policy-gradient",
        "Lyapunov transposed",
        {"linear_policy_value": linear_policy_value_transposed},
    ),
    (
        "deterministic-policy-gradient",
        "action cost left out",
        {"linear_policy_value": linear_policy_value_without_action_cost},
    ),
    (
        "soft-bellman-contraction",
        "alpha outside forgotten",
        {"soft_value": soft_value_without_alpha},
    ),
    (
        "soft-bellman-contraction",
        "hard max backup",
        {"soft_bellman_backup": soft_backup_hard_max},
    ),
    (
        "soft-bellman-contraction",
        "fifty sweeps",
        {"soft_value_iteration": soft_vi_fifty_sweeps},
    ),
    (
        "soft-policy-improvement",
        "inverse temperature",
        {"soft_greedy_policy": soft_greedy_inverse_temperature},
    ),
    (
        "soft-policy-improvement",
        "no entropy bonus",
        {"soft_policy_evaluation": soft_evaluation_without_entropy},
    ),
    (
        "soft-policy-improvement",
        "entropy penalty",
        {"soft_policy_evaluation": soft_evaluation_entropy_sign},
    ),
    (
        "soft-value-limit",
        "log-mean-exp",
        {"soft_value_iteration": soft_vi_log_mean_exp},
    ),
    (
        "soft-value-limit",
        "inverse temperature",
        {"soft_value_iteration": soft_vi_inverse_temperature},
    ),
]


@pytest.mark.parametrize(
    ("theorem_id", "bug", "overrides"),
    MUTANTS,
    ids=[f"{t}: {b}" for t, b, _ in MUTANTS],
)
def test_check_catches_the_bug(
    theorem_id: str, bug: str, overrides: dict[str, Any]
) -> None:
    assert_caught(theorem_id, bug, overrides, max_examples=200)


def test_every_continuous_control_theorem_has_a_mutant() -> None:
    assert {t for t, _, _ in MUTANTS} == theorems_of("theory.continuous_control")
