"""Learning loops written independently of reference/learning.py, as a student would write
them from Sutton & Barto's boxes: other loops, other ways to draw the random numbers (a
fresh environment seed every episode, epsilon-greedy by a coin and a uniform action, ties
broken at random), backward returns. Correct, but never the reference's random streams: the
registry's theorems must accept them (tests/test_learning_algorithms.py).

The file is self-contained (numpy only), so that its source can also be graded in the
grader's sandbox.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Prediction:
    V: np.ndarray
    history: np.ndarray
    episode_returns: np.ndarray
    episode_lengths: np.ndarray


@dataclass(frozen=True)
class Control:
    Q: np.ndarray
    episode_returns: np.ndarray
    episode_lengths: np.ndarray
    initial_actions: np.ndarray


def _step_size(alpha: Any) -> Any:
    return alpha if callable(alpha) else (lambda t: float(alpha))


def _argmax(q: np.ndarray, rng: np.random.Generator) -> int:
    best = np.flatnonzero(q == q.max())
    return int(best[0] if best.size == 1 else rng.choice(best))


def _explore(q: np.ndarray, epsilon: float, rng: np.random.Generator) -> int:
    if rng.random() < epsilon:
        return int(rng.integers(q.size))
    return _argmax(q, rng)


def _act(policy: np.ndarray, s: int, rng: np.random.Generator) -> int:
    p = np.asarray(policy, dtype=float)
    if p.ndim == 1:
        return int(p[s])
    return int(rng.choice(p.shape[1], p=p[s] / p[s].sum()))


def _episode(
    env: Any, policy: np.ndarray, rng: np.random.Generator
) -> tuple[list[int], list[float]]:
    s, _ = env.reset(seed=int(rng.integers(2**31)))
    states, rewards = [int(s)], []
    done = False
    while not done:
        s, r, terminated, truncated, _ = env.step(_act(policy, states[-1], rng))
        states.append(int(s))
        rewards.append(float(r))
        done = terminated or truncated
    return states, rewards


def td0_prediction(
    env, policy, n_episodes, rng, *, alpha=0.1, gamma=None, V0=None, max_steps=10_000
):
    gamma = env.gamma if gamma is None else gamma
    step = _step_size(alpha)
    V = (
        np.array(V0, dtype=float)
        if V0 is not None
        else np.zeros(env.observation_space.n)
    )
    N = np.zeros(V.size, dtype=int)
    history, returns, lengths = [V.copy()], [], []
    for _ in range(n_episodes):
        s, _ = env.reset(seed=int(rng.integers(2**31)))
        total, t, done = 0.0, 0, False
        while not done:
            s2, r, terminated, truncated, _ = env.step(_act(policy, s, rng))
            target = r if terminated else r + gamma * V[s2]
            V[s] += step(N[s]) * (target - V[s])
            N[s] += 1
            total, t, s, done = total + r, t + 1, s2, terminated or truncated
        history.append(V.copy())
        returns.append(total)
        lengths.append(t)
    return Prediction(V, np.array(history), np.array(returns), np.array(lengths))


def mc_prediction(
    env,
    policy,
    n_episodes,
    rng,
    *,
    first_visit=True,
    alpha=None,
    gamma=None,
    V0=None,
    max_steps=10_000,
):
    """S&B's box "First-visit MC prediction": returns accumulated backward, t = T-1, ..., 0."""
    gamma = env.gamma if gamma is None else gamma
    V = (
        np.array(V0, dtype=float)
        if V0 is not None
        else np.zeros(env.observation_space.n)
    )
    step = (lambda t: 1.0 / (t + 1)) if alpha is None else _step_size(alpha)
    N = np.zeros(V.size, dtype=int)
    history, returns, lengths = [V.copy()], [], []
    for _ in range(n_episodes):
        states, rewards = _episode(env, policy, rng)
        G = 0.0
        for t in range(len(rewards) - 1, -1, -1):
            G = gamma * G + rewards[t]
            s = states[t]
            if first_visit and s in states[:t]:
                continue
            V[s] += step(N[s]) * (G - V[s])
            N[s] += 1
        history.append(V.copy())
        returns.append(sum(rewards))
        lengths.append(len(rewards))
    return Prediction(V, np.array(history), np.array(returns), np.array(lengths))


