"""The array math of deep Q-learning: targets, losses, the dueling head, target-network updates
and the categorical (C51) projection (pure numpy functions of arrays).

These are the equations of the DQN family written once, as numpy, so that Hypothesis can
call them thousands of times; the jitted training code uses the same equations in
``jax.numpy`` (:mod:`reference.dqn_jax`), and ``tests/test_dqn_jax.py`` pins the two together.

Conventions are those of :mod:`reference.td`: a batch of transitions (s_tm1, a_tm1, r_t,
discount_t, s_t), with ``discount_t = gamma * (1 - terminated)``, so a transition into a
terminal state never bootstraps, while a time-limit truncation keeps ``discount_t = gamma``.
``q_t`` holds the action values of s_t, shape (B, A).

Sources: Mnih et al. (2015), "Human-level control through deep reinforcement learning"
(DQN, its target network and error clipping); van Hasselt, Guez and Silver (2016), "Deep
reinforcement learning with double Q-learning"; Wang et al. (2016), "Dueling network
architectures for deep reinforcement learning"; Lillicrap et al. (2016), "Continuous control
with deep reinforcement learning" (Polyak target updates); Bellemare, Dabney and Munos
(2017), "A distributional perspective on reinforcement learning" (C51, Algorithm 1);
CS229 notes, deep-dive on DQN.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ._validate import real_array
from .bellman import policy_matrix
from .mdp import TabularMDP

__all__ = [
    "dqn_targets",
    "double_dqn_targets",
    "huber_loss",
    "huber_grad",
    "linear_dqn_step",
    "dueling_q",
    "polyak_update",
    "hard_update",
    "categorical_projection",
    "distributional_backup",
    "noisy_linear",
]


def _batch(
    r_t: Any, discount_t: Any, q: Any, name: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(r_t (B,), discount_t (B,), q (B, A)), checked: one reward and discount per row of q."""
    r = real_array(r_t, "r_t", ndim=1)
    d = real_array(discount_t, "discount_t", ndim=1)
    qq = real_array(q, name, ndim=2)
    if d.shape != r.shape:
        raise ValueError(
            f"discount_t must have the shape of r_t {r.shape}, got {d.shape}"
        )
    if qq.shape[0] != r.shape[0] or qq.shape[1] == 0:
        raise ValueError(
            f"{name} must have shape ({r.shape[0]}, A) with A >= 1, got {qq.shape}"
        )
    if np.any((d < 0) | (d > 1)):
        i = int(np.flatnonzero((d < 0) | (d > 1))[0])
        raise ValueError(f"discount_t[{i}] = {float(d[i])!r} is not in [0, 1]")
    return r, d, qq


def dqn_targets(r_t: Any, discount_t: Any, q_t: Any) -> np.ndarray:
    """y = r_t + discount_t * max_a Q(s_t, a; theta^-): the DQN target, shape (B,).

    Mnih et al. (2015), Methods, equation (2) and Algorithm 1: ``q_t`` comes from the
    *target* network theta^-, a copy of the online parameters refreshed every C steps (or
    by :func:`polyak_update`). The loss is (1/2)(y - Q(s_tm1, a_tm1; theta))^2 (or its Huber
    version, :func:`huber_loss`), with y held fixed: no gradient flows through y.
    Checked by ``double-dqn-reduces`` and ``n-step-targets`` (n = 1).
    """
    r, d, q = _batch(r_t, discount_t, q_t, "q_t")
    return r + d * q.max(axis=1)


def double_dqn_targets(
    r_t: Any, discount_t: Any, q_t_target: Any, q_t_online: Any
) -> np.ndarray:
    """y = r_t + discount_t * Q(s_t, argmax_a Q(s_t, a; theta); theta^-): Double DQN, shape (B,).

    van Hasselt, Guez and Silver (2016), equation (4): the online network theta chooses the
    action and the target network theta^- values it, the double estimator of van Hasselt
    (2010) with the target network as the second estimate. Ties go to the lowest action.
    Checked by ``double-dqn-reduces``.
    """
    r, d, q_target = _batch(r_t, discount_t, q_t_target, "q_t_target")
    q_online = real_array(q_t_online, "q_t_online", ndim=2)
    if q_online.shape != q_target.shape:
        raise ValueError(
            f"q_t_online must have the shape of q_t_target {q_target.shape}, got {q_online.shape}"
        )
    a_star = q_online.argmax(axis=1)
    return r + d * np.take_along_axis(q_target, a_star[:, None], axis=1)[:, 0]


