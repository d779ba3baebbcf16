"""The jax.numpy CartPole equals Gymnasium's CartPole-v1 step for step.

From random states (anywhere inside the termination bounds, with velocities beyond what
an episode usually reaches), random step counts (near the time limit too) and random action
sequences, both environments step until Gymnasium ends the episode; the jax state must equal
Gymnasium's float64 state to rounding (1e-9 after at most 40 steps of the same float64
operations, whose rounding grows by at most a factor of about 1.1 per step), the float32
observations, rewards, terminations and truncations must be equal.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import jax
import numpy as np
from gymnasium.wrappers import TimeLimit
from hypothesis import given
from hypothesis import strategies as st

from reference.envs.jax_envs import CARTPOLE_MAX_STEPS, CartPoleState, cartpole_reset, cartpole_step

STEP = jax.jit(cartpole_step)  # compiled once per dtype, reused by every example
ENV = gym.make("CartPole-v1")


def _time_limit(env: Any) -> TimeLimit:
    while not isinstance(env, TimeLimit):
        env = env.env
    return env


states = st.tuples(
    st.floats(-2.4, 2.4), st.floats(-3.0, 3.0), st.floats(-0.2094, 0.2094), st.floats(-3.5, 3.5)
)
step_counts = st.one_of(
    st.integers(0, CARTPOLE_MAX_STEPS - 1), st.integers(CARTPOLE_MAX_STEPS - 5, CARTPOLE_MAX_STEPS - 1)
)


@given(states, step_counts, st.lists(st.integers(0, 1), min_size=1, max_size=40))
def test_cartpole_matches_gymnasium(physics: tuple[float, ...], t: int, actions: list[int]) -> None:
    ENV.reset(seed=0)
    ENV.unwrapped.state = np.array(physics, dtype=np.float64)  # type: ignore[attr-defined]
    _time_limit(ENV)._elapsed_steps = t
    with jax.enable_x64(True):
        state = CartPoleState(
            jax.numpy.asarray(physics, dtype=jax.numpy.float64), jax.numpy.asarray(t, jax.numpy.int32)
        )
        for i, a in enumerate(actions):
            obs, reward, terminated, truncated, _ = ENV.step(a)
            state, jobs, jreward, jterminated, jtruncated = STEP(state, jax.numpy.asarray(a))
            where = f"step {i} from state {physics}, t = {t}, action {a}"
            np.testing.assert_allclose(
                np.asarray(state.physics), ENV.unwrapped.state, rtol=0, atol=1e-9, err_msg=where
            )  # type: ignore[attr-defined]
            np.testing.assert_allclose(
                np.asarray(jobs).astype(np.float32), obs, rtol=1e-6, atol=1e-7, err_msg=where
            )
            assert float(jreward) == reward, where
            assert bool(jterminated) == terminated, where
            assert bool(jtruncated) == truncated, where
            if terminated or truncated:
                break


def test_reset_is_gymnasium_s_distribution() -> None:
    """Each state variable uniform on [-0.05, 0.05]: all inside, and spread over it (the
    chance that 400 uniform draws all miss a quarter of the interval is (3/4)^400 < 1e-49)."""
    keys = jax.random.split(jax.random.key(0), 100)
    states, obs = jax.vmap(cartpole_reset)(keys)
    x = np.asarray(obs)
    assert x.shape == (100, 4) and np.all(np.abs(x) <= 0.05)
    assert x.min() < -0.025 and x.max() > 0.025
    assert np.all(np.asarray(states.t) == 0)
    np.testing.assert_array_equal(
        np.asarray(cartpole_reset(jax.random.key(7))[1]), np.asarray(cartpole_reset(jax.random.key(7))[1])
    )


def test_truncation_at_the_time_limit() -> None:
    """From the upright rest state 20 steps before the limit, alternating pushes keep the pole
    up (it moves less than a degree in 20 steps); exactly the 20th step is truncated."""
    start = CARTPOLE_MAX_STEPS - 20
    state = CartPoleState(jax.numpy.zeros(4), jax.numpy.asarray(start, jax.numpy.int32))

    def body(s: CartPoleState, a: jax.Array) -> tuple[CartPoleState, tuple[jax.Array, jax.Array]]:
        s, _, _, term, trunc = cartpole_step(s, a)
        return s, (term, trunc)

    _, (term, trunc) = jax.lax.scan(body, state, jax.numpy.arange(20) % 2)
    assert not bool(term.any())
    assert np.flatnonzero(np.asarray(trunc)).tolist() == [19]