def td_lambda_prediction(
    env,
    policy,
    lambda_,
    n_episodes,
    rng,
    *,
    trace="accumulating",
    online=True,
    alpha=0.1,
    gamma=None,
    V0=None,
    max_steps=10_000,
):
    gamma = env.gamma if gamma is None else gamma
    step = _step_size(alpha)
    V = (
        np.array(V0, dtype=float)
        if V0 is not None
        else np.zeros(env.observation_space.n)
    )
    history, returns, lengths = [V.copy()], [], []
    for k in range(n_episodes):
        states, rewards = _episode(env, policy, rng)
        frozen, e, dV = V.copy(), np.zeros(V.size), np.zeros(V.size)
        for t, r in enumerate(rewards):
            s, s2 = states[t], states[t + 1]
            e *= gamma * lambda_
            e[s] = 1.0 if trace == "replacing" else e[s] + 1.0
            W = V if online else frozen
            last = t == len(rewards) - 1
            delta = r + (0.0 if last else gamma * W[s2]) - W[s]
            if online:
                V += step(k) * delta * e
            else:
                dV += step(k) * delta * e
        V += dV
        history.append(V.copy())
        returns.append(sum(rewards))
        lengths.append(len(rewards))
    return Prediction(V, np.array(history), np.array(returns), np.array(lengths))


def lambda_return_prediction(
    env,
    policy,
    lambda_,
    n_episodes,
    rng,
    *,
    sequential=True,
    alpha=0.1,
    gamma=None,
    V0=None,
    max_steps=10_000,
):
    """The forward view: G^lambda_t as the weighted sum of n-step returns, term by term."""
    gamma = env.gamma if gamma is None else gamma
    step = _step_size(alpha)
    V = (
        np.array(V0, dtype=float)
        if V0 is not None
        else np.zeros(env.observation_space.n)
    )
    history, returns, lengths = [V.copy()], [], []
    for k in range(n_episodes):
        states, rewards = _episode(env, policy, rng)
        T, frozen = len(rewards), V.copy()
        G_lambda = []
        for t in range(T):
            total = 0.0
            # G_{t:t+n}, bootstrapped unless it reaches the end
            for n in range(1, T - t + 1):
                G = sum(gamma**i * rewards[t + i] for i in range(n))
                if t + n < T:
                    G += gamma**n * frozen[states[t + n]]
                weight = (
                    (1 - lambda_) * lambda_ ** (n - 1)
                    if t + n < T
                    else lambda_ ** (T - t - 1)
                )
                total += weight * G
            G_lambda.append(total)
        if sequential:
            for t in range(T):
                V[states[t]] += step(k) * (G_lambda[t] - V[states[t]])
        else:
            for t in range(T):
                V[states[t]] += step(k) * (G_lambda[t] - frozen[states[t]])
        history.append(V.copy())
        returns.append(sum(rewards))
        lengths.append(T)
    return Prediction(V, np.array(history), np.array(returns), np.array(lengths))


def _window_return(rewards, tau, n, T, gamma):
    """R_{tau+1} + gamma R_{tau+2} + ... up to R_{min(tau+n, T)}, summed forwards (rewards[i] is R_i)."""
    return sum(
        gamma ** (i - tau - 1) * rewards[i]
        for i in range(tau + 1, int(min(tau + n, T)) + 1)
    )


def n_step_td_prediction(
    env, policy, n, n_episodes, rng, *, alpha=0.1, gamma=None, V0=None, max_steps=10_000
):
    """Sutton & Barto's box "n-step TD", the return summed forwards with powers of gamma."""
    gamma = env.gamma if gamma is None else gamma
    step = _step_size(alpha)
    V = (
        np.array(V0, dtype=float)
        if V0 is not None
        else np.zeros(env.observation_space.n)
    )
    N = np.zeros(V.size, dtype=int)
    history, returns, lengths = [V.copy()], [], []
    for _ in range(n_episodes):
        s, _ = env.reset(seed=int(rng.integers(2**31)))
        states, rewards, T, t = [int(s)], [0.0], float("inf"), 0
        while True:
            if t < T:
                s2, r, terminated, truncated, _ = env.step(_act(policy, states[t], rng))
                states.append(int(s2))
                rewards.append(float(r))  # rewards[i] is R_i
                if terminated or truncated:
                    T = t + 1
            tau = t - n + 1
            if tau >= 0:
                G = _window_return(rewards, tau, n, T, gamma)
                if tau + n < T:
                    G += gamma**n * V[states[tau + n]]
                V[states[tau]] += step(N[states[tau]]) * (G - V[states[tau]])
                N[states[tau]] += 1
            if tau == T - 1:
                break
            t += 1
        history.append(V.copy())
        returns.append(sum(rewards))
        lengths.append(len(rewards) - 1)
    return Prediction(V, np.array(history), np.array(returns), np.array(lengths))