def _kappa(kappa: Any) -> float:
    if isinstance(kappa, bool) or not isinstance(
        kappa, (int, float, np.integer, np.floating)
    ):
        raise ValueError(f"kappa must be a positive number, got {kappa!r}")
    if not (np.isfinite(kappa) and kappa > 0):
        raise ValueError(f"kappa must be a positive finite number, got {kappa!r}")
    return float(kappa)


def huber_loss(delta: Any, kappa: float = 1.0) -> np.ndarray:
    """L_kappa(delta) = delta^2 / 2 if |delta| <= kappa, else kappa (|delta| - kappa / 2); elementwise.

    Huber (1964). Mnih et al. (2015, Methods, "Training details") clip the TD error's
    *derivative* to [-1, 1]; the loss whose derivative that is is this one with kappa = 1
    (:func:`huber_grad`). Quadratic near 0, linear in the tails, continuously differentiable.
    Checked by ``huber-is-clipped-error``.
    """
    x = real_array(delta, "delta")
    k = _kappa(kappa)
    a = np.abs(x)
    return np.where(a <= k, 0.5 * x**2, k * (a - 0.5 * k))


def huber_grad(delta: Any, kappa: float = 1.0) -> np.ndarray:
    """dL_kappa/d delta = clip(delta, -kappa, kappa): DQN's error clipping (Mnih et al. 2015).

    Checked by ``huber-is-clipped-error`` (against central differences of :func:`huber_loss`).
    """
    x = real_array(delta, "delta")
    k = _kappa(kappa)
    return np.clip(x, -k, k)


def linear_dqn_step(
    theta: Any,
    theta_target: Any,
    phi_tm1: Any,
    a_tm1: Any,
    r_t: Any,
    discount_t: Any,
    phi_t: Any,
    alpha: float,
    *,
    double: bool = False,
    kappa: float | None = None,
    weights: Any = None,
) -> np.ndarray:
    """One DQN gradient step for a linear Q, Q(s, a; theta) = phi(s)^T theta[:, a]: the new theta.

    The notes' loss and its gradient (Mnih et al. 2015, Algorithm 1), on a minibatch of B
    transitions with features ``phi_tm1`` (B, d) and ``phi_t`` (B, d)::

        y_b     = r_b + discount_b max_a phi_t[b]^T theta^-[:, a]          (dqn_targets)
                  (double: r_b + discount_b phi_t[b]^T theta^-[:, argmax_a phi_t[b]^T theta[:, a]])
        delta_b = y_b - phi_tm1[b]^T theta[:, a_b]
        L(theta) = (1/B) sum_b w_b l(delta_b),  l = delta^2 / 2 (or huber_loss with kappa)
        theta'  = theta - alpha grad L = theta + (alpha / B) sum_b w_b l'(delta_b) phi_tm1[b] e_{a_b}^T

    with y held fixed (the semi-gradient: the target network theta^- = ``theta_target`` is a
    constant of the step) and l'(delta) = delta, or clip(delta, -kappa, kappa) (:func:`huber_grad`).
    ``weights`` w (B,) >= 0 are prioritized replay's importance weights (default 1). With
    one-hot features phi(s) = e_s, theta is the Q table and one step on one transition with
    theta^- = theta is one Q-learning update (``dqn-is-q-learning``); with the expected
    transition batch it is relaxed value iteration (``dqn-converges-on-tabular``). Checked by
    those two and ``gradients-match-finite-differences``. theta is (d, A); a copy is returned.
    """
    th = real_array(theta, "theta", ndim=2)
    tt = real_array(theta_target, "theta_target", ndim=2)
    if tt.shape != th.shape:
        raise ValueError(
            f"theta_target must have the shape of theta {th.shape}, got {tt.shape}"
        )
    d_feat, A = th.shape
    f0 = real_array(phi_tm1, "phi_tm1", ndim=2)
    f1 = real_array(phi_t, "phi_t", ndim=2)
    for name, f in (("phi_tm1", f0), ("phi_t", f1)):
        if f.shape[1] != d_feat:
            raise ValueError(
                f"{name} must have shape (B, {d_feat}) for theta of shape {th.shape}, got {f.shape}"
            )
    B = f0.shape[0]
    if f1.shape[0] != B or B == 0:
        raise ValueError(
            f"phi_tm1 and phi_t must hold the same B >= 1 rows, got {f0.shape} and {f1.shape}"
        )
    a = np.asarray(a_tm1)
    if a.shape != (B,) or not np.issubdtype(a.dtype, np.integer):
        raise ValueError(f"a_tm1 must be {B} integer actions, got {a_tm1!r}")
    if np.any((a < 0) | (a >= A)):
        raise ValueError(f"a_tm1 has an action outside 0..{A - 1}: {a_tm1!r}")
    if (
        isinstance(alpha, bool)
        or not isinstance(alpha, (int, float, np.integer, np.floating))
        or not (np.isfinite(alpha) and alpha > 0)
    ):
        raise ValueError(f"alpha must be a positive finite number, got {alpha!r}")
    w = np.ones(B) if weights is None else real_array(weights, "weights", ndim=1)
    if w.shape != (B,) or np.any(w < 0):
        raise ValueError(f"weights must be {B} nonnegative numbers, got {weights!r}")
    q_t_target = f1 @ tt
    if double:
        y = double_dqn_targets(r_t, discount_t, q_t_target, f1 @ th)
    else:
        y = dqn_targets(r_t, discount_t, q_t_target)
    delta = y - (f0 @ th)[np.arange(B), a]
    g = delta if kappa is None else huber_grad(delta, kappa)
    coef = np.zeros((B, A))
    coef[np.arange(B), a] = alpha * w * g / B
    return th + f0.T @ coef


