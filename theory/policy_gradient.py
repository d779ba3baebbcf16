"""Theorems of on-policy policy gradients: the policy gradient theorem, the baseline, the
optimal constant baseline, GAE, the performance difference lemma, TRPO's bound and natural
gradient step, and PPO's clipped objective.

Every check raises TheoremViolation when its statement is false for ``impl``;
``tests/test_policy_gradient_checks_can_fail.py`` shows each one catching a plausible bug.
The checks are exact: gradients come from complex-step differentiation through exact
linear solves or backward recursions (Squire and Trapp 1998: Im f(x + ih) / h = f'(x) +
O(h^2), with no subtraction, so h = 1e-30 gives the derivative to rounding), expectations
from enumerating every trajectory of a tiny finite-horizon MDP. None is statistical; each
tolerance is derived next to it.
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import reference as ref

from . import oracles
from ._judging import array as _array
from ._judging import call, fmt
from ._judging import sup as _sup
from .registry import TheoremViolation, theorem
from .strategies import dirichlet_rows, mdps

NOTES = "CS229 notes, deep-dive on policy gradients"
SUTTON_2000 = (
    "Sutton, McAllester, Singh and Mansour (2000), Policy gradient methods for reinforcement learning "
    "with function approximation"
)
WILLIAMS = "Williams (1992), Simple statistical gradient-following algorithms"
GREENSMITH = (
    "Greensmith, Bartlett and Baxter (2004), Variance reduction techniques for gradient estimates "
    "in reinforcement learning"
)
GAE = "Schulman et al. (2016), High-dimensional continuous control using generalized advantage estimation"
KAKADE = "Kakade and Langford (2002), Approximately optimal approximate reinforcement learning"
TRPO = "Schulman et al. (2015), Trust region policy optimization"
PPO = "Schulman et al. (2017), Proximal policy optimization algorithms"
SB = "Sutton & Barto (2018)"

#: The complex step: Im J(theta + i h e_k) / h = dJ/dtheta_k - h^2 J'''/6 + ..., so with
#: h = 1e-30 the truncation error is ~1e-60 and only rounding of J's evaluation is left.
H_STEP = 1e-30


# ---------------------------------------------------------------------------- oracles
def _softmax(theta: np.ndarray) -> np.ndarray:
    """Row softmax of real or complex logits (shifted by the rows' real maxima)."""
    z = theta - np.max(theta.real, axis=1, keepdims=True)
    e = np.exp(z)
    return e / e.sum(axis=1, keepdims=True)


def _log_softmax(theta: np.ndarray) -> np.ndarray:
    z = theta - np.max(theta, axis=1, keepdims=True)
    return z - np.log(np.exp(z).sum(axis=1, keepdims=True))


def _score(theta: np.ndarray, s: int, a: int) -> np.ndarray:
    g = np.zeros_like(theta)
    g[s] = -_softmax(theta)[s]
    g[s, a] += 1.0
    return g


def _complex_gradient(J: Any, theta: np.ndarray) -> np.ndarray:
    """dJ/dtheta by the complex step, one entry at a time."""
    grad = np.empty(theta.shape)
    for k in np.ndindex(*theta.shape):
        tc = theta.astype(complex)
        tc[k] += 1j * H_STEP
        grad[k] = J(tc).imag / H_STEP
    return grad


def _value(P: np.ndarray, R: np.ndarray, gamma: float, pi: np.ndarray) -> np.ndarray:
    """V^pi from the linear solve (I - gamma P_pi) V = R_pi (real or complex pi)."""
    P_pi = np.einsum("sa,sat->st", pi, P)
    R_pi = np.einsum("sa,sa->s", pi, R)
    return np.linalg.solve(np.eye(P.shape[0]) - gamma * P_pi, R_pi)


def _eta(
    P: np.ndarray, R: np.ndarray, gamma: float, rho: np.ndarray, pi: np.ndarray
) -> Any:
    """rho0^T V^pi (real or complex pi)."""
    return rho @ _value(P, R, gamma, pi)


def _values(
    P: np.ndarray, R: np.ndarray, gamma: float, pi: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(V^pi, Q^pi) by the linear solve."""
    V = _value(P, R, gamma, pi)
    return V, R + gamma * P @ V


def _visitation(
    P: np.ndarray, gamma: float, rho: np.ndarray, pi: np.ndarray
) -> np.ndarray:
    P_pi = np.einsum("sa,sat->st", pi, P)
    return (1.0 - gamma) * np.linalg.solve((np.eye(P.shape[0]) - gamma * P_pi).T, rho)


def _close(
    got: np.ndarray, want: np.ndarray, tol: float, what: str, context: str = ""
) -> None:
    err = np.abs(np.asarray(got, dtype=float) - np.asarray(want, dtype=float))
    if err.size and float(err.max()) > tol:
        raise TheoremViolation(
            f"{what} = {fmt(got)}, expected {fmt(want)}{context} (max error {float(err.max()):.3g}, "
            f"tolerance {tol:.3g})"
        )


# ---------------------------------------------------------------------------- strategies
def _logits(S: int, A: int) -> Any:
    """Logits: small integers (ties, uniform rows), moderate floats, or near-deterministic rows."""
    ints = hnp.arrays(np.float64, (S, A), elements=st.integers(-2, 2).map(float))
    floats = hnp.arrays(np.float64, (S, A), elements=st.floats(-5.0, 5.0, width=32))
    sharp = hnp.arrays(np.float64, (S, A), elements=st.floats(-30.0, 30.0, width=32))
    return st.one_of(ints, floats, sharp)


def _distribution(draw: Any, n: int) -> np.ndarray:
    return np.asarray(draw(dirichlet_rows(1, 1, n)).reshape(n))


discounted = st.one_of(st.sampled_from([0.0, 0.5, 0.9, 0.99]), st.floats(0.0, 0.99))


@st.composite
def _tabular(draw: Any) -> dict[str, Any]:
    mdp = draw(mdps(max_states=4, max_actions=3, gamma=discounted))
    S, A = mdp.n_states, mdp.n_actions
    return {"mdp": mdp, "theta": draw(_logits(S, A)), "rho0": _distribution(draw, S)}


@st.composite
def _policy_pairs(draw: Any) -> dict[str, Any]:
    mdp = draw(mdps(max_states=4, max_actions=3, gamma=discounted))
    S, A = mdp.n_states, mdp.n_actions
    theta = draw(_logits(S, A))
    # the new policy: anything, or a small step from the old one (where TRPO's bound is tight)
    step = draw(st.sampled_from([1.0, 0.1, 0.01]))
    theta_new = theta + step * draw(_logits(S, A))
    return {
        "mdp": mdp,
        "pi_old": _softmax(theta),
        "pi_new": _softmax(theta_new),
        "rho0": _distribution(draw, S),
        "g": draw(
            hnp.arrays(np.float64, (S * A,), elements=st.floats(-10.0, 10.0, width=32))
        ),
        "damping": draw(st.sampled_from([1e-3, 0.1, 1.0])),
        "max_kl": draw(st.sampled_from([1e-4, 0.01, 0.1])),
    }


@st.composite
def _finite_horizon(draw: Any) -> dict[str, Any]:
    """A tiny MDP with horizon H, small enough to enumerate its (S A)^H trajectories."""
    H = draw(st.integers(1, 3))
    mdp = draw(
        mdps(
            max_states=3,
            max_actions=2,
            gamma=st.one_of(st.sampled_from([0.0, 1.0]), st.floats(0, 1)),
        )
    )
    S, A = mdp.n_states, mdp.n_actions
    return {
        "mdp": mdp,
        "H": H,
        "theta": draw(_logits(S, A)),
        "rho0": _distribution(draw, S),
        # b_t(s): any function of time and state, of any size (a baseline far from the returns
        # changes the variance, not the mean)
        "baseline": draw(
            st.one_of(
                hnp.arrays(np.float64, (H, S), elements=st.floats(-1e3, 1e3, width=32)),
                hnp.arrays(np.float64, (H, S), elements=st.integers(-2, 2).map(float)),
            )
        ),
    }


def _trajectories(
    mdp: Any, H: int, theta: np.ndarray, rho: np.ndarray
) -> dict[str, np.ndarray]:
    """Every trajectory (s_0, a_0, ..., s_{H-1}, a_{H-1}), its probability and rewards."""
    S, A = mdp.n_states, mdp.n_actions
    P = oracles.transitions(mdp)
    pi = _softmax(theta)
    pairs = np.array(
        list(itertools.product(range(S * A), repeat=H)), dtype=np.int64
    ).reshape(-1, H)
    states, actions = pairs // A, pairs % A
    prob = rho[states[:, 0]] * np.prod(pi[states, actions], axis=1)
    for t in range(H - 1):
        prob = prob * P[states[:, t], actions[:, t], states[:, t + 1]]
    return {
        "states": states,
        "actions": actions,
        "prob": prob,
        "rewards": np.asarray(mdp.R)[states, actions],
    }


def _finite_horizon_J(mdp: Any, H: int, rho: np.ndarray) -> Any:
    """theta -> E[sum_{t<H} gamma^t r_t] by the backward recursion V_t = sum_a pi (R + gamma P V_{t+1})."""
    P, R, gamma = oracles.transitions(mdp), np.asarray(mdp.R), mdp.gamma

    def J(theta: np.ndarray) -> Any:
        pi = _softmax(theta)
        V = np.zeros(mdp.n_states, dtype=theta.dtype)
        for _ in range(H):
            V = np.einsum("sa,sa->s", pi, R + gamma * P @ V)
        return rho @ V

    return J


# ---------------------------------------------------------------------------- the theorem
@theorem(
    id="policy-gradient-theorem",
    title="The policy gradient theorem",
    statement=r"""
For a tabular softmax policy $\pi_\theta(a|s) = e^{\theta_{sa}} / \sum_b e^{\theta_{sb}}$ on a finite
MDP with $\gamma < 1$ and start distribution $\rho_0$, the gradient of
$J(\theta) = \rho_0^\top V^{\pi_\theta}$ is (writing $\pi$ for $\pi_\theta$)
$\nabla_\theta J = \frac{1}{1-\gamma}\sum_s d^\pi(s)\sum_a \pi(a|s)\,\nabla_\theta\log\pi(a|s)\,Q^\pi(s,a)$,
where $d^{\pi}(s) = (1-\gamma)\sum_{t\ge0}\gamma^t \Pr(s_t = s)$ is the normalized discounted
visitation: the solution of $d = (1-\gamma)\rho_0 + \gamma P_\pi^\top d$, a distribution. For the
softmax the sum over actions collapses to
$\partial J / \partial\theta_{sa} = d^{\pi}(s)\,\pi_\theta(a|s)\,A^{\pi}(s, a) / (1-\gamma)$ with
$A^\pi = Q^\pi - V^\pi$.
""",
    source=f"{NOTES}; {SUTTON_2000}, Theorem 1; {SB}, section 13.2, equation (13.5)",
    uses=("exact_policy_gradient", "discounted_visitation"),
    strategy=_tabular(),
    chapter="policy-gradients",
)
def check_policy_gradient_theorem(ex: dict[str, Any], impl: Any) -> None:
    mdp, theta, rho = ex["mdp"], ex["theta"], ex["rho0"]
    S, A, gamma = mdp.n_states, mdp.n_actions, mdp.gamma
    P, R = oracles.transitions(mdp), np.asarray(mdp.R)
    pi = _softmax(theta)
    # d^pi: the linear solve of a matrix whose inf-norm condition number is at most
    # (1 + gamma) / (1 - gamma) <= 200 has relative error <= S * eps * 200 < 1e-12; d is O(1)
    d = _array(
        call(impl, "discounted_visitation", mdp, pi.copy(), rho.copy()),
        (S,),
        "discounted_visitation",
    )
    tol_d = 1e-10
    if abs(float(d.sum()) - 1.0) > tol_d or float(d.min()) < -tol_d:
        raise TheoremViolation(
            f"discounted_visitation = {fmt(d)} is not a distribution (sum {float(d.sum())!r})"
        )
    residual = (
        d
        - (1 - gamma) * rho
        - gamma * np.einsum("s,st->t", d, np.einsum("sa,sat->st", pi, P))
    )
    _close(
        residual,
        np.zeros(S),
        tol_d,
        "d - (1 - gamma) rho0 - gamma P_pi^T d",
        f" for d = {fmt(d)}",
    )
    # The oracle: complex-step derivative of rho0^T V^pi through the linear solve. Both it and
    # the reference are linear solves whose inf-norm condition number is at most
    # (1 + gamma) / (1 - gamma) <= 200, so V^pi (of size <= R_max / (1 - gamma)) errs by at most
    # S eps 200 |V| < 3e-13 R_max / (1 - gamma), and the gradient, which divides advantages by
    # 1 - gamma, by 3e-13 R_max / (1 - gamma)^2: 1e-10 of that scale leaves a margin of 300.
    want = _complex_gradient(lambda tc: _eta(P, R, gamma, rho, _softmax(tc)), theta)
    tol = 1e-10 * (1.0 + _sup(R) / (1.0 - gamma) ** 2)
    got = _array(
        call(impl, "exact_policy_gradient", mdp, theta.copy(), rho.copy()),
        (S, A),
        "exact_policy_gradient",
    )
    _close(
        got,
        want,
        tol,
        "exact_policy_gradient",
        " (the complex-step derivative of rho0^T V^pi)",
    )
    # the theorem's right-hand side, with the implementation's d^pi and the oracle's Q^pi
    _, Q = _values(P, R, gamma, pi)
    rhs = sum(
        d[s] * pi[s, a] * Q[s, a] * _score(theta, s, a)
        for s in range(S)
        for a in range(A)
    ) / (1 - gamma)
    _close(
        rhs,
        want,
        tol,
        "(1/(1-gamma)) sum_s d(s) sum_a pi grad log pi Q",
        f" with d = {fmt(d)}",
    )


# ---------------------------------------------------------------------------- the baseline
@theorem(
    id="unbiased-baseline",
    title="A baseline leaves the policy gradient unbiased",
    statement=r"""
For the softmax policy and any baseline $b(s)$,
$\sum_a \pi_\theta(a|s)\,\nabla_\theta\log\pi_\theta(a|s)\,b(s) = 0$,
because $\sum_a \pi_\theta(a|s)\nabla_\theta\log\pi_\theta(a|s) = \nabla_\theta\sum_a\pi_\theta(a|s) = 0$.
Hence on an MDP with horizon $H$ the REINFORCE estimate
$\hat g = \sum_{t<H}\gamma^t\,\nabla_\theta\log\pi_\theta(a_t|s_t)\,(G_t - b_t(s_t))$, with the reward to go
$G_t = \sum_{k\ge0}\gamma^k r_{t+k}$ and any baseline $b_t(s_t)$ that depends on the time and the
state but not on the action, has expectation $\nabla_\theta J(\theta)$,
$J(\theta) = \mathbb E[\sum_{t<H}\gamma^t r_t]$, with the baseline and without it. The estimate
is the gradient of `reinforce_loss`, $-\frac1T\sum_t \log\pi_\theta(a_t|s_t)(G_t - b_t)$, times $-T$.
""",
    source=f"{NOTES}; {WILLIAMS}, Theorem 1; {SB}, section 13.4",
    uses=("softmax_policy", "softmax_score", "reward_to_go", "reinforce_loss"),
    strategy=_finite_horizon(),
    chapter="policy-gradients",
)
def check_unbiased_baseline(ex: dict[str, Any], impl: Any) -> None:
    mdp, H, theta, rho, b = ex["mdp"], ex["H"], ex["theta"], ex["rho0"], ex["baseline"]
    S, A, gamma = mdp.n_states, mdp.n_actions, mdp.gamma
    # the softmax itself: rows of probabilities, to rounding (eps per entry, a few roundings)
    pi = _array(call(impl, "softmax_policy", theta.copy()), (S, A), "softmax_policy")
    _close(pi, _softmax(theta), 1e-12, "softmax_policy", f" for theta = {fmt(theta)}")
    scores = {
        (s, a): _array(
            call(impl, "softmax_score", theta.copy(), s, a),
            (S, A),
            f"softmax_score(theta, {s}, {a})",
        )
        for s in range(S)
        for a in range(A)
    }
    # sum_a pi(a|s) score(s, a) b = 0: pi sums to 1 within A eps and |score| <= 1, so the sum
    # is below 4 A eps |b|
    for s in range(S):
        mean = sum(pi[s, a] * scores[s, a] for a in range(A)) * b[0, s]
        _close(
            mean,
            np.zeros((S, A)),
            1e-12 * (1.0 + abs(b[0, s])),
            f"sum_a pi(a|{s}) score({s}, a) b({s})",
        )
    # Every trajectory, as one stream of episodes of H steps.
    tr = _trajectories(mdp, H, theta, rho)
    N = tr["prob"].size
    r = tr["rewards"].ravel()
    end = np.zeros((N, H), dtype=bool)
    end[:, -1] = True
    G_want = np.zeros((N, H))
    acc = np.zeros(N)
    for t in range(H - 1, -1, -1):
        acc = tr["rewards"][:, t] + gamma * acc
        G_want[:, t] = acc
    scale = H * (1.0 + _sup(mdp.R))
    G = _array(
        call(impl, "reward_to_go", r.copy(), gamma, end.ravel()),
        (N * H,),
        "reward_to_go",
    )
    _close(
        G,
        G_want.ravel(),
        1e-12 * scale,
        "reward_to_go",
        " (sum_k gamma^k r_{t+k} within each episode)",
    )
    log_probs = _log_softmax(theta)[tr["states"], tr["actions"]].ravel()
    baseline = b[np.arange(H)[None, :], tr["states"]].ravel()
    loss = call(impl, "reinforce_loss", log_probs.copy(), G.copy(), baseline.copy())
    want_loss = -np.mean(log_probs * (G - baseline))
    _close(
        np.asarray(loss),
        want_loss,
        1e-12 * (1 + _sup(log_probs)) * (scale + _sup(b)),
        "reinforce_loss",
    )
    # E[g] = sum_tau p(tau) g(tau) = -T grad of reinforce_loss on the stream whose returns and
    # baselines are weighted by w_t = p(tau) gamma^t (the loss is linear in log_probs, so its
    # derivative along a direction v is loss(v) - loss(0): one call per entry of theta).
    w = (tr["prob"][:, None] * gamma ** np.arange(H)[None, :]).ravel()
    direction = np.stack(
        [
            scores[s, a]
            for s, a in zip(tr["states"].ravel(), tr["actions"].ravel(), strict=True)
        ]
    )
    want = _complex_gradient(_finite_horizon_J(mdp, H, rho), theta)
    # each estimate sums N H terms of size <= (scale + |b|) w_t, sum_t w_t <= H: rounding ~1e-15
    tol = 1e-10 * (scale + _sup(b)) * H
    for label, base in (("with", w * baseline), ("without", None)):
        zero = float(call(impl, "reinforce_loss", np.zeros(N * H), w * G, base))
        est = np.empty((S, A))
        for k in np.ndindex(S, A):
            v = direction[:, k[0], k[1]]
            est[k] = -(N * H) * (
                float(call(impl, "reinforce_loss", v.copy(), w * G, base)) - zero
            )
        _close(
            est,
            want,
            tol,
            f"E[REINFORCE estimate] {label} the baseline",
            " (the exact gradient of J)",
        )


@theorem(
    id="optimal-constant-baseline",
    title="The constant baseline of least variance",
    statement=r"""
For the whole-trajectory REINFORCE estimate $\hat g_b = (R(\tau) - b)\,g(\tau)$, with
$g(\tau) = \sum_t\nabla_\theta\log\pi_\theta(a_t|s_t)$ and $R(\tau) = \sum_t\gamma^t r_t$, every constant $b$
gives the same mean $\nabla_\theta J$, and the variance $\mathbb E\|\hat g_b\|^2 - \|\nabla_\theta J\|^2$ is a
parabola in $b$, minimized by $b^* = \mathbb E[\|g\|^2 R] / \mathbb E[\|g\|^2]$. The expected return
$\mathbb E[R] = \rho_0^\top V^\pi$ is a baseline of no smaller variance, and equal only when $\|g\|^2$ and
$R$ are uncorrelated. What is true of the value baseline $b(s_t) = V^\pi(s_t)$: it keeps the
estimate unbiased and makes $G_t - V^\pi(s_t)$ an estimate of the advantage $A^\pi(s_t, a_t)$.
What is not: it is not the variance-minimizing baseline in general; that one weights the
returns by $\|\nabla_\theta\log\pi_\theta(a|s)\|^2$, as $b^*$ does.
""",
    source=f"{NOTES}; {GREENSMITH}, section on baselines; Weaver and Tao (2001)",
    uses=("optimal_constant_baseline",),
    strategy=_finite_horizon(),
    chapter="policy-gradients",
)
def check_optimal_constant_baseline(ex: dict[str, Any], impl: Any) -> None:
    mdp, H, theta, rho = ex["mdp"], ex["H"], ex["theta"], ex["rho0"]
    gamma = mdp.gamma
    tr = _trajectories(mdp, H, theta, rho)
    p = tr["prob"]
    # g(tau) = sum_t grad log pi(a_t|s_t): row s_t gains onehot(a_t) - pi(s_t) at each step
    pi, rows = _softmax(theta), np.arange(p.size)
    g = np.zeros((p.size, *theta.shape))
    for t in range(H):
        s_t, a_t = tr["states"][:, t], tr["actions"][:, t]
        g[rows, s_t] -= pi[s_t]
        g[rows, s_t, a_t] += 1.0
    g = g.reshape(p.size, -1)
    R = tr["rewards"] @ gamma ** np.arange(H)
    b = call(impl, "optimal_constant_baseline", g.copy(), R.copy(), p.copy())
    b = float(_array(b, (), "optimal_constant_baseline"))
    sq = np.einsum("nd,nd->n", g, g)
    alpha = float(p @ sq)

    def variance(c: float) -> float:
        est = (R - c)[:, None] * g
        return float(p @ np.einsum("nd,nd->n", est, est) - np.sum((p @ est) ** 2))

    if alpha == 0.0:  # every score is zero: every baseline has variance zero
        return
    b_star = float((p * sq) @ R) / alpha
    # b* is a ratio of two weighted sums of N terms; the numerator's rounding is below
    # N eps sum p |g|^2 |R|, so b* errs by at most that over alpha: 1e-9 of it is generous
    tol = 1e-9 * (1.0 + float((p * sq) @ np.abs(R)) / alpha)
    if abs(b - b_star) > tol:
        raise TheoremViolation(
            f"optimal_constant_baseline = {b!r}, expected E[|g|^2 R] / E[|g|^2] = {b_star!r} "
            f"(variance {variance(b)!r} against {variance(b_star)!r}; tolerance {tol:.3g})"
        )
    mean_return = float(p @ R)
    # the variance is the parabola alpha (c - b*)^2 + const: its values at b and at E[R] differ by
    # alpha ((E[R] - b*)^2 - (b - b*)^2) >= -alpha tol^2 plus the rounding of the two sums
    slack = 1e-9 * (1.0 + float(p @ (sq * R**2)))
    if variance(b) > variance(mean_return) + slack:
        raise TheoremViolation(
            f"the baseline {b!r} has variance {variance(b)!r}, more than {variance(mean_return)!r} of E[R] = "
            f"{mean_return!r}"
        )


# ---------------------------------------------------------------------------- GAE
@st.composite
def _advantage_streams(draw: Any) -> dict[str, Any]:
    T = draw(st.integers(1, 10))
    # each step ends its episode by termination (1), by truncation (2), or not at all (0)
    ends = draw(hnp.arrays(np.int64, (T,), elements=st.sampled_from([0, 0, 1, 2])))
    values = draw(hnp.arrays(np.float64, (T,), elements=st.floats(-10, 10, width=32)))
    final = draw(hnp.arrays(np.float64, (T,), elements=st.floats(-10, 10, width=32)))
    end = ends > 0
    # within an episode the next state's value is the next step's value; at an episode end it
    # is the value of the final observation (used only at a truncation), as a rollout records it
    cont = np.append(~end[:-1], False)
    next_values = np.where(cont, np.roll(values, -1), final)
    return {
        "rewards": draw(
            hnp.arrays(np.float64, (T,), elements=st.floats(-10, 10, width=32))
        ),
        "values": values,
        "next_values": next_values,
        "terminated": ends == 1,
        "episode_end": end,
        "gamma": draw(st.one_of(st.sampled_from([0.0, 0.99, 1.0]), st.floats(0, 1))),
        "lam": draw(st.one_of(st.sampled_from([0.0, 1.0, 0.95]), st.floats(0, 1))),
    }


def _segments(end: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) of each episode of the stream (the last may be unfinished)."""
    stops = [int(t) + 1 for t in np.flatnonzero(end)]
    if not stops or stops[-1] != end.size:
        stops.append(end.size)
    return list(zip([0, *stops[:-1]], stops, strict=True))


@theorem(
    id="gae-limits",
    title="GAE's limits: the TD error, the Monte Carlo advantage, the lambda-return",
    statement=r"""
The generalized advantage estimate $\hat A_t = \sum_{k\ge0}(\gamma\lambda)^k\delta_{t+k}$, summed within
$t$'s episode, with $\delta_t = r_t + \gamma(1 - \mathrm{terminated}_t)V(s_{t+1}) - V(s_t)$, is the TD error
$\delta_t$ for $\lambda = 0$; for $\lambda = 1$ it is the Monte Carlo return minus the value,
$\sum_k\gamma^k r_{t+k} + \gamma^{n}V(s_{t+n}) - V(s_t)$, which bootstraps from the final observation
$s_{t+n}$ of an episode cut by a time limit and not of one that terminated; in general it is the
$\lambda$-return $G^\lambda_t$ of the episode minus $V(s_t)$. Nothing leaks across an episode end: the
estimates of an episode do not depend on the rewards or values of the episodes after it.
""",
    source=f"{NOTES}; {GAE}, equations (16)-(18); {SB}, section 12.1, equation (12.3)",
    uses=("gae", "reward_to_go"),
    strategy=_advantage_streams(),
    chapter="policy-gradients",
)
def check_gae_limits(ex: dict[str, Any], impl: Any) -> None:
    r, v, nv = ex["rewards"], ex["values"], ex["next_values"]
    term, end, gamma, lam = ex["terminated"], ex["episode_end"], ex["gamma"], ex["lam"]
    T = r.size

    def advantages(
        lam_: float, r_: np.ndarray = r, v_: np.ndarray = v, nv_: np.ndarray = nv
    ) -> np.ndarray:
        out = call(
            impl,
            "gae",
            r_.copy(),
            v_.copy(),
            nv_.copy(),
            term.copy(),
            end.copy(),
            gamma,
            lam_,
        )
        return _array(out, (T,), f"gae(lam = {lam_})")

    # the quantities are sums of at most T = 10 terms of size <= 30: rounding below 1e-13
    tol = 1e-9 * (1.0 + _sup(r) + _sup(v) + _sup(nv))
    bootstrap = gamma * np.where(term, 0.0, nv)
    delta = r + bootstrap - v
    _close(
        advantages(0.0),
        delta,
        tol,
        "gae with lambda = 0",
        f", the TD errors (gamma = {gamma})",
    )
    last = np.zeros(T, dtype=bool)
    last[[stop - 1 for _, stop in _segments(end)]] = True
    mc = call(
        impl, "reward_to_go", r + np.where(last, bootstrap, 0.0), gamma, end.copy()
    )
    mc = _array(mc, (T,), "reward_to_go")
    _close(
        advantages(1.0),
        mc - v,
        tol,
        "gae with lambda = 1",
        " (the bootstrapped Monte Carlo return minus V)",
    )
    want = np.empty(T)
    for start, stop in _segments(end):
        seg = slice(start, stop)
        discount = gamma * (1.0 - term[seg])
        want[seg] = ref.lambda_returns(r[seg], discount, nv[seg], lam) - v[seg]
    got = advantages(lam)
    _close(
        got,
        want,
        tol,
        f"gae with lambda = {lam}",
        " (the lambda-return of reference.td minus V)",
    )
    if np.any(end[:-1]):
        first = int(np.flatnonzero(end)[0]) + 1
        later = np.arange(T) >= first
        # change every reward and value after the first episode (keeping next_values consistent)
        r2 = np.where(later, r + 1.0, r)
        v2 = np.where(later, -v - 1.0, v)
        nv2 = np.where(later, -nv - 1.0, nv)
        nv2[first - 1] = nv[
            first - 1
        ]  # the first episode's final observation is its own
        moved = advantages(lam, r2, v2, nv2)
        _close(
            moved[:first],
            got[:first],
            tol,
            "the first episode's gae after changing the later episodes",
        )


# ---------------------------------------------------------------------------- trust regions
@theorem(
    id="performance-difference",
    title="The performance difference lemma",
    statement=r"""
For any two policies $\pi, \pi'$ of a finite MDP with $\gamma < 1$ and $\eta(\pi) = \rho_0^\top V^\pi$,
$\eta(\pi') - \eta(\pi) = \frac{1}{1-\gamma}\,\mathbb E_{s\sim d^{\pi'},\,a\sim\pi'(\cdot|s)}[A^{\pi}(s, a)]$,
with
$d^{\pi'}$ the normalized discounted visitation of the *new* policy and $A^\pi = Q^\pi - V^\pi$ the
advantage of the *old* one.
""",
    source=f"{NOTES}; {KAKADE}, Lemma 6.1; {TRPO}, equation (1)",
    uses=("discounted_visitation", "policy_value", "policy_q"),
    strategy=_policy_pairs(),
    chapter="trust-regions",
)
def check_performance_difference(ex: dict[str, Any], impl: Any) -> None:
    mdp, pi, pi_new, rho = ex["mdp"], ex["pi_old"], ex["pi_new"], ex["rho0"]
    S, A, gamma = mdp.n_states, mdp.n_actions, mdp.gamma
    P, R = oracles.transitions(mdp), np.asarray(mdp.R)
    lhs = float(_eta(P, R, gamma, rho, pi_new) - _eta(P, R, gamma, rho, pi))
    d_new = _array(
        call(impl, "discounted_visitation", mdp, pi_new.copy(), rho.copy()),
        (S,),
        "discounted_visitation",
    )
    V = _array(call(impl, "policy_value", mdp, pi.copy()), (S,), "policy_value")
    Q = _array(call(impl, "policy_q", mdp, pi.copy()), (S, A), "policy_q")
    rhs = float(d_new @ np.einsum("sa,sa->s", pi_new, Q - V[:, None])) / (1.0 - gamma)
    # values are at most R_max / (1 - gamma); solves of condition <= 200 and the division by
    # 1 - gamma leave errors below 1e-12 of R_max / (1 - gamma)^2
    tol = 1e-9 * (1.0 + _sup(R) / (1.0 - gamma) ** 2)
    if abs(lhs - rhs) > tol:
        raise TheoremViolation(
            f"eta(pi') - eta(pi) = {lhs!r}, but (1/(1-gamma)) E_(d^pi', pi')[A^pi] = {rhs!r} "
            f"(d^pi' = {fmt(d_new)}, V^pi = {fmt(V)}; tolerance {tol:.3g})"
        )


def _fisher(pi: np.ndarray, d: np.ndarray, damping: float) -> np.ndarray:
    """F = sum_s d(s) sum_a pi(a|s) score score^T + damping I of the tabular softmax, (SA, SA)."""
    S, A = pi.shape
    F = damping * np.eye(S * A)
    for s in range(S):
        block = np.diag(pi[s]) - np.outer(pi[s], pi[s])  # E_a[score score^T] of row s
        F[s * A : (s + 1) * A, s * A : (s + 1) * A] += d[s] * block
    return F


@theorem(
    id="trpo-lower-bound",
    title="TRPO's lower bound and its natural-gradient step",
    statement=r"""
With the surrogate $L_\pi(\pi') = \eta(\pi) + \frac{1}{1-\gamma}\sum_s d^{\pi}(s)\sum_a\pi'(a|s)A^\pi(s, a)$
(the old policy's visitation in place of the new one's),
$\eta(\pi') \ge L_\pi(\pi') - \frac{4\epsilon\gamma}{(1-\gamma)^2}\alpha^2$ for all policies
$\pi, \pi'$, where $\alpha = \max_s D_{TV}(\pi(\cdot|s)\,\|\,\pi'(\cdot|s))$ and
$\epsilon = \max_{s,a}|A^\pi(s, a)|$. The natural gradient step
$s = \sqrt{2\delta / (g^\top F^{-1}g)}\;F^{-1}g$, with $F^{-1}g$ solved by conjugate gradient
from products $Fv$ alone, equals the one from a dense solve and meets the quadratic KL constraint
$\frac12 s^\top F s = \delta$.
""",
    source=f"{NOTES}; {TRPO}, Theorem 1, equation (9) and Appendix C",
    uses=("surrogate_advantage", "conjugate_gradient_step"),
    strategy=_policy_pairs(),
    chapter="trust-regions",
)
def check_trpo_lower_bound(ex: dict[str, Any], impl: Any) -> None:
    mdp, pi, pi_new, rho = ex["mdp"], ex["pi_old"], ex["pi_new"], ex["rho0"]
    gamma = mdp.gamma
    P, R = oracles.transitions(mdp), np.asarray(mdp.R)
    V, Q = _values(P, R, gamma, pi)
    adv = Q - V[:, None]
    d = _visitation(P, gamma, rho, pi)
    want = float(d @ np.einsum("sa,sa->s", pi_new, adv)) / (1.0 - gamma)
    got = float(
        _array(
            call(
                impl, "surrogate_advantage", mdp, pi.copy(), pi_new.copy(), rho.copy()
            ),
            (),
            "surrogate",
        )
    )
    tol = 1e-9 * (1.0 + _sup(R) / (1.0 - gamma) ** 2)  # as in performance-difference
    if abs(got - want) > tol:
        raise TheoremViolation(
            f"surrogate_advantage = {got!r}, expected L_pi(pi') - eta(pi) = "
            f"(1/(1-gamma)) E_(d^pi, pi')[A^pi] = {want!r} (tolerance {tol:.3g})"
        )
    improvement = float(_eta(P, R, gamma, rho, pi_new) - _eta(P, R, gamma, rho, pi))
    alpha = float(np.max(0.5 * np.abs(pi - pi_new).sum(axis=1)))
    eps = float(np.max(np.abs(adv)))
    bound = got - 4.0 * eps * gamma * alpha**2 / (1.0 - gamma) ** 2
    if improvement < bound - tol:
        raise TheoremViolation(
            f"eta(pi') - eta(pi) = {improvement!r} is below the bound "
            f"L - 4 eps gamma alpha^2 / (1 - gamma)^2 = {bound!r} "
            f"(surrogate {got!r}, eps = {eps!r}, alpha = {alpha!r})"
        )
    # The natural-gradient step against a dense solve. F is the damped Fisher matrix of the
    # softmax at d^pi, eigenvalues in [damping, damping + 1], so its condition number is at
    # most 1001; cg stops at residual 1e-10 |g| (the reference's rtol), so F^-1 g errs by at
    # most 1e-7 of its size, and the step, a scaling of it, by about as much.
    F = _fisher(pi, d, ex["damping"])
    g, delta = ex["g"], ex["max_kl"]
    step = call(
        impl, "conjugate_gradient_step", lambda v: F @ np.asarray(v), g.copy(), delta
    )
    step = _array(step, g.shape, "conjugate_gradient_step")
    if not np.any(g):
        _close(step, np.zeros_like(g), 0.0, "conjugate_gradient_step for g = 0")
        return
    x = np.linalg.solve(F, g)
    want_step = np.sqrt(2.0 * delta / float(g @ x)) * x
    _close(
        step,
        want_step,
        1e-6 * _sup(want_step),
        "conjugate_gradient_step",
        " (sqrt(2 delta / g^T F^-1 g) F^-1 g)",
    )
    kl = 0.5 * float(step @ F @ step)
    if abs(kl - delta) > 1e-5 * delta:
        raise TheoremViolation(
            f"the step's quadratic KL (1/2) s^T F s = {kl!r}, expected max_kl = {delta!r}"
        )


# ---------------------------------------------------------------------------- PPO
@st.composite
def _ppo_batches(draw: Any) -> dict[str, Any]:
    n = draw(st.integers(1, 8))
    epsilon = draw(st.one_of(st.sampled_from([0.2, 0.1]), st.floats(0.01, 0.5)))
    special = st.sampled_from([0.0, 1.0, 1.0 - epsilon, 1.0 + epsilon])
    ratio = draw(
        hnp.arrays(np.float64, (n,), elements=st.one_of(special, st.floats(0.0, 5.0)))
    )
    adv = draw(
        hnp.arrays(
            np.float64,
            (n,),
            elements=st.one_of(st.sampled_from([0.0, 1.0, -1.0]), st.floats(-1e3, 1e3)),
        )
    )
    A = draw(st.integers(1, 4))
    logits = st.one_of(st.floats(-5, 5), st.floats(-1e3, 1e3))
    return {
        "ratio": ratio,
        "advantages": adv,
        "epsilon": epsilon,
        "p_logits": draw(hnp.arrays(np.float64, (n, A), elements=logits)),
        "q_logits": draw(hnp.arrays(np.float64, (n, A), elements=logits)),
        "shift": draw(st.floats(-100, 100)),
    }


@theorem(
    id="ppo-clip",
    title="PPO's clipped objective is a pessimistic bound",
    statement=r"""
With $r$ the probability ratio $\pi_\theta(a|s) / \pi_{\theta_{old}}(a|s)$, $A$ an advantage and
$0 < \epsilon < 1$,
the clipped objective $\ell(r) = \min(rA, \operatorname{clip}(r, 1-\epsilon, 1+\epsilon)A)$ satisfies
$\ell(r) \le rA$ for every $r \ge 0$ and $A$; at $r = 1$ it equals $rA$ and its derivative in $r$ is $A$,
the derivative of $rA$; and its derivative is zero where the clip is active in the direction of
$A$ ($r > 1+\epsilon$ with $A > 0$, or $r < 1-\epsilon$ with $A < 0$) and $A$ elsewhere. The KL divergence of
two categorical policies, $\mathrm{KL}(p\,\|\,q) = \sum_a p(a)\log(p(a)/q(a))$, is $\ge 0$, and $0$ when
$p = q$ (logits equal up to a constant).
""",
    source=f"{NOTES}; {PPO}, equations (6)-(8) and Figure 1",
    uses=("ppo_clip_objective", "categorical_kl"),
    strategy=_ppo_batches(),
    chapter="trust-regions",
)
def check_ppo_clip(ex: dict[str, Any], impl: Any) -> None:
    r, A, eps = ex["ratio"], ex["advantages"], ex["epsilon"]
    n = r.size
    obj = _array(
        call(impl, "ppo_clip_objective", r.copy(), A.copy(), eps),
        (n,),
        "ppo_clip_objective",
    )
    # min(rA, clip(r) A) is computed with two roundings of |rA| <= 5e3
    tol = 1e-12 * (1.0 + np.abs(r * A))
    if np.any(obj > r * A + tol):
        i = int(np.argmax(obj - r * A - tol))
        raise TheoremViolation(
            f"ppo_clip_objective({r[i]!r}, {A[i]!r}) = {obj[i]!r} > r A = {r[i] * A[i]!r}"
        )
    at_one = _array(
        call(impl, "ppo_clip_objective", np.ones(n), A.copy(), eps),
        (n,),
        "ppo_clip_objective(1, A)",
    )
    _close(at_one, A, 0.0, "ppo_clip_objective at r = 1", f" = A (epsilon = {eps})")
    # Central differences with step h: exact on each linear piece up to rounding 4 eps |rA| / h;
    # points within 2h of a kink (1 +- eps) or of r = 0 are skipped, and r = 1 is always tested.
    h = 1e-6
    # The example's ratios, r = 1, and a grid of ratios over [0.05, 3] with advantages of both
    # signs, so that every piece of the objective (each side of each kink, with A > 0 and A < 0)
    # is tested whatever the example's ratios are.
    grid = np.linspace(0.05, 3.0, 60)
    size = 1.0 + float(np.max(np.abs(A)))
    grid_A = np.repeat([-1.0, 1.0, -size, size], grid.size)
    rr = np.concatenate([r, np.ones(n), np.tile(grid, 4)])
    AA = np.concatenate([A, A, grid_A])
    far = (
        (np.abs(rr - (1 - eps)) > 2 * h)
        & (np.abs(rr - (1 + eps)) > 2 * h)
        & (rr > 2 * h)
    )
    rr, AA = rr[far], AA[far]
    if rr.size:
        up = _array(
            call(impl, "ppo_clip_objective", rr + h, AA.copy(), eps),
            rr.shape,
            "ppo_clip_objective",
        )
        down = _array(
            call(impl, "ppo_clip_objective", rr - h, AA.copy(), eps),
            rr.shape,
            "ppo_clip_objective",
        )
        slope = (up - down) / (2 * h)
        clipped = ((AA > 0) & (rr > 1 + eps)) | ((AA < 0) & (rr < 1 - eps))
        want = np.where(clipped, 0.0, AA)
        bad = np.abs(slope - want) > 1e-15 * (1 + 6 * np.abs(AA)) / h + 1e-7 * np.abs(
            AA
        )
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            raise TheoremViolation(
                f"d/dr ppo_clip_objective at r = {rr[i]!r}, A = {AA[i]!r} (epsilon = {eps}) is {slope[i]!r}, "
                f"expected {want[i]!r} ({'the clip is active' if clipped[i] else 'the unclipped rA'})"
            )
    p, q = ex["p_logits"], ex["q_logits"]
    kl = _array(
        call(impl, "categorical_kl", p.copy(), q.copy()), (n,), "categorical_kl"
    )
    lp, lq = _log_softmax(p), _log_softmax(q)
    want_kl = np.sum(np.exp(lp) * (lp - lq), axis=1)
    # the log-probabilities are exact to eps (1 + |logits|), and so is each term of the sum
    scale = 1.0 + np.max(np.abs(p), axis=1) + np.max(np.abs(q), axis=1)
    _close(
        kl,
        want_kl,
        1e-12 * float(np.max(scale)),
        "categorical_kl",
        f" for logits {fmt(p)} and {fmt(q)}",
    )
    # Gibbs' inequality: KL >= 0, up to the same rounding (a correct sum of p (log p - log q)
    # over equal distributions can come out as -1e-16)
    if np.any(kl < -1e-12 * scale):
        raise TheoremViolation(f"categorical_kl = {fmt(kl)} has negative entries")
    same = _array(
        call(impl, "categorical_kl", p.copy(), p + ex["shift"]),
        (n,),
        "categorical_kl(p, p + c)",
    )
    _close(
        same,
        np.zeros(n),
        1e-12 * float(np.max(scale) + abs(ex["shift"])),
        "categorical_kl(p, p + c)",
    )