def n_step_sarsa(
    env,
    n,
    n_episodes,
    rng,
    *,
    alpha=0.5,
    epsilon=0.1,
    gamma=None,
    Q0=None,
    max_steps=10_000,
):
    """Sutton & Barto's box "n-step Sarsa", the return summed forwards."""
    gamma = env.gamma if gamma is None else gamma
    step, eps = _step_size(alpha), _step_size(epsilon)
    S, A = env.observation_space.n, env.action_space.n
    Q = np.array(Q0, dtype=float) if Q0 is not None else np.zeros((S, A))
    N = np.zeros((S, A), dtype=int)
    returns, lengths, firsts = [], [], []
    for k in range(n_episodes):
        s, _ = env.reset(seed=int(rng.integers(2**31)))
        states, actions, rewards = [int(s)], [_explore(Q[s], eps(k), rng)], [0.0]
        firsts.append(actions[0])
        T, t = float("inf"), 0
        while True:
            if t < T:
                s2, r, terminated, truncated, _ = env.step(actions[t])
                states.append(int(s2))
                rewards.append(float(r))
                if terminated or truncated:
                    T = t + 1
                else:
                    actions.append(_explore(Q[s2], eps(k), rng))
            tau = t - n + 1
            if tau >= 0:
                G = _window_return(rewards, tau, n, T, gamma)
                if tau + n < T:
                    G += gamma**n * Q[states[tau + n], actions[tau + n]]
                sa = (states[tau], actions[tau])
                Q[sa] += step(N[sa]) * (G - Q[sa])
                N[sa] += 1
            if tau == T - 1:
                break
            t += 1
        returns.append(sum(rewards))
        lengths.append(len(rewards) - 1)
    return Control(Q, np.array(returns), np.array(lengths), np.array(firsts))


def _control(env, n_episodes, rng, alpha, epsilon, gamma, Q0, kind):
    gamma = env.gamma if gamma is None else gamma
    step, eps = _step_size(alpha), _step_size(epsilon)
    S, A = env.observation_space.n, env.action_space.n
    Q = np.array(Q0, dtype=float) if Q0 is not None else np.zeros((S, A))
    N = np.zeros((S, A), dtype=int)
    returns, lengths, firsts = [], [], []
    for k in range(n_episodes):
        s, _ = env.reset(seed=int(rng.integers(2**31)))
        a = _explore(Q[s], eps(k), rng)
        firsts.append(a)
        total, t, done = 0.0, 0, False
        while not done:
            s2, r, terminated, truncated, _ = env.step(a)
            a2 = None if terminated else _explore(Q[s2], eps(k), rng)
            if terminated:
                target = r
            elif kind == "sarsa":
                target = r + gamma * Q[s2, a2]
            elif kind == "expected_sarsa":
                # equation (6.9), the mean over the epsilon-greedy policy written out
                e, best = eps(k), np.flatnonzero(Q[s2] == Q[s2].max())
                target = r + gamma * (e * Q[s2].mean() + (1 - e) * Q[s2, best].mean())
            else:
                target = r + gamma * Q[s2].max()
            Q[s, a] += step(N[s, a]) * (target - Q[s, a])
            N[s, a] += 1
            total, t, done = total + r, t + 1, terminated or truncated
            s, a = s2, a2
        returns.append(total)
        lengths.append(t)
    return Control(Q, np.array(returns), np.array(lengths), np.array(firsts))


def expected_sarsa(
    env,
    n_episodes,
    rng,
    *,
    alpha=0.5,
    epsilon=0.1,
    gamma=None,
    Q0=None,
    max_steps=10_000,
):
    return _control(env, n_episodes, rng, alpha, epsilon, gamma, Q0, "expected_sarsa")


def q_learning(
    env,
    n_episodes,
    rng,
    *,
    alpha=0.5,
    epsilon=0.1,
    gamma=None,
    Q0=None,
    max_steps=10_000,
):
    return _control(env, n_episodes, rng, alpha, epsilon, gamma, Q0, "q_learning")