def dueling_q(v: Any, adv: Any, aggregator: str = "mean") -> np.ndarray:
    """The dueling head's aggregation of a value stream V(s) and an advantage stream A(s, a).

    Wang et al. (2016), equations (8) and (9):

        max:  Q(s, a) = V(s) + (A(s, a) - max_a' A(s, a'))
        mean: Q(s, a) = V(s) + (A(s, a) - (1/|A|) sum_a' A(s, a'))

    Subtracting the max (or the mean) makes V identifiable from Q: with ``max``, V = max_a Q;
    with ``mean``, V is the mean of Q over the actions. The paper uses ``mean`` in its
    experiments (it is more stable); both are here. ``v`` has shape (...,), ``adv`` (..., A).
    Checked by ``dueling-identifiability``.
    """
    value = real_array(v, "v")
    a = real_array(adv, "adv")
    if a.ndim == 0 or a.shape[-1] == 0 or a.shape[:-1] != value.shape:
        raise ValueError(
            f"adv must have shape v.shape + (A,) = {value.shape} + (A,), got {a.shape}"
        )
    if aggregator == "mean":
        baseline = a.mean(axis=-1, keepdims=True)
    elif aggregator == "max":
        baseline = a.max(axis=-1, keepdims=True)
    else:
        raise ValueError(f"aggregator must be 'mean' or 'max', got {aggregator!r}")
    return value[..., None] + (a - baseline)


def _same_arrays(target: Any, online: Any) -> tuple[np.ndarray, np.ndarray]:
    t = real_array(target, "target")
    o = real_array(online, "online")
    if t.shape != o.shape:
        raise ValueError(
            f"target and online must have one shape, got {t.shape} and {o.shape}"
        )
    return t, o


def polyak_update(target: Any, online: Any, tau: float) -> np.ndarray:
    """theta^- <- (1 - tau) theta^- + tau theta: a soft (Polyak) target-network update.

    Lillicrap et al. (2016), Algorithm 1 (tau = 0.001 there). tau = 1 is the hard copy of
    DQN; tau = 0 leaves the target unchanged. After k updates towards a fixed theta,
    theta^- - theta shrinks by (1 - tau)^k. One parameter array at a time (the jax version,
    :func:`reference.dqn_jax.polyak_update`, maps it over a parameter pytree).
    Checked by ``target-updates``.
    """
    t, o = _same_arrays(target, online)
    if (
        isinstance(tau, bool)
        or not isinstance(tau, (int, float, np.integer, np.floating))
        or not 0 <= tau <= 1
    ):
        raise ValueError(f"tau must be a number in [0, 1], got {tau!r}")
    return (1.0 - tau) * t + tau * o


