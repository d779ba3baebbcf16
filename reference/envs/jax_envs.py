"""Environments in ``jax.numpy``, for training loops that run as one jitted ``lax.scan``.

Each is a pair of pure functions, ``reset(key) -> (state, obs)`` and
``step(state, action) -> (state, obs, reward, terminated, truncated)``, with the state an
explicit pytree (no hidden attributes), so that ``jax.jit``, ``jax.vmap`` and ``lax.scan``
apply. They reproduce Gymnasium's environments step for step (``tests/test_jax_envs.py``
checks dynamics, rewards, termination and truncation against ``gymnasium.make(...)`` from
random states and actions); trained policies are then evaluated in Gymnasium itself.

Importing this module needs the ``deep`` extra (``pip install -e ".[deep]"``).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

__all__ = ["CartPoleState", "cartpole_reset", "cartpole_step", "CARTPOLE_MAX_STEPS"]

#: CartPole-v1's time limit (Gymnasium's registration: max_episode_steps=500).
CARTPOLE_MAX_STEPS = 500

# Gymnasium's CartPoleEnv constants (Barto, Sutton and Anderson 1983).
GRAVITY, MASS_CART, MASS_POLE, HALF_LENGTH, FORCE, TAU = 9.8, 1.0, 0.1, 0.5, 10.0, 0.02
TOTAL_MASS = MASS_CART + MASS_POLE
POLEMASS_LENGTH = MASS_POLE * HALF_LENGTH
THETA_LIMIT = 12 * 2 * jnp.pi / 360  # 12 degrees, in radians
X_LIMIT = 2.4


class CartPoleState(NamedTuple):
    physics: jax.Array  # (x, x_dot, theta, theta_dot)
    t: jax.Array  # steps taken in this episode (an int32 scalar)


def cartpole_reset(key: jax.Array) -> tuple[CartPoleState, jax.Array]:
    """A new episode: each of the four state variables uniform on [-0.05, 0.05] (as Gymnasium)."""
    physics = jax.random.uniform(key, (4,), minval=-0.05, maxval=0.05)
    return CartPoleState(physics, jnp.zeros((), jnp.int32)), physics


def cartpole_step(
    state: CartPoleState, action: jax.Array
) -> tuple[CartPoleState, jax.Array, jax.Array, jax.Array, jax.Array]:
    """One Euler step of the cart-pole equations of Gymnasium's CartPole-v1 (Florian 2007's
    corrected equations, as Gymnasium implements them):

        temp      = (F + m_p l theta_dot^2 sin theta) / (m_c + m_p)
        theta_acc = (g sin theta - cos theta temp) / (l (4/3 - m_p cos^2 theta / (m_c + m_p)))
        x_acc     = temp - m_p l theta_acc cos theta / (m_c + m_p)

    with F = +10 for action 1 and -10 for action 0, then x += tau x_dot, x_dot += tau x_acc,
    theta += tau theta_dot, theta_dot += tau theta_acc (tau = 0.02 s). Reward 1 on every step,
    including the one that terminates; terminated when |x| > 2.4 or |theta| > 12 degrees;
    truncated when the episode reaches 500 steps (the TimeLimit of CartPole-v1).
    """
    x, x_dot, theta, theta_dot = state.physics
    force = jnp.where(action == 1, FORCE, -FORCE)
    cos, sin = jnp.cos(theta), jnp.sin(theta)
    temp = (force + POLEMASS_LENGTH * theta_dot**2 * sin) / TOTAL_MASS
    theta_acc = (GRAVITY * sin - cos * temp) / (HALF_LENGTH * (4.0 / 3.0 - MASS_POLE * cos**2 / TOTAL_MASS))
    x_acc = temp - POLEMASS_LENGTH * theta_acc * cos / TOTAL_MASS
    physics = jnp.stack(
        [x + TAU * x_dot, x_dot + TAU * x_acc, theta + TAU * theta_dot, theta_dot + TAU * theta_acc]
    )
    t = state.t + 1
    terminated = (jnp.abs(physics[0]) > X_LIMIT) | (jnp.abs(physics[2]) > THETA_LIMIT)
    truncated = t >= CARTPOLE_MAX_STEPS
    reward = jnp.ones((), physics.dtype)
    return CartPoleState(physics, t), physics, reward, terminated, truncated
