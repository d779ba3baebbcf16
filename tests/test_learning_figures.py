"""Sutton & Barto's figures of model-free learning, reproduced and checked.

Each test reruns the computation of a figure of book/td_prediction.md, book/td_control.md or
book/double_q.md with fixed seeds (so the numbers are deterministic) and fewer runs than the
book's (which averages 100 or 10,000 runs), and asserts the shape the book reports with
tolerances wide enough for the extra noise of few runs; each test cites its figure.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np
import pytest

from reference import (
    PredictionResult,
    double_q_learning,
    greedy_rollout,
    lambda_return_prediction,
    mc_prediction,
    n_step_td_prediction,
    q_learning,
    sarsa,
    td0_prediction,
    td_lambda_prediction,
    value_iteration,
)
from reference.envs import (
    CLIFF_GOAL,
    CLIFF_START,
    MAX_BIAS_LEFT,
    cliff_walking,
    maximization_bias_mdp,
    notes_gridworld,
    random_walk,
    random_walk_values,
)


def _rms(history: np.ndarray, V_true: np.ndarray) -> np.ndarray:
    return np.sqrt(((history[:, 1:-1] - V_true[1:-1]) ** 2).mean(axis=1))


def test_example_6_2_td_learns_faster_than_mc_on_the_random_walk() -> None:
    """Sutton & Barto (2018), Example 6.2 (right): after 100 episodes TD(0) with alpha = 0.05
    is at an RMS error of about 0.05, below every constant-alpha MC curve, and MC with
    alpha = 0.01 is the slowest curve. The book's constant-alpha MC, equation (6.1), is
    every-visit (``first_visit=False``), as in the chapter's figure."""
    env, pol, V_true = random_walk(), np.zeros(7, dtype=np.int64), random_walk_values()
    V0 = np.r_[0.0, [0.5] * 5, 0.0]
    runs = 20

    def curve(algo: Callable[..., PredictionResult], alpha: float) -> np.ndarray:
        return np.mean(
            [
                _rms(algo(env, pol, 100, np.random.default_rng(r), alpha=alpha, V0=V0).history, V_true)
                for r in range(runs)
            ],
            axis=0,
        )

    td_05, td_15 = curve(td0_prediction, 0.05), curve(td0_prediction, 0.15)
    every_visit = functools.partial(mc_prediction, first_visit=False)
    mc_01, mc_04 = curve(every_visit, 0.01), curve(every_visit, 0.04)
    assert td_05[0] == mc_01[0] == pytest.approx(np.sqrt(np.mean((0.5 - V_true[1:-1]) ** 2)))  # one start
    assert 0.02 <= td_05[100] <= 0.07
    assert td_05[50:].mean() < mc_04[50:].mean() - 0.01
    assert mc_01[50:].mean() > td_15[50:].mean() + 0.03
    # Ten disjoint sets of 20 runs put mc_01[100] at 0.090-0.112 (mean 0.099, standard
    # deviation 0.007 between sets): the band is that mean +- 5 of those deviations.
    assert 0.064 <= mc_01[100] <= 0.134


def test_example_6_2_values_after_100_episodes() -> None:
    """Sutton & Barto (2018), Example 6.2 (left): after 100 episodes of TD(0), alpha = 0.1, the
    estimates lie close to the true values 1/6, ..., 5/6 (the book's curve is within about 0.1)."""
    res = td0_prediction(
        random_walk(),
        np.zeros(7, dtype=np.int64),
        100,
        np.random.default_rng(0),
        alpha=0.1,
        V0=np.r_[0, [0.5] * 5, 0],
    )
    np.testing.assert_allclose(res.V[1:-1], random_walk_values()[1:-1], atol=0.15)
    np.testing.assert_allclose(res.history[0, 1:-1], 0.5)


def _first_ten_episodes_error(
    run: Callable[[np.random.Generator], PredictionResult], V_true: np.ndarray
) -> float:
    return float(np.mean([_rms(run(np.random.default_rng(r)).history[1:], V_true).mean() for r in range(5)]))


def test_figure_7_2_intermediate_n_is_best() -> None:
    """Sutton & Barto (2018), Figure 7.2: on the 19-state walk, the RMS error over the first 10
    episodes is smallest for intermediate n; n = 4 reaches about 0.25 (at alpha near 0.4),
    below the best of n = 1 (about 0.35) and of n = 16 (about 0.3)."""
    env, pol = random_walk(19, left_reward=-1.0), np.zeros(21, dtype=np.int64)
    V_true = random_walk_values(19, left_reward=-1.0)
    best = {
        n: min(
            _first_ten_episodes_error(
                lambda rng, n=n, a=a: n_step_td_prediction(env, pol, n, 10, rng, alpha=a), V_true
            )
            for a in (0.1, 0.4, 0.8)
        )
        for n in (1, 4, 16)
    }
    assert 0.2 <= best[4] <= 0.3
    assert best[4] < best[1] - 0.05
    assert best[4] < best[16] - 0.02


def test_figure_12_3_intermediate_lambda_is_best() -> None:
    """Sutton & Barto (2018), Figure 12.3: the offline lambda-return algorithm on the 19-state
    walk does best at intermediate lambda (about 0.25 near lambda = 0.8), better than
    lambda = 0 (TD(0)) and lambda = 1 (Monte Carlo)."""
    env, pol = random_walk(19, left_reward=-1.0), np.zeros(21, dtype=np.int64)
    V_true = random_walk_values(19, left_reward=-1.0)
    best = {
        lam: min(
            _first_ten_episodes_error(
                lambda rng, lam=lam, a=a: lambda_return_prediction(env, pol, lam, 10, rng, alpha=a), V_true
            )
            for a in (0.2, 0.4, 0.8)
        )
        for lam in (0.0, 0.8, 1.0)
    }
    assert 0.2 <= best[0.8] <= 0.3
    assert best[0.8] < best[0.0] - 0.05
    assert best[0.8] < best[1.0] - 0.05


