"""The jitted DQN agent: deterministic for a seed, its step is Q-learning's (fast), and it
solves CartPole-v1 (slow).

The slow test is marked ``slow_deep`` (skipped by the default run; ``pytest -m slow_deep``):
DQN with rl-baselines3-zoo's CartPole hyperparameters, and Double DQN with the same ones but a
target copy every 100 steps instead of 10, 3 seeds each, 50k environment steps of the
jax.numpy CartPole; then the greedy policy's mean return over 100 episodes of Gymnasium's own
CartPole-v1 must be >= 475 (Gymnasium's reward threshold for CartPole-v1).

Measured on 2 loaded cores: 30-162 s per run, about 50 s of CPU each (all 6 runs: 11 min,
all passing). Double DQN with C = 10 stayed at 201 and 234 on seeds 0 and 1: its target
network is then almost the online one, and the double estimator's selection and evaluation
are no longer independent.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import reference as ref
from reference.dqn_agent import DQNConfig, _loss, greedy_returns_gymnasium, train_dqn

TINY = DQNConfig(
    total_steps=400, buffer_size=200, batch_size=8, learning_starts=50, target_every=20, hidden=(8,)
)


def test_training_is_deterministic_for_a_seed_and_learns_something() -> None:
    a, b, c = train_dqn(TINY, 0), train_dqn(TINY, 0), train_dqn(TINY, 1)
    same = [
        np.array_equal(x, y)
        for x, y in zip(jax.tree.leaves(a.params), jax.tree.leaves(b.params), strict=True)
    ]
    assert all(same)
    np.testing.assert_array_equal(a.episode_returns, b.episode_returns)
    assert not all(
        np.array_equal(x, y)
        for x, y in zip(jax.tree.leaves(a.params), jax.tree.leaves(c.params), strict=True)
    )
    # the learning curve is the returns of finished episodes: positive integers up to 500,
    # ending at increasing steps, whose lengths add up to at most the steps taken
    assert a.episode_returns.size >= 1 and np.all(a.episode_returns >= 1) and np.all(a.episode_returns <= 500)
    assert np.all(np.diff(a.episode_ends) > 0) and a.episode_returns.sum() <= TINY.total_steps
    np.testing.assert_array_equal(np.diff(np.concatenate([[0], a.episode_ends])), a.episode_returns)


def test_greedy_returns_are_gymnasium_episode_lengths() -> None:
    """The greedy policy of untrained parameters plays real Gymnasium episodes: each return is
    the episode's length, between 8 (the fastest a pole can fall, Gymnasium's CartPole
    from its reset range) and 500 (the time limit)."""
    params = train_dqn(TINY, 0).params  # compiled already by the test above
    g = greedy_returns_gymnasium(params, episodes=5)
    assert g.shape == (5,) and np.all((g >= 8) & (g <= 500)) and np.all(g == np.round(g))


CONFIGS = {"dqn": DQNConfig(), "double-dqn": DQNConfig(double=True, target_every=100)}


@pytest.mark.slow_deep
@pytest.mark.parametrize("agent", sorted(CONFIGS))
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_dqn_solves_cartpole(seed: int, agent: str) -> None:
    res = train_dqn(CONFIGS[agent], seed)
    returns = greedy_returns_gymnasium(res.params, episodes=100, seed=10_000)
    assert returns.mean() >= 475, (
        f"{agent}, seed {seed}: greedy mean return {returns.mean():.1f} over 100 episodes"
    )


S, A = 4, 3
_GRAD = jax.jit(jax.grad(_loss), static_argnums=3)


@given(
    hnp.arrays(np.float64, (S, A), elements=st.floats(-10, 10)),
    st.integers(0, S - 1),
    st.integers(0, A - 1),
    st.floats(-10, 10),
    st.integers(0, S - 1),
    st.booleans(),
    st.floats(0.0, 1.0),
    st.floats(0.01, 1.0),
)
def test_one_dqn_step_with_one_hot_features_is_a_q_learning_update(
    W: np.ndarray, s: int, a: int, r: float, s_next: int, terminated: bool, gamma: float, alpha: float
) -> None:
    """With one-hot state features and no hidden layer (Q(s, .) = W[s], a table), the current
    transition as the batch, the target network equal to the online one and one SGD step of
    size alpha on the agent's loss (1/2) delta^2, DQN's update is tabular Q-learning's:
    Q(s, a) += alpha (r + gamma (1 - terminated) max_a' Q(s', a') - Q(s, a)), via
    reference.q_learning_td_error. Only W is stepped (the bias is held at 0, or Q would not
    be a table)."""
    cfg = DQNConfig(gamma=gamma, hidden=())
    with jax.enable_x64(True):
        params = [{"w": jnp.asarray(W), "b": jnp.zeros(A)}]
        eye = np.eye(S)
        batch = (
            jnp.asarray(eye[[s]]), jnp.asarray([a]), jnp.asarray([r]),
            jnp.asarray(eye[[s_next]]), jnp.asarray([float(terminated)]),
        )  # fmt: skip
        grads = _GRAD(params, params, batch, cfg)
        W_next = W - alpha * np.asarray(grads[0]["w"])
    delta = ref.q_learning_td_error(W[s], a, r, gamma * (1.0 - terminated), W[s_next])
    Q_next = W.copy()
    Q_next[s, a] += alpha * delta
    np.testing.assert_allclose(W_next, Q_next, rtol=0, atol=1e-12)
