"""Bug: a DQN step that also differentiates the target (the residual gradient), though the
target network's values are a constant of the step."""

import numpy as np


def linear_dqn_step(
    theta, theta_target, phi_tm1, a_tm1, r_t, discount_t, phi_t, alpha,
    *, double=False, kappa=None, weights=None,
):  # fmt: skip
    theta = np.asarray(theta, dtype=float)
    f0, f1 = np.asarray(phi_tm1, dtype=float), np.asarray(phi_t, dtype=float)
    a, B = np.asarray(a_tm1), f0.shape[0]
    d = np.asarray(discount_t, dtype=float)
    w = np.ones(B) if weights is None else np.asarray(weights, dtype=float)
    q_next = f1 @ np.asarray(theta_target, dtype=float)
    a_star = (f1 @ theta).argmax(axis=1) if double else q_next.argmax(axis=1)
    y = np.asarray(r_t, dtype=float) + d * q_next[np.arange(B), a_star]
    delta = y - (f0 @ theta)[np.arange(B), a]
    g = delta if kappa is None else np.clip(delta, -kappa, kappa)
    coef = np.zeros((B, theta.shape[1]))
    coef[np.arange(B), a] = alpha * w * g / B
    # BUG: the gradient of y through Q(s', a*) as well, as if theta_target were theta
    back = np.zeros_like(coef)
    back[np.arange(B), a_star] = -alpha * w * d * g / B
    return theta + f0.T @ coef + f1.T @ back
