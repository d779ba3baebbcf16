"""Theorems of continuous control and maximum-entropy RL: the score function's zero mean,
the squashed Gaussian's density, the KL of Gaussian policies, the deterministic policy
gradient on a discounted LQR, and the soft Bellman backup, soft policy improvement and the
alpha -> 0 limit of soft value iteration on tabular MDPs.

Every check raises TheoremViolation when its statement is false for ``impl``;
``tests/test_continuous_control_checks_can_fail.py`` shows each one catching a plausible
bug. The oracles are independent of the code under test: ``scipy.stats.norm``, Gauss-Hermite
quadrature (``numpy.polynomial.hermite_e``, exact for polynomial integrands),
``scipy.integrate.quad``, ``scipy.linalg.solve_discrete_lyapunov`` and ``solve_discrete_are``,
dense linear solves, and :mod:`theory.oracles` for V*. Each tolerance is derived next to it.
None of the checks is statistical.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import scipy.linalg
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from numpy.polynomial.hermite_e import hermegauss
from scipy import integrate, stats
from scipy.special import softmax as _softmax

from . import oracles
from ._judging import array as _array
from ._judging import call, fmt, stops_at_first_below
from ._judging import sup as _sup
from .registry import TheoremViolation, theorem
from .strategies import gammas, mdps, policies

NOTES = "CS229 notes, deep-dive on continuous control (DDPG, TD3, SAC)"
SILVER = "Silver et al. (2014), Deterministic policy gradient algorithms, Theorem 1"
HAARNOJA17 = (
    "Haarnoja et al. (2017), Reinforcement learning with deep energy-based policies"
)
HAARNOJA18 = (
    "Haarnoja et al. (2018), Soft actor-critic: off-policy maximum entropy deep reinforcement "
    "learning with a stochastic actor"
)
WILLIAMS = (
    "Williams (1992), Simple statistical gradient-following algorithms, section 6"
)

EPS = float(np.finfo(float).eps)
seeds = st.integers(0, 2**32 - 1)


def _norm(x: np.ndarray) -> float:
    return float(np.linalg.norm(x, 2))


def _gauss_hermite(d: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Nodes z (n^d, d) and weights w (n^d,) with sum_k w_k f(z_k) = E[f(Z)], Z ~ N(0, I_d),
    exactly for every polynomial f of degree <= 2n - 1 in each coordinate."""
    x, w = hermegauss(n)
    w = w / math.sqrt(2.0 * math.pi)
    grid = np.stack(np.meshgrid(*([x] * d), indexing="ij"), axis=-1).reshape(-1, d)
    weights = np.prod(
        np.stack(np.meshgrid(*([w] * d), indexing="ij"), axis=-1).reshape(-1, d), axis=1
    )
    return grid, weights


def _log_sech2(u: np.ndarray) -> np.ndarray:
    """log(1 - tanh(u)^2) = log(4) - 2 log(e^u + e^{-u}), finite for every finite u."""
    return np.asarray(np.log(4.0) - 2.0 * np.logaddexp(u, -u))


# ---------------------------------------------------------------------------- strategies
def _values(lo: float, hi: float) -> Any:
    return st.one_of(
        st.integers(int(lo), int(hi)).map(float),
        st.floats(lo, hi, allow_subnormal=False),
    )


log_stds = st.one_of(st.sampled_from([0.0, -3.0, 2.0]), st.floats(-3.0, 2.0))


@st.composite
def _gaussian_policies(draw: Any) -> dict[str, Any]:
    d = draw(st.integers(1, 3))
    S, A = draw(st.integers(1, 3)), draw(st.integers(1, 5))
    return {
        "mean": draw(hnp.arrays(np.float64, (d,), elements=_values(-5.0, 5.0))),
        "log_std": draw(hnp.arrays(np.float64, (d,), elements=log_stds)),
        # logits: ties, and values large enough that a naive exp overflows
        "theta": draw(hnp.arrays(np.float64, (S, A), elements=_values(-800.0, 800.0))),
    }


#: Pre-squash samples u: zero, tiny, and beyond 19, where tanh(u) rounds to +-1 in float64.
_corner_u = st.sampled_from(
    [0.0, 1e-300, -1e-300, 0.5, 19.5, -20.0, 40.0, -400.0, 1e4, -1e4]
)


@st.composite
def _squashed(draw: Any) -> dict[str, Any]:
    d = draw(st.integers(1, 3))
    n = draw(st.integers(1, 5))
    u = draw(
        hnp.arrays(
            np.float64, (n, d), elements=st.one_of(_corner_u, st.floats(-60.0, 60.0))
        )
    )
    # always some samples where the naive form is -inf
    big = np.array([[25.0] * d, [-400.0] * d])
    return {
        "u": np.vstack([u, big]),
        "mean": draw(hnp.arrays(np.float64, (d,), elements=_values(-3.0, 3.0))),
        "log_std": draw(
            hnp.arrays(
                np.float64,
                (d,),
                elements=st.one_of(st.sampled_from([0.0]), st.floats(-2.5, 1.0)),
            )
        ),
    }


@st.composite
def _gaussian_pairs(draw: Any) -> dict[str, Any]:
    d = draw(st.integers(1, 3))
    mp = draw(hnp.arrays(np.float64, (d,), elements=_values(-5.0, 5.0)))
    lp = draw(hnp.arrays(np.float64, (d,), elements=log_stds))
    same = draw(st.booleans())  # q = p half of the time, and q = p in some coordinates
    mq = (
        mp.copy()
        if same
        else draw(hnp.arrays(np.float64, (d,), elements=_values(-5.0, 5.0)))
    )
    lq = lp.copy() if same else draw(hnp.arrays(np.float64, (d,), elements=log_stds))
    return {"mean_p": mp, "log_std_p": lp, "mean_q": mq, "log_std_q": lq}


# ---------------------------------------------------------------------------- score functions
#: Gauss-Hermite nodes per coordinate: exact for the score's polynomials (degree <= 2 in z)
#: and for the log-densities (degree 2), with room to spare.
GH_NODES = 6
#: Step of the central differences in mean and log_std.
FD_STEP = 1e-4


def _fd_tolerance(z2: np.ndarray, magnitude: np.ndarray) -> np.ndarray:
    """Bound on |central difference - derivative| of a Gaussian log-density in mean or log_std.

    In mean_i the log-density is quadratic, so the central difference is exact up to rounding.
    In log_std_i = s it is -(x - mu)^2 e^{-2s} / 2 - s + c, whose third derivative is
    4 (x - mu)^2 e^{-2s} = 4 z^2 at s and at most 4 z^2 e^{2h} on [s - h, s + h]: the
    truncation error h^2 f''' / 6 is at most (2/3) h^2 z^2 e^{2h}. Rounding: each evaluation
    is a sum of a few dozen rounded terms of total size ``magnitude``, so errs by at most
    64 eps (1 + magnitude) (a generous count), and the difference quotient by that over h.
    """
    h = FD_STEP
    return np.asarray(
        (2.0 / 3.0) * h**2 * z2 * math.exp(2 * h)
        + 64 * EPS * (1.0 + magnitude) / h
        + 1e-12
    )