def hard_update(target: Any, online: Any, step: int, period: int) -> np.ndarray:
    """theta^- <- theta when step is a multiple of C = ``period``, else theta^- unchanged.

    Mnih et al. (2015), Algorithm 1: "Every C steps reset Q_hat = Q". A copy is returned
    either way (inputs are never modified). Checked by ``target-updates``.
    """
    t, o = _same_arrays(target, online)
    for name, x, low in (("step", step, 0), ("period", period, 1)):
        if isinstance(x, bool) or not isinstance(x, (int, np.integer)) or x < low:
            raise ValueError(f"{name} must be an integer >= {low}, got {x!r}")
    return (o if step % period == 0 else t).copy()


def categorical_projection(z: Any, p_t: Any, r_t: Any, discount_t: Any) -> np.ndarray:
    """Phi T z: the C51 projection of the distribution of r_t + discount_t Z onto the support z.

    Bellemare, Dabney and Munos (2017), Algorithm 1 and equation (7): atom z_j of the
    shifted distribution moves to Tz_j = clip(r_t + discount_t z_j, V_min, V_max), and its
    probability p_j is split between the two support atoms around it in proportion to
    closeness:

        (Phi T Z)_i = sum_j [1 - |Tz_j - z_i| / Delta z]_0^1 p_j,   Delta z = (V_max - V_min) / (K - 1).

    ``z`` is the support, K >= 2 evenly spaced increasing atoms; ``p_t`` (B, K) are
    probabilities on it (the target network's distribution at the greedy next action);
    ``r_t`` and ``discount_t`` are (B,). Returns (B, K) probabilities. The hat-function form
    above (as in rlax's ``categorical_l2_project``) is the paper's floor/ceil split written
    without an index scatter; it also covers an atom landing exactly on z_i (l = u), where
    Algorithm 1 as printed drops the mass. Checked by ``categorical-projection``.
    """
    atoms = real_array(z, "z", ndim=1)
    K = atoms.size
    if K < 2:
        raise ValueError(f"the support z needs at least 2 atoms, got {K}")
    dz = (atoms[-1] - atoms[0]) / (K - 1)
    if not dz > 0 or not np.allclose(np.diff(atoms), dz, rtol=1e-9, atol=0):
        raise ValueError("the support z must be evenly spaced and increasing")
    p = real_array(p_t, "p_t", ndim=2)
    r = real_array(r_t, "r_t", ndim=1)
    d = real_array(discount_t, "discount_t", ndim=1)
    if p.shape[1] != K or p.shape[0] != r.shape[0] or d.shape != r.shape:
        raise ValueError(
            f"p_t must be (B, {K}) and r_t, discount_t (B,), got {p.shape}, {r.shape}, {d.shape}"
        )
    if np.any(p < 0) or not np.allclose(p.sum(axis=1), 1.0, rtol=0, atol=1e-9):
        raise ValueError(
            "each row of p_t must be a probability distribution (non-negative, summing to 1)"
        )
    if np.any((d < 0) | (d > 1)):
        raise ValueError("discount_t must be in [0, 1]")
    # (B, K): atom j moved
    Tz = np.clip(r[:, None] + d[:, None] * atoms[None, :], atoms[0], atoms[-1])
    # (B, i, j)
    hat = np.clip(1.0 - np.abs(Tz[:, None, :] - atoms[None, :, None]) / dz, 0.0, 1.0)
    return np.einsum("bij,bj->bi", hat, p)


