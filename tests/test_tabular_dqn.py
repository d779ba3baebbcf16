"""``reference.tabular_dqn``: DQN with one-hot features, the loop of the book's
overestimation figure (``book/dqn.md``).

The step it takes is judged by ``dqn-is-q-learning``, ``dqn-converges-on-tabular`` and
``gradients-match-finite-differences``; these tests check the loop around it: the buffer,
the target copies and the bookkeeping.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from seeds import rng as seeded_rng

import reference as ref
from reference.envs import maximization_bias_mdp

MAX_BIAS_A = 2  # state A of the maximization-bias MDP (reference/envs/episodic.py)


class Logged:
    """The environment, with every transition it makes recorded."""

    def __init__(self, env: Any) -> None:
        self.env, self.log = env, []
        self.observation_space, self.action_space = (
            env.observation_space,
            env.action_space,
        )
        self.gamma = env.gamma

    def reset(self, *, seed: Any = None) -> Any:
        s, info = self.env.reset(seed=seed)
        self.s = int(s)
        return s, info

    def step(self, a: int) -> Any:
        s1, r, term, trunc, info = self.env.step(a)
        self.log.append((self.s, int(a), float(r), bool(term), int(s1)))
        self.s = int(s1)
        return s1, r, term, trunc, info


def test_one_transition_buffers_synced_every_step_are_q_learning() -> None:
    """batch 1, buffer 1, target copied every step: each step is the Q-learning update of the
    transition just made, in order (Q(s, a) += alpha (r + gamma_t max Q(s') - Q(s, a)))."""
    env = Logged(maximization_bias_mdp())
    alpha, Q0 = 0.3, np.random.default_rng(0).normal(size=(4, 10))
    res = ref.tabular_dqn(
        env, 60, np.random.default_rng(1), alpha=alpha, epsilon=0.5, Q0=Q0,
        batch_size=1, buffer_size=1, target_every=1,
    )  # fmt: skip
    Q = Q0.copy()
    for s, a, r, term, s1 in env.log:
        Q[s, a] += alpha * (r + (0.0 if term else 1.0) * Q[s1].max() - Q[s, a])
    np.testing.assert_allclose(res.Q, Q, rtol=0, atol=1e-12)
    assert res.Q_history.shape == (60, 4, 10)
    np.testing.assert_array_equal(res.Q_history[-1], res.Q)
    assert res.episode_lengths.sum() == len(env.log)


def test_the_target_table_lags_until_it_is_copied() -> None:
    """With a target copied every C steps, a step bootstraps from Q as it was at the last
    copy: replaying the logged transitions with a lagged table and the same minibatches
    (a buffer of one transition, batch 1) gives the loop's Q; the unlagged replay does not."""
    env = Logged(maximization_bias_mdp())
    alpha, C = 0.5, 7
    Q0 = np.random.default_rng(2).normal(size=(4, 10))
    res = ref.tabular_dqn(
        env, 80, np.random.default_rng(3), alpha=alpha, epsilon=1.0, Q0=Q0,
        batch_size=1, buffer_size=1, target_every=C,
    )  # fmt: skip

    def replay(lag: bool) -> np.ndarray:
        Q, target = Q0.copy(), Q0.copy()
        for t, (s, a, r, term, s1) in enumerate(env.log, start=1):
            boot = (target if lag else Q)[s1].max()
            Q[s, a] += alpha * (r + (0.0 if term else 1.0) * boot - Q[s, a])
            if t % C == 0:
                target = Q.copy()
        return Q

    np.testing.assert_allclose(res.Q, replay(lag=True), rtol=0, atol=1e-12)
    assert np.abs(res.Q - replay(lag=False)).max() > 1e-3


def test_bad_input_is_refused_and_inputs_are_not_modified() -> None:
    env = maximization_bias_mdp()
    Q0 = np.zeros((4, 10))
    for kwargs in ({"batch_size": 0}, {"buffer_size": 0}, {"target_every": 0}):
        with pytest.raises(ValueError, match=next(iter(kwargs))):
            ref.tabular_dqn(env, 3, np.random.default_rng(0), **kwargs)
    with pytest.raises(ValueError, match="alpha"):
        ref.tabular_dqn(env, 3, np.random.default_rng(0), alpha=-1.0)
    with pytest.raises(ValueError, match="double"):
        ref.tabular_dqn(env, 3, np.random.default_rng(0), double="yes")
    ref.tabular_dqn(env, 20, np.random.default_rng(0), Q0=Q0, batch_size=4)
    assert not Q0.any()


RUNS = 100


@pytest.mark.statistical
def test_dqn_overestimates_the_value_of_its_greedy_policy() -> None:
    """On the maximization-bias MDP (V*(A) = 0, going left is worth -0.1), DQN's estimate
    max_a Q(A, a) after 400 episodes exceeds the true value of its own greedy policy at A.

    Measured on 3 sets of 100 runs: the gap g = estimate - V^greedy(A) has mean 0.10-0.12
    and standard deviation 0.09-0.10, so the standard error of the mean is about 0.01 and
    the mean lies 10 standard errors above 0. The test asserts mean - 5 se > 0: by the CLT
    (100 independent runs) a false failure needs the sample mean to fall 5 standard errors
    below its expectation or further, probability below 3e-7.
    """
    env = maximization_bias_mdp()
    gaps = []
    for run in range(RUNS):
        res = ref.tabular_dqn(
            env, 400, seeded_rng(9000 + run), alpha=0.1, epsilon=0.1,
            batch_size=8, buffer_size=1000, target_every=200,
        )  # fmt: skip
        q_a = res.Q[MAX_BIAS_A, :2]
        true = -0.1 if q_a[0] > q_a[1] else 0.0
        gaps.append(q_a.max() - true)
    g = np.array(gaps)
    se = g.std(ddof=1) / np.sqrt(RUNS)
    assert g.mean() - 5 * se > 0, (g.mean(), se)
