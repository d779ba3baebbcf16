"""Theorems of continuous-state MDPs and linear value-function approximation.

The notes' section 4 (discretization, model learning, fitted value iteration) and the
facts that explain it: the LQR oracle for fitted value iteration and discounted LQR as the
undiscounted regulator of the scaled system, least-squares model recovery and the unbiased
noise covariance, the nearest vertex of a grid and convergence of discretization, fitted
value and Q-iteration as exact value iteration on a finite MDP, Gordon's averagers, the
Tsitsiklis-Van Roy divergence example; and for linear function approximation, tile coding,
the stationary distribution, linear TD(0)'s expected update and the TD fixed point. Every
check raises TheoremViolation when its statement is false for ``impl``;
``tests/test_continuous_checks_can_fail.py`` shows each one catching a plausible bug.

The oracles are independent of the code under test: scipy's Riccati and Lyapunov solvers,
numpy's linear solves and eigenvectors, brute force, or the equation written out in a few
lines of numpy in the check; each tolerance is derived next to it.

Inputs that must be "in general position" (sample states for a regression, random
features) are drawn by numpy from a seed that Hypothesis chooses, and stored in the
example, so a counterexample is still plain arrays that paste back into Python.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np
import scipy.linalg
from hypothesis import strategies as st
from scipy import stats
from scipy.spatial import distance

from ._judging import array, call, fmt, matrix, vector
from ._judging import sup as _sup
from .registry import TheoremViolation, theorem

NOTES = "CS229 lecture notes, Part XIII (Reinforcement learning and control)"

#: Significance of the statistical checks: a correct implementation fails one example with
#: probability at most 3 * SIGNIFICANCE (three tail tests), so a run of the ``thorough``
#: profile (1000 examples) fails falsely with probability at most 3e-7.
SIGNIFICANCE = 1e-10

seeds = st.integers(0, 2**32 - 1)


def _norm(x: np.ndarray) -> float:
    """The spectral norm of a matrix (the Euclidean norm of a vector)."""
    return float(np.linalg.norm(x, 2))


def _conditioned(rng: np.random.Generator, size: int) -> np.ndarray:
    """A random invertible matrix with singular values in [0.5, 2] (condition number <= 4)."""
    U, _ = np.linalg.qr(rng.normal(size=(size, size)))
    return np.asarray(U * rng.uniform(0.5, 2.0, size=size))


# ---------------------------------------------------------------------------- LQR oracle
@st.composite
def _lqr_problem(draw: Any, max_gamma: float = 0.95) -> dict[str, Any]:
    rng = np.random.default_rng(draw(seeds))
    d = draw(st.integers(1, 3))
    m = draw(st.integers(1, 2))
    rho = draw(st.floats(0.1, 1.0))
    A0 = rng.normal(size=(d, d))
    # ||A||_2 = rho <= 1: sqrt(gamma) A is stable
    A = rho * A0 / max(np.linalg.norm(A0, 2), 1e-12)
    B = rng.normal(size=(d, m))
    L = rng.normal(size=(d, d))
    Lr = rng.normal(size=(m, m))
    p = 1 + d * (d + 1) // 2
    return {
        "A": A,
        "B": B,
        "Q": L @ L.T / d + 0.1 * np.eye(d),
        "R": Lr @ Lr.T / m + 0.1 * np.eye(m),
        "gamma": draw(st.floats(0.3, max_gamma)),
        "sigma": draw(st.sampled_from([0.0, 0.1, 0.5])),
        "states": rng.uniform(-1.0, 1.0, size=(2 * p + 2, d)),
    }


@theorem(
    id="lqr-fitted-vi-riccati",
    title="Fitted value iteration with quadratic features solves the linear-quadratic regulator",
    statement=r"""
For linear dynamics $s' = As + Ba + w$, $w \sim \mathcal N(0, \sigma^2 I)$, reward
$R(s, a) = -(s^\top Q s + a^\top R a)$ with $Q, R \succ 0$, and $\sqrt\gamma A$ stable,
fitted value iteration with features $\phi(s) = (1, s_i s_j)_{i \le j}$ started at
$\theta = 0$ and fitted on states in general position converges to the exact value
$V^*(s) = -\big(s^\top P s + \tfrac{\gamma}{1-\gamma}\sigma^2 \operatorname{tr} P\big)$, where $P$
solves the discounted Riccati equation
$P = Q + \gamma A^\top P A - \gamma^2 A^\top P B (R + \gamma B^\top P B)^{-1} B^\top P A$
(`scipy.linalg.solve_discrete_are`); started at $\theta_0$ with $\theta_0^\top\phi = V^*$, it
stays there ($V^*$ is its fixed point).
""",
    source=f"{NOTES}, section 4.2.2 (fitted value iteration); Bertsekas (2017), section 3.1 "
    "(discounted LQR, Riccati recursion); Bradtke (1993)",
    uses=("lqr_fitted_value_iteration", "quadratic_form"),
    strategy=_lqr_problem(),
    chapter="fitted-value-iteration",
)
def check_lqr_fitted_vi(ex: dict[str, Any], impl: Any) -> None:
    A, B, Q, R, g, sigma = ex["A"], ex["B"], ex["Q"], ex["R"], ex["gamma"], ex["sigma"]
    d = A.shape[0]
    P = scipy.linalg.solve_discrete_are(np.sqrt(g) * A, np.sqrt(g) * B, Q, R)
    c_star = -g / (1 - g) * sigma**2 * np.trace(P)
    # Value iteration from 0 is within gamma^K of its limit (the constant converges at rate
    # gamma, the quadratic part at least as fast): K iterations reach 1e-10 relative error.
    K = math.ceil(math.log(1e-10) / math.log(g))
    res = call(
        impl,
        "lqr_fitted_value_iteration",
        A,
        B,
        Q,
        R,
        g,
        ex["states"].copy(),
        K,
        sigma**2 * np.eye(d),
    )
    theta = vector(res.theta, 1 + d * (d + 1) // 2, "theta")
    M, c = call(impl, "quadratic_form", theta, d)
    M = matrix(M, (d, d), "M")
    tol = 1e-7 * (1.0 + _sup(P))
    if _sup(M + P) > tol:
        raise TheoremViolation(
            f"the fitted V(s) = s^T M s + c has M = {fmt(M)}, but -P = {fmt(-P)}"
        )
    if abs(c - c_star) > tol * (1 + abs(c_star)):
        raise TheoremViolation(
            f"the fitted constant is {c!r}, but -gamma/(1-gamma) sigma^2 tr P = {c_star!r}"
        )
    # Started at the exact value V* (theta_0 given: the constant, then the coefficients of
    # s_i s_j, i <= j, of -s^T P s, the off-diagonal ones doubled), fitted value iteration
    # stays there: V* is its fixed point. Two iterations, each exact up to rounding.
    i, j = np.triu_indices(d)
    theta_star = np.concatenate([[c_star], -P[i, j] * np.where(i == j, 1.0, 2.0)])
    res = call(
        impl,
        "lqr_fitted_value_iteration",
        A,
        B,
        Q,
        R,
        g,
        ex["states"].copy(),
        2,
        sigma**2 * np.eye(d),
        theta_star.copy(),
    )
    thetas = array(res.thetas, (3, theta_star.size), "thetas")
    M, c = call(impl, "quadratic_form", vector(res.theta, theta_star.size, "theta"), d)
    M = matrix(M, (d, d), "M")
    if (
        _sup(thetas[0] - theta_star) > 0
        or _sup(M + P) > tol
        or abs(c - c_star) > tol * (1 + abs(c_star))
    ):
        raise TheoremViolation(
            f"started at the exact value theta_0 = {fmt(theta_star)}, fitted value iteration "
            f"went to theta = {fmt(res.theta)} (thetas {fmt(thetas)}): V* is its fixed point"
        )


@theorem(
    id="discounted-lqr-riccati",
    title="Discounted LQR is the undiscounted regulator of the scaled system",
    statement=r"""
For $s_{t+1} = A s_t + B a_t$ and the cost $\sum_t \gamma^t (s_t^\top Q s_t + a_t^\top R a_t)$ with
$Q, R \succ 0$, the substitution $\tilde s_t = \gamma^{t/2} s_t$, $\tilde a_t = \gamma^{t/2} a_t$
gives $\tilde s_{t+1} = \sqrt\gamma A \tilde s_t + \sqrt\gamma B \tilde a_t$ and the undiscounted
cost $\sum_t \tilde s_t^\top Q \tilde s_t + \tilde a_t^\top R \tilde a_t$. So the cost-to-go is
$s^\top P s$ with $P$ the stabilizing solution of the algebraic Riccati equation of
$(\sqrt\gamma A, \sqrt\gamma B, Q, R)$,
$P = Q + \gamma A^\top P A - \gamma^2 A^\top P B (R + \gamma B^\top P B)^{-1} B^\top P A$, the
optimal action is $a = -Ks$ with $K = \gamma (R + \gamma B^\top P B)^{-1} B^\top P A$, and the
policy $a = -Ks$ has exactly this cost-to-go:
$P = Q + K^\top R K + \gamma (A - BK)^\top P (A - BK)$.
""",
    source="Bertsekas (2017), Dynamic Programming and Optimal Control I, section 3.1 (linear systems "
    f"and quadratic cost, the Riccati equation); {NOTES}, section 4 and the LQR notes",
    uses=("discounted_lqr",),
    strategy=_lqr_problem(max_gamma=1.0),
    chapter="fitted-value-iteration",
)
def check_discounted_lqr(ex: dict[str, Any], impl: Any) -> None:
    A, B, Q, R, g = ex["A"], ex["B"], ex["Q"], ex["R"], ex["gamma"]
    d, m = B.shape
    As, Bs = math.sqrt(g) * A, math.sqrt(g) * B
    P_star = scipy.linalg.solve_discrete_are(As, Bs, Q, R)
    H = R + Bs.T @ P_star @ Bs
    # the undiscounted gain of the scaled system
    K_star = np.linalg.solve(H, Bs.T @ P_star @ As)
    out = call(impl, "discounted_lqr", A.copy(), B.copy(), Q.copy(), R.copy(), g)
    try:
        P_out, K_out = out
    except (TypeError, ValueError) as exc:
        raise TheoremViolation(
            f"discounted_lqr returned {out!r}, not a pair (P, K)"
        ) from exc
    P, K = matrix(P_out, (d, d), "P"), matrix(K_out, (m, d), "K")

    def kappa(K_: np.ndarray) -> float:
        """||L^{-1}|| for L(X) = X - gamma (A - BK)^T X (A - BK): ||sum_j gamma^j (A_K^T)^j A_K^j||."""
        return float(
            np.linalg.norm(
                scipy.linalg.solve_discrete_lyapunov(As.T - K_.T @ Bs.T, np.eye(d)), 2
            )
        )

    # Tolerances. At the optimum the Riccati map's derivative is X -> gamma A_K^T X A_K
    # (envelope theorem), so a matrix with Riccati residual e is within kappa e of P, kappa =
    # ||L^{-1}|| as above (L^{-1} is a positive map: |X| <= ||X|| I gives ||L^{-1} X|| <=
    # ||X|| ||L^{-1} I||). A backward-stable solve of a d <= 3 problem leaves e of order
    # 10 u (1 + ||P||) ~ 1e-15 (1 + ||P||); 1e-9 kappa (1 + ||P||) allows a factor 1e5 (room
    # for an iterative solver stopped at a relative residual of 1e-10). Then from
    # K = H^{-1} G, H = R + gamma B^T P B, G = gamma B^T P A:
    # ||dK|| <= ||H^{-1}|| gamma ||B|| ||dP|| (||A|| + ||B|| ||K||).
    tol_P = 1e-9 * kappa(K_star) * (1.0 + _norm(P_star))
    tol_K = tol_P * _norm(np.linalg.inv(H)) * g * _norm(B) * (
        _norm(A) + _norm(B) * _norm(K_star)
    ) + 1e-12 * (1.0 + _norm(K_star))
    if _sup(P - P_star) > tol_P:
        raise TheoremViolation(
            f"P = {fmt(P)}, but the Riccati solution of (sqrt(gamma) A, sqrt(gamma) B, Q, R) is "
            f"{fmt(P_star)} (gamma = {g}; tolerance {tol_P:.3g})"
        )
    if _sup(K - K_star) > tol_K:
        raise TheoremViolation(
            f"K = {fmt(K)}, but gamma (R + gamma B^T P B)^-1 B^T P A = {fmt(K_star)} (gamma = {g})"
        )
    # The cost-to-go of a = -K s: P_K = Q + K^T R K + gamma (A - BK)^T P_K (A - BK), a
    # Lyapunov equation, solvable when sqrt(gamma) (A - BK) is stable; it equals P up to the
    # same kind of tolerance (its solve is conditioned by kappa(K)).
    closed = As - Bs @ K
    if np.max(np.abs(np.linalg.eigvals(closed))) >= 1:
        raise TheoremViolation(
            f"a = -K s with K = {fmt(K)} does not stabilize sqrt(gamma) (A - BK)"
        )
    P_K = scipy.linalg.solve_discrete_lyapunov(closed.T, Q + K.T @ R @ K)
    tol_cost = 1e-9 * kappa(K) * (1.0 + _norm(P_star))
    if _sup(P_K - P_star) > tol_cost:
        raise TheoremViolation(
            f"the policy a = -K s costs s^T P_K s with P_K = {fmt(P_K)}, not the optimal P = {fmt(P_star)}"
        )


# ---------------------------------------------------------------------------- model learning
@st.composite
def _linear_system_data(draw: Any) -> dict[str, Any]:
    rng = np.random.default_rng(draw(seeds))
    d = draw(st.integers(1, 3))
    m = draw(st.integers(1, 2))
    n = draw(st.integers(d + m + 2, 60))
    sigma = draw(st.floats(0.01, 1.0))
    A = rng.uniform(-1, 1, size=(d, d))
    B = rng.uniform(-1, 1, size=(d, m))
    N = 16 * n
    s = rng.normal(size=(N, d))
    a = rng.normal(size=(N, m))
    s_next = s @ A.T + a @ B.T + sigma * rng.normal(size=(N, d))
    return {"A": A, "B": B, "sigma": sigma, "n": n, "s_t": s, "a_t": a, "s_tp1": s_next}


@theorem(
    id="least-squares-model-recovery",
    title="Least-squares model learning recovers the linear dynamics at rate one over root n",
    statement=r"""
Let $s_{t+1} = A s_t + B a_t + \varepsilon_t$ with $\varepsilon_t \sim \mathcal N(0, \sigma^2 I)$
independent of the inputs $x_t = (s_t, a_t) \in \mathbb R^p$, and let $(\hat A, \hat B)$ be the
least-squares fit on $n$ transitions with design matrix $X$. Then
$\sum_{j=1}^d \|X(\hat\theta_j - \theta_j)\|^2 / \sigma^2 \sim \chi^2_{pd}$, where $\theta_j$ is
row $j$ of $[A\ B]$, so the error is of order
$\sigma \sqrt{pd / (n\, \lambda_{\min}(X^\top X / n))} \propto 1/\sqrt n$; and the residual
covariance $\hat\Sigma = E^\top E / (n - p)$ has $(n - p) \operatorname{tr}\hat\Sigma / \sigma^2
\sim \chi^2_{d(n-p)}$. The check tests both at $n$ and at $16 n$ transitions, rejecting at
significance $10^{-10}$ per tail (a scalar action may be given as one number per step, an
array of shape $(n,)$).
""",
    source=f"{NOTES}, section 4.2.1 (model learning); Seber and Lee (2003), Linear Regression "
    "Analysis, Theorems 3.5 and 3.8",
    uses=("fit_linear_model", "noise_covariance"),
    strategy=_linear_system_data(),
    chapter="continuous-state",
)
def check_model_recovery(ex: dict[str, Any], impl: Any) -> None:
    A, B, sigma = ex["A"], ex["B"], ex["sigma"]
    d, m = B.shape
    p = d + m
    for n in (ex["n"], 16 * ex["n"]):
        s, a, y = ex["s_t"][:n], ex["a_t"][:n], ex["s_tp1"][:n]
        # one action per step may come as an (n,) array: the first fit takes it so
        a_in = a[:, 0].copy() if m == 1 and n == ex["n"] else a.copy()
        A_hat, B_hat = call(impl, "fit_linear_model", s.copy(), a_in, y.copy())
        A_hat, B_hat = matrix(A_hat, (d, d), "A_hat"), matrix(B_hat, (d, m), "B_hat")
        X = np.hstack([s, a])
        err = np.hstack([A_hat - A, B_hat - B])  # (d, p), row j = theta_hat_j - theta_j
        chi2 = float(np.sum((X @ err.T) ** 2)) / sigma**2
        p_value = float(stats.chi2.sf(chi2, p * d))
        if p_value < SIGNIFICANCE:
            raise TheoremViolation(
                f"with n = {n}: the whitened error {chi2:.4g} is far in the tail of chi^2({p * d}) "
                f"(p = {p_value:.2g}); ||A_hat - A|| = {_sup(A_hat - A):.3g}, "
                f"||B_hat - B|| = {_sup(B_hat - B):.3g}"
            )
        E = y - s @ A_hat.T - a @ B_hat.T
        Sigma = matrix(call(impl, "noise_covariance", E, p), (d, d), "Sigma")
        t = (n - p) * float(np.trace(Sigma)) / sigma**2
        dof = d * (n - p)
        lo, hi = stats.chi2.cdf(t, dof), stats.chi2.sf(t, dof)
        if min(lo, hi) < SIGNIFICANCE:
            raise TheoremViolation(
                f"with n = {n}: (n - p) tr(Sigma_hat) / sigma^2 = {t:.4g} is implausible for chi^2({dof}) "
                f"(tails {lo:.2g}, {hi:.2g}); Sigma_hat = {fmt(Sigma)}, sigma^2 = {sigma**2:.4g}"
            )


@st.composite
def _regression_design(draw: Any) -> dict[str, Any]:
    rng = np.random.default_rng(draw(seeds))
    d = draw(st.integers(1, 3))
    m = draw(st.integers(1, 2))
    p = d + m
    n = p + draw(st.integers(1, 8))
    U, _ = np.linalg.qr(rng.normal(size=(n, p)))
    # singular values in [0.5, 2] sqrt(n): condition <= 4
    X = U @ _conditioned(rng, p) * math.sqrt(n)
    L = rng.normal(size=(d, d))
    return {
        "A": rng.uniform(-1, 1, size=(d, d)),
        "B": rng.uniform(-1, 1, size=(d, m)),
        "Sigma": L @ L.T / d + draw(st.sampled_from([0.01, 0.5])) * np.eye(d),
        "s_t": X[:, :d],
        "a_t": X[:, d:],
    }


@theorem(
    id="noise-covariance-unbiased",
    title="Least-squares model learning is unbiased, and so is the residual covariance over n - p",
    statement=r"""