def sarsa(
    env,
    n_episodes,
    rng,
    *,
    alpha=0.5,
    epsilon=0.1,
    gamma=None,
    Q0=None,
    max_steps=10_000,
):
    return _control(env, n_episodes, rng, alpha, epsilon, gamma, Q0, "sarsa")


def double_q_learning(
    env,
    n_episodes,
    rng,
    *,
    alpha=0.5,
    epsilon=0.1,
    gamma=None,
    Q0=None,
    max_steps=10_000,
):
    """S&B's box "Double Q-learning", with a coin drawn before the step and ties at random."""
    gamma = env.gamma if gamma is None else gamma
    step, eps = _step_size(alpha), _step_size(epsilon)
    S, A = env.observation_space.n, env.action_space.n
    Q1 = np.array(Q0, dtype=float) if Q0 is not None else np.zeros((S, A))
    Q2 = Q1.copy()
    N1, N2 = np.zeros((S, A), dtype=int), np.zeros((S, A), dtype=int)
    returns, lengths, firsts = [], [], []
    for k in range(n_episodes):
        s, _ = env.reset(seed=int(rng.integers(2**31)))
        total, t, done = 0.0, 0, False
        while not done:
            first_table = rng.random() < 0.5
            a = _explore(Q1[s] + Q2[s], eps(k), rng)
            if t == 0:
                firsts.append(a)
            s2, r, terminated, truncated, _ = env.step(a)
            Qi, Qo, Ni = (Q1, Q2, N1) if first_table else (Q2, Q1, N2)
            target = r if terminated else r + gamma * Qo[s2, _argmax(Qi[s2], rng)]
            Qi[s, a] += step(Ni[s, a]) * (target - Qi[s, a])
            Ni[s, a] += 1
            total, t, done, s = total + r, t + 1, terminated or truncated, s2
        returns.append(total)
        lengths.append(t)
    return Control(
        (Q1 + Q2) / 2, np.array(returns), np.array(lengths), np.array(firsts)
    )


@dataclass(frozen=True)
class DQNControl(Control):
    Q_history: np.ndarray


def tabular_dqn(
    env,
    n_episodes,
    rng,
    *,
    alpha=0.1,
    epsilon=0.1,
    gamma=None,
    Q0=None,
    max_steps=10_000,
    batch_size=32,
    buffer_size=10_000,
    target_every=100,
    double=False,
):
    """Mnih et al. (2015), Algorithm 1, on a table: a list as the replay memory, the
    minibatch drawn with replacement, its mean TD error per entry, ties broken at random."""
    gamma = env.gamma if gamma is None else gamma
    eps = _step_size(epsilon)
    S, A = env.observation_space.n, env.action_space.n
    Q = np.array(Q0, dtype=float) if Q0 is not None else np.zeros((S, A))
    Q_minus, memory, steps = Q.copy(), [], 0
    returns, lengths, firsts, history = [], [], [], []
    for k in range(n_episodes):
        s, _ = env.reset(seed=int(rng.integers(2**31)))
        total, t, done = 0.0, 0, False
        while not done:
            a = _explore(Q[s], eps(k), rng)
            if t == 0:
                firsts.append(a)
            s2, r, terminated, truncated, _ = env.step(a)
            memory.append((s, a, r, 0.0 if terminated else gamma, s2))
            memory = memory[-buffer_size:]
            if len(memory) >= batch_size:
                change = np.zeros((S, A))
                for i in rng.integers(len(memory), size=batch_size):
                    bs, ba, br, bd, bs2 = memory[i]
                    nxt = (
                        Q_minus[bs2, _argmax(Q[bs2], rng)]
                        if double
                        else Q_minus[bs2].max()
                    )
                    change[bs, ba] += br + bd * nxt - Q[bs, ba]
                Q = Q + alpha * change / batch_size
            steps += 1
            if steps % target_every == 0:
                Q_minus = Q.copy()
            total, t, s = total + r, t + 1, s2
            done = terminated or truncated or t >= max_steps
        returns.append(total)
        lengths.append(t)
        history.append(Q.copy())
    return DQNControl(
        Q, np.array(returns), np.array(lengths), np.array(firsts), np.array(history)
    )