def test_q_learning_on_the_notes_gridworld_finds_the_shortest_path() -> None:
    """The notes' 5x5 GridWorld (book/td_control.md): the greedy policy of Q-learning reaches
    the goal in 8 steps, the Manhattan distance along the free top row and right column,
    and its discounted return from the start is V*(start) from value iteration."""
    env = notes_gridworld()
    V_star = value_iteration(env.mdp).V
    start = env.layout.state_of((0, 0))
    for seed in (0, 1, 2):
        res = q_learning(env, 300, np.random.default_rng(seed), alpha=0.5, epsilon=0.1)
        path, _ = greedy_rollout(env, res.Q)
        assert len(path) - 1 == 8, [env.layout.cells[s] for s in path]
        assert env.layout.cells[path[-1]] == (4, 4)
        steps = zip(path[:-1], path[1:], strict=True)
        rewards = [env.R_sas[s, int(np.argmax(res.Q[s])), t] for s, t in steps]
        discounted = sum(0.9**k * r for k, r in enumerate(rewards))
        assert discounted == np.float64(V_star[start]) or abs(discounted - V_star[start]) < 1e-9


def test_example_6_6_sarsa_is_safe_and_q_learning_is_optimal() -> None:
    """Sutton & Barto (2018), Example 6.6 (cliff walking, epsilon = 0.1, alpha = 0.5): SARSA's
    online sum of rewards settles near -25, Q-learning's near -50 (it falls off the cliff while
    exploring along the edge); Q-learning's greedy path is the optimal 13-step one (return
    -13), SARSA's is longer and safer."""
    env = cliff_walking()
    runs = {
        name: [algo(env, 300, np.random.default_rng(r), alpha=0.5, epsilon=0.1) for r in range(4)]
        for name, algo in (("sarsa", sarsa), ("q", q_learning))
    }
    online = {name: np.mean([r.episode_returns[100:] for r in rs]) for name, rs in runs.items()}
    assert -35.0 <= online["sarsa"] <= -15.0
    assert -75.0 <= online["q"] <= -35.0
    assert online["sarsa"] > online["q"] + 10.0
    for res in runs["q"]:
        path, ret = greedy_rollout(env, res.Q)
        assert (len(path) - 1, ret) == (13, -13.0)
    safe = 0
    for res in runs["sarsa"]:
        path, ret = greedy_rollout(env, res.Q)
        cells = [env.layout.cells[s] for s in path]
        # the safe path: up to the top row, along it, and down the last column (17 steps)
        if cells[-1] == CLIFF_GOAL and len(path) - 1 == 17 and ret == -17.0 and min(r for r, _ in cells) == 0:
            safe += 1
    # SARSA's greedy policy is only as good as the states its behaviour visits: in a seeded run
    # it may loop in a rarely visited state; at least three of the four take the safe path
    assert safe >= 3
    assert value_iteration(env.mdp).V[env.layout.state_of(CLIFF_START)] == -13.0


def test_figure_6_5_double_q_learning_avoids_the_maximization_bias() -> None:
    """Sutton & Barto (2018), Figure 6.5: Q-learning goes left from A far more often than the
    optimal 5% early on (the book's curve peaks above 50% within the first few dozen
    episodes) and recovers only slowly; Double Q-learning stays near 5-10% throughout."""
    env = maximization_bias_mdp()
    runs = 50

    def left(algo: Callable[..., object]) -> np.ndarray:
        return np.mean(
            [
                algo(env, 300, np.random.default_rng(r), alpha=0.1, epsilon=0.1).initial_actions
                == MAX_BIAS_LEFT
                for r in range(runs)
            ],  # type: ignore[attr-defined]
            axis=0,
        )

    q, dq = left(q_learning), left(double_q_learning)
    assert np.convolve(q[:50], np.ones(5) / 5, mode="valid").max() >= 0.5
    assert q[250:].mean() <= 0.25
    assert dq[:50].mean() < q[:50].mean() - 0.2
    assert dq[200:].mean() <= 0.12


def test_replacing_traces_are_stable_where_accumulating_traces_overshoot() -> None:
    """Sutton & Barto (1998), section 7.8 (book/td_prediction.md): online TD(0.8) on the
    19-state walk; at alpha = 1 accumulating traces overshoot (error above 0.8 here) while
    replacing traces stay near their best (below 0.45); at alpha = 0.4 both are near 0.25."""
    env, pol = random_walk(19, left_reward=-1.0), np.zeros(21, dtype=np.int64)
    V_true = random_walk_values(19, left_reward=-1.0)

    def error(trace: str, alpha: float) -> float:
        return _first_ten_episodes_error(
            lambda rng: td_lambda_prediction(env, pol, 0.8, 10, rng, alpha=alpha, trace=trace), V_true
        )

    assert error("accumulating", 1.0) > 0.8
    assert error("replacing", 1.0) < 0.45
    for trace in ("accumulating", "replacing"):
        assert 0.2 <= error(trace, 0.4) <= 0.3