def _central_differences(
    impl: Any, name: str, x: np.ndarray, mean: np.ndarray, log_std: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Central differences of impl.name(x, mean, log_std) in each mean_i and log_std_i: (N, d) each."""
    N, d = x.shape
    h = FD_STEP
    out = []
    for which in ("mean", "log_std"):
        cols = []
        for i in range(d):
            e = np.zeros(d)
            e[i] = h
            args_up = (mean + e, log_std) if which == "mean" else (mean, log_std + e)
            args_dn = (mean - e, log_std) if which == "mean" else (mean, log_std - e)
            up = _array(
                call(impl, name, x.copy(), *[a.copy() for a in args_up]), (N,), name
            )
            dn = _array(
                call(impl, name, x.copy(), *[a.copy() for a in args_dn]), (N,), name
            )
            cols.append((up - dn) / (2 * h))
        out.append(np.stack(cols, axis=1))
    return out[0], out[1]


@theorem(
    id="score-function-mean-zero",
    title="The score function has mean zero (softmax, Gaussian and tanh-Gaussian policies)",
    statement=r"""
For every policy with a differentiable density, $\mathbb E_{a \sim \pi_\theta}[\nabla_\theta \log
\pi_\theta(a)] = \int \nabla_\theta \pi_\theta(a)\,da = \nabla_\theta \int \pi_\theta = 0$. Three cases:
the tabular softmax, $\sum_a \pi(a|s)\,\nabla_\theta \log\pi(a|s) = 0$ exactly (the row $s$ of
the score is $e_a - \pi(\cdot|s)$); the diagonal Gaussian $\mathcal N(\mu, \operatorname{diag}\sigma^2)$,
whose scores $\partial_{\mu_i}\log\pi = z_i/\sigma_i$ and $\partial_{\log\sigma_i}\log\pi = z_i^2 - 1$,
$z = (a - \mu)/\sigma$, have mean zero (and are the derivatives of its log-density); and the
squashed Gaussian $a = \tanh(u)$, $u \sim \mathcal N(\mu, \operatorname{diag}\sigma^2)$, whose
log-density differs from the Gaussian's by a term free of $\theta = (\mu, \log\sigma)$, so its
score at fixed $a$ is the Gaussian score of $u = \operatorname{atanh}(a)$, again of mean zero.
""",
    source=f"{NOTES}; {WILLIAMS}; Sutton & Barto (2018), section 13.4 (baselines) and exercise 13.3; "
    f"{HAARNOJA18}, Appendix C",
    uses=(
        "softmax_score",
        "gaussian_log_prob",
        "gaussian_score",
        "tanh_gaussian_log_prob",
    ),
    strategy=_gaussian_policies(),
    chapter="continuous-control",
)
def check_score_function_mean_zero(ex: dict[str, Any], impl: Any) -> None:
    theta, mean, log_std = ex["theta"], ex["mean"], ex["log_std"]
    # The softmax: an exact sum over the actions. Each score entry lies in [-1, 1] and the
    # probabilities sum to 1, so the sum's rounding error is below A eps: 1e-12 is generous.
    S, A = theta.shape
    for s in range(S):
        pi = _softmax(theta[s])
        mean_score = np.zeros((S, A))
        for a in range(A):
            mean_score += pi[a] * _array(
                call(impl, "softmax_score", theta.copy(), s, a),
                (S, A),
                f"softmax_score(theta, {s}, {a})",
            )
        if _sup(mean_score) > 1e-12:
            raise TheoremViolation(
                f"sum_a pi(a|{s}) softmax_score(theta, {s}, a) = {fmt(mean_score)}, not 0 "
                f"(theta = {fmt(theta)})"
            )
    # The Gaussian: Gauss-Hermite nodes x = mean + sigma z, weights of N(0, I).
    d = mean.size
    z, w = _gauss_hermite(d, GH_NODES)
    std = np.exp(log_std)
    x = mean + std * z
    N = x.shape[0]
    want = stats.norm.logpdf(x, mean, std).sum(axis=1)
    magnitude = np.sum(0.5 * z**2 + np.abs(log_std) + 1.0, axis=1)
    lp = _array(
        call(impl, "gaussian_log_prob", x.copy(), mean.copy(), log_std.copy()),
        (N,),
        "gaussian_log_prob",
    )
    tol_lp = 64 * EPS * (1.0 + magnitude)
    bad = np.abs(lp - want) > tol_lp
    if np.any(bad):
        k = int(np.flatnonzero(bad)[0])
        raise TheoremViolation(
            f"gaussian_log_prob({fmt(x[k])}, mean = {fmt(mean)}, log_std = {fmt(log_std)}) = {lp[k]!r}, but "
            f"log N = {want[k]!r}"
        )
    out = call(impl, "gaussian_score", x.copy(), mean.copy(), log_std.copy())
    try:
        g_mu_out, g_ls_out = out
    except (TypeError, ValueError) as exc:
        raise TheoremViolation(
            f"gaussian_score returned {out!r}, not a pair (d/d mean, d/d log_std)"
        ) from exc
    g_mu = _array(g_mu_out, (N, d), "gaussian_score's d/d mean")
    g_ls = _array(g_ls_out, (N, d), "gaussian_score's d/d log_std")
    # gaussian_score is the gradient of gaussian_log_prob (central differences, see _fd_tolerance)
    fd_mu, fd_ls = _central_differences(impl, "gaussian_log_prob", x, mean, log_std)
    # d/d mean scales as 1/sigma
    tol_fd = _fd_tolerance(z**2, magnitude[:, None]) * (1.0 + np.exp(-log_std))
    for what, g, fd in (("d/d mean", g_mu, fd_mu), ("d/d log_std", g_ls, fd_ls)):
        bad = np.abs(g - fd) > tol_fd
        if np.any(bad):
            k, i = (int(j) for j in np.argwhere(bad)[0])
            raise TheoremViolation(
                f"gaussian_score's {what} at x = {fmt(x[k])} (mean = {fmt(mean)}, log_std = {fmt(log_std)}) "
                f"is {g[k, i]!r} in coordinate {i}, but the central difference of gaussian_log_prob is "
                f"{fd[k, i]!r}"
            )
    # Mean zero, exactly by Gauss-Hermite (the scores are polynomials of degree <= 2 in z);
    # rounding: |score| <= (|z| + 1) / sigma + z^2 + 1, summed with weights summing to 1.
    for what, g in (("d/d mean", g_mu), ("d/d log_std", g_ls)):
        m = w @ g
        tol = 64 * EPS * (1.0 + _sup(g))
        if _sup(m) > tol:
            raise TheoremViolation(
                f"E_a~pi[gaussian_score's {what}] = {fmt(m)}, not 0 "
                f"(mean = {fmt(mean)}, log_std = {fmt(log_std)})"
            )
    # The squashed Gaussian at the same pre-squash nodes u = x.
    want_t = want - _log_sech2(x).sum(axis=1)
    magnitude_t = magnitude + np.sum(2.0 * np.abs(x) + 2.0, axis=1)
    lt = _array(
        call(impl, "tanh_gaussian_log_prob", x.copy(), mean.copy(), log_std.copy()),
        (N,),
        "tanh_gaussian_log_prob",
    )
    bad = np.abs(lt - want_t) > 64 * EPS * (1.0 + magnitude_t)
    if np.any(bad):
        k = int(np.flatnonzero(bad)[0])
        raise TheoremViolation(
            f"tanh_gaussian_log_prob(u = {fmt(x[k])}, mean = {fmt(mean)}, log_std = {fmt(log_std)}) = "
            f"{lt[k]!r}, "
            f"but log N(u) - sum log(1 - tanh(u)^2) = {want_t[k]!r}"
        )
    # Its score at fixed a = tanh(u), by central differences in (mean, log_std) at fixed u.
    # The expectation of the truncation error is (2/3) h^2 e^{2h} E[z^2] (E[z^2] = 1, exactly
    # by Gauss-Hermite) in log_std and 0 in mean; plus the rounding of _fd_tolerance.
    ft_mu, ft_ls = _central_differences(
        impl, "tanh_gaussian_log_prob", x, mean, log_std
    )
    tol_t = (2.0 / 3.0) * FD_STEP**2 * math.exp(2 * FD_STEP) + 64 * EPS * (
        1.0 + float(magnitude_t.max())
    ) / FD_STEP
    for what, fd in (("mean", ft_mu), ("log_std", ft_ls)):
        m = w @ fd
        if _sup(m) > tol_t + 1e-12:
            raise TheoremViolation(
                f"E_a~pi[d/d {what} tanh_gaussian_log_prob] = {fmt(m)} (central differences), not 0 "
                f"(mean = {fmt(mean)}, log_std = {fmt(log_std)}; tolerance {tol_t:.3g})"
            )


# ---------------------------------------------------------------------------- the squashed density
def _normalization_1d(impl: Any, mean: float, log_std: float) -> float:
    """int_{-1}^{1} pi(a) da for the 1-d squashed Gaussian of impl, by Gauss-Legendre quadrature.

    Written in the pre-squash variable, a = tanh(u), da = (1 - tanh(u)^2) du, so that the
    quadrature sees the whole of (-1, 1), including the ends where float64 cannot tell
    tanh(u) from +-1: int pi(a) da = int exp(log pi(tanh u) + log(1 - tanh(u)^2)) du, with
    log pi(tanh u) = impl.tanh_gaussian_log_prob(u, ...). ``scipy.integrate.fixed_quad``
    with 100 nodes on mean +- 14 sigma, one vectorized call of impl: for a correct density
    the integrand is a Gaussian (an entire function), on which the rule errs by below 1e-14
    (measured: 2e-15 to 2e-14 over the strategy's range), and the mass outside, 2 Phi(-14),
    is below 1e-44. (A density wrong only beyond 14 sigma escapes this part of the check, not
    the pointwise comparison with the formula, whose samples reach |u| = 1e4.)
    """
    m, ls = np.array([mean]), np.array([log_std])

    def f(u: np.ndarray) -> np.ndarray:
        out = _array(
            call(
                impl, "tanh_gaussian_log_prob", u[:, None].copy(), m.copy(), ls.copy()
            ),
            u.shape,
            "log pi",
        )
        return np.exp(out + _log_sech2(u))

    sd = math.exp(log_std)
    value, _ = integrate.fixed_quad(f, mean - 14 * sd, mean + 14 * sd, n=100)
    return float(value)


#: Gauss-Hermite nodes per coordinate for the 2-d product rule (exact when the integrand is a
#: polynomial of degree <= 39 times the Gaussian weight; a correct density's ratio is 1).
GH_NODES_2D = 20


@theorem(
    id="tanh-gaussian-density",
    title="The tanh-squashed Gaussian's density: change of variables, normalized, stable",
    statement=r"""
If $u \sim \mathcal N(\mu, \operatorname{diag}\sigma^2)$ in $\mathbb R^d$ and $a = \tanh(u)$, then $a$ has
the density on $(-1, 1)^d$ given by
$\log \pi(a) = \log \mathcal N(u; \mu, \sigma^2) - \sum_i \log\bigl(1 - \tanh^2(u_i)\bigr)$,
which integrates to 1 (in each coordinate, and over the square for $d = 2$). The correction
equals $\sum_i 2\bigl(\log 2 - u_i - \operatorname{softplus}(-2u_i)\bigr)$, which stays finite and
accurate at every finite $u$, whereas $\log(1 - \tanh^2 u)$ evaluated as written is
$-\infty$ once $|u| > 19$ (where $\tanh u$ rounds to $\pm 1$).
""",
    source=f"{NOTES}; {HAARNOJA18}, Appendix C, equation (21); the change-of-variables formula for "
    "densities (e.g. Bishop 2006, equation (1.27))",
    uses=("tanh_gaussian_log_prob",),
    strategy=_squashed(),
    chapter="continuous-control",
)
def check_tanh_gaussian_density(ex: dict[str, Any], impl: Any) -> None:
    u, mean, log_std = ex["u"], ex["mean"], ex["log_std"]
    n, d = u.shape
    std = np.exp(log_std)
    # The change-of-variables formula, at every u (including |u| up to 1e4). Each term is a
    # rounded function of size 0.5 z^2, |log sigma| + 1, 2 |u| + 2: 64 eps of their sum is generous.
    want = stats.norm.logpdf(u, mean, std).sum(axis=1) - _log_sech2(u).sum(axis=1)
    magnitude = np.sum(
        0.5 * ((u - mean) / std) ** 2 + np.abs(log_std) + 2.0 * np.abs(u) + 3.0, axis=1
    )
    got = _array(
        call(impl, "tanh_gaussian_log_prob", u.copy(), mean.copy(), log_std.copy()),
        (n,),
        "tanh_gaussian_log_prob",
    )
    bad = np.abs(got - want) > 64 * EPS * (1.0 + magnitude)
    if np.any(bad):
        k = int(np.flatnonzero(bad)[0])
        raise TheoremViolation(
            f"tanh_gaussian_log_prob(u = {fmt(u[k])}, mean = {fmt(mean)}, log_std = {fmt(log_std)}) = "
            f"{got[k]!r}, "
            f"but log N(u) - sum log(1 - tanh(u)^2) = {want[k]!r}"
        )
    # Normalization in each coordinate (see _normalization_1d: the rule errs by < 1e-13 on a
    # correct density; 1e-10 allows a factor 1e3 over that).
    for i in range(d):
        total = _normalization_1d(impl, float(mean[i]), float(log_std[i]))
        if not abs(total - 1.0) <= 1e-10:
            raise TheoremViolation(
                f"the squashed density with mean {mean[i]!r}, log_std {log_std[i]!r} integrates to {total!r} "
                "over (-1, 1), not 1"
            )
    # The square (-1, 1)^2 for d >= 2, by the product Gauss-Hermite rule in u: the integral
    # is E_{u ~ N(mu, sigma^2)}[pi(tanh u) prod_i (1 - tanh^2 u_i) / N(u)], whose integrand is
    # the constant 1 for a correct density, so the rule is exact up to rounding (1e-12).
    if d >= 2:
        z, w = _gauss_hermite(2, GH_NODES_2D)
        uu = mean[:2] + std[:2] * z
        lp = _array(
            call(
                impl,
                "tanh_gaussian_log_prob",
                uu.copy(),
                mean[:2].copy(),
                log_std[:2].copy(),
            ),
            (uu.shape[0],),
            "tanh_gaussian_log_prob",
        )
        ratio = np.exp(
            lp
            + _log_sech2(uu).sum(axis=1)
            - stats.norm.logpdf(uu, mean[:2], std[:2]).sum(axis=1)
        )
        total = float(w @ ratio)
        if abs(total - 1.0) > 1e-9:
            raise TheoremViolation(
                f"the 2-d squashed density with mean {fmt(mean[:2])}, log_std {fmt(log_std[:2])} "
                "integrates to "
                f"{total!r} over (-1, 1)^2 (product Gauss-Hermite rule), not 1"
            )


# ---------------------------------------------------------------------------- Gaussian KL
@theorem(
    id="gaussian-kl",
    title="The KL divergence and entropy of diagonal Gaussian policies",
    statement=r"""
For diagonal Gaussians $p = \mathcal N(\mu_p, \operatorname{diag}\sigma_p^2)$, $q = \mathcal N(\mu_q,
\operatorname{diag}\sigma_q^2)$,
$\mathrm{KL}(p\,\|\,q) = \mathbb E_p[\log p - \log q]$ is
$\sum_i \log\frac{\sigma_{q,i}}{\sigma_{p,i}} + \frac{\sigma_{p,i}^2 + (\mu_{p,i} -
\mu_{q,i})^2}{2\sigma_{q,i}^2} - \frac12$ and $\mathrm{KL}(p\,\|\,q) \ge 0$,
with equality if and only if $p = q$; and the entropy is
$H(p) = -\mathbb E_p[\log p] = \sum_i \log\sigma_{p,i} + \tfrac12(1 + \log 2\pi)$.
""",
    source=f"{NOTES}; Kullback (1959); Cover and Thomas (2006), Theorem 8.4.1 and Theorem 8.6.1 "
    "(KL >= 0, equality iff p = q)",
    uses=("gaussian_kl", "gaussian_entropy"),
    strategy=_gaussian_pairs(),
    chapter="continuous-control",
)
def check_gaussian_kl(ex: dict[str, Any], impl: Any) -> None:
    mp, lp, mq, lq = ex["mean_p"], ex["log_std_p"], ex["mean_q"], ex["log_std_q"]
    d = mp.size
    sp_, sq = np.exp(lp), np.exp(lq)
    # Oracle: E_p[log p - log q] by Gauss-Hermite (log p - log q is quadratic in z: exact).
    z, w = _gauss_hermite(1, GH_NODES)
    z = z[:, 0]
    # (n, d): the coordinates are independent
    x = mp[None, :] + sp_[None, :] * z[:, None]
    per_coord = w @ (stats.norm.logpdf(x, mp, sp_) - stats.norm.logpdf(x, mq, sq))
    want = float(per_coord.sum())
    scale = float(
        np.sum(
            np.abs(lp - lq)
            + (sp_**2 + (mp - mq) ** 2) / sq**2
            + 1.0
            + GH_NODES**2 * (1 + sp_ / sq) ** 2
        )
    )
    got = float(
        _array(
            call(impl, "gaussian_kl", mp.copy(), lp.copy(), mq.copy(), lq.copy()),
            (),
            "gaussian_kl",
        )
    )
    # The quadrature sums 6 terms of size up to z^2 (sigma_p / sigma_q)^2 + ...: rounding 64 eps scale.
    if abs(got - want) > 64 * EPS * scale + 1e-13:
        raise TheoremViolation(
            f"gaussian_kl(p = N({fmt(mp)}, exp({fmt(lp)})^2), q = N({fmt(mq)}, exp({fmt(lq)})^2)) = {got!r}, "
            f"but E_p[log p - log q] = {want!r}"
        )
    if got < 0:
        raise TheoremViolation(
            f"gaussian_kl = {got!r} < 0 for p = N({fmt(mp)}, ...), q = N({fmt(mq)}, ...)"
        )
    same = _array(
        call(impl, "gaussian_kl", mp.copy(), lp.copy(), mp.copy(), lp.copy()),
        (),
        "gaussian_kl(p, p)",
    )
    if float(same) != 0.0 and abs(float(same)) > 64 * EPS * d:
        raise TheoremViolation(
            f"gaussian_kl(p, p) = {float(same)!r}, not 0, for p = N({fmt(mp)}, exp({fmt(lp)})^2)"
        )
    H = float(_array(call(impl, "gaussian_entropy", lp.copy()), (), "gaussian_entropy"))
    H_want = float(-(w @ stats.norm.logpdf(x, mp, sp_)).sum())
    if abs(H - H_want) > 64 * EPS * float(np.sum(np.abs(lp) + GH_NODES**2 + 2.0)):
        raise TheoremViolation(
            f"gaussian_entropy(log_std = {fmt(lp)}) = {H!r}, but -E_p[log p] = {H_want!r}"
        )


# ---------------------------------------------------------------------------- deterministic policy gradient
@st.composite
def _lqr_policies(draw: Any) -> dict[str, Any]:
    rng = np.random.default_rng(draw(seeds))
    d, m = draw(st.integers(1, 3)), draw(st.integers(1, 2))
    A0 = rng.normal(size=(d, d))
    A = draw(st.floats(0.1, 1.0)) * A0 / max(np.linalg.norm(A0, 2), 1e-12)  # ||A|| <= 1
    B = rng.normal(size=(d, m))
    L, Lr = rng.normal(size=(d, d)), rng.normal(size=(m, m))
    Q = L @ L.T / d + 0.1 * np.eye(d)
    R = Lr @ Lr.T / m + 0.1 * np.eye(m)
    gamma = draw(st.one_of(st.sampled_from([0.05, 0.99]), st.floats(0.05, 0.99)))
    P = scipy.linalg.solve_discrete_are(
        math.sqrt(gamma) * A, math.sqrt(gamma) * B, Q, R
    )
    # a = K s convention
    K_star = -gamma * np.linalg.solve(R + gamma * B.T @ P @ B, B.T @ P @ A)
    # A gain near the optimal one, moved towards it until sqrt(gamma) (A + B K) is stable
    # (spectral radius <= 0.98) by construction: at K* it is stable.
    E = rng.normal(size=(m, d)) * draw(st.sampled_from([0.0, 0.1, 1.0, 3.0]))
    for _ in range(60):
        if (
            np.max(np.abs(np.linalg.eigvals(math.sqrt(gamma) * (A + B @ (K_star + E)))))
            <= 0.98
        ):
            break
        E = E / 2
    else:
        E = np.zeros_like(E)
    L0 = rng.normal(size=(d, d))
    rank_one = draw(st.booleans())
    Sigma0 = np.outer(L0[0], L0[0]) if rank_one else L0 @ L0.T / d + 0.1 * np.eye(d)
    # K_star (scipy's Riccati solution, in the a = K s convention) travels with the example,
    # so the check need not solve the Riccati equation again
    return {
        "A": A,
        "B": B,
        "Q": Q,
        "R": R,
        "gamma": gamma,
        "K": K_star + E,
        "Sigma0": Sigma0,
        "K_star": K_star,
    }


def _lyapunov(a: np.ndarray, q: np.ndarray) -> np.ndarray:
    """X = a X a^T + q (scipy), symmetrized."""
    X = scipy.linalg.solve_discrete_lyapunov(a, q)
    return np.asarray((X + X.T) / 2)


@theorem(
    id="deterministic-policy-gradient",
    title="The deterministic policy gradient theorem on the linear-quadratic regulator",
    statement=r"""
For $s' = As + Ba$, reward $r(s, a) = -(s^\top Q s + a^\top R a)$ and a linear policy $\mu_K(s) = Ks$ with
$\sqrt\gamma(A + BK)$ stable, $V^K(s) = -s^\top P_K s$ with
$P_K = Q + K^\top R K + \gamma (A + BK)^\top P_K (A + BK)$, and $Q^K(s, a) = r(s, a) + \gamma V^K(As + Ba)$.
The objective $J(K) = \mathbb E_{s_0}[V^K(s_0)] = -\operatorname{tr}(P_K \Sigma_0)$ has the gradient
$\nabla_K J = \mathbb E_{s \sim \rho^K}\bigl[\nabla_K \mu_K(s)\, \nabla_a Q^K(s, a)|_{a = Ks}\bigr]$,
which is $-2\bigl(RK + \gamma B^\top P_K (A + BK)\bigr)\Sigma_K$,
where $\rho^K = \sum_t \gamma^t p(s_t)$ is the discounted state distribution, whose second moment
solves $\Sigma_K = \Sigma_0 + \gamma (A + BK)\Sigma_K (A + BK)^\top$; it vanishes at the optimal gain
$K = -K^*$ of the Riccati equation.
""",
    source=f"{NOTES}; {SILVER} (equation (9)); Fazel et al. (2018), Global convergence of policy gradient "
    "methods for the linear quadratic regulator, Lemma 1; Bradtke, Ydstie and Barto (1994)",
    uses=(
        "linear_policy_value",
        "linear_policy_q",
        "linear_policy_objective",
        "discounted_state_covariance",
        "deterministic_policy_gradient",
    ),
    strategy=_lqr_policies(),
    chapter="continuous-control",
)
def check_deterministic_policy_gradient(ex: dict[str, Any], impl: Any) -> None:
    A, B, Q, R, g, K, S0 = (ex[k] for k in ("A", "B", "Q", "R", "gamma", "K", "Sigma0"))
    d, m = B.shape
    args = (A, B, Q, R)

    def oracle(K_: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, float]:
        """(P_K, Sigma_K, kappa, kappa') with kappa = ||L^{-1}||, L(X) = X - gamma A_K^T X A_K:
        L^{-1} is a positive map, so ||L^{-1}(X)|| <= ||X|| ||L^{-1}(I)|| (and kappa' for L's adjoint)."""
        closed = math.sqrt(g) * (A + B @ K_)
        P = _lyapunov(closed.T, Q + K_.T @ R @ K_)
        Sig = _lyapunov(closed, S0)
        return (
            P,
            Sig,
            _norm(_lyapunov(closed.T, np.eye(d))),
            _norm(_lyapunov(closed, np.eye(d))),
        )

    def grad_oracle(K_: np.ndarray, P: np.ndarray) -> np.ndarray:
        """dJ/dK_ij by differentiating the Lyapunov equation: dP = M + gamma A_K^T dP A_K with
        M = dK^T R K + K^T R dK + gamma (B dK)^T P A_K + gamma A_K^T P B dK, dJ = -tr(dP Sigma0).
        (Exact calculus on the definition of J: no Q-function, no state distribution.) All m d
        directions at once: vec(dP) = (I - gamma A_K^T kron A_K^T)^{-1} vec(M), one dense solve."""
        A_K = A + B @ K_
        Ms = []
        for i in range(m):
            for j in range(d):
                dK = np.zeros((m, d))
                dK[i, j] = 1.0
                M = (
                    dK.T @ R @ K_
                    + K_.T @ R @ dK
                    + g * (B @ dK).T @ P @ A_K
                    + g * A_K.T @ P @ B @ dK
                )
                Ms.append(M.ravel())
        L = np.eye(d * d) - g * np.kron(A_K.T, A_K.T)
        # (d^2, m d): column k is vec(dP) of direction k
        dP = np.linalg.solve(L, np.array(Ms).T)
        return np.asarray(-(S0.ravel() @ dP).reshape(m, d))

    def judge(K_: np.ndarray, where: str, full: bool) -> None:
        P, Sig, kappa, kappa_adj = oracle(K_)
        # Tolerances: a backward-stable Lyapunov solve of a d <= 3 problem leaves a residual of
        # order 10 eps times the size of its terms, so an error of kappa times that; 1e-9
        # kappa (1 + size) allows a factor 1e5 over it (an iterative solver, another ordering).
        tol_P = 1e-9 * kappa * (1.0 + _norm(Q + K_.T @ R @ K_))
        tol_S = 1e-9 * kappa_adj * (1.0 + _norm(S0))
        # The theorem: the gradient of J (exact calculus, above) equals the DPG expectation.
        # Scale of both: ||grad|| <= 2 ||RK + gamma B^T P A_K|| ||Sigma_K||; each is built from
        # one or two solves of relative error ~ 1e-9 kappa: tolerance 1e-8 max(kappa, kappa') scale.
        G = grad_oracle(K_, P)
        E = R @ K_ + g * B.T @ P @ (A + B @ K_)
        scale = (
            1.0
            + 2.0 * (_norm(R) * _norm(K_) + g * _norm(B) * _norm(P) * _norm(A + B @ K_))
        ) * (1.0 + _norm(Sig))
        tol_G = 1e-8 * max(kappa, kappa_adj) * scale
        Gi = _array(
            call(
                impl,
                "deterministic_policy_gradient",
                *[x.copy() for x in args],
                g,
                K_.copy(),
                S0.copy(),
            ),
            (m, d),
            "deterministic_policy_gradient",
        )
        if _sup(Gi - G) > tol_G:
            raise TheoremViolation(
                f"deterministic_policy_gradient{where} = {fmt(Gi)}, but the gradient of "
                "J(K) = -tr(P_K Sigma0) is "
                f"{fmt(G)} (tolerance {tol_G:.3g})"
            )
        if not full:
            return
        Pi = _array(
            call(impl, "linear_policy_value", *[x.copy() for x in args], g, K_.copy()),
            (d, d),
            "P_K",
        )
        if _sup(Pi - P) > tol_P:
            raise TheoremViolation(
                f"linear_policy_value{where} = {fmt(Pi)}, but the Lyapunov solution P_K = Q + K^T R K + "
                f"gamma (A + BK)^T P_K (A + BK) is {fmt(P)} (gamma = {g})"
            )
        AB = np.hstack([A, B])
        H = scipy.linalg.block_diag(Q, R) + g * AB.T @ P @ AB
        Hi = _array(
            call(impl, "linear_policy_q", *[x.copy() for x in args], g, K_.copy()),
            (d + m, d + m),
            "H_K",
        )
        tol_H = tol_P * g * _norm(AB) ** 2 + 1e-12 * (1.0 + _norm(H))
        if _sup(Hi - H) > tol_H:
            raise TheoremViolation(
                f"linear_policy_q{where} = {fmt(Hi)}, but Q^K(s, a) = -[s; a]^T H [s; a] with H = {fmt(H)}"
            )
        Si = _array(
            call(
                impl,
                "discounted_state_covariance",
                A.copy(),
                B.copy(),
                g,
                K_.copy(),
                S0.copy(),
            ),
            (d, d),
            "Sigma_K",
        )
        if _sup(Si - Sig) > tol_S:
            raise TheoremViolation(
                f"discounted_state_covariance{where} = {fmt(Si)}, but sum_t gamma^t E[s_t s_t^T] = {fmt(Sig)}"
            )
        J = -float(np.sum(P * S0))
        Ji = float(
            _array(
                call(
                    impl,
                    "linear_policy_objective",
                    *[x.copy() for x in args],
                    g,
                    K_.copy(),
                    S0.copy(),
                ),
                (),
                "J",
            )
        )
        tol_J = tol_P * float(np.sum(np.abs(S0))) + 1e-12 * (1.0 + abs(J))
        if abs(Ji - J) > tol_J:
            raise TheoremViolation(
                f"linear_policy_objective{where} = {Ji!r}, but -tr(P_K Sigma0) = {J!r}"
            )
        # E_rho[grad_K mu grad_a Q] from impl's H and Sigma
        dpg = -2.0 * (Hi[d:, :d] + Hi[d:, d:] @ K_) @ Si
        if _sup(dpg - G) > tol_G + 2 * (
            tol_H * (1 + _norm(K_)) * _norm(Sig) + _norm(E) * tol_S
        ):
            raise TheoremViolation(
                "E_rho[grad_K mu(s) grad_a Q^K(s, Ks)] from linear_policy_q and "
                "discounted_state_covariance is "
                f"{fmt(dpg)}, but grad J = {fmt(G)}{where}"
            )

    judge(K, "", full=True)
    judge(ex["K_star"], " at the optimal gain K = -K*", full=False)  # where grad J = 0


# ---------------------------------------------------------------------------- maximum entropy
alphas = st.one_of(
    st.sampled_from([0.0, 1e-12, 1e-3, 1.0, 10.0]), st.floats(1e-2, 10.0)
)
#: gamma = 0 and gamma near 1 (0.99, where soft value iteration needs thousands of sweeps) as corners
_soft_gammas = st.one_of(st.sampled_from([0.0, 0.9, 0.99]), gammas(0.95))


def _soft_oracle_v(q: np.ndarray, alpha: float) -> np.ndarray:
    """alpha log sum_a exp(q / alpha) (max for alpha = 0): the sum of the exponentials of the
    shifted values, each in [0, 1] with the largest = 1, in plain numpy (no log-sum-exp helper,
    so that the oracle shares no code with the reference's)."""
    mx = q.max(axis=-1)
    if alpha == 0.0:
        return np.asarray(mx)
    return np.asarray(
        mx + alpha * np.log(np.sum(np.exp((q - mx[..., None]) / alpha), axis=-1))
    )


def _soft_scale(mdp: Any, alpha: float) -> float:
    """A bound on |Q| of soft values: (R_max + gamma alpha log A) / (1 - gamma)."""
    r_max = float(np.max(np.abs(mdp.R), initial=0.0))
    return (r_max + alpha * math.log(mdp.n_actions)) / (1.0 - mdp.gamma)


@st.composite
def _soft_backups(draw: Any) -> dict[str, Any]:
    mdp = draw(mdps(max_states=5, max_actions=4, gamma=_soft_gammas, ties=True))
    alpha = draw(alphas)
    shape = (mdp.n_states, mdp.n_actions)
    q = hnp.arrays(np.float64, shape, elements=_values(-100.0, 100.0))
    return {"mdp": mdp, "alpha": alpha, "Q1": draw(q), "Q2": draw(q)}


#: The stopping tolerance passed to soft_value_iteration.
SOFT_TOL = 1e-8


@theorem(
    id="soft-bellman-contraction",
    title="The soft Bellman backup is a gamma-contraction",
    statement=r"""
With the soft maximum $V(s) = \alpha \log \sum_a \exp(Q(s, a)/\alpha)$, the soft Bellman backup
$(\mathcal T_\alpha Q)(s, a) = R(s, a) + \gamma \sum_{s'} P_{sa}(s') V(s')$ satisfies
$\|\mathcal T_\alpha Q_1 - \mathcal T_\alpha Q_2\|_\infty \le \gamma \|Q_1 - Q_2\|_\infty$. So soft value
iteration $Q_{k+1} = \mathcal T_\alpha Q_k$ contracts at rate $\gamma$, $\|Q_{k+2} - Q_{k+1}\|_\infty
\le \gamma\|Q_{k+1} - Q_k\|_\infty$, to the unique soft-optimal $Q^*_\alpha$. `soft_value_iteration`
stops after the first sweep with $\|Q_{k+1} - Q_k\|_\infty < \varepsilon(1 - \gamma)/(2\gamma)$,
value iteration's rule.
""",
    source=f"{NOTES}; {HAARNOJA17}, Theorem 2 and Appendix A.2; {HAARNOJA18}, Lemma 1 (the same argument "
    "for the backup of a fixed policy); "
    "Ziebart (2010)",
    uses=("soft_value", "soft_bellman_backup", "soft_value_iteration"),
    strategy=_soft_backups(),
    chapter="continuous-control",
)
def check_soft_bellman_contraction(ex: dict[str, Any], impl: Any) -> None:
    mdp, alpha, Q1, Q2 = ex["mdp"], ex["alpha"], ex["Q1"], ex["Q2"]
    S, A = mdp.n_states, mdp.n_actions
    g = mdp.gamma
    # The soft maximum and the backup are a few dozen rounded operations on values of size
    # |Q| + alpha log A: 1e-12 relative is generous.
    scale = _sup(Q1) + _sup(Q2) + alpha * math.log(A) + _soft_scale(mdp, alpha)
    tol = 1e-12 * (1.0 + scale)
    v1 = _array(call(impl, "soft_value", Q1.copy(), alpha), (S,), "soft_value")
    if _sup(v1 - _soft_oracle_v(Q1, alpha)) > tol:
        raise TheoremViolation(
            f"soft_value(Q, alpha = {alpha!r}) = {fmt(v1)}, but alpha log sum_a exp(Q / alpha) = "
            f"{fmt(_soft_oracle_v(Q1, alpha))} for Q = {fmt(Q1)}"
        )
    P = oracles.transitions(mdp)
    T1 = _array(
        call(impl, "soft_bellman_backup", mdp, Q1.copy(), alpha),
        (S, A),
        "soft_bellman_backup",
    )
    T2 = _array(
        call(impl, "soft_bellman_backup", mdp, Q2.copy(), alpha),
        (S, A),
        "soft_bellman_backup",
    )
    want = mdp.R + g * P @ _soft_oracle_v(Q1, alpha)
    if _sup(T1 - want) > tol:
        raise TheoremViolation(
            f"soft_bellman_backup(mdp, Q, alpha = {alpha!r}) = {fmt(T1)}, but "
            f"R + gamma P V_soft = {fmt(want)}"
        )
    if _sup(T1 - T2) > g * _sup(Q1 - Q2) + 2 * tol:
        raise TheoremViolation(
            f"||T Q1 - T Q2|| = {_sup(T1 - T2)!r} > gamma ||Q1 - Q2|| = {g * _sup(Q1 - Q2)!r} (gamma = {g}, "
            f"alpha = {alpha!r})"
        )
    res = call(impl, "soft_value_iteration", mdp, alpha, SOFT_TOL)
    Q = _array(res.Q, (S, A), "soft_value_iteration's Q")
    V = _array(res.V, (S,), "soft_value_iteration's V")
    r = np.asarray(res.residuals, dtype=float)
    # Rate gamma between consecutive sweeps (each sweep's rounding is below tol).
    if r.size > 1 and np.any(r[1:] > g * r[:-1] + 2 * tol):
        k = int(np.flatnonzero(r[1:] > g * r[:-1] + 2 * tol)[0])
        raise TheoremViolation(
            f"soft value iteration's residuals {r[k]!r} then {r[k + 1]!r}: "
            f"not a contraction at rate gamma = {g}"
        )
    # It stops after the first sweep below the threshold (value iteration's rule), not later.
    threshold = np.inf if g == 0 else SOFT_TOL * (1 - g) / (2 * g)
    if not stops_at_first_below(r, threshold):
        raise TheoremViolation(
            f"soft value iteration's residuals {fmt(r)} do not end at the first sweep below "
            f"tol (1 - gamma) / (2 gamma) = {threshold:.3g} (gamma = {g})"
        )
    # The stopping rule ||Q_{k+1} - Q_k|| < tol (1 - gamma) / (2 gamma) gives ||T Q - Q|| <
    # tol (1 - gamma) / 2, hence ||Q - Q*|| <= ||T Q - Q|| / (1 - gamma) < tol / 2.
    TQ = mdp.R + g * P @ _soft_oracle_v(Q, alpha)
    if _sup(TQ - Q) > SOFT_TOL * (1 - g) / 2 + 4 * tol:
        raise TheoremViolation(
            f"soft_value_iteration's Q is no fixed point of the soft backup: ||T Q - Q|| = {_sup(TQ - Q)!r} "
            f"(gamma = {g}, alpha = {alpha!r})"
        )
    if _sup(V - _soft_oracle_v(Q, alpha)) > 4 * tol:
        raise TheoremViolation(
            f"soft_value_iteration's V = {fmt(V)} is not the soft maximum of its Q = {fmt(Q)}"
        )


@st.composite
def _soft_policies(draw: Any) -> dict[str, Any]:
    mdp = draw(mdps(max_states=5, max_actions=4, gamma=_soft_gammas, ties=True))
    return {"mdp": mdp, "alpha": draw(alphas), "policy": draw(policies(mdp))}


def _soft_evaluate(mdp: Any, pi: np.ndarray, alpha: float) -> np.ndarray:
    """V^pi_soft by a dense solve of (I - gamma P_pi) V = R_pi + alpha H(pi(.|s))."""
    P_pi, R_pi = oracles.chain(mdp, pi)
    with np.errstate(divide="ignore", invalid="ignore"):
        H = -np.sum(
            np.where(pi > 0, pi * np.log(np.where(pi > 0, pi, 1.0)), 0.0), axis=1
        )
    return np.asarray(
        np.linalg.solve(np.eye(mdp.n_states) - mdp.gamma * P_pi, R_pi + alpha * H)
    )


@theorem(
    id="soft-policy-improvement",
    title="Soft policy improvement: the Boltzmann policy of Q^pi does not lower the soft value",
    statement=r"""
Let
$V^\pi_\alpha(s) = \mathbb E_\pi\bigl[\sum_t \gamma^t (R(s_t, a_t) + \alpha \mathcal H(\pi(\cdot|s_t)))\bigr]$
be the soft value of a policy $\pi$ (the solution of a linear system) and $Q^\pi_\alpha(s, a) =
R(s, a) + \gamma\sum_{s'} P_{sa}(s') V^\pi_\alpha(s')$. The policy
$\pi'(a|s) = \exp(Q^\pi_\alpha(s, a)/\alpha) / \sum_b \exp(Q^\pi_\alpha(s, b)/\alpha)$ satisfies
$V^{\pi'}_\alpha(s) \ge V^\pi_\alpha(s)$ in every state.
""",
    source=f"{NOTES}; {HAARNOJA18}, Lemma 2 (soft policy improvement) and equation (4); {HAARNOJA17}, "
    "Theorem 4 (Appendix A.1)",
    uses=("soft_policy_evaluation", "soft_greedy_policy"),
    strategy=_soft_policies(),
    chapter="continuous-control",
)
def check_soft_policy_improvement(ex: dict[str, Any], impl: Any) -> None:
    mdp, alpha = ex["mdp"], ex["alpha"]
    pi = oracles.policy_probabilities(mdp, ex["policy"])
    S, A = mdp.n_states, mdp.n_actions
    # A dense solve with ||(I - gamma P_pi)^{-1}||_inf <= 1 / (1 - gamma) of a right-hand side
    # of size R_max + alpha log A: error below 1e-13 of the value scale; 1e-9 is generous.
    tol = 1e-9 * (1.0 + _soft_scale(mdp, alpha))
    V = _soft_evaluate(mdp, pi, alpha)
    Vi = _array(
        call(impl, "soft_policy_evaluation", mdp, ex["policy"].copy(), alpha),
        (S,),
        "soft_policy_evaluation",
    )
    if _sup(Vi - V) > tol:
        raise TheoremViolation(
            f"soft_policy_evaluation(mdp, pi, alpha = {alpha!r}) = {fmt(Vi)}, but the soft value of pi "
            f"(reward R + alpha H(pi)) is {fmt(V)}"
        )
    Q = oracles.action_values(mdp, V)
    new = _array(
        call(impl, "soft_greedy_policy", Q.copy(), alpha), (S, A), "soft_greedy_policy"
    )
    want = (
        (Q == Q.max(axis=1, keepdims=True))
        / np.sum(Q == Q.max(axis=1, keepdims=True), axis=1, keepdims=True)
        if alpha == 0
        # shifted by the row maximum before dividing: Q / alpha itself would round at the scale
        # of max|Q| / alpha (seen at alpha = 1e-12: 2e-5 off in the probabilities)
        else _softmax((Q - Q.max(axis=1, keepdims=True)) / alpha, axis=1)
    )
    if _sup(new - want) > 1e-12:
        raise TheoremViolation(
            f"soft_greedy_policy(Q, alpha = {alpha!r}) = {fmt(new)}, but softmax(Q / alpha) = {fmt(want)}"
        )
    V_new = _soft_evaluate(mdp, new, alpha)
    Vi_new = _array(
        call(impl, "soft_policy_evaluation", mdp, new.copy(), alpha),
        (S,),
        "soft_policy_evaluation",
    )
    for what, before, after in (
        ("", V, V_new),
        (" (by soft_policy_evaluation)", Vi, Vi_new),
    ):
        if np.any(after < before - 2 * tol):
            s = int(np.argmin(after - before))
            raise TheoremViolation(
                f"the soft-greedy policy lowers the soft value{what} in state {s}: "
                f"{before[s]!r} -> {after[s]!r} "
                f"(alpha = {alpha!r}, gamma = {mdp.gamma})"
            )


@st.composite
def _soft_limits(draw: Any) -> dict[str, Any]:
    # at most 4^4 deterministic policies for the brute-force V* of theory.oracles
    mdp = draw(mdps(max_states=4, max_actions=4, gamma=_soft_gammas, ties=True))
    return {"mdp": mdp, "alpha": draw(alphas)}


@theorem(
    id="soft-value-limit",
    title="Soft value iteration tends to V* as the temperature goes to 0",
    statement=r"""
The soft-optimal value $V^*_\alpha$ (the fixed point of soft value iteration) and the optimal
value $V^*$ satisfy $0 \le V^*_\alpha(s) - V^*(s) \le \alpha \log|\mathcal A| / (1 - \gamma)$ in every state,
so $V^*_\alpha \to V^*$ as $\alpha \to 0$.
""",
    source=f"{NOTES}; {HAARNOJA17}, section 2.1; Ziebart (2010); the bound from "
    "max_a q_a <= alpha log sum_a exp(q_a / alpha) <= max_a q_a + alpha log |A|",
    uses=("soft_value_iteration",),
    strategy=_soft_limits(),
    chapter="continuous-control",
)
def check_soft_value_limit(ex: dict[str, Any], impl: Any) -> None:
    mdp, alpha = ex["mdp"], ex["alpha"]
    S = mdp.n_states
    V_star, _ = oracles.optimal(mdp)
    res = call(impl, "soft_value_iteration", mdp, alpha, SOFT_TOL)
    V = _array(res.V, (S,), "soft_value_iteration's V")
    # soft_value_iteration's V is within SOFT_TOL / 2 of V*_alpha (its stopping rule), and V* of
    # the oracle is exact up to 1e-12 of the value scale.
    tol = SOFT_TOL / 2 + 1e-10 * (1.0 + _soft_scale(mdp, alpha))
    gap = V - V_star
    bound = alpha * math.log(mdp.n_actions) / (1.0 - mdp.gamma)
    if np.any(gap < -tol):
        s = int(np.argmin(gap))
        raise TheoremViolation(
            f"V*_alpha({s}) = {V[s]!r} < V*({s}) = {V_star[s]!r} (alpha = {alpha!r}, "
            f"gamma = {mdp.gamma}): the "
            "soft maximum is at least the maximum"
        )
    if np.any(gap > bound + tol):
        s = int(np.argmax(gap))
        raise TheoremViolation(
            f"V*_alpha({s}) - V*({s}) = {gap[s]!r} > alpha log A / (1 - gamma) = {bound!r} "
            f"(alpha = {alpha!r}, gamma = {mdp.gamma})"
        )