Let $s_{t+1} = A s_t + B a_t + \varepsilon_t$, $t = 1..n$, with $\varepsilon_t$ independent, mean 0,
covariance $\Sigma$, inputs $x_t = (s_t, a_t) \in \mathbb R^p$ fixed, design $X$ of rank $p < n$.
The least-squares fit $\hat\Theta = [\hat A\ \hat B]$ has $\mathbb E \hat\Theta = \Theta$ and
$\operatorname{Cov}(\hat\theta_i, \hat\theta_j) = \Sigma_{ij} (X^\top X)^{-1}$ for its rows, and
its residuals $E = (I - H)\varepsilon$ have $\mathbb E[E^\top E] = \operatorname{tr}(I - H)\,\Sigma =
(n - p)\Sigma$, so $\hat\Sigma = E^\top E / (n - p)$ is unbiased (over $n$ it is biased by
$(n - p)/n$). The estimators are polynomials of degree at most 2 in the noise, so their
expectations depend only on its mean and covariance; the check computes them exactly, as the
average over the $2nd$ noise matrices $\pm\sqrt{nd}\, e_t (L e_j)^\top$ ($LL^\top = \Sigma$), which
have the same first two moments.
""",
    source=f"{NOTES}, section 4.2.1 (model learning with noise); Seber and Lee (2003), Linear "
    "Regression Analysis, chapter 3 (the moments of the least-squares estimate, and E[RSS / (n - p)] = "
    "sigma^2)",
    uses=("fit_linear_model", "noise_covariance"),
    strategy=_regression_design(),
    chapter="continuous-state",
)
def check_noise_covariance(ex: dict[str, Any], impl: Any) -> None:
    A, B, Sigma, s, a = ex["A"], ex["B"], ex["Sigma"], ex["s_t"], ex["a_t"]
    d, m = B.shape
    n, p = s.shape[0], d + m
    L = np.linalg.cholesky(Sigma)
    mean_next = s @ A.T + a @ B.T
    theta = np.hstack([A, B])
    sum_theta, sum_cov, sum_sigma = (
        np.zeros((d, p)),
        np.zeros((d * p, d * p)),
        np.zeros((d, d)),
    )
    for t in range(n):
        for j in range(d):
            for sign in (1.0, -1.0):
                eps = np.zeros((n, d))
                eps[t] = sign * math.sqrt(n * d) * L[:, j]
                y = mean_next + eps
                A_hat, B_hat = call(
                    impl, "fit_linear_model", s.copy(), a.copy(), y.copy()
                )
                A_hat, B_hat = (
                    matrix(A_hat, (d, d), "A_hat"),
                    matrix(B_hat, (d, m), "B_hat"),
                )
                E = y - s @ A_hat.T - a @ B_hat.T
                sum_sigma += matrix(
                    call(impl, "noise_covariance", E, p), (d, d), "Sigma_hat"
                )
                err = (np.hstack([A_hat, B_hat]) - theta).ravel()
                sum_theta += np.hstack([A_hat, B_hat])
                sum_cov += np.outer(err, err)
    count = 2 * n * d
    X = np.hstack([s, a])
    # Floating-point error: each fit is a least-squares solve with cond(X) <= 4 and a
    # right-hand side of norm at most y_max = |X| |Theta| + sqrt(n d) ||L||, so its
    # coefficients err by at most c n p u cond(X)^2 y_max / sigma_min(X) and its residuals by
    # c n p u cond(X) y_max (Higham 2002, chapter 20, c ~ 10); products of two such
    # quantities err by at most 10 * 16 * u n p (1 + y_max)^2 ~ 3.5e-14 scale. The tolerance
    # is 1e-12 scale, about 30 times that; the averages of the wrong denominator n differ by
    # (p/n) Sigma, at least 0.01 p/n.
    y_max = _norm(X) * _norm(theta) + math.sqrt(n * d) * _norm(L)
    scale = (1.0 + y_max) ** 2 * n * p
    checks = [
        ("the mean of (A_hat, B_hat)", sum_theta / count, theta),
        (
            "the covariance of the rows of (A_hat, B_hat)",
            sum_cov / count,
            np.kron(Sigma, np.linalg.inv(X.T @ X)),
        ),
        ("the mean of Sigma_hat", sum_sigma / count, Sigma),
    ]
    for what, got, expected in checks:
        if _sup(got - expected) > 1e-12 * scale:
            raise TheoremViolation(
                f"over noise with covariance Sigma = {fmt(Sigma)} and n = {n}, p = {p}: {what} is "
                f"{fmt(got)}, but it must be {fmt(expected)} (difference {_sup(got - expected):.3g})"
            )


# ---------------------------------------------------------------------------- discretization
@st.composite
def _scaling_problem(draw: Any) -> dict[str, Any]:
    n_actions = draw(st.integers(1, 3))
    return {
        "d": draw(st.integers(1, 2)),
        "c": np.array(
            draw(st.lists(st.floats(-1.0, 1.0), min_size=n_actions, max_size=n_actions))
        ),
        "sign": draw(st.sampled_from([1.0, -1.0])),
        "gamma": draw(st.floats(0.3, 0.95)),
        "k": draw(st.integers(3, 9)),
    }


@theorem(
    id="discretization-converges",
    title="The discretized value converges to the continuous one as the grid refines",
    statement=r"""