def distributional_backup(
    mdp: TabularMDP, policy: Any, atoms: Any, probs: Any
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """(T^pi Z)(s) = the law of R(s, A) + gamma Z(S'), A ~ pi(. | s), S' ~ P_sA.

    The distributional Bellman operator of a fixed policy (Bellemare, Dabney and Munos 2017,
    equation (1) with section 3.3's evaluation operator), on discrete return distributions:
    Z(s) puts probability ``probs[s][i]`` on the return ``atoms[s][i]``. The result's atoms
    for state s are R(s, a) + gamma z for every action a, successor s' and atom z of Z(s'),
    with probability pi(a | s) P_sa(s') p(z); terms of probability 0 are dropped and equal
    atoms merged, in increasing order. Its mean is the Bellman expectation backup of the
    means. Lemma 3 of the paper: T^pi is a gamma-contraction in the maximal Wasserstein
    metric, checked by ``distributional-contraction``.
    """
    if not isinstance(mdp, TabularMDP):
        raise ValueError(f"mdp must be a TabularMDP, got {type(mdp).__name__}")
    S = mdp.n_states
    pi = policy_matrix(mdp, policy)
    if len(atoms) != S or len(probs) != S:
        raise ValueError(f"atoms and probs must hold one distribution per state ({S})")
    zs, ps = [], []
    for s in range(S):
        z = real_array(atoms[s], f"atoms[{s}]", ndim=1)
        p = real_array(probs[s], f"probs[{s}]", ndim=1)
        if z.shape != p.shape or z.size == 0:
            raise ValueError(
                f"atoms[{s}] and probs[{s}] must be non-empty and of one length, "
                f"got {z.shape} and {p.shape}"
            )
        if np.any(p < 0) or abs(p.sum() - 1.0) > 1e-9:
            raise ValueError(f"probs[{s}] must be a probability distribution, got {p}")
        zs.append(z)
        ps.append(p)
    P = mdp.dense_P()
    new_atoms, new_probs = [], []
    A = mdp.n_actions
    for s in range(S):
        values, weights = [], []
        for a in range(A):
            for s2 in np.flatnonzero(pi[s, a] * P[s, a] > 0):
                values.append(mdp.R[s, a] + mdp.gamma * zs[s2])
                weights.append(pi[s, a] * P[s, a, s2] * ps[s2])
        v, w = np.concatenate(values), np.concatenate(weights)
        keep = w > 0
        merged, where = np.unique(v[keep], return_inverse=True)
        new_atoms.append(merged)
        new_probs.append(np.bincount(where, weights=w[keep], minlength=merged.size))
    return new_atoms, new_probs


def noisy_linear(
    x: Any, mu_w: Any, sigma_w: Any, mu_b: Any, sigma_b: Any, eps_in: Any, eps_out: Any
) -> np.ndarray:
    """y = x (mu_w + sigma_w * eps_w) + mu_b + sigma_b * eps_b: a noisy linear layer.

    Fortunato et al. (2018), "Noisy networks for exploration", equations (9)-(11), with
    factorized Gaussian noise: eps_w = f(eps_in) f(eps_out)^T and eps_b = f(eps_out),
    f(e) = sign(e) sqrt(|e|), for eps_in (n_in,) and eps_out (n_out,) standard normal draws.
    ``x`` is (..., n_in), ``mu_w`` and ``sigma_w`` (n_in, n_out), ``mu_b`` and ``sigma_b``
    (n_out,). f is odd, so negating eps_out negates the noise: the layer's mean over the
    noise is x mu_w + mu_b, the greedy network. :func:`reference.dqn_agent.noisy_linear_with_noise`
    is its jax twin (a test pins the two). Checked by ``noisy-linear-mean``.
    """
    xx = real_array(x, "x")
    w, sw = real_array(mu_w, "mu_w", ndim=2), real_array(sigma_w, "sigma_w", ndim=2)
    n_in, n_out = w.shape
    b, sb = real_array(mu_b, "mu_b", ndim=1), real_array(sigma_b, "sigma_b", ndim=1)
    e_in = real_array(eps_in, "eps_in", ndim=1)
    e_out = real_array(eps_out, "eps_out", ndim=1)
    if xx.ndim == 0 or xx.shape[-1] != n_in or sw.shape != w.shape:
        raise ValueError(
            f"x must be (..., {n_in}) and sigma_w {w.shape}, got {xx.shape} and {sw.shape}"
        )
    if b.shape != (n_out,) or sb.shape != (n_out,):
        raise ValueError(
            f"mu_b and sigma_b must be ({n_out},), got {b.shape}, {sb.shape}"
        )
    if e_in.shape != (n_in,) or e_out.shape != (n_out,):
        raise ValueError(
            f"eps_in must be ({n_in},) and eps_out ({n_out},), got {e_in.shape}, {e_out.shape}"
        )
    f_in = np.sign(e_in) * np.sqrt(np.abs(e_in))
    f_out = np.sign(e_out) * np.sqrt(np.abs(e_out))
    return xx @ (w + sw * np.outer(f_in, f_out)) + b + sb * f_out