On the box $[-1, 1]^d$ let action $a$ move the state to $s' = c_a s$ ($|c_a| \le 1$) and let
$R(s) = \pm\|s\|^2$, so that $V^*(s) = \pm\|s\|^2 / (1 - \gamma c_*^2)$ with $c_*$ the
coefficient of largest (for $+$) or smallest (for $-$) magnitude. Discretize on the grid of
spacing $h$ by multilinear interpolation of the successor over its cell's vertices. Then at
every vertex $x$
$|V_h(x) - V^*(x)| \le \frac{\gamma}{1-\gamma}\, \epsilon_h$, with
$\epsilon_h = \frac{h^2}{8} \sum_i \sup |\partial_i^2 V^*| = \frac{h^2 d}{4 (1 - \gamma c_*^2)}$ the
interpolation error of $V^*$; the error vanishes as $h^2$. The check uses $k$ and $2k - 1$
vertices per dimension.
""",
    source=f"{NOTES}, section 4.1 (discretization); Munos and Moore (2002), Variable resolution "
    "discretization in optimal control, section 3; Gordon (1995)",
    uses=("discretize_by_interpolation", "grid_points", "value_iteration"),
    strategy=_scaling_problem(),
    chapter="continuous-state",
)
def check_discretization(ex: dict[str, Any], impl: Any) -> None:
    d, c, sign, g = ex["d"], ex["c"], ex["sign"], ex["gamma"]
    c_star = float(np.max(np.abs(c)) if sign > 0 else np.min(np.abs(c)))
    kappa = 1.0 / (1.0 - g * c_star**2)
    low, high = -np.ones(d), np.ones(d)

    def dynamics(X: np.ndarray, a: int) -> np.ndarray:
        return c[a] * X

    def reward(X: np.ndarray, a: int) -> np.ndarray:
        return sign * np.sum(X**2, axis=1)

    for k in (ex["k"], 2 * ex["k"] - 1):
        mdp = call(
            impl,
            "discretize_by_interpolation",
            dynamics,
            reward,
            low,
            high,
            k,
            c.size,
            g,
        )
        X = matrix(call(impl, "grid_points", low, high, k), (k**d, d), "grid_points")
        V = vector(call(impl, "value_iteration", mdp, tol=1e-10).V, k**d, "V_h")
        V_star = sign * kappa * np.sum(X**2, axis=1)
        h = 2.0 / (k - 1)
        bound = g / (1 - g) * h**2 * d * kappa / 4.0
        err = _sup(V - V_star)
        if err > bound + 1e-8 * (1 + kappa):
            i = int(np.argmax(np.abs(V - V_star)))
            raise TheoremViolation(
                f"with {k} vertices per dimension (h = {h:.3g}): |V_h - V*| = {err:.4g} > bound {bound:.4g}, "
                f"worst at x = {fmt(X[i])}: V_h = {V[i]:.6g}, V* = {V_star[i]:.6g}"
            )


# ---------------------------------------------------------------------------- fitted VI, exact case
@st.composite
def _finite_fvi_problem(draw: Any) -> dict[str, Any]:
    rng = np.random.default_rng(draw(seeds))
    n = draw(st.integers(1, 6))
    A = draw(st.integers(1, 3))
    k = draw(st.integers(1, 3))
    succ = rng.integers(0, n, size=(n, A, k))
    done = rng.random((n, A, k)) < draw(st.sampled_from([0.0, 0.2, 0.5]))
    if A >= 2 and draw(st.booleans()):  # the last action repeats action 0: exact ties
        succ[:, -1], done[:, -1] = succ[:, 0], done[:, 0]
    return {
        "succ": succ,
        "done": done,
        "R": rng.integers(-3, 4, size=n).astype(float),
        "gamma": draw(st.floats(0.0, 0.95)),
        "iterations": draw(st.integers(0, 25)),
        "F": _conditioned(rng, n),
        "theta0": rng.normal(size=n) * draw(st.sampled_from([0.0, 3.0])),
        "G": _conditioned(rng, n * A),
        "q_theta0": rng.normal(size=n * A) * draw(st.sampled_from([0.0, 3.0])),
        "r_sa": rng.normal(size=(n, A)) * 5,
        "v_next": rng.normal(size=(n, A, k)) * 5,
    }


def _expected_next(V: np.ndarray, succ: np.ndarray, done: np.ndarray) -> np.ndarray:
    """(1/k) sum_j V(s'_j) over the k listed successors of each (s, a), terminal ones counting 0."""
    return np.where(done, 0.0, V[succ]).mean(axis=2)


@theorem(
    id="fitted-vi-exact-on-finite-mdp",
    title="With a basis of the values, fitted value iteration and fitted Q-iteration are value iteration",
    statement=r"""
Let the sample states be all $n$ states of a finite MDP whose model lists, for each $(s, a)$,
$k$ successors $s'_{sa1}, \dots, s'_{sak}$ (so $P_{sa}$ is their empirical distribution;
terminal successors have value 0), with reward $R(s)$, and let $\phi$ be an invertible linear
map of the one-hot features ($\Phi = F$ invertible). Then the least-squares fit is exact, so
fitted value iteration's $V_t = \Phi\theta_t$ is value iteration,
$V_{t+1}(s) = \max_a \big[R(s) + \gamma \frac1k \sum_j V_t(s'_{saj})\big]$, from $V_0 = \Phi\theta_0$
($\theta_0 = 0$ unless given);
each target is $y = \max_a [R + \gamma \frac1k \sum_j v_j]$ (a maximum over actions, not an
average); fitted Q-iteration with features of $(s, a)$ likewise is Q-iteration,
$Q_{t+1}(s, a) = R(s) + \gamma \frac1k \sum_j \max_{a'} Q_t(s'_{saj}, a')$; and the greedy policy
of $V$ is $\arg\max_a \frac1k \sum_j V(s'_{saj})$, ties going to the lowest action. The oracle is
value iteration written in the check.
""",
    source=f"{NOTES}, section 4.2.2 (fitted value iteration and its greedy policy); Ernst, Geurts and "
    "Wehenkel (2005), Tree-based batch mode reinforcement learning (fitted Q-iteration); Gordon "
    "(1995) (a tabular representation is an exact averager)",
    uses=(
        "fitted_value_iteration",
        "fitted_vi_targets",
        "fitted_q_iteration",
        "greedy_actions",
    ),
    strategy=_finite_fvi_problem(),
    chapter="fitted-value-iteration",
)
def check_fitted_vi_exact(ex: dict[str, Any], impl: Any) -> None:
    succ, done, R, g, K = ex["succ"], ex["done"], ex["R"], ex["gamma"], ex["iterations"]
    n, A, k = succ.shape
    F, G = ex["F"], ex["G"]
    # state i of the finite MDP is the point (i, -i / 2) of the plane: two coordinates, so
    # that the features see each sampled next state whole (a row of d = 2 numbers)
    states = np.arange(n, dtype=float)[:, None] * np.array([[1.0, -0.5]])

    def features(s: np.ndarray) -> np.ndarray:
        return (np.asarray(s)[:, :1] == np.arange(n)).astype(float) @ F

    def sample_next(
        s: np.ndarray, a: int, k_: int, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray]:
        # the model lists the successors: no sampling
        i = np.rint(np.asarray(s)[:, 0]).astype(np.int64)
        nxt = succ[i, a, :k_, None] * np.array([1.0, -0.5])  # (n, k, 2)
        return nxt, done[i, a, :k_]

    # Floating-point error: a backup errs by at most (k + 4) u (|R| + |V|) and the fit, a
    # solve with F (condition number <= 4), by at most 10 n u 4 |y|; errors shrink by gamma
    # each iteration, so V_t errs by at most 50 n (k + 4) u V_max / (1 - gamma) <= 6e-11 V_max
    # with V_max = |V_0| + max|R| / (1 - gamma). The tolerance is 1e-9 (1 + V_max).
    v_max = _sup(F @ ex["theta0"]) + _sup(ex["G"] @ ex["q_theta0"]) + _sup(R) / (1 - g)
    tol = 1e-9 * (1.0 + v_max)
    r_sa, v_next = ex["r_sa"], ex["v_next"]
    for r in (r_sa[:, 0], r_sa):  # R(s) of the notes, and R(s, a)
        y = vector(
            call(impl, "fitted_vi_targets", r.copy(), v_next.copy(), g),
            n,
            "fitted_vi_targets",
        )
        expected = np.max(
            (r if r.ndim == 2 else r[:, None]) + g * v_next.mean(axis=2), axis=1
        )
        if _sup(y - expected) > 1e-12 * (1 + _sup(r) + _sup(v_next)):
            raise TheoremViolation(
                f"fitted_vi_targets = {fmt(y)}, but max_a [R + gamma mean_j v] = {fmt(expected)} "
                f"for R = {fmt(r)}, v_next = {fmt(v_next)}, gamma = {g}"
            )
    res = call(
        impl,
        "fitted_value_iteration",
        states.copy(),
        A,
        sample_next,
        lambda s: R[np.rint(np.asarray(s)[:, 0]).astype(np.int64)],
        features,
        g,
        K,
        np.random.default_rng(0),
        **({"k": k} if k != 1 else {}),  # k = 1 is the default
        # theta_0 = 0 is the default ("initialize theta := 0"): then it is not passed
        **({"theta0": ex["theta0"].copy()} if ex["theta0"].any() else {}),
    )
    thetas = np.asarray(res.thetas, dtype=float)
    if thetas.shape != (K + 1, n) or not np.all(np.isfinite(thetas)):
        raise TheoremViolation(
            f"expected {K + 1} finite iterates theta_0..theta_K of size {n}, got {thetas.shape}"
        )
    V = F @ ex["theta0"]
    for t in range(K + 1):
        if t:
            V = np.max(R[:, None] + g * _expected_next(V, succ, done), axis=1)
        got = F @ thetas[t]
        if _sup(got - V) > tol:
            raise TheoremViolation(
                f"after {t} iterations Phi theta = {fmt(got)}, but value iteration gives {fmt(V)}; "
                f"successors {fmt(succ)} (terminal {fmt(done)}), R = {fmt(R)}, gamma = {g}"
            )
    q = _expected_next(V, succ, done)  # V = V_K of the value iteration above
    theta = np.linalg.solve(F, V)
    rng = np.random.default_rng(0)
    pi = np.asarray(
        call(
            impl,
            "greedy_actions",
            states.copy(),
            A,
            sample_next,
            features,
            theta,
            rng,
            **({"k": k} if k != 1 else {}),  # k = 1 is the default
        )
    )
    if (
        pi.shape != (n,)
        or not np.issubdtype(pi.dtype, np.integer)
        or np.any((pi < 0) | (pi >= A))
    ):
        raise TheoremViolation(
            f"greedy_actions returned {fmt(pi)}, not {n} actions in 0..{A - 1}"
        )
    for i in range(n):
        a = int(pi[i])
        if q[i, a] < q[i].max() - tol:
            raise TheoremViolation(
                f"greedy_actions chose {a} in state {i}, whose mean next value {q[i, a]:.6g} is below "
                f"max_a {q[i].max():.6g} (values {fmt(q[i])}; V = {fmt(V)})"
            )
        twins = [
            b
            for b in range(a)
            if np.array_equal(succ[i, b], succ[i, a])
            and np.array_equal(done[i, b], done[i, a])
        ]
        if twins:
            raise TheoremViolation(
                f"greedy_actions chose {a} in state {i}, but action {twins[0]} has the same successors "
                f"{fmt(succ[i, a])}, so the two tie and the lowest action is the rule"
            )
    # Fitted Q-iteration on the batch of all n A k transitions: one-hot (s, a) features times G.
    rows = np.arange(n * A * k)
    s_of, a_of, j_of = np.unravel_index(rows, (n, A, k))
    one_hot = np.eye(n * A)
    phi_sa = one_hot[s_of * A + a_of] @ G
    nxt = succ[s_of, a_of, j_of]
    phi_next = one_hot[(nxt[:, None] * A + np.arange(A))] @ G  # (n A k, A, n A)
    discount = np.where(done[s_of, a_of, j_of], 0.0, g)
    # theta_0 = 0 is the default: then it is not passed
    q_start = (ex["q_theta0"].copy(),) if ex["q_theta0"].any() else ()
    fqi = call(
        impl,
        "fitted_q_iteration",
        phi_sa,
        R[s_of],
        phi_next,
        discount,
        K,
        *q_start,
    )
    q_thetas = np.asarray(fqi.thetas, dtype=float)
    if q_thetas.shape != (K + 1, n * A) or not np.all(np.isfinite(q_thetas)):
        raise TheoremViolation(
            f"expected {K + 1} finite iterates of size {n * A}, got {q_thetas.shape}"
        )
    Qt = (G @ ex["q_theta0"]).reshape(n, A)
    for t in range(K + 1):
        if t:
            Qt = R[:, None] + g * _expected_next(Qt.max(axis=1), succ, done)
        got = (G @ q_thetas[t]).reshape(n, A)
        if _sup(got - Qt) > tol:
            raise TheoremViolation(
                f"after {t} iterations fitted Q-iteration has Q = {fmt(got)}, but Q-iteration gives "
                f"{fmt(Qt)}; successors {fmt(succ)} (terminal {fmt(done)}), R = {fmt(R)}, gamma = {g}"
            )


# ---------------------------------------------------------------------------- nearest vertex
@st.composite
def _grid_queries(draw: Any) -> dict[str, Any]:
    rng = np.random.default_rng(draw(seeds))
    d = draw(st.integers(1, 3))
    low = rng.uniform(-3, 3, size=d)
    high = low + rng.uniform(0.1, 5, size=d)
    res = rng.integers(2, 6, size=d)
    n = draw(st.integers(1, 20))
    pad = 0.25 * (high - low)
    states = rng.uniform(low - pad, high + pad, size=(n, d))  # some outside the box
    return {
        "low": low,
        "high": high,
        "resolution": int(res[0])
        if draw(st.booleans())
        else res,  # one k for every axis, or one per axis
        "states": states,
    }


def _vertices(
    low: np.ndarray, high: np.ndarray, res: Any
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(k, multi, X) of the grid: vertices per dimension, row j the multi-index of vertex j in
    C order (the last dimension fastest), and vertex j = low + multi_j (high - low) / (k - 1)."""
    d = low.size
    k = np.broadcast_to(np.asarray(res), (d,))
    multi = np.indices(tuple(k)).reshape(d, -1).T
    return k, multi, low + multi * (high - low) / (k - 1)


@theorem(
    id="nearest-vertex",
    title="The nearest vertex of a grid is found by rounding, not by flooring",
    statement=r"""
On the grid with the $k_i$ coordinates $\mathrm{low}_i + j\,h_i$, $j = 0..k_i - 1$,
$h_i = (\mathrm{high}_i - \mathrm{low}_i)/(k_i - 1)$, in dimension $i$ (vertex index in C order:
the last dimension varies fastest), the vertex nearest to $s$ in the Euclidean norm, after
clipping $s$ onto the box, is the one whose coordinates round $(s_i - \mathrm{low}_i)/h_i$ to the
nearest integer: $\|s - x_{\mathrm{nv}(s)}\| = \min_j \|s - x_j\|$. The oracle is the minimum over
all vertices (any of several equally near vertices is accepted).
""",
    source=f"{NOTES}, section 4.1 (discretization: each state is represented by its grid cell)",
    uses=("nearest_vertex",),
    strategy=_grid_queries(),
    chapter="continuous-state",
)
def check_nearest_vertex(ex: dict[str, Any], impl: Any) -> None:
    low, high, res, s = ex["low"], ex["high"], ex["resolution"], ex["states"]
    d = low.size
    k, _, X = _vertices(low, high, res)
    clipped = np.clip(s, low, high)
    dist = np.linalg.norm(clipped[:, None, :] - X[None], axis=2)  # (n, prod k)
    j = np.asarray(call(impl, "nearest_vertex", s.copy(), low.copy(), high.copy(), res))
    if (
        j.shape != (s.shape[0],)
        or not np.issubdtype(j.dtype, np.integer)
        or np.any((j < 0) | (j >= X.shape[0]))
    ):
        raise TheoremViolation(
            f"nearest_vertex returned {fmt(j)}, not {s.shape[0]} indices in 0..{X.shape[0] - 1}"
        )
    # A coordinate low + j h is computed with error at most 3 u (|low| + |high|), in the
    # reference and here, so distances agree to 6 u sqrt(d) (|low| + |high|); 16 u sqrt(d) (1 +
    # |low| + |high|) is the tolerance below which two vertices count as equally near.
    tol = (
        16 * float(np.finfo(float).eps) * math.sqrt(d) * (1.0 + _sup(low) + _sup(high))
    )
    got = dist[np.arange(s.shape[0]), j]
    bad = np.flatnonzero(got > dist.min(axis=1) + tol)
    if bad.size:
        i = int(bad[0])
        best = int(np.argmin(dist[i]))
        raise TheoremViolation(
            f"nearest_vertex({fmt(s[i])}) = {int(j[i])}, the vertex {fmt(X[j[i]])} at distance {got[i]:.6g}, "
            f"but vertex {best} = {fmt(X[best])} is at distance {dist[i, best]:.6g} (grid {fmt(low)}.."
            f"{fmt(high)}, {fmt(k)} vertices per dimension)"
        )


@st.composite
def _interpolation_queries(draw: Any) -> dict[str, Any]:
    ex = draw(_grid_queries())
    rng = np.random.default_rng(draw(seeds))
    low, high, s = ex["low"], ex["high"], ex["states"]
    # the corners of the box and points on its faces, where a cell index can run off the grid
    corners = np.where(rng.random((3, low.size)) < 0.5, low, high)
    face = s[:2].copy()
    face[:, 0] = high[0]
    ex["states"] = np.vstack([s, corners, face])
    return ex


@theorem(
    id="interpolation-weights",
    title="Interpolation weights are a distribution over a cell's corners that reproduces the state",
    statement=r"""
For every state $s$ (clipped onto the box first), `interpolation_weights` returns $2^d$
vertices and weights $w_b \ge 0$ with $\sum_b w_b = 1$ and $\sum_b w_b x_b = s$: the corners
of one grid cell that contains $s$, each weighted by
$\prod_i u_i^{b_i}(1 - u_i)^{1 - b_i}$ for the position $u \in [0, 1]^d$ of $s$ in the cell.
Checked on random states, some outside the box, and on the box's corners and faces (the
upper edge belongs to the last cell). So `interpolate_values`, which reads values $V(x_j)$
given at the vertices back as $V(s) = \sum_b w_b V(x_b)$ (entries past the last vertex, such as
a terminal state's value, ignored), reproduces an affine $V$ exactly.
""",
    source=f"{NOTES}, section 4.1; Munos and Moore (2002), section 3; Gordon (1995)",
    uses=("interpolation_weights", "interpolate_values"),
    strategy=_interpolation_queries(),
    chapter="continuous-state",
)
def check_interpolation_weights(ex: dict[str, Any], impl: Any) -> None:
    low, high, res, s = ex["low"], ex["high"], ex["resolution"], ex["states"]
    d, n = low.size, s.shape[0]
    k, multi, X = _vertices(low, high, res)
    out = call(impl, "interpolation_weights", s.copy(), low.copy(), high.copy(), res)
    idx, w = (np.asarray(a) for a in out)
    shapes_ok = idx.shape == (n, 2**d) and w.shape == (n, 2**d)
    if not shapes_ok or np.any((idx < 0) | (idx >= X.shape[0])):
        raise TheoremViolation(
            f"interpolation_weights returned indices {fmt(idx)} and weights of shape {w.shape}, not "
            f"({n}, {2**d}) indices in 0..{X.shape[0] - 1}"
        )
    clipped = np.clip(s, low, high)
    h = (high - low) / (k - 1)
    scale = 1.0 + _sup(low) + _sup(high)
    for i in range(n):
        corners = multi[idx[i]]
        span = corners.max(axis=0) - corners.min(axis=0)
        if np.any(w[i] < -1e-12) or abs(w[i].sum() - 1.0) > 1e-12 or np.any(span > 1):
            raise TheoremViolation(
                f"at s = {fmt(s[i])} the weights {fmt(w[i])} on the vertices {fmt(corners)} are not a "
                "distribution over the corners of one cell"
            )
        if _sup(w[i] @ X[idx[i]] - clipped[i]) > 1e-12 * scale:
            raise TheoremViolation(
                f"at s = {fmt(s[i])} (clipped {fmt(clipped[i])}) the weights {fmt(w[i])} on the "
                f"vertices {fmt(X[idx[i]])} reproduce {fmt(w[i] @ X[idx[i]])}, not s"
            )
        inside = np.all((X[idx[i]].min(axis=0) - 1e-12 * scale <= clipped[i])
                        & (clipped[i] <= X[idx[i]].max(axis=0) + 1e-12 * scale))  # fmt: skip
        if not inside or np.any(h <= 0):
            raise TheoremViolation(
                f"the cell {fmt(X[idx[i]])} does not contain s = {fmt(clipped[i])}"
            )
    # Reading values back: an affine V(x) = 1/2 + sum_i (i + 1) x_i given at the vertices (and
    # one more entry, a terminal state's value, to be ignored) is reproduced at clip(s), since
    # the weights reproduce the state. Its error is (1 + d) times that of the reproduction,
    # 1e-12 scale, plus a rounding of the sum of 2^d terms: 1e-11 (1 + d) scale covers both.
    b = np.arange(1.0, d + 1.0)
    want = 0.5 + clipped @ b
    for V in (
        0.5 + X @ b,
        np.append(0.5 + X @ b, 1e6),
    ):  # one value per vertex, or one more
        got = vector(
            call(
                impl,
                "interpolate_values",
                V.copy(),
                s.copy(),
                low.copy(),
                high.copy(),
                res,
            ),
            n,
            "interpolate_values",
        )
        if _sup(got - want) > 1e-11 * (1 + d) * scale:
            q = int(np.argmax(np.abs(got - want)))
            raise TheoremViolation(
                f"interpolate_values of the affine V(x) = 1/2 + {fmt(b)} . x ({V.size} values) "
                f"at s = {fmt(s[q])} is {got[q]!r}, but V(clip(s)) = {want[q]!r}"
            )


# ---------------------------------------------------------------------------- averagers
@st.composite
def _averager_problem(draw: Any) -> dict[str, Any]:
    rng = np.random.default_rng(draw(seeds))
    n = draw(st.integers(2, 8))
    d = draw(st.integers(1, 2))
    A = draw(st.integers(1, 3))
    k = draw(st.integers(1, 3))
    states = rng.uniform(-1, 1, size=(n, d))
    if draw(st.booleans()):  # two equal sample states: the nearest neighbour is a tie
        states[-1] = states[0]
    return {
        "states": states,
        "next_states": rng.uniform(-1.2, 1.2, size=(n, A, k, d)),
        "r_s": rng.uniform(-10, 10, size=n),
        "gamma": draw(st.floats(0.0, 0.99)),
        "bandwidth": draw(st.floats(0.05, 2.0)),
        "kernel": draw(st.booleans()),
        "v": rng.uniform(-100, 100, size=n),
        "u": rng.uniform(-100, 100, size=n),
    }


@theorem(
    id="averager-fitted-vi-contraction",
    title="Fitted value iteration with an averager is a contraction",
    statement=r"""
Let $\hat V(s) = \sum_j w_j(s)\, v_j$ over the sample states $s^{(j)}$, with the Gaussian kernel
weights $w_j(s) = e^{-\|s - s^{(j)}\|^2 / (2b^2)} / \sum_l e^{-\|s - s^{(l)}\|^2 / (2b^2)}$ (bandwidth
$b$) or the nearest-neighbour weights $w_j(s) = 1$ for the nearest $s^{(j)}$ (ties to the lowest
$j$), 0 otherwise: $w_j(s) \ge 0$, $\sum_j w_j(s) = 1$, an averager. The fitted value iteration
map $(T v)_i = \max_a \big[R(s^{(i)}) + \gamma \frac1k \sum_{l} \hat V(s'_{ial})\big]$ is then the
Bellman optimality operator of the finite MDP on the sample states with
$P_{ia}(j) = \frac1k \sum_l w_j(s'_{ial})$, so
$\|T v - T u\|_\infty \le \gamma \|v - u\|_\infty$ and the iterates $v_{t+1} = T v_t$ converge to
its unique fixed point with $\|v_{t+1} - v_t\|_\infty \le \gamma \|v_t - v_{t-1}\|_\infty$. The
check tests the weights, $T$ and 30 iterates (from a given $v_0$, and from the default
$v_0 = 0$) against these formulas written in the check, and the two inequalities.
""",
    source="Gordon (1995), Stable function approximation in dynamic programming, Theorem 4.1; "
    f"{NOTES}, section 4.2.2",
    uses=(
        "kernel_weights",
        "nearest_neighbour_weights",
        "averager_backup",
        "averager_value_iteration",
    ),
    strategy=_averager_problem(),
    chapter="fitted-value-iteration",
)
def check_averager(ex: dict[str, Any], impl: Any) -> None:
    X, Y, g, r, v = ex["states"], ex["next_states"], ex["gamma"], ex["r_s"], ex["v"]
    n, A, k, d = Y.shape
    flat = Y.reshape(-1, d)
    sq = ((flat[:, None, :] - X[None]) ** 2).sum(axis=2)  # (n A k, n) squared distances
    if ex["kernel"]:
        b = ex["bandwidth"]
        W = matrix(
            call(impl, "kernel_weights", flat.copy(), X.copy(), b),
            sq.shape,
            "kernel_weights",
        )
        logk = -sq / (2 * b * b)
        expected = np.exp(logk - logk.max(axis=1, keepdims=True))
        expected /= expected.sum(axis=1, keepdims=True)
        # exp(z) of a z computed with error 4 u |z| has relative error 5 u |z|, and the
        # normalization adds n u: the weights agree to 1e-13 (1 + max |z|), 100 times that.
        if _sup(W - expected) > 1e-13 * (1.0 + _sup(logk)):
            q = int(np.argmax(np.abs(W - expected).max(axis=1)))
            raise TheoremViolation(
                f"kernel_weights of the point {fmt(flat[q])} are {fmt(W[q])}, but exp(-||x - c||^2 / "
                f"(2 b^2)) normalized over the centers {fmt(X)} gives {fmt(expected[q])} (b = {b})"
            )
    else:
        W = matrix(
            call(impl, "nearest_neighbour_weights", flat.copy(), X.copy()),
            sq.shape,
            "weights",
        )
        chosen = np.argmax(W, axis=1)
        one_hot = np.all((W == 0) | (W == 1), axis=1) & (W.sum(axis=1) == 1)
        # A squared distance between points of [-1.2, 1.2]^2 is computed to 16 u (|x|^2 + |c|^2)
        # < 2e-14 in any order of the sums; 1e-12 is the tolerance for "equally near". The
        # lowest-index rule is enforced among equal centers, which tie exactly.
        far = sq[np.arange(sq.shape[0]), chosen] > sq.min(axis=1) + 1e-12
        lower_twin = [
            bool(np.any(np.all(X[: chosen[q]] == X[chosen[q]], axis=1)))
            for q in range(sq.shape[0])
        ]
        bad = np.flatnonzero(~one_hot | far | np.array(lower_twin))
        if bad.size:
            q = int(bad[0])
            raise TheoremViolation(
                f"nearest_neighbour_weights of the point {fmt(flat[q])} are {fmt(W[q])}, but the nearest "
                f"center (the lowest index among equal ones) is {int(np.argmin(sq[q]))} of {fmt(X)}"
            )
        W = np.eye(n)[np.argmin(sq, axis=1)]  # np.argmin: the lowest index among ties
    W = W.reshape(n, A, k, n)

    def backup(x: np.ndarray) -> np.ndarray:
        return np.max(r[:, None] + g * (W @ x).mean(axis=2), axis=1)

    # T v sums n k <= 24 products of size |v|: rounding below 30 u (|r| + |v|); the iterates
    # shrink earlier errors by gamma, so 30 of them err by at most 30 u (|r| + |v|) / (1 - gamma).
    scale = (1.0 + _sup(r) / (1 - g) + _sup(v) + _sup(ex["u"])) / (1 - g)
    Tv = vector(
        call(impl, "averager_backup", v.copy(), r.copy(), W.copy(), g), n, "T v"
    )
    Tu = vector(
        call(impl, "averager_backup", ex["u"].copy(), r.copy(), W.copy(), g), n, "T u"
    )
    if _sup(Tv - backup(v)) > 1e-12 * scale:
        raise TheoremViolation(
            f"averager_backup(v) = {fmt(Tv)}, but max_a [R + gamma (1/k) sum_l V(s'_l)] = {fmt(backup(v))}"
        )
    lhs, rhs = _sup(Tv - Tu), g * _sup(v - ex["u"])
    if lhs > rhs + 1e-9 * (1 + _sup(Tv) + _sup(Tu)):
        raise TheoremViolation(f"||Tv - Tu|| = {lhs:.6g} > gamma ||v - u|| = {rhs:.6g}")

    def thirty_backups(start: np.ndarray, *v0: np.ndarray) -> np.ndarray:
        """averager_value_iteration's 30 steps (from v0, if given) against 30 backups from
        ``start``; its residuals. Both round alike: 1e-12 of the scale apart at most."""
        v_out, res = call(
            impl, "averager_value_iteration", r.copy(), W.copy(), g, 30, *v0
        )
        v_out, res = vector(v_out, n, "v_30"), vector(res, 30, "residuals")
        x, steps = start.copy(), []
        for _ in range(30):
            x_next = backup(x)
            steps.append(_sup(x_next - x))
            x = x_next
        if (
            _sup(v_out - x) > 1e-12 * scale
            or _sup(res - np.array(steps)) > 1e-12 * scale
        ):
            called = "" if v0 else " without v0"
            raise TheoremViolation(
                f"averager_value_iteration{called} returned v_30 = {fmt(v_out)} and residuals "
                f"{fmt(res)}, but 30 backups from v_0 = {fmt(start)} give {fmt(x)} and "
                f"residuals {fmt(np.array(steps))}"
            )
        return res

    res = thirty_backups(v, v.copy())
    bad = np.flatnonzero(res[1:] > g * res[:-1] + 1e-9 * (1 + res[0]))
    if bad.size:
        t = int(bad[0])
        raise TheoremViolation(
            f"residual {res[t + 1]:.6g} at step {t + 1} > gamma x {res[t]:.6g}"
        )
    # without v0 the iteration starts at v_0 = 0
    thirty_backups(np.zeros(n))


# ---------------------------------------------------------------------------- divergence
@st.composite
def _tvr_example(draw: Any) -> dict[str, Any]:
    return {
        "gamma": draw(st.floats(0.84, 0.999)),
        "theta0": draw(st.floats(0.01, 10.0)) * draw(st.sampled_from([1.0, -1.0])),
        "iterations": draw(st.integers(20, 80)),
    }


@theorem(
    id="linear-fitted-vi-diverges",
    title="Fitted value iteration with linear regression can diverge",
    statement=r"""
Two states $s \in \{1, 2\}$, one action, reward $0$, moves $1 \to 2$ and $2 \to 2$, so
$V^* = 0$, which the single feature $\phi(s) = s$ represents exactly ($\theta = 0$). Fitted
value iteration with least squares on both states gives
$\theta_{k+1} = \arg\min_\theta \sum_s (\theta s - 2\gamma\theta_k)^2 = \tfrac{6\gamma}{5}\theta_k$, so
$\theta_k = (6\gamma/5)^k \theta_0$: for $\gamma > 5/6$ and every $\theta_0 \ne 0$ the iterates
grow without bound.
""",
    source="Tsitsiklis and Van Roy (1996), Feature-based methods for large scale dynamic "
    "programming, section 6 (the two-state example); Sutton & Barto (2018), section 11.2",
    uses=("fitted_value_iteration",),
    strategy=_tvr_example(),
    chapter="linear-fa",
)
def check_tvr_divergence(ex: dict[str, Any], impl: Any) -> None:
    g, th0, K = ex["gamma"], ex["theta0"], ex["iterations"]

    def sample_next(
        s: np.ndarray, a: int, k: int, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray]:
        nxt = np.full((s.shape[0], k, 1), 2.0)  # both states move to state 2
        return nxt, np.zeros((s.shape[0], k), dtype=bool)

    res = call(
        impl,
        "fitted_value_iteration",
        np.array([[1.0], [2.0]]),
        1,
        sample_next,
        lambda s: np.zeros(s.shape[0]),
        lambda s: np.asarray(s, dtype=float),
        g,
        K,
        np.random.default_rng(0),
        theta0=np.array([th0]),
    )
    thetas = np.asarray(res.thetas, dtype=float).reshape(-1)
    if thetas.shape != (K + 1,):
        raise TheoremViolation(
            f"expected {K + 1} iterates theta_0..theta_K, got shape {thetas.shape}"
        )
    expected = th0 * (6 * g / 5) ** np.arange(K + 1)
    bad = np.flatnonzero(np.abs(thetas - expected) > 1e-9 * np.abs(expected))
    if bad.size:
        k = int(bad[0])
        raise TheoremViolation(
            f"theta_{k} = {thetas[k]!r}, but (6 gamma / 5)^{k} theta_0 = {expected[k]!r}"
        )
    if not abs(thetas[-1]) > abs(th0) * (6 * g / 5) ** K * (1 - 1e-9) > abs(th0):
        raise TheoremViolation(
            f"|theta_K| = {abs(thetas[-1])!r} did not grow from |theta_0| = {abs(th0)!r}"
        )


# ---------------------------------------------------------------------------- TD fixed point
@st.composite
def _markov_chain_features(draw: Any) -> dict[str, Any]:
    rng = np.random.default_rng(draw(seeds))
    S = draw(st.integers(2, 6))
    p = draw(st.integers(1, S))
    # every entry positive: irreducible and aperiodic
    W = rng.exponential(size=(S, S)) + 0.05
    return {
        "P": W / W.sum(axis=1, keepdims=True),
        "r": rng.uniform(-10, 10, size=S),
        "Phi": rng.normal(size=(S, p)),
        "gamma": draw(st.floats(0.0, 0.95)),
    }


def _chain(ex: dict[str, Any]) -> tuple[np.ndarray, ...]:
    """Stationary d, V, and every transition (s, s') with weight d(s) P(s, s')."""
    P, r, g = ex["P"], ex["r"], ex["gamma"]
    S = P.shape[0]
    evals, evecs = scipy.linalg.eig(P.T)
    d = np.real(evecs[:, np.argmin(np.abs(evals - 1))])
    d = d / d.sum()
    V = np.linalg.solve(np.eye(S) - g * P, r)
    s, s1 = np.divmod(np.arange(S * S), S)
    return d, V, s, s1, (d[:, None] * P).ravel()


@theorem(
    id="td0-converges-to-lstd",
    title="Semi-gradient TD(0) converges to the LSTD solution",
    statement=r"""
For an irreducible Markov chain with stationary distribution $d$, $D = \operatorname{diag}(d)$,
and features $\Phi$ of full column rank, the expected semi-gradient TD(0) update
$\theta \mapsto \theta + \alpha\, \Phi^\top D (r + \gamma P \Phi\theta - \Phi\theta)$ has the
unique fixed point $\theta_{TD} = A^{-1} b$ with $A = \Phi^\top D (I - \gamma P)\Phi$,
$b = \Phi^\top D r$ (the LSTD solution), and for
$\alpha = \lambda_{\min}(\tfrac{A + A^\top}{2}) / \|A\|^2$ it is a contraction toward it:
$\|\theta_{k+1} - \theta_{TD}\|
\le \sqrt{1 - \alpha \lambda_{\min}(\tfrac{A + A^\top}{2})}\, \|\theta_k - \theta_{TD}\|$.
""",
    source="Tsitsiklis and Van Roy (1997), An analysis of temporal-difference learning with "
    "function approximation, Lemma 7 and Theorem 1; Sutton & Barto (2018), section 9.4, "
    "equations (9.11)-(9.12); Bradtke and Barto (1996)",
    uses=("lstd", "batch_td0_update"),
    strategy=_markov_chain_features(),
    chapter="linear-fa",
)
def check_td_lstd(ex: dict[str, Any], impl: Any) -> None:
    P, r, Phi, g = ex["P"], ex["r"], ex["Phi"], ex["gamma"]
    d, V, s, s1, w = _chain(ex)
    p = Phi.shape[1]
    A = Phi.T @ (d[:, None] * (Phi - g * P @ Phi))
    b = Phi.T @ (d * r)
    theta_td = np.linalg.solve(A, b)
    scale = 1.0 + _sup(theta_td)
    theta = vector(call(impl, "lstd", Phi[s], r[s], g, Phi[s1], w), p, "lstd(...)")
    if _sup(theta - theta_td) > 1e-7 * scale * np.linalg.cond(A):
        raise TheoremViolation(
            f"lstd returned {fmt(theta)}, but A^-1 b = {fmt(theta_td)}"
        )
    lam = float(np.min(np.linalg.eigvalsh((A + A.T) / 2)))
    alpha = lam / float(np.linalg.norm(A, 2)) ** 2
    q = math.sqrt(max(0.0, 1.0 - alpha * lam))
    th = np.zeros(p)
    for k in range(40):
        nxt = vector(
            call(impl, "batch_td0_update", th, Phi[s], r[s], g, Phi[s1], alpha, w),
            p,
            "TD(0) update",
        )
        before, after = np.linalg.norm(th - theta_td), np.linalg.norm(nxt - theta_td)
        if after > q * before + 1e-9 * scale:
            raise TheoremViolation(
                f"step {k}: ||theta - theta_TD|| went from {before:.6g} to {after:.6g}, "
                f"more than {q:.6g} x {before:.6g}"
            )
        th = nxt


@theorem(
    id="td-fixed-point-error-bound",
    title="The TD fixed point is close to the best linear fit",
    statement=r"""
With $d$, $D$, $\Phi$ as above and $V = (I - \gamma P)^{-1} r$ the true values, the TD fixed
point satisfies
$\|\Phi\theta_{TD} - V\|_D \le \frac{1}{\sqrt{1 - \gamma^2}} \|\Pi V - V\|_D$, where
$\Pi V = \Phi \arg\min_\theta \|\Phi\theta - V\|_D$ is the best linear fit in the on-policy
norm $\|x\|_D = \sqrt{\sum_s d(s) x(s)^2}$. (This is the sharper form; it implies the
$\frac{1}{1-\gamma}$ bound, since $\sqrt{1-\gamma^2} \ge 1-\gamma$. The check tests the sharper
one.)
""",
    source="Tsitsiklis and Van Roy (1997), Theorem 1(iii) (stated with 1/sqrt(1 - gamma^2) in "
    "the proof, 1/(1 - gamma) in the theorem); Sutton & Barto (2018), section 9.4, equation (9.14)",
    uses=("lstd",),
    strategy=_markov_chain_features(),
    chapter="linear-fa",
)
def check_td_bound(ex: dict[str, Any], impl: Any) -> None:
    r, Phi, g = ex["r"], ex["Phi"], ex["gamma"]
    d, V, s, s1, w = _chain(ex)
    theta = vector(
        call(impl, "lstd", Phi[s], r[s], g, Phi[s1], w), Phi.shape[1], "lstd(...)"
    )
    sw = np.sqrt(d)
    best = Phi @ np.linalg.lstsq(Phi * sw[:, None], V * sw, rcond=None)[0]
    err_td = float(np.sqrt(d @ (Phi @ theta - V) ** 2))
    err_best = float(np.sqrt(d @ (best - V) ** 2))
    bound = err_best / math.sqrt(1 - g * g)
    if err_td > bound + 1e-7 * (1 + _sup(V)):
        raise TheoremViolation(
            f"||Phi theta - V||_D = {err_td:.6g} > ||Pi V - V||_D / sqrt(1 - gamma^2) = {bound:.6g} "
            f"(best fit error {err_best:.6g})"
        )


# ---------------------------------------------------------------------------- batch TD(0)
@st.composite
def _episode_batch(draw: Any) -> dict[str, Any]:
    """Episodes of a random absorbing Markov reward process, as one batch of transitions.

    States 0..S-1 are nonterminal; from each, the episode ends with probability at least
    0.2 per step, so an episode is longer than 200 steps with probability below 0.8^200
    (about 4e-20); such an episode is cut there, which changes nothing below (its
    transitions are still transitions of the process).
    """
    rng = np.random.default_rng(draw(seeds))
    S = draw(st.integers(1, 5))
    end = rng.uniform(0.2, 0.9, size=S) if draw(st.booleans()) else np.full(S, 0.2)
    W = rng.exponential(size=(S, S)) + 0.05
    # the rest goes to the terminal
    P = (1 - end)[:, None] * W / W.sum(axis=1, keepdims=True)
    R = rng.uniform(-10, 10, size=(S, S + 1)) * 10.0 ** draw(st.integers(-3, 3))
    s_t, s_tp1 = [], []
    for _ in range(draw(st.integers(1, 8))):
        s = int(rng.integers(S))
        for _ in range(200):
            nxt = int(rng.choice(S + 1, p=np.r_[P[s], end[s]]))  # S = the terminal
            s_t.append(s)
            s_tp1.append(nxt)
            if nxt == S:
                break
            s = nxt
    s_arr, s1_arr = np.array(s_t), np.array(s_tp1)
    noise = rng.normal(size=s_arr.size) if draw(st.booleans()) else np.zeros(s_arr.size)
    return {
        "n_states": S,
        "s_t": s_arr,
        "r_t": R[s_arr, s1_arr] + noise,
        "s_tp1": s1_arr,
        "gamma": draw(st.sampled_from([0.0, 0.5, 0.9, 0.99, 1.0])),
    }


def certainty_equivalence(
    ex: dict[str, Any],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The maximum-likelihood model of a batch, and its values (the oracle of the check).

    Over the states the batch starts a transition from: P_hat(s, s') = n(s, s') / n(s),
    R_hat(s) the mean reward observed from s, and V_CE = (I - gamma P_hat)^{-1} R_hat, by a
    dense solve. A successor never left in the batch is only the terminal here (every
    episode runs to its end), whose value is 0. Returns (visited states, P_hat, V_CE).
    """
    S, s, s1, r, g = ex["n_states"], ex["s_t"], ex["s_tp1"], ex["r_t"], ex["gamma"]
    visited = np.unique(s)
    index = {int(v): i for i, v in enumerate(visited)}
    n = np.zeros(len(visited))
    counts = np.zeros((len(visited), len(visited)))
    reward = np.zeros(len(visited))
    for a, b, x in zip(s, s1, r, strict=True):
        i = index[int(a)]
        n[i] += 1
        reward[i] += x
        if int(b) != S:
            counts[i, index[int(b)]] += 1
    P_hat = counts / n[:, None]
    V = np.linalg.solve(np.eye(len(visited)) - g * P_hat, reward / n)
    return visited, P_hat, V


def _one_hot_batch(
    ex: dict[str, Any], visited: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """phi(s) = the indicator of s among the visited states; phi(terminal) = 0 (the terminal,
    index n_states, is never among them)."""
    X = (ex["s_t"][:, None] == visited).astype(float)
    X1 = (ex["s_tp1"][:, None] == visited).astype(float)
    return X, X1


@theorem(
    id="batch-td0-is-certainty-equivalence",
    title="Batch TD(0) converges to the certainty-equivalence estimate",
    statement=r"""
Present a finite batch of episodes again and again, summing the TD(0) increments
$\delta_t\, \phi(S_t)$ over the batch before each change of $V$ (batch updating), with
tabular (one-hot) features and $\phi(	ext{terminal}) = 0$. Its fixed point, the LSTD
solution of the batch, is the value function of the maximum-likelihood model of the batch,
$V_{CE} = (I - \gamma \hat P)^{-1} \hat R$ with $\hat P(s, s') = n(s, s')/n(s)$ and
$\hat R(s)$ the mean reward observed from $s$ (the certainty-equivalence estimate), and for
$lpha = 1 / \max_s \hat d(s)$, $\hat d(s) = n(s)/n$, each batch step contracts toward it in
the max norm:
$\|V_{k+1} - V_{CE}\|_\infty \le (1 - lpha \min_s \hat d(s) (1 - \gamma))\, \|V_k - V_{CE}\|_\infty$.
""",
    source="Sutton & Barto (2018), section 6.3 (batch updating; Example 6.4, certainty-equivalence "
    "estimate); Bradtke and Barto (1996), LSTD",
    uses=("lstd", "batch_td0_update"),
    strategy=_episode_batch(),
    chapter="td-prediction",
)
def check_batch_td_certainty_equivalence(ex: dict[str, Any], impl: Any) -> None:
    visited, P_hat, V_ce = certainty_equivalence(ex)
    X, X1 = _one_hot_batch(ex, visited)
    g, r = ex["gamma"], ex["r_t"]
    k = visited.size
    n = X.sum(axis=0)
    d = n / n.sum()
    scale = 1.0 + _sup(V_ce)
    # (I - gamma P_hat) is invertible: every visited state reaches the terminal in P_hat, so
    # its condition number bounds the error of two dense solves of the same system.
    cond = float(np.linalg.cond(np.eye(k) - g * P_hat))
    tol = 1e-9 * scale * cond
    theta = vector(call(impl, "lstd", X, r, g, X1), k, "lstd(...)")
    if _sup(theta - V_ce) > tol:
        raise TheoremViolation(
            f"lstd of the batch with one-hot features is {fmt(theta)}, but the certainty-equivalence "
            f"values are {fmt(V_ce)} (states {visited.tolist()})"
        )
    # The batch step V + alpha sum_t w_t delta_t phi_t with uniform weights w_t = 1/n is
    # V + alpha D_hat (R_hat + gamma P_hat V - V): at V_CE it moves nothing, and with
    # alpha d(s) <= 1 the map is (I - alpha D_hat) + alpha D_hat gamma P_hat, a nonnegative
    # matrix with row sums at most 1 - alpha d(s)(1 - gamma): the contraction of the statement.
    alpha = 1.0 / float(d.max())
    q = 1.0 - alpha * float(d.min()) * (1.0 - g)
    rng = np.random.default_rng(k)
    V = V_ce + rng.uniform(-1, 1, size=k) * scale
    for step in range(10):
        nxt = vector(
            call(impl, "batch_td0_update", V, X, r, g, X1, alpha),
            k,
            "batch_td0_update(...)",
        )
        before, after = _sup(V - V_ce), _sup(nxt - V_ce)
        if after > q * before + tol:
            raise TheoremViolation(
                f"batch step {step} with alpha = {alpha:.6g}: ||V - V_CE|| went from {before:.6g} to "
                f"{after:.6g}, more than {q:.6g} x {before:.6g} (V_CE = {fmt(V_ce)})"
            )
        V = nxt
    fixed = vector(
        call(impl, "batch_td0_update", V_ce, X, r, g, X1, alpha),
        k,
        "batch_td0_update(...)",
    )
    if _sup(fixed - V_ce) > tol:
        raise TheoremViolation(
            f"batch TD(0) moves the certainty-equivalence values {fmt(V_ce)} to {fmt(fixed)}"
        )


# ---------------------------------------------------------------------------- stationary distribution
@st.composite
def _irreducible_chain(draw: Any) -> dict[str, Any]:
    rng = np.random.default_rng(draw(seeds))
    S = draw(st.integers(1, 8))
    density = draw(st.sampled_from([0.0, 0.3, 1.0]))
    # the cycle order[0] -> order[1] -> ... -> order[0]: irreducible
    order = rng.permutation(S)
    cycle = np.zeros((S, S))
    cycle[order, np.roll(order, -1)] = 1.0
    W = rng.exponential(size=(S, S)) * (
        rng.random((S, S)) < density
    ) + cycle * rng.exponential(size=(S, S))
    return {"P": W / W.sum(axis=1, keepdims=True)}


@theorem(
    id="stationary-distribution",
    title="The stationary distribution is the left eigenvector of P for eigenvalue 1",
    statement=r"""
An irreducible Markov chain with transition matrix $P$ (rows $P(s, \cdot)$ summing to 1) has a
unique stationary distribution: the $\mu \ge 0$ with $\sum_s \mu(s) = 1$ and $\mu P = \mu$,
a left (not a right) eigenvector of $P$ for the eigenvalue 1; the right eigenvector is the
constant vector, so solving $P\mu = \mu$ instead gives the uniform distribution. The
oracle is `numpy.linalg.eig` of $P^\top$; the chains include periodic and sparse ones.
""",
    source="Levin, Peres and Wilmer (2017), Markov chains and mixing times, section 1.5 (the "
    "stationary distribution of an irreducible chain); Tsitsiklis and Van Roy (1997) (the on-policy "
    "weighting d)",
    uses=("stationary_distribution",),
    strategy=_irreducible_chain(),
    chapter="linear-fa",
)
def check_stationary_distribution(ex: dict[str, Any], impl: Any) -> None:
    P = ex["P"]
    S = P.shape[0]
    evals, evecs = np.linalg.eig(P.T)
    mu_star = np.real(evecs[:, np.argmin(np.abs(evals - 1))])
    mu_star = mu_star / mu_star.sum()
    mu = vector(
        call(impl, "stationary_distribution", P.copy()), S, "stationary_distribution(P)"
    )
    # If x sums to 1 then (x - mu*)(I - P + 1 mu*^T) = x(I - P) + (sum x - 1) mu*^T, and the
    # matrix Z = (I - P + 1 mu*^T)^-1 (Kemeny and Snell's fundamental matrix) exists because the
    # eigenvalue 1 of an irreducible P is simple, so
    # ||x - mu*||_1 <= (||x P - x||_1 + |sum x - 1|) ||Z||_inf.
    # A backward-stable solve for S <= 8 states leaves ||x P - x||_1 below 10 S u ~ 2e-14;
    # the tolerances allow 1e-12, and the eigenvector's own residual.
    Z = np.linalg.inv(np.eye(S) - P + np.outer(np.ones(S), mu_star))
    residual = float(np.abs(mu @ P - mu).sum())
    if residual > 1e-12 or abs(mu.sum() - 1) > 1e-12 or np.any(mu < -1e-12):
        raise TheoremViolation(
            f"mu = {fmt(mu)} is not a stationary distribution of P = {fmt(P)}: ||mu P - mu||_1 = "
            f"{residual:.3g}, sum mu = {float(mu.sum())!r} (mu P = {fmt(mu @ P)})"
        )
    own = float(np.abs(mu_star @ P - mu_star).sum())
    bound = (2e-12 + own) * float(np.abs(Z).sum(axis=1).max()) + 1e-15
    if float(np.abs(mu - mu_star).sum()) > bound:
        raise TheoremViolation(
            f"mu = {fmt(mu)}, but the left eigenvector of P for eigenvalue 1 is {fmt(mu_star)}"
        )


# ---------------------------------------------------------------------------- tile coding
@st.composite
def _tile_queries(draw: Any) -> dict[str, Any]:
    rng = np.random.default_rng(draw(seeds))
    d = draw(st.integers(1, 3))  # up to d = 3: the displacements 1, 3 and 5
    low = rng.uniform(-3, 3, size=d)
    high = low + rng.uniform(0.5, 4, size=d)
    n = draw(st.integers(1, 25))
    pad = 0.2 * (high - low)
    states = rng.uniform(low - pad, high + pad, size=(n, d))  # some outside the box
    corners = np.array([low, high, (low + high) / 2])[: draw(st.integers(0, 3))]
    return {
        "low": low,
        "high": high,
        "tiles": draw(st.integers(1, 5)),
        "n_tilings": draw(st.integers(1, 6)),
        "states": np.vstack([states, corners]),
    }


@theorem(
    id="tile-coding-tiles",
    title="Tile coding activates the one tile of each tiling that contains the state",
    statement=r"""
Tile coding with $m$ tilings of $k$ tiles of width $w_l = (\mathrm{high}_l - \mathrm{low}_l)/k$
per dimension: tiling $i = 0..m-1$ is offset in dimension $l = 1..d$ by
$o_{il} = (i (2l - 1) / m) \bmod 1$ tile widths (the asymmetric displacements
$1, 3, 5, \dots$), its tiles in dimension $l$ are the intervals
$[\mathrm{low}_l + (j - o_{il}) w_l,\ \mathrm{low}_l + (j + 1 - o_{il}) w_l)$, $j = 0..k$ (one more
than $k$, so that the offset tilings still cover the box), and the feature of tile
$(j_1, \dots, j_d)$ of tiling $i$ has index $i (k+1)^d + \sum_l j_l (k+1)^{d-l}$. A state
(clipped onto the box) activates exactly the $m$ features of the tiles that contain it, one
per tiling. The oracle tests interval membership for every tile; a state within $10^{-9}$ of
a tile edge may take the tile on either side.
""",
    source="Sutton & Barto (2018), section 9.5.4 (tile coding, asymmetric offsets after Miller and "
    "Glanz 1996); Albus (1981) (CMAC)",
    uses=("tile_coding",),
    strategy=_tile_queries(),
    chapter="linear-fa",
)
def check_tile_coding(ex: dict[str, Any], impl: Any) -> None:
    low, high, k, m, s = (
        ex["low"],
        ex["high"],
        ex["tiles"],
        ex["n_tilings"],
        ex["states"],
    )
    n, d = s.shape
    size = (k + 1) ** d
    phi = matrix(
        call(impl, "tile_coding", s.copy(), low.copy(), high.copy(), k, m),
        (n, m * size),
        "tile_coding",
    )
    if np.any((phi != 0) & (phi != 1)):
        raise TheoremViolation(f"tile coding features must be 0 or 1, got {fmt(phi)}")
    w = (high - low) / k
    x = np.clip(s, low, high)
    j = np.arange(k + 1)
    # C order: the last dimension varies fastest
    place = (k + 1) ** (d - 1 - np.arange(d))
    near = 1e-9 * (1.0 + _sup(low) + _sup(high))
    for i in range(m):
        offset = (i * (2 * np.arange(d) + 1) / m) % 1.0
        left = (
            low[None, :, None]
            + (j[None, None, :] - offset[None, :, None]) * w[None, :, None]
        )  # (1, d, k+1)
        # (n, d, k+1)
        inside = (left - near <= x[:, :, None]) & (
            x[:, :, None] < left + w[None, :, None] + near
        )
        block = phi[:, i * size : (i + 1) * size]
        for q in range(n):
            active = np.flatnonzero(block[q])
            tile = np.unravel_index(active, (k + 1,) * d)
            if active.size != 1 or not all(inside[q, l, tile[l][0]] for l in range(d)):
                want = [np.flatnonzero(inside[q, l]).tolist() for l in range(d)]
                raise TheoremViolation(
                    f"tiling {i} (offset {fmt(offset)} tiles) activates features {fmt(active)} for the state "
                    f"{fmt(s[q])}, but the tiles containing it have indices {want} per dimension, feature "
                    f"{int(sum(want[l][0] * place[l] for l in range(d)))} (box {fmt(low)}..{fmt(high)}, "
                    f"{k} tiles, {m} tilings)"
                )


# ---------------------------------------------------------------------------- linear TD
@st.composite
def _td_problem(draw: Any) -> dict[str, Any]:
    ex = draw(_markov_chain_features())
    rng = np.random.default_rng(draw(seeds))
    S = ex["P"].shape[0]
    T = draw(st.integers(1, 40))
    states = [int(rng.integers(S))]
    for _ in range(T):
        states.append(int(rng.choice(S, p=ex["P"][states[-1]])))
    # alpha ||phi||^2 < 1
    scale = 1.0 / (1.0 + float(np.max(np.sum(ex["Phi"] ** 2, axis=1))))
    alpha = rng.uniform(0.01, 0.9, size=T) * scale
    ex.update(
        {
            "theta": rng.normal(size=ex["Phi"].shape[1]),
            "trajectory": np.array(states),
            "alpha": alpha if draw(st.booleans()) else float(alpha[0]),
            "ends": rng.random(T)
            < draw(st.sampled_from([0.0, 0.2])),  # transitions into a terminal state
        }
    )
    return ex


@theorem(
    id="linear-td-fixed-point",
    title="Linear TD(0)'s expected update is b - A theta, so its fixed point is LSTD's",
    statement=r"""
Semi-gradient TD(0) with $v(s) = \theta^\top\phi(s)$ updates
$\theta_{t+1} = \theta_t + \alpha_t \big(r_{t+1} + \gamma_t \theta_t^\top \phi(s_{t+1}) -
\theta_t^\top\phi(s_t)\big)\phi(s_t)$ ($\gamma_t = \gamma$, or 0 into a terminal state). On an
irreducible chain with stationary distribution $d$, $D = \operatorname{diag}(d)$, the update
averaged over the transitions $(s, s')$ with weights $d(s) P(s, s')$ is
$\alpha (b - A\theta)$ with $A = \Phi^\top D (\Phi - \gamma P \Phi)$, $b = \Phi^\top D r$, so
for $\Phi$ of full column rank its unique fixed point is $\theta_{TD} = A^{-1} b$, the
solution of LSTD (the oracle is `numpy.linalg.solve`). The check tests the one-step update,
the expected (batch) update at a random $\theta$ and at $\theta_{TD}$, and the run along a
trajectory (from a given $\theta_0$, and from the default $\theta_0 = 0$) against these
equations written in the check.
""",
    source="Tsitsiklis and Van Roy (1997), An analysis of temporal-difference learning with function "
    "approximation, Lemma 7 and Theorem 1; Sutton & Barto (2018), sections 9.3 and 9.4, equations "
    "(9.7), (9.10)-(9.12)",
    uses=("td0_update", "batch_td0_update", "semi_gradient_td0"),
    strategy=_td_problem(),
    chapter="linear-fa",
)
def check_linear_td(ex: dict[str, Any], impl: Any) -> None:
    P, r, Phi, g, theta = ex["P"], ex["r"], ex["Phi"], ex["gamma"], ex["theta"]
    d, _, s, s1, w = _chain(ex)
    p = Phi.shape[1]
    A = Phi.T @ (d[:, None] * (Phi - g * P @ Phi))
    b = Phi.T @ (d * r)
    theta_td = np.linalg.solve(A, b)
    alpha = 0.5 / (1.0 + float(np.max(np.sum(Phi**2, axis=1))))
    # Rounding: one update errs by at most 6 u alpha |delta| |phi| (p <= 6 terms per dot
    # product), |delta| <= |r| + 2 |Phi| |theta|_1; a weighted average of S^2 <= 36 of them
    # by as much again plus 36 u of the sum. 1e-12 (1 + |r| + 2 |Phi| |theta|_1)(1 + |Phi|)
    # is more than 100 times that.
    for th in (theta, theta_td):
        tol = (
            1e-12
            * (1.0 + _sup(r) + 2 * _sup(Phi) * float(np.abs(th).sum()))
            * (1.0 + _sup(Phi))
        )
        expected = th + alpha * (b - A @ th)
        mean_step = np.zeros(p)
        for q in range(s.size):
            nxt = call(
                impl,
                "td0_update",
                th.copy(),
                Phi[s[q]].copy(),
                float(r[s[q]]),
                g,
                Phi[s1[q]].copy(),
                alpha,
            )
            mean_step += w[q] * (vector(nxt, p, "td0_update(...)") - th)
        if _sup(th + mean_step - expected) > tol:
            raise TheoremViolation(
                f"td0_update averaged over the stationary transitions moves theta = {fmt(th)} to "
                f"{fmt(th + mean_step)}, but theta + alpha (b - A theta) = {fmt(expected)} (gamma = {g})"
            )
        batch = vector(
            call(
                impl,
                "batch_td0_update",
                th.copy(),
                Phi[s],
                r[s],
                g,
                Phi[s1],
                alpha,
                w.copy(),
            ),
            p,
            "batch_td0_update(...)",
        )
        if _sup(batch - expected) > tol:
            raise TheoremViolation(
                f"batch_td0_update(theta = {fmt(th)}) = {fmt(batch)}, but theta + alpha (b - A theta) = "
                f"{fmt(expected)}; at theta_TD = A^-1 b = {fmt(theta_td)} the step must vanish (gamma = {g})"
            )
    traj, ends = ex["trajectory"], ex["ends"]
    discount = np.where(ends, 0.0, g)
    out = call(
        impl,
        "semi_gradient_td0",
        Phi[traj],
        r[traj[:-1]],
        discount,
        ex["alpha"],
        theta.copy(),
    )
    _check_linear_td_rows(ex, out, 0.0, "semi_gradient_td0")
    # without theta0 the run starts at theta_0 = 0
    out = call(
        impl, "semi_gradient_td0", Phi[traj], r[traj[:-1]], discount, ex["alpha"]
    )
    _check_linear_td_rows({**ex, "theta": np.zeros(p)}, out, 0.0, "semi_gradient_td0")


def _check_linear_td_rows(ex: dict[str, Any], out: Any, lam: float, name: str) -> None:
    """Row t of ``out`` must be one TD(lambda) update of row t - 1 (and row 0 theta_0), with
    the accumulating trace z_t = gamma_{t-1} lambda z_{t-1} + phi(s_t) computed here (lambda
    = 0: TD(0), z_t = phi(s_t)). Each row is checked against the update of the
    implementation's own previous row, so the tolerance is the rounding of one update: it
    errs by at most 6 u alpha |delta| |z|_1 (p <= 6 terms per dot product), |delta| <= |r| +
    2 |Phi| |theta|_1, and 1e-12 (1 + |r| + 2 |Phi| |theta|_1)(1 + |Phi|)(1 + |z|_1) is more
    than 100 times that."""
    Phi, r, theta, traj = ex["Phi"], ex["r"], ex["theta"], ex["trajectory"]
    T, p = traj.size - 1, Phi.shape[1]
    discount = np.where(ex["ends"], 0.0, ex["gamma"])
    steps = np.broadcast_to(np.asarray(ex["alpha"], dtype=float), (T,))
    thetas = matrix(out, (T + 1, p), f"{name}(...)")
    z = np.zeros(p)
    for t in range(T + 1):
        prev = theta if t == 0 else thetas[t - 1]
        if t == 0:
            th = theta
        else:
            x, x1 = Phi[traj[t - 1]], Phi[traj[t]]
            z = (discount[t - 2] * lam * z if t > 1 else z) + x
            delta = r[traj[t - 1]] + discount[t - 1] * (prev @ x1) - prev @ x
            th = prev + steps[t - 1] * delta * z
        tol = (
            1e-12
            * (1.0 + _sup(r) + 2 * _sup(Phi) * float(np.abs(prev).sum()))
            * (1.0 + _sup(Phi))
            * (1.0 + float(np.abs(z).sum()))
        )
        if _sup(thetas[t] - th) > tol:
            raise TheoremViolation(
                f"{name}'s theta after {t} steps is {fmt(thetas[t])}, but one update of the "
                f"previous {fmt(prev)} with the trace {fmt(z)} gives {fmt(th)} (lambda = {lam!r}, "
                f"states {fmt(traj[: t + 1])}, discounts {fmt(discount[:t])}, alpha {fmt(steps[:t])})"
            )


@st.composite
def _td_lambda_problem(draw: Any) -> dict[str, Any]:
    ex = draw(_td_problem())
    ex["lambda_"] = draw(st.floats(0.0, 1.0))
    return ex


@theorem(
    id="linear-td-lambda-loop",
    title="Semi-gradient TD(lambda) moves theta by alpha delta z with the accumulating trace z",
    statement=r"""
Along a trajectory $s_0, r_1, s_1, \dots$ with discounts $\gamma_t$ ($\gamma$, or 0 into a
terminal state), `td_lambda` makes, at every step,
$z_t = \gamma_{t-1}\lambda z_{t-1} + \phi(s_t)$ ($z_0 = \phi(s_0)$),
$\delta_t = r_{t+1} + \gamma_t \theta_t^\top\phi(s_{t+1}) - \theta_t^\top\phi(s_t)$ and
$\theta_{t+1} = \theta_t + \alpha_t \delta_t z_t$, from the given $\theta_0$ (0 by default):
equations (12.5)-(12.7) of Sutton & Barto. So $\lambda = 0$ is semi-gradient TD(0), and a terminal
transition ($\gamma_t = 0$) cuts the trace. The check computes the traces itself and tests
each row of the result against one update of the previous row.
""",
    source="Sutton & Barto (2018), section 12.2, equations (12.5)-(12.7); Sutton (1988)",
    uses=("td_lambda",),
    strategy=_td_lambda_problem(),
    chapter="linear-fa",
)
def check_linear_td_lambda_loop(ex: dict[str, Any], impl: Any) -> None:
    Phi, r, g, theta, lam = ex["Phi"], ex["r"], ex["gamma"], ex["theta"], ex["lambda_"]
    traj, ends = ex["trajectory"], ex["ends"]
    discount = np.where(ends, 0.0, g)
    out = call(
        impl,
        "td_lambda",
        Phi[traj],
        r[traj[:-1]],
        discount,
        ex["alpha"],
        lam,
        theta.copy(),
    )
    _check_linear_td_rows(ex, out, lam, "td_lambda")
    # without theta0 the run starts at theta_0 = 0
    out = call(impl, "td_lambda", Phi[traj], r[traj[:-1]], discount, ex["alpha"], lam)
    zero = {**ex, "theta": np.zeros(theta.size)}
    _check_linear_td_rows(zero, out, lam, "td_lambda")


@st.composite
def _projection_problem(draw: Any) -> dict[str, Any]:
    rng = np.random.default_rng(draw(seeds))
    S = draw(st.integers(1, 7))
    p = draw(st.integers(1, S))
    Phi = rng.normal(size=(S, p)) * draw(st.sampled_from([1e-3, 1.0, 1e3]))
    if draw(st.booleans()) and p > 1:
        Phi[:, -1] = Phi[:, 0]  # a repeated feature: Phi not of full column rank
    d = rng.dirichlet(np.ones(S)) + 1e-3
    return {
        "Phi": Phi,
        "d": d / d.sum(),
        "V": rng.normal(size=S) * draw(st.sampled_from([1e-6, 1.0, 1e6])),
        "W": rng.normal(size=S),
        "a": float(rng.normal()),
    }


@theorem(
    id="weighted-projection",
    title="The D-weighted projection is the orthogonal projection onto the features' span in the D-norm",
    statement=r"""
For a distribution $d > 0$ and $D = \operatorname{diag}(d)$, `weighted_norm` is
$\|x\|_D = \sqrt{\sum_s d(s) x(s)^2}$, and `weighted_projection` is
$\Pi V = \Phi\theta^*$ with $\theta^* \in \arg\min_\theta \|\Phi\theta - V\|_D$: the residual is
$D$-orthogonal to every feature, $\Phi^\top D (V - \Pi V) = 0$; $\Pi$ is linear and
idempotent ($\Pi \Pi V = \Pi V$), also when $\Phi$ has dependent columns; and Pythagoras holds,
$\|V\|_D^2 = \|\Pi V\|_D^2 + \|V - \Pi V\|_D^2$, so $\|\Pi V\|_D \le \|V\|_D$ (the
non-expansion behind the TD fixed point's error bound).
""",
    source="Tsitsiklis and Van Roy (1997), section IV; Sutton & Barto (2018), section 11.4, "
    "equation (11.12)",
    uses=("weighted_norm", "weighted_projection"),
    strategy=_projection_problem(),
    chapter="linear-fa",
)
def check_weighted_projection(ex: dict[str, Any], impl: Any) -> None:
    Phi, d, V, W, a = ex["Phi"], ex["d"], ex["V"], ex["W"], ex["a"]
    S = V.size
    for x in (V, W):
        got = float(call(impl, "weighted_norm", x.copy(), d.copy()))
        want = math.sqrt(math.fsum(d * x**2))
        if not math.isclose(got, want, rel_tol=1e-12, abs_tol=1e-300):
            raise TheoremViolation(
                f"weighted_norm({fmt(x)}, d = {fmt(d)}) = {got!r}, not {want!r}"
            )

    def project(x: np.ndarray) -> np.ndarray:
        return vector(call(impl, "weighted_projection", Phi.copy(), x.copy(), d.copy()), S,
                      "weighted_projection(...)")  # fmt: skip

    PV, PW = project(V), project(W)
    # the residual's D-inner products with the features, against the scale they cancel from
    scale = (1.0 + _sup(Phi)) * (1.0 + _sup(V)) * S
    normal = Phi.T @ (d * (V - PV))
    if _sup(normal) > 1e-8 * scale:
        raise TheoremViolation(
            f"Phi^T D (V - Pi V) = {fmt(normal)} is not 0: Pi V = {fmt(PV)} is not the D-orthogonal "
            f"projection of V = {fmt(V)} (Phi = {fmt(Phi)}, d = {fmt(d)})"
        )
    # Pi V lies in the span of Phi: its own least-squares residual in the plain norm is 0
    coef = scipy.linalg.lstsq(Phi, PV)[0]
    if _sup(Phi @ coef - PV) > 1e-8 * (1.0 + _sup(PV)) * S:
        raise TheoremViolation(
            f"Pi V = {fmt(PV)} is not in the span of Phi = {fmt(Phi)}"
        )
    if _sup(project(PV) - PV) > 1e-8 * (1.0 + _sup(V)) * S:
        raise TheoremViolation(
            f"Pi is not idempotent: Pi Pi V = {fmt(project(PV))}, Pi V = {fmt(PV)}"
        )
    lin = project(a * V + W) - (a * PV + PW)
    if _sup(lin) > 1e-8 * (1.0 + abs(a) * _sup(V) + _sup(W)) * S:
        raise TheoremViolation(
            f"Pi is not linear: Pi(a V + W) - (a Pi V + Pi W) = {fmt(lin)} (a = {a!r})"
        )
    n2 = math.fsum(d * V**2)
    parts = math.fsum(d * PV**2) + math.fsum(d * (V - PV) ** 2)
    if not math.isclose(n2, parts, rel_tol=1e-8, abs_tol=1e-300):
        raise TheoremViolation(
            f"||V||_D^2 = {n2!r}, but ||Pi V||_D^2 + ||V - Pi V||_D^2 = {parts!r}"
        )


@st.composite
def _polynomial_problem(draw: Any) -> dict[str, Any]:
    rng = np.random.default_rng(draw(seeds))
    d = draw(st.integers(1, 3))
    return {
        "s": rng.uniform(-1, 1, size=(draw(st.integers(1, 5)), d)),
        "degree": draw(st.integers(0, 4)),
    }


@theorem(
    id="polynomial-features",
    title="Polynomial features are every monomial of degree at most k, once, the constant first",
    statement=r"""
For states $s \in \mathbb R^d$ and a degree $k \ge 0$, `polynomial_features` has one column
for each exponent vector $c \in \mathbb N^d$ with $\sum_i c_i \le k$, the monomial
$\prod_i s_i^{c_i}$: $\binom{d + k}{k}$ columns, no monomial twice and none missing, the
constant $c = 0$ first. The check evaluates the monomials it enumerates itself and matches
them with the columns.
""",
    source="Sutton & Barto (2018), section 9.5.1, equation (9.17)",
    uses=("polynomial_features",),
    strategy=_polynomial_problem(),
    chapter="linear-fa",
)
def check_polynomial_features(ex: dict[str, Any], impl: Any) -> None:
    x, k = ex["s"], ex["degree"]
    n, d = x.shape
    count = math.comb(d + k, k)
    got = matrix(call(impl, "polynomial_features", x.copy(), k), (n, count),
                 f"polynomial_features(s, {k})")  # fmt: skip
    exponents = [c for c in itertools.product(range(k + 1), repeat=d) if sum(c) <= k]
    # evaluated at a generic point too, where distinct monomials differ
    probe = np.vstack(
        [x, np.linspace(0.3, 0.9, d)[None, :] ** np.arange(1, d + 1)[None, :]]
    )
    cols = matrix(call(impl, "polynomial_features", probe, k), (n + 1, count),
                  f"polynomial_features(s, {k})")  # fmt: skip
    if not np.allclose(got[:, 0], 1.0, rtol=0, atol=1e-15):
        raise TheoremViolation(
            f"the first column of polynomial_features(s, {k}) is {fmt(got[:, 0])}, not 1"
        )
    unmatched = list(range(count))
    for c in exponents:
        want = np.prod(probe ** np.array(c)[None, :], axis=1)
        hit = [
            j
            for j in unmatched
            if np.allclose(cols[:, j], want, rtol=1e-12, atol=1e-15)
        ]
        if not hit:
            raise TheoremViolation(
                f"polynomial_features(s, {k}) has no column for the monomial with exponents {c} "
                f"(d = {d}): expected {fmt(want)} at s = {fmt(probe)}"
            )
        unmatched.remove(hit[0])


# ---------------------------------------------------------------------------- discretization by sampling
def _grid(low: np.ndarray, high: np.ndarray, res: np.ndarray) -> np.ndarray:
    """The grid's vertices in C order (the last dimension fastest), written out in the check."""
    axes = [np.linspace(low[i], high[i], int(res[i])) for i in range(low.size)]
    return np.array(list(itertools.product(*axes)), dtype=float).reshape(-1, low.size)


@st.composite
def _sampling_problem(draw: Any) -> dict[str, Any]:
    rng = np.random.default_rng(draw(seeds))
    d = draw(st.integers(1, 2))
    A = draw(st.integers(1, 3))
    m = draw(st.integers(1, 5))
    low = rng.uniform(-2, 1, size=d)
    high = low + rng.uniform(0.5, 3, size=d)
    res = rng.integers(2, 5, size=d)
    # Sample j of action a moves x to c[a, j] x + b[a, j]; the pairs are drawn from a few
    # candidates, so that several samples land on the same state (multiplicities k / m).
    pick = rng.integers(0, draw(st.integers(1, 3)), size=(A, m))
    c, b = rng.uniform(-1.2, 1.2, size=(A, 3)), rng.uniform(-1, 1, size=(A, 3, d))
    return {
        "low": low,
        "high": high,
        "resolution": int(res[0]) if draw(st.booleans()) else res,
        "n_actions": A,
        "n_samples": m,
        "gamma": draw(st.floats(0.0, 0.95)),
        "c": np.take_along_axis(c, pick, axis=1),
        "b": np.take_along_axis(b, pick[:, :, None], axis=1),
        "noise": draw(st.sampled_from([0.0, 0.0, 0.3])),
        "w": rng.normal(size=(A, d)),
        "r0": rng.normal(size=A),
        # terminal(s) = s_0 > threshold; None: no terminal state
        "threshold": draw(st.sampled_from([None, 0.0, 0.5])),
        "seed": int(rng.integers(2**31)),
    }


@theorem(
    id="discretize-by-sampling-frequencies",
    title="Discretization by sampling estimates P_sa by the frequencies of the nearest vertices",
    statement=r"""
Let a simulator draw $m$ next states $s'_1, \dots, s'_m$ from each vertex $x$ of a grid and
action $a$. The discretized MDP has $P_{xa}(x_j) = \frac1m \#\{i : \mathrm{nv}(s'_i) = x_j\}$,
with $\mathrm{nv}(s)$ the vertex nearest to $s$ clipped onto the box, and $R(x, a)$ the reward
of the vertex: each row is a probability vector whose entries are multiples of $1/m$, and a
state that $k$ of the $m$ samples reach has mass $k/m$ (mass 1 for a deterministic
simulator). With a terminal set, samples in it (and all samples from a terminal vertex) go
to one extra absorbing state of reward 0, which is also the reward of a terminal vertex. The
oracle finds the nearest vertex by brute force over all vertices and counts the samples the
simulator returned.
""",
    source=f"{NOTES}, sections 4.1 (discretization) and 4.2 (a simulator, P_sa estimated by "
    "frequencies); Kushner and Dupuis (2001) (Markov chain approximation)",
    uses=("discretize_by_sampling",),
    strategy=_sampling_problem(),
    chapter="continuous-state",
)
def check_discretize_by_sampling(ex: dict[str, Any], impl: Any) -> None:
    low, high, A, m = ex["low"], ex["high"], ex["n_actions"], ex["n_samples"]
    d = low.size
    res = np.broadcast_to(np.asarray(ex["resolution"]), (d,))
    X = _grid(low, high, res)
    N = X.shape[0]
    thr, noise = ex["threshold"], ex["noise"]
    has_end = thr is not None
    seen: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def sample_next(
        Xs: np.ndarray, a: int, k: int, rng: np.random.Generator
    ) -> np.ndarray:
        Xs = np.asarray(Xs, dtype=float)
        Y = ex["c"][a][None, :k, None] * Xs[:, None, :] + ex["b"][a][None, :k]
        if noise:
            Y = Y + noise * rng.normal(size=Y.shape)
        seen[int(a)] = (Xs.copy(), Y.copy())  # the samples the oracle counts
        return Y

    def reward(Xs: np.ndarray, a: int) -> np.ndarray:
        return np.asarray(Xs, dtype=float) @ ex["w"][a] + ex["r0"][a]

    def terminal(Xs: np.ndarray) -> np.ndarray:
        return np.asarray(Xs, dtype=float)[:, 0] > thr

    mdp = call(
        impl,
        "discretize_by_sampling",
        sample_next,
        reward,
        low.copy(),
        high.copy(),
        ex["resolution"],
        A,
        ex["gamma"],
        m,
        np.random.default_rng(ex["seed"]),
        terminal if has_end else None,
    )
    S = N + has_end
    if mdp.n_states != S or mdp.n_actions != A:
        raise TheoremViolation(
            f"the discretized MDP has {mdp.n_states} states and {mdp.n_actions} actions, expected "
            f"{S} ({N} vertices{' and the terminal' if has_end else ''}) and {A}"
        )
    P = np.asarray(mdp.dense_P(), dtype=float)
    R = np.asarray(mdp.R, dtype=float)
    end = terminal(X) if has_end else np.zeros(N, dtype=bool)
    for a in range(A):
        if a not in seen:
            raise TheoremViolation(f"the simulator was never called for action {a}")
        Xs, Y = seen[a]
        # the vertex each call row stands for, and each sample's nearest vertex, by brute force
        row = np.argmin(((Xs[:, None, :] - X[None]) ** 2).sum(axis=2), axis=1)
        clipped = np.clip(Y.reshape(-1, d), low, high)
        near = np.argmin(((clipped[:, None, :] - X[None]) ** 2).sum(axis=2), axis=1)
        near = near.reshape(Y.shape[:2])
        if has_end:
            near = np.where(
                terminal(Y.reshape(-1, d)).reshape(Y.shape[:2]) | end[row, None],
                N,
                near,
            )
        if Xs.shape[0] != N or sorted(row.tolist()) != list(range(N)):
            raise TheoremViolation(
                f"the simulator was called for action {a} at {Xs.shape[0]} states, not at the {N} vertices"
            )
        expected = np.zeros((N, S))
        for q in range(N):
            np.add.at(expected[row[q]], near[q], 1.0 / m)
        # Rounding: a sum of at most m <= 5 terms 1/m errs by at most 5 u.
        got = P[:N, a]
        if _sup(got - expected) > 1e-12:
            x = int(np.argmax(np.abs(got - expected).max(axis=1)))
            raise TheoremViolation(
                f"P(x, {a}, .) at the vertex x = {fmt(X[x])} is {fmt(got[x])}, but its {m} samples "
                f"{fmt(Y[np.flatnonzero(row == x)[0]])} have nearest vertices giving {fmt(expected[x])} "
                f"(grid {fmt(low)}..{fmt(high)}, resolution {fmt(res)})"
            )
        r_star = np.where(end, 0.0, reward(X, a))
        if _sup(R[:N, a] - r_star) > 1e-12 * (1.0 + _sup(r_star)):
            raise TheoremViolation(
                f"R(., {a}) = {fmt(R[:N, a])}, but reward(X, {a}) (0 at terminal vertices) is {fmt(r_star)}"
            )
    if has_end:
        sink = np.zeros(S)
        sink[N] = 1.0
        if _sup(P[N] - sink[None]) > 1e-12 or _sup(R[N]) > 0:
            raise TheoremViolation(
                f"the terminal state must absorb with reward 0, but P(end, a, .) = {fmt(P[N])}, "
                f"R(end, .) = {fmt(R[N])}"
            )
    scaled = P * m
    if _sup(scaled - np.rint(scaled)) > 1e-9 or _sup(P.sum(axis=2) - 1.0) > 1e-12:
        raise TheoremViolation(
            f"the rows of P are not probability vectors of multiples of 1/{m}: {fmt(P)}"
        )


# ---------------------------------------------------------------------------- discretization cost
def _to_one_point(low: np.ndarray, high: np.ndarray, u: np.ndarray) -> Any:
    """Dynamics that move every vertex, under action a, to the one point low + (high - low)
    u[a]: strictly inside a cell when u avoids the grid lines (generic draws in (0, 1)), so
    multilinear interpolation spreads it over 2^d vertices."""

    def dynamics(X: np.ndarray, a: int) -> np.ndarray:
        return np.broadcast_to(low + (high - low) * u[a], np.shape(X)).copy()

    return dynamics


@st.composite
def _cost_problem(draw: Any) -> dict[str, Any]:
    rng = np.random.default_rng(draw(seeds))
    d = draw(st.integers(1, 3))
    return {
        "resolution": draw(st.integers(2, 5 if d < 3 else 4)),
        "dim": d,
        "n_actions": draw(st.integers(1, 3)),
        "successors": draw(st.integers(1, 9)),
        # successors strictly inside the box: in general position, so all 2^d weights are > 0
        "u": rng.uniform(0.02, 0.98, size=(3, d)),
        "w": rng.normal(size=(3, d)),
    }


@theorem(
    id="discretization-cost",
    title="The discretized MDP has k^d states and S A 2^d transition entries",
    statement=r"""
A grid with $k$ vertices in each of $d$ dimensions has $S = k^d$ states; with $A$ actions and
$q$ successors per $(s, a)$ ($q = 2^d$ for multilinear interpolation) the transition model has
$\mathrm{nnz} = S A q$ nonzeros, a dense $(S, A, S)$ float64 array takes $8 S^2 A$ bytes and a
CSR matrix with float64 data and int32 indices takes $12\,\mathrm{nnz} + 4(SA + 1)$ bytes. The
check compares these closed forms, and the size of the sparse model that
`discretize_by_interpolation` builds for successors in general position inside the box
(shape $(SA, S)$, $S A 2^d$ stored entries, the bytes of its arrays), and its rewards.
""",
    source=f"{NOTES}, section 4.1 (the curse of dimensionality); Bellman (1957); the CSR format "
    "(scipy.sparse.csr_array: data, indices and indptr arrays)",
    uses=("discretization_cost", "discretize_by_interpolation"),
    strategy=_cost_problem(),
    chapter="continuous-state",
)
def check_discretization_cost(ex: dict[str, Any], impl: Any) -> None:
    k, d, A, q = ex["resolution"], ex["dim"], ex["n_actions"], ex["successors"]
    S = k**d
    for succ, nnz in ((None, S * A * 2**d), (q, S * A * q)):
        want = {
            "states": S,
            "nonzeros": nnz,
            "dense_bytes": 8 * S * A * S,
            "sparse_bytes": 12 * nnz + 4 * (S * A + 1),
        }
        args = (k, d, A) if succ is None else (k, d, A, succ)
        got = call(impl, "discretization_cost", *args)
        try:
            bad = {key: got[key] for key in want if got[key] != want[key]}
        except (TypeError, KeyError, IndexError) as exc:
            raise TheoremViolation(
                f"discretization_cost{args} returned {got!r}, not a dict with keys {sorted(want)}"
            ) from exc
        if bad:
            raise TheoremViolation(
                f"discretization_cost{args} gives {bad}, but k^d = {S} states with {A} actions and "
                f"{2**d if succ is None else succ} successors need {want}"
            )
    low, high = -np.ones(d), np.ones(d)
    u, w = ex["u"], ex["w"]

    dynamics = _to_one_point(low, high, u)

    def reward(X: np.ndarray, a: int) -> np.ndarray:
        return np.asarray(X, dtype=float) @ w[a]

    mdp = call(
        impl, "discretize_by_interpolation", dynamics, reward, low, high, k, A, 0.9
    )
    P = mdp.P_matrix
    stored = int(P.nnz) if hasattr(P, "nnz") else int(np.count_nonzero(P))
    nonzero = int(np.count_nonzero(np.asarray(mdp.dense_P())))
    cost = call(impl, "discretization_cost", k, d, A)
    if (
        tuple(P.shape) != (cost["states"] * A, cost["states"])
        or nonzero != cost["nonzeros"]
    ):
        raise TheoremViolation(
            f"discretize_by_interpolation on {k}^{d} vertices with {A} actions built a model of shape "
            f"{tuple(P.shape)} with {nonzero} nonzero probabilities, but discretization_cost says "
            f"{cost['states']} states and {cost['nonzeros']} nonzeros"
        )
    if hasattr(
        P, "indices"
    ):  # a sparse model: CSR with int32 indices, as the cost counts them
        if P.indices.dtype != np.int32 or P.indptr.dtype != np.int32:
            raise TheoremViolation(
                f"the CSR model of {cost['states'] * A} rows has {P.indices.dtype} indices and "
                f"{P.indptr.dtype} row offsets: below 2^31 entries they fit in int32, which the "
                "cost counts (4 bytes each)"
            )
        nbytes = P.data.nbytes + P.indices.nbytes + P.indptr.nbytes
        if stored != nonzero or nbytes != cost["sparse_bytes"]:
            raise TheoremViolation(
                f"the CSR model stores {stored} entries in {nbytes} bytes, but discretization_cost "
                f"says {cost['nonzeros']} nonzeros in {cost['sparse_bytes']} bytes"
            )
    X = _grid(low, high, np.full(d, k))
    R = np.asarray(mdp.R, dtype=float)
    r_star = np.stack([reward(X, a) for a in range(A)], axis=1)
    if R.shape != r_star.shape or _sup(R - r_star) > 1e-12 * (1.0 + _sup(r_star)):
        raise TheoremViolation(
            f"discretize_by_interpolation's rewards are {fmt(R)}, but reward(X, a) = {fmt(r_star)}"
        )


@st.composite
def _sink_problem(draw: Any) -> dict[str, Any]:
    ex = draw(_cost_problem())
    rng = np.random.default_rng(draw(seeds))
    ex["cut"] = float(rng.uniform(-1.0, 1.0))  # x_0 >= cut is terminal
    ex["successor_terminal"] = draw(st.booleans())
    return ex


@theorem(
    id="discretization-terminal-sink",
    title="With a terminal test the discretized MDP gets one absorbing sink of reward 0",
    statement=r"""
With a terminal test, `discretize_by_interpolation` adds one state $N$ after the $N$ grid
vertices: a terminal vertex moves to it with probability 1 and reward 0 under every action,
a vertex whose successor is terminal moves to it with probability 1 and its reward, every
other vertex keeps its interpolation weights (which the check computes itself), and each of
the sink's $A$ rows puts probability 1 on the sink with reward 0: a proper absorbing state,
so the discretized MDP's values are those of an episodic problem.
""",
    source=f"{NOTES}, sections 4.1 and 4.2; Sutton & Barto (2018), section 3.4 (absorbing states)",
    uses=("discretize_by_interpolation",),
    strategy=_sink_problem(),
    chapter="continuous-state",
)
def check_discretization_terminal_sink(ex: dict[str, Any], impl: Any) -> None:
    k, d, A, u, w, cut = (
        ex["resolution"],
        ex["dim"],
        ex["n_actions"],
        ex["u"],
        ex["w"],
        ex["cut"],
    )
    low, high = -np.ones(d), np.ones(d)
    X = _grid(low, high, np.full(d, k))
    N = X.shape[0]
    successor_terminal = ex["successor_terminal"]

    dynamics = _to_one_point(low, high, u)

    def reward(Y: np.ndarray, a: int) -> np.ndarray:
        return np.asarray(Y, dtype=float) @ w[a] + 1.0

    def terminal(Y: np.ndarray) -> np.ndarray:
        Y = np.asarray(Y, dtype=float)
        is_vertex = np.array([np.any(np.all(np.isclose(X, y), axis=1)) for y in Y])
        # the vertices with x_0 >= cut, and (if so drawn) every successor point
        return (Y[:, 0] >= cut) & is_vertex | (successor_terminal & ~is_vertex)

    mdp = call(impl, "discretize_by_interpolation", dynamics, reward, low, high, k, A, 0.9,
               terminal=terminal)  # fmt: skip
    P = np.asarray(mdp.dense_P(), dtype=float)
    R = np.asarray(mdp.R, dtype=float)
    if P.shape != (N + 1, A, N + 1) or R.shape != (N + 1, A):
        raise TheoremViolation(
            f"with a terminal test the model has P of shape {P.shape} and R of shape {R.shape}, "
            f"not {(N + 1, A, N + 1)} and {(N + 1, A)}: one sink state after the {N} vertices"
        )
    end = X[:, 0] >= cut
    sink = np.zeros(N + 1)
    sink[N] = 1.0
    for a in range(A):
        y = low + (high - low) * u[a]
        # the interpolation weights of y, written out: the cell's corners and their products
        h = (high - low) / (k - 1)
        c = np.minimum(np.floor((y - low) / h), k - 2)
        f = (y - low) / h - c
        weights = np.zeros(N + 1)
        for b in itertools.product((0, 1), repeat=d):
            corner = low + (c + np.array(b)) * h
            j = int(np.flatnonzero(np.all(np.isclose(X, corner), axis=1))[0])
            weights[j] += float(np.prod(np.where(np.array(b) == 1, f, 1.0 - f)))
        r_a = reward(X, a)
        for s in range(N + 1):
            absorbed = s == N or end[s]
            want_p = sink if absorbed or successor_terminal else weights
            want_r = 0.0 if absorbed else float(r_a[s])
            where = (
                "the sink"
                if s == N
                else ("terminal vertex" if end[s] else "vertex") + f" {s}"
            )
            if _sup(P[s, a] - want_p) > 1e-9 or abs(R[s, a] - want_r) > 1e-9 * (
                1.0 + abs(want_r)
            ):
                raise TheoremViolation(
                    f"{where} under action {a}: P = {fmt(P[s, a])} and R = {R[s, a]!r}, but it should "
                    f"be P = {fmt(want_p)}, R = {want_r!r} (sink = state {N}; successors terminal: "
                    f"{successor_terminal})"
                )


# ---------------------------------------------------------------------------- feature model
def _model_features(s: np.ndarray, a: np.ndarray, M: np.ndarray) -> np.ndarray:
    """phi(s, a) = tanh(M [s; a; 1]): bounded features, nonlinear in (s, a)."""
    return np.asarray(np.tanh(np.hstack([s, a, np.ones((s.shape[0], 1))]) @ M))


@st.composite
def _feature_model_data(draw: Any) -> dict[str, Any]:
    rng = np.random.default_rng(draw(seeds))
    d = draw(st.integers(1, 3))
    m = draw(st.integers(1, 2))
    p = draw(st.integers(1, 4))
    M = rng.normal(size=(d + m + 1, p))
    W = rng.uniform(-1, 1, size=(p, d))
    sigma = draw(st.sampled_from([0.0, 0.0, 0.1]))
    lengths = draw(st.lists(st.integers(1, 8), min_size=1, max_size=3))
    scalar = m == 1 and draw(st.booleans())  # actions given as (T,) arrays
    states, actions = [], []
    for T in lengths:
        s = [rng.normal(size=d)]
        a = rng.normal(size=(T, m))
        for t in range(T):
            phi = _model_features(s[-1][None], a[t][None], M)[0]
            s.append(W.T @ phi + sigma * rng.normal(size=d))
        states.append(np.array(s))
        actions.append(a[:, 0] if scalar else a)
    # stored concatenated (plain arrays paste back into Python); the check splits them
    return {
        "M": M,
        "W": W,
        "sigma": sigma,
        "lengths": lengths,
        "states": np.concatenate(states),
        "actions": np.concatenate(actions),
    }


@theorem(
    id="feature-model-least-squares",
    title="Model learning with features: the transitions of the trajectories, and least squares on them",
    statement=r"""
Trajectories $s^{(i)}_0, a^{(i)}_0, s^{(i)}_1, \dots, s^{(i)}_{T_i}$ stack into the $n = \sum_i T_i$
transitions $(s^{(i)}_t, a^{(i)}_t, s^{(i)}_{t+1})$, $t = 0..T_i - 1$, in order (no pair crosses
from one trajectory into the next; scalar actions become one column). For features
$\phi(s, a) \in \mathbb R^p$ with design matrix $X$ (row $t$ is $\phi(s_t, a_t)^\top$) and targets
$Y$ (row $t$ is $s_{t+1}^\top$), $\hat W = \arg\min_W \sum_t \|s_{t+1} - W^\top\phi(s_t, a_t)\|^2$
satisfies the normal equations $X^\top (Y - X\hat W) = 0$; when $X$ has full column rank it is
unique, $\hat W = (X^\top X)^{-1} X^\top Y$ (the oracle is `scipy.linalg.lstsq`), and on
noise-free data $s_{t+1} = W^\top \phi(s_t, a_t)$ it is $W$ itself.
""",
    source=f"{NOTES}, section 4.2.1 (model learning from m trials; other features of the state "
    "and action); Seber and Lee (2003), Linear Regression Analysis, section 3.1",
    uses=("transitions_from_trajectories", "fit_feature_model"),
    strategy=_feature_model_data(),
    chapter="continuous-state",
)
def check_feature_model(ex: dict[str, Any], impl: Any) -> None:
    M, W, lengths = ex["M"], ex["W"], ex["lengths"]
    ends = np.cumsum(lengths)
    states = np.split(ex["states"], (ends + np.arange(1, len(lengths) + 1))[:-1])
    actions = np.split(ex["actions"], ends[:-1])
    d, p = W.shape[1], W.shape[0]
    acts = [a[:, None] if a.ndim == 1 else a for a in actions]
    s_t = np.concatenate([s[:-1] for s in states])
    a_t = np.concatenate(acts)
    s_tp1 = np.concatenate([s[1:] for s in states])
    n, m = a_t.shape
    out = call(
        impl,
        "transitions_from_trajectories",
        [s.copy() for s in states],
        [a.copy() for a in actions],
    )
    try:
        got = tuple(out)
        if len(got) != 3:
            raise ValueError
    except (TypeError, ValueError) as exc:
        raise TheoremViolation(
            f"transitions_from_trajectories returned {out!r}, not (s_t, a_t, s_tp1)"
        ) from exc
    for what, arr, want in (
        ("s_t", got[0], s_t),
        ("a_t", got[1], a_t),
        ("s_tp1", got[2], s_tp1),
    ):
        arr = matrix(arr, want.shape, what)
        if not np.array_equal(arr, want):
            t = int(np.flatnonzero(np.any(arr != want, axis=1))[0])
            raise TheoremViolation(
                f"transitions_from_trajectories' {what} has row {t} = {fmt(arr[t])}, but the "
                f"consecutive pairs of the trajectories (lengths {[len(a) for a in actions]}) give "
                f"{fmt(want[t])}"
            )
    X = _model_features(s_t, a_t, M)
    W_hat = matrix(
        call(impl, "fit_feature_model", X.copy(), s_tp1.copy()), (p, d), "W_hat"
    )
    # Rounding: a backward-stable least-squares solve is exact for X + E, ||E|| <= c n p u ||X||
    # (Higham 2002, chapter 20), so X^T (Y - X W_hat) is at most about 2 c n p u ||X||
    # (||X|| ||W_hat|| + ||Y||); with c = 10, n <= 24, p <= 4 that is below 5e-13 of the
    # scale, and the tolerance 1e-10 of it leaves room for a normal-equations solver.
    nx, ny = _norm(X), _norm(s_tp1)
    scale = nx * (nx * _norm(W_hat) + ny) + 1e-300
    normal = X.T @ (s_tp1 - X @ W_hat)
    if _norm(normal) > 1e-10 * scale:
        raise TheoremViolation(
            f"W_hat = {fmt(W_hat)} violates the normal equations: X^T (Y - X W_hat) = {fmt(normal)} "
            f"(X = {fmt(X)})"
        )
    sv = np.linalg.svd(X, compute_uv=False)
    cond = float(sv[0] / sv[-1]) if n >= p and sv[-1] > 0 else math.inf
    if cond < 1e6:
        # unique least-squares solution: perturbation theory gives a relative error at most
        # cond(X)^2 (times u and the residual), so 1e-9 cond^2 is generous and still tight
        W_star = scipy.linalg.lstsq(X, s_tp1)[0]
        tol = 1e-12 * cond**2 * (1.0 + _sup(W_star))
        if _sup(W_hat - W_star) > tol:
            raise TheoremViolation(
                f"X has full column rank (cond {cond:.3g}), so the least-squares W is unique: "
                f"{fmt(W_star)}, but fit_feature_model gives {fmt(W_hat)}"
            )
        if ex["sigma"] == 0 and _sup(W_hat - W) > tol + 1e-12 * cond * (1.0 + _sup(W)):
            raise TheoremViolation(
                f"on noise-free data s' = W^T phi(s, a) with W = {fmt(W)}, fit_feature_model gives "
                f"{fmt(W_hat)}"
            )


# ---------------------------------------------------------------------------- sampling the model
@st.composite
def _sampling_model(draw: Any) -> dict[str, Any]:
    rng = np.random.default_rng(draw(seeds))
    d = draw(st.integers(1, 3))
    m = draw(st.integers(1, 2))
    n = draw(st.integers(1, 4))
    L = rng.normal(size=(d, d)) * draw(st.sampled_from([0.3, 1.0, 2.0]))
    return {
        "A": rng.uniform(-1, 1, size=(d, d)),
        "B": rng.uniform(-1, 1, size=(d, m)),
        "Sigma": L @ L.T + draw(st.sampled_from([0.05, 1.0])) * np.eye(d),
        "s": rng.normal(size=(n, d)) * 2,
        "a": rng.normal(size=(n, m)) * 2,
        "k": draw(st.integers(200, 800)),
        "seed": int(rng.integers(2**31)),
    }


#: Per-tail significance of the moment tests of ``sample-linear-model-moments``.
MOMENT_SIGNIFICANCE = 1e-8


@theorem(
    id="sample-linear-model-moments",
    title="Sampling the learned model: s' ~ N(A s + B a, Sigma)",
    statement=r"""
The stochastic model $s' = A s + B a + \varepsilon$, $\varepsilon \sim \mathcal N(0, \Sigma)$,
sampled $k$ times at each of $n$ pairs $(s_i, a_i)$: with $\Sigma = LL^\top$ and the whitened
deviations $z = L^{-1}(s' - A s_i - B a_i) \sim \mathcal N(0, I_d)$, independent over draws,
the means satisfy $k \sum_i \|\bar z_i\|^2 \sim \chi^2_{nd}$ and, for every unit vector $u$,
$\sum (u^\top z)^2 \sim \chi^2_{nk}$. The check tests the mean and the directions $e_j$ and
$(e_i \pm e_j)/\sqrt 2$ (the variances and correlations of $\Sigma$), each tail at
significance $10^{-8}$, with a fixed seed: a correct sampler fails with probability below
$2 \cdot 10^{-7}$. Scalar actions are given as an array of shape $(n,)$.
""",
    source=f"{NOTES}, section 4.2.1 (the stochastic model s_(t+1) = A s_t + B a_t + eps_t); "
    "Anderson (2003), An Introduction to Multivariate Statistical Analysis, section 3.3",
    uses=("sample_linear_model",),
    strategy=_sampling_model(),
    chapter="continuous-state",
)
def check_sample_linear_model(ex: dict[str, Any], impl: Any) -> None:
    A, B, Sigma, s, a, k = ex["A"], ex["B"], ex["Sigma"], ex["s"], ex["a"], ex["k"]
    n, d = s.shape
    out = call(
        impl,
        "sample_linear_model",
        A.copy(),
        B.copy(),
        Sigma.copy(),
        s.copy(),
        a[:, 0].copy()
        if a.shape[1] == 1
        else a.copy(),  # scalar actions as an (n,) array
        k,
        np.random.default_rng(ex["seed"]),
    )
    Y = array(out, (n, k, d), "sample_linear_model(...)")
    mean = s @ A.T + a @ B.T
    L = np.linalg.cholesky(Sigma)
    Z = scipy.linalg.solve_triangular(
        L, (Y - mean[:, None, :]).reshape(-1, d).T, lower=True
    ).T
    # Error budget: at most 1 + 9 statistics (d <= 3), each rejected at 1e-8 per tail, so a
    # correct sampler fails an example with probability at most 2e-7 (union bound) <= 1e-6.
    zbar = Z.reshape(n, k, d).mean(axis=1)
    t_mean = k * float(np.sum(zbar**2))
    p_mean = float(stats.chi2.sf(t_mean, n * d))
    if p_mean < MOMENT_SIGNIFICANCE:
        raise TheoremViolation(
            f"the sample means {fmt(Y.mean(axis=1))} are too far from A s + B a = {fmt(mean)}: "
            f"k sum ||L^-1 (mean - A s - B a)||^2 = {t_mean:.4g} (p = {p_mean:.2g} for chi^2({n * d}))"
        )
    eye = np.eye(d)
    dirs = [eye[j] for j in range(d)]
    for i, j in itertools.combinations(range(d), 2):
        dirs += [(eye[i] + eye[j]) / math.sqrt(2), (eye[i] - eye[j]) / math.sqrt(2)]
    dof = n * k
    for u in dirs:
        t = float(np.sum((Z @ u) ** 2))
        lo, hi = float(stats.chi2.cdf(t, dof)), float(stats.chi2.sf(t, dof))
        if min(lo, hi) < MOMENT_SIGNIFICANCE:
            emp = np.cov((Y - mean[:, None, :]).reshape(-1, d).T, bias=True).reshape(
                d, d
            )
            raise TheoremViolation(
                f"the noise of the samples has the wrong covariance: along the whitened direction "
                f"{fmt(u)} the sum of squares is {t:.5g}, implausible for chi^2({dof}) (tails {lo:.2g}, "
                f"{hi:.2g}); empirical covariance {fmt(emp)}, Sigma = {fmt(Sigma)}"
            )


# ---------------------------------------------------------------------------- RBF features
@st.composite
def _rbf_problem(draw: Any) -> dict[str, Any]:
    rng = np.random.default_rng(draw(seeds))
    d = draw(st.integers(1, 3))
    n_c = draw(st.integers(1, 6))
    centers = rng.uniform(-2, 2, size=(n_c, d))
    n = draw(st.integers(1, 8))
    states = np.vstack(
        [rng.uniform(-2, 2, size=(n, d)), centers[: draw(st.integers(0, n_c))]]
    )
    width = rng.uniform(0.3, 3, size=d)
    return {
        "states": states,
        "centers": centers,
        "width": float(width[0]) if draw(st.booleans()) else width,
    }


@theorem(
    id="rbf-features",
    title="Radial basis features are Gaussians of the scaled distance to the centers",
    statement=r"""
The radial basis feature of center $c_j$ and widths $\sigma \in \mathbb R^d_{>0}$ (one per
dimension, or one for all) is
$\phi_j(s) = \exp\big(-\tfrac12 \sum_l (s_l - c_{jl})^2 / \sigma_l^2\big)$: it lies in $(0, 1]$,
is 1 exactly at $s = c_j$, decreases with the scaled distance, and is symmetric,
$\phi_{c}(s) = \phi_{s}(c)$. The oracle is `scipy.spatial.distance.cdist` (squared Euclidean)
on the coordinates divided by $\sigma$.
""",
    source="Sutton & Barto (2018), section 9.5.5, equation (9.18) (radial basis functions)",
    uses=("rbf_features",),
    strategy=_rbf_problem(),
    chapter="linear-fa",
)
def check_rbf_features(ex: dict[str, Any], impl: Any) -> None:
    S, C, width = ex["states"], ex["centers"], ex["width"]
    n, m = S.shape[0], C.shape[0]
    sig = np.broadcast_to(np.asarray(width, dtype=float), (S.shape[1],))
    D = distance.cdist(S / sig, C / sig, "sqeuclidean")
    want = np.exp(-0.5 * D)
    phi = matrix(
        call(impl, "rbf_features", S.copy(), C.copy(), width), (n, m), "rbf_features"
    )
    # Rounding: D errs by a few u (1 + D) (the scaled coordinates), so exp(-D/2) by a
    # relative (1 + D) few u; 1e-12 (1 + D) is some 50 times that.
    err = np.abs(phi - want) / np.maximum(want, 1e-300)
    if np.any(err > 1e-12 * (1.0 + D)) or np.any(phi <= 0) or np.any(phi > 1):
        i, j = np.unravel_index(int(np.argmax(err)), err.shape)
        raise TheoremViolation(
            f"rbf_features(s = {fmt(S[i])}, c = {fmt(C[j])}, sigma = {fmt(sig)}) = {phi[i, j]!r}, but "
            f"exp(-||(s - c)/sigma||^2 / 2) = {want[i, j]!r} (all values must lie in (0, 1])"
        )
    at_center = np.isclose(D, 0.0, atol=0.0)
    if np.any(phi[at_center] != 1.0) and _sup(phi[at_center] - 1.0) > 1e-15:
        raise TheoremViolation(
            f"rbf_features is not 1 at its centers: {fmt(phi[at_center])}"
        )
    back = matrix(
        call(impl, "rbf_features", C.copy(), S.copy(), width), (m, n), "rbf_features"
    )
    if _sup(back.T - phi) > 1e-12:
        raise TheoremViolation(
            f"rbf_features is not symmetric: phi_c(s) = {fmt(phi)}, but phi_s(c) = {fmt(back.T)}"
        )


# ---------------------------------------------------------------------------- gradient Monte Carlo
@st.composite
def _gmc_problem(draw: Any) -> dict[str, Any]:
    rng = np.random.default_rng(draw(seeds))
    T = draw(st.integers(1, 20))
    p = draw(st.integers(1, 4))
    phi = rng.normal(size=(T, p))
    # alpha ||phi||^2 < 2 keeps the steps stable (not needed for the identities)
    alpha = rng.uniform(0.01, 1.0, size=T) / (1.0 + np.sum(phi**2, axis=1))
    n_states = draw(st.integers(1, 5))
    return {
        "phi": phi,
        "returns": rng.normal(size=T) * 3,
        "alpha": alpha if draw(st.booleans()) else float(alpha.min()),
        "theta0": rng.normal(size=p) if draw(st.booleans()) else None,
        "visits": rng.integers(0, n_states, size=draw(st.integers(1, 20))),
        "n_states": n_states,
    }


@theorem(
    id="gradient-monte-carlo-sgd",
    title="Gradient Monte Carlo is SGD on the squared error of the return; one-hot, it averages returns",
    statement=r"""
Gradient Monte Carlo updates
$\theta_{t+1} = \theta_t + \alpha_t \big(G_t - \theta_t^\top\phi(s_t)\big)\phi(s_t)$, $t = 0..T-1$,
a stochastic-gradient step on $\tfrac12 (G_t - \theta^\top\phi(s_t))^2$, and returns
$\theta_0, \dots, \theta_T$ ($\theta_0 = 0$ unless given). With one-hot features of $N$ states and
the step $\alpha_t = 1/n_t(s_t)$, $n_t(s)$ the number of visits to $s$ up to and including
step $t$, each weight $\theta_t(s)$ of a visited state is the sample average of the returns
observed at $s$ so far (and an unvisited state keeps $\theta_0(s)$). The oracle replays each
step from the implementation's previous weights.
""",
    source='Sutton & Barto (2018), section 9.3, equation (9.7) and the box "Gradient Monte Carlo '
    'Algorithm for Estimating v_pi"; section 2.4 (incremental sample averages)',
    uses=("gradient_monte_carlo",),
    strategy=_gmc_problem(),
    chapter="linear-fa",
)
def check_gradient_monte_carlo(ex: dict[str, Any], impl: Any) -> None:
    F, G, alpha, theta0 = ex["phi"], ex["returns"], ex["alpha"], ex["theta0"]
    T, p = F.shape
    steps = np.broadcast_to(np.asarray(alpha, dtype=float), (T,))
    args = () if theta0 is None else (theta0.copy(),)
    out = call(impl, "gradient_monte_carlo", F.copy(), G.copy(), alpha, *args)
    thetas = matrix(out, (T + 1, p), "gradient_monte_carlo(...)")
    start = np.zeros(p) if theta0 is None else theta0
    for t in range(T + 1):
        prev = start if t == 0 else thetas[t - 1]
        th = (
            prev
            if t == 0
            else prev + steps[t - 1] * (G[t - 1] - prev @ F[t - 1]) * F[t - 1]
        )
        # one update's rounding: p-term dot product and an axpy, below 10 p u of this scale
        tol = (
            1e-12
            * (1.0 + _sup(G) + _sup(F) * float(np.abs(prev).sum()))
            * (1.0 + _sup(F))
        )
        if _sup(thetas[t] - th) > tol:
            raise TheoremViolation(
                f"gradient Monte Carlo's theta after {t} steps is {fmt(thetas[t])}, but the SGD step "
                f"on (G - theta^T phi)^2 / 2 from the previous {fmt(prev)} gives {fmt(th)} "
                f"(phi = {fmt(F[max(t - 1, 0)])}, G = {G[max(t - 1, 0)]!r}, alpha = {steps[max(t - 1, 0)]!r})"
            )
    visits, N = ex["visits"], ex["n_states"]
    one_hot = np.eye(N)[visits]
    counts = np.zeros(N)
    schedule = np.empty(visits.size)
    for t, s in enumerate(visits):
        counts[s] += 1
        schedule[t] = 1.0 / counts[s]
    G2 = G[np.arange(visits.size) % T] + np.arange(visits.size)  # returns, distinct
    init = np.arange(N, dtype=float) - 7.0
    avg = matrix(
        call(impl, "gradient_monte_carlo", one_hot, G2, schedule, init.copy()),
        (visits.size + 1, N),
        "gradient_monte_carlo(...)",
    )
    for t in range(visits.size + 1):
        want = init.copy()
        for s in range(N):
            seen = G2[:t][visits[:t] == s]
            if seen.size:
                want[s] = seen.mean()
        # the incremental mean of up to 20 returns errs by a few u per step
        if _sup(avg[t] - want) > 1e-12 * (1.0 + _sup(G2) + _sup(init)):
            raise TheoremViolation(
                f"with one-hot features and alpha = 1/n(s), theta after {t} steps is {fmt(avg[t])}, but "
                f"the sample averages of the returns per state are {fmt(want)} (visits "
                f"{fmt(visits[:t])}, returns {fmt(G2[:t])})"
            )
