"""Episode loops for model-free prediction and control (Monte Carlo, TD, SARSA, Q-learning, ...).

Each function drives any Gymnasium environment with ``Discrete`` observation and action
spaces (the project's :class:`~reference.envs.TabularEnv`, Gymnasium's FrozenLake,
CliffWalking and Taxi) for ``n_episodes`` episodes and returns a small frozen result: the
learned table and the per-episode returns and lengths. The update equations are the pure
functions of :mod:`reference.td`; the loop around them is the algorithm.

Common conventions:

- ``rng`` (a ``numpy.random.Generator``) drives every random choice: the actions, and the
  environment's seed (the first ``reset`` is seeded from ``rng``). Same seed, same result.
- ``gamma`` defaults to ``env.unwrapped.gamma`` (every TabularEnv has one); Gymnasium's
  environments have none, so pass it.
- Episode ends: the transition that *terminates* the episode has ``discount_t = 0``, so its
  target is the reward alone (never the value of the terminal state). A *truncation*
  (``truncated=True`` from a ``TimeLimit``, or ``max_steps`` reached) is not a termination:
  the last target bootstraps with ``discount_t = gamma``.
- Step sizes ``alpha``: a number (constant) or a schedule ``t -> alpha_t`` from
  :mod:`reference.exploration`, called with t = the number of earlier updates of the entry
  being updated, so ``inverse_schedule()`` is the Robbins-Monro step size 1/N(s) (or
  1/N(s, a)), which makes every estimate the running average of its targets (Sutton &
  Barto 2018, equation (2.7)). Departure: the TD(lambda) and lambda-return loops update
  every state at once, and call their schedule with t = the episode index instead.
- Exploration ``epsilon``: a number or a schedule ``k -> epsilon_k`` of the episode index k
  (``constant_schedule``, ``linear_schedule``, ``inverse_schedule`` for GLIE); the
  behaviour policy is ``epsilon_greedy_probs(Q[s], epsilon_k)``, ties split evenly.
- Action masks: when ``info["action_mask"]`` is present (Gymnasium's Taxi, the
  maximization-bias MDP of :func:`reference.envs.maximization_bias_mdp`), actions are
  chosen, and targets are maximized or averaged, over the allowed actions only.
- ``episode_returns[k]`` is the undiscounted sum of the rewards of episode k (Sutton &
  Barto's "sum of rewards during episode"), ``episode_lengths[k]`` its number of steps.
"""

from __future__ import annotations

import numbers
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from gymnasium import spaces

from .dqn import linear_dqn_step
from .exploration import constant_schedule, epsilon_greedy_probs, inverse_schedule
from .td import (
    accumulating_trace,
    discounted_returns,
    double_q_learning_td_error,
    expected_sarsa_target,
    lambda_returns,
    q_learning_td_error,
    replacing_trace,
    sarsa_td_error,
    td_error,
)

__all__ = [
    "PredictionResult",
    "ControlResult",
    "mc_prediction",
    "td0_prediction",
    "n_step_td_prediction",
    "td_lambda_prediction",
    "lambda_return_prediction",
    "sarsa",
    "expected_sarsa",
    "q_learning",
    "double_q_learning",
    "TabularDQNResult",
    "tabular_dqn",
    "n_step_sarsa",
    "greedy_rollout",
]

Schedule = Callable[[int], float]
#: Steps after which an episode is truncated (bootstrapped, not terminated).
MAX_STEPS = 10_000


def _frozen(x: Any) -> np.ndarray:
    y = np.array(x, copy=True)
    y.flags.writeable = False
    return y


@dataclass(frozen=True)
class PredictionResult:
    """What a prediction loop returns.

    ``V`` (S,) the learned values; ``history[k]`` (n_episodes + 1, S) the values after k
    episodes (``history[0]`` the initial values); ``episode_returns``, ``episode_lengths``
    (n_episodes,).
    """

    V: np.ndarray
    history: np.ndarray
    episode_returns: np.ndarray
    episode_lengths: np.ndarray

    def __post_init__(self) -> None:
        for name in ("V", "history", "episode_returns", "episode_lengths"):
            object.__setattr__(self, name, _frozen(getattr(self, name)))


@dataclass(frozen=True)
class ControlResult:
    """What a control loop returns.

    ``Q`` (S, A) the learned action values (for Double Q-learning the mean of its two
    tables); ``episode_returns``, ``episode_lengths`` (n_episodes,) as the agent behaved
    (online, exploration included); ``initial_actions[k]`` the first action of episode k.
    """

    Q: np.ndarray
    episode_returns: np.ndarray
    episode_lengths: np.ndarray
    initial_actions: np.ndarray

    def __post_init__(self) -> None:
        for name in ("Q", "episode_returns", "episode_lengths", "initial_actions"):
            object.__setattr__(self, name, _frozen(getattr(self, name)))

    @property
    def policy(self) -> np.ndarray:
        """The greedy policy argmax_a Q(s, a), ties to the lowest action."""
        return np.argmax(self.Q, axis=1).astype(np.int64)

    @property
    def V(self) -> np.ndarray:
        """max_a Q(s, a)."""
        return self.Q.max(axis=1)


# ---------------------------------------------------------------------------- plumbing
def _sizes(env: Any) -> tuple[int, int]:
    obs, act = (
        getattr(env, "observation_space", None),
        getattr(env, "action_space", None),
    )
    if not (isinstance(obs, spaces.Discrete) and isinstance(act, spaces.Discrete)):
        raise ValueError(
            "tabular learning needs Discrete observation and action spaces, got "
            f"{type(obs).__name__} and {type(act).__name__}"
        )
    if int(obs.start) != 0 or int(act.start) != 0:
        raise ValueError("the Discrete spaces must start at 0")
    return int(obs.n), int(act.n)


def _gamma(env: Any, gamma: float | None) -> float:
    if gamma is None:
        gamma = getattr(getattr(env, "unwrapped", env), "gamma", None)
        if gamma is None:
            raise ValueError(
                f"{type(env).__name__} has no attribute gamma: pass gamma=..."
            )
    if (
        isinstance(gamma, bool)
        or not isinstance(gamma, numbers.Real)
        or not 0.0 <= float(gamma) <= 1.0
    ):
        raise ValueError(f"gamma must be a number in [0, 1], got {gamma!r}")
    return float(gamma)


def _schedule(x: float | Schedule, name: str) -> Schedule:
    if callable(x):
        return x
    if isinstance(x, bool) or not isinstance(x, numbers.Real) or not np.isfinite(x):
        raise ValueError(f"{name} must be a number or a schedule t -> value, got {x!r}")
    return constant_schedule(float(x))


def _step_size(alpha: Schedule, t: int) -> float:
    a = float(alpha(t))
    if not 0.0 < a <= 1.0:
        raise ValueError(f"the step size alpha({t}) = {a!r} is not in (0, 1]")
    return a


def _count(n: Any, name: str) -> int:
    if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 0:
        raise ValueError(f"{name} must be a nonnegative integer, got {n!r}")
    return int(n)


def _table(x: Any, shape: tuple[int, ...], name: str) -> np.ndarray:
    if x is None:
        return np.zeros(shape)
    arr = np.array(x, dtype=float, copy=True)
    if arr.shape != shape or not np.all(np.isfinite(arr)):
        raise ValueError(
            f"{name} must be a finite array of shape {shape}, got shape {arr.shape}"
        )
    return arr


def _policy_cdf(policy: Any, S: int, A: int) -> np.ndarray:
    """Cumulative pi(.|s) rows (S, A) of a deterministic (S,) or stochastic (S, A) policy."""
    arr = np.asarray(policy)
    if (
        arr.shape == (S,)
        and np.issubdtype(arr.dtype, np.integer)
        and arr.dtype != np.bool_
    ):
        if np.any((arr < 0) | (arr >= A)):
            raise ValueError(f"policy has actions outside 0..{A - 1}")
        pi = np.zeros((S, A))
        pi[np.arange(S), arr] = 1.0
    elif arr.shape == (S, A) and np.issubdtype(arr.dtype, np.floating):
        if np.any(arr < 0) or not np.allclose(arr.sum(axis=1), 1.0, atol=1e-8):
            raise ValueError(
                "a stochastic policy must have rows that are probability distributions"
            )
        pi = arr
    else:
        raise ValueError(
            f"policy must be (S,) = ({S},) ints or (S, A) = ({S}, {A}) floats, got {arr.shape}"
        )
    return np.cumsum(pi, axis=1)


def _draw(cdf: np.ndarray, rng: np.random.Generator) -> int:
    """Inverse-CDF sampling of one action (``exploration.sample`` without re-validating)."""
    a = int(np.searchsorted(cdf, rng.random() * cdf[-1], side="right"))
    return min(a, cdf.size - 1)


def _mask(info: dict[str, Any], A: int) -> np.ndarray | None:
    m = info.get("action_mask") if isinstance(info, dict) else None
    if m is None:
        return None
    mask = np.asarray(m).astype(bool)
    if mask.shape != (A,) or not mask.any():
        raise ValueError(
            f"info['action_mask'] must be a nonempty mask of shape ({A},), got {m!r}"
        )
    return None if mask.all() else mask


def _behaviour(q_s: np.ndarray, epsilon: float, mask: np.ndarray | None) -> np.ndarray:
    """epsilon-greedy probabilities over the allowed actions (zero elsewhere)."""
    if mask is None:
        return epsilon_greedy_probs(q_s, epsilon)
    p = np.zeros(q_s.shape)
    p[mask] = epsilon_greedy_probs(q_s[mask], epsilon)
    return p


def _allowed(q_s: np.ndarray, mask: np.ndarray | None) -> np.ndarray:
    return q_s if mask is None else q_s[mask]


class _Episodes:
    """Seeds the environment once from ``rng``, then resets it for every episode."""

    def __init__(self, env: Any, rng: np.random.Generator) -> None:
        if not isinstance(rng, np.random.Generator):
            raise ValueError(
                f"rng must be a numpy.random.Generator, got {type(rng).__name__}"
            )
        self.env, self.rng, self.first = env, rng, True

    def reset(self) -> tuple[int, dict[str, Any]]:
        seed = int(self.rng.integers(2**63)) if self.first else None
        self.first = False
        s, info = self.env.reset(seed=seed)
        return int(s), info

    def step(self, a: int) -> tuple[int, float, bool, bool, dict[str, Any]]:
        s, r, terminated, truncated, info = self.env.step(int(a))
        return int(s), float(r), bool(terminated), bool(truncated), info


def _common(
    env: Any, n_episodes: Any, rng: Any, gamma: Any, max_steps: Any
) -> tuple[int, int, float, int]:
    S, A = _sizes(env)
    _count(n_episodes, "n_episodes")
    if _count(max_steps, "max_steps") < 1:
        raise ValueError("max_steps must be at least 1")
    if not isinstance(rng, np.random.Generator):
        raise ValueError(
            f"rng must be a numpy.random.Generator, got {type(rng).__name__}"
        )
    return S, A, _gamma(env, gamma), int(max_steps)


def _run_policy(
    episodes: _Episodes, cdf: np.ndarray, max_steps: int
) -> tuple[list[int], list[float], list[bool], bool]:
    """One episode under a fixed policy: states s_0..s_T, rewards, terminated flags."""
    s, _ = episodes.reset()
    states, rewards, dones = [s], [], []
    for _ in range(max_steps):
        a = _draw(cdf[s], episodes.rng)
        s, r, terminated, truncated, _ = episodes.step(a)
        states.append(s)
        rewards.append(r)
        dones.append(terminated)
        if terminated or truncated:
            break
    return states, rewards, dones, bool(dones and dones[-1])


# ---------------------------------------------------------------------------- prediction
def mc_prediction(
    env: Any,
    policy: Any,
    n_episodes: int,
    rng: np.random.Generator,
    *,
    first_visit: bool = True,
    alpha: float | Schedule | None = None,
    gamma: float | None = None,
    V0: Any = None,
    max_steps: int = MAX_STEPS,
) -> PredictionResult:
    """Monte Carlo prediction: V(S_t) <- V(S_t) + alpha [G_t - V(S_t)] at the end of each episode.

    G_t = R_{t+1} + gamma G_{t+1} is computed backward (:func:`reference.td.discounted_returns`).
    First-visit MC updates each state once per episode, at its first visit; every-visit MC
    (``first_visit=False``) at every visit (Sutton & Barto 2018, section 5.1). The default
    ``alpha=None`` is ``inverse_schedule()``, 1/N(s): V(s) is then the average of the returns
    observed from s, the sample-average method of S&B's first-visit MC algorithm;
    a constant ``alpha`` is constant-alpha MC, equation (6.1), as in Example 6.2.
    Departure: a truncated episode's returns bootstrap from V(S_T).
    """
    S, A, g, max_steps = _common(env, n_episodes, rng, gamma, max_steps)
    cdf = _policy_cdf(policy, S, A)
    step = inverse_schedule() if alpha is None else _schedule(alpha, "alpha")
    V, N = _table(V0, (S,), "V0"), np.zeros(S, dtype=np.int64)
    episodes = _Episodes(env, rng)
    history, returns, lengths = [V.copy()], [], []
    for _ in range(int(n_episodes)):
        states, rewards, dones, terminated = _run_policy(episodes, cdf, max_steps)
        discounts = g * (1.0 - np.asarray(dones, dtype=float))
        if rewards:
            G = discounted_returns(
                rewards, discounts, 0.0 if terminated else V[states[-1]]
            )
            seen: set[int] = set()
            for t, s in enumerate(states[:-1]):
                if first_visit and s in seen:
                    continue
                seen.add(s)
                V[s] += _step_size(step, int(N[s])) * (G[t] - V[s])
                N[s] += 1
        history.append(V.copy())
        returns.append(sum(rewards))
        lengths.append(len(rewards))
    return PredictionResult(
        V, np.array(history), np.array(returns, dtype=float), np.array(lengths)
    )


def td0_prediction(
    env: Any,
    policy: Any,
    n_episodes: int,
    rng: np.random.Generator,
    *,
    alpha: float | Schedule = 0.1,
    gamma: float | None = None,
    V0: Any = None,
    max_steps: int = MAX_STEPS,
) -> PredictionResult:
    """Tabular TD(0): V(S_t) <- V(S_t) + alpha [R_{t+1} + gamma V(S_{t+1}) - V(S_t)] after every step.

    Sutton & Barto (2018), section 6.1, equation (6.2); CS229 notes (TD learning). The TD
    error is :func:`reference.td.td_error` with ``discount_t = 0`` on the terminating step.
    Under ``alpha=inverse_schedule()`` (1/N(s), Robbins-Monro) it converges to V^pi with
    probability 1 (Sutton 1988; Dayan 1992). Checked by ``td0-converges``.
    """
    S, A, g, max_steps = _common(env, n_episodes, rng, gamma, max_steps)
    cdf = _policy_cdf(policy, S, A)
    step = _schedule(alpha, "alpha")
    V, N = _table(V0, (S,), "V0"), np.zeros(S, dtype=np.int64)
    episodes = _Episodes(env, rng)
    history, returns, lengths = [V.copy()], [], []
    for _ in range(int(n_episodes)):
        s, _ = episodes.reset()
        total, t = 0.0, 0
        while t < max_steps:
            a = _draw(cdf[s], rng)
            s_next, r, terminated, truncated, _ = episodes.step(a)
            delta = td_error(V[s], r, g * (1.0 - terminated), V[s_next])
            V[s] += _step_size(step, int(N[s])) * delta
            N[s] += 1
            total, t, s = total + r, t + 1, s_next
            if terminated or truncated:
                break
        history.append(V.copy())
        returns.append(total)
        lengths.append(t)
    return PredictionResult(
        V, np.array(history), np.array(returns, dtype=float), np.array(lengths)
    )


def n_step_td_prediction(
    env: Any,
    policy: Any,
    n: int,
    n_episodes: int,
    rng: np.random.Generator,
    *,
    alpha: float | Schedule = 0.1,
    gamma: float | None = None,
    V0: Any = None,
    max_steps: int = MAX_STEPS,
) -> PredictionResult:
    """n-step TD: V(S_tau) <- V(S_tau) + alpha [G_{tau:tau+n} - V(S_tau)], tau = t - n + 1.

    Sutton & Barto (2018), section 7.1, equation (7.2) and the box "n-step TD for estimating
    V ~ v_pi": the update of S_tau waits until R_{tau+n} and S_{tau+n} are seen, and
    bootstraps from the current V(S_{tau+n}); after the episode ends the remaining states
    are updated with the shorter returns. G is the window's
    :func:`reference.td.discounted_returns` bootstrapped from V(S_{tau+n}), which is
    :func:`reference.td.n_step_return` at tau (``n-step-return-limits``). n = 1 is TD(0);
    n >= the episode length is constant-alpha every-visit MC.
    """
    S, A, g, max_steps = _common(env, n_episodes, rng, gamma, max_steps)
    if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 1:
        raise ValueError(f"n must be a positive integer, got {n!r}")
    cdf = _policy_cdf(policy, S, A)
    step = _schedule(alpha, "alpha")
    V, N = _table(V0, (S,), "V0"), np.zeros(S, dtype=np.int64)
    episodes = _Episodes(env, rng)
    history, returns, lengths = [V.copy()], [], []
    for _ in range(int(n_episodes)):
        s, _ = episodes.reset()
        states, rewards, discounts = [s], [], []
        T, t = np.inf, 0
        while True:
            if t < T:
                a = _draw(cdf[states[t]], rng)
                s_next, r, terminated, truncated, _ = episodes.step(a)
                states.append(s_next)
                rewards.append(r)
                discounts.append(g * (1.0 - terminated))
                if terminated or truncated or t + 1 >= max_steps:
                    T = t + 1
            # the episode ended before any update: skip the idle steps
            if t >= T - 1 and t < n - 1:
                t = n - 1
            tau = t - n + 1
            if tau >= 0:
                end = int(min(tau + n, T))
                # G_{tau:tau+n} (S&B (7.1)): the window's discounted return, bootstrapped from
                # V(S_end) (multiplied by a zero discount when the window ends the episode)
                G = float(
                    discounted_returns(
                        rewards[tau:end], discounts[tau:end], V[states[end]]
                    )[0]
                )
                s_tau = states[tau]
                V[s_tau] += _step_size(step, int(N[s_tau])) * (G - V[s_tau])
                N[s_tau] += 1
            if tau == T - 1:
                break
            t += 1
        history.append(V.copy())
        returns.append(sum(rewards))
        lengths.append(len(rewards))
    return PredictionResult(
        V, np.array(history), np.array(returns, dtype=float), np.array(lengths)
    )


def td_lambda_prediction(
    env: Any,
    policy: Any,
    lambda_: float,
    n_episodes: int,
    rng: np.random.Generator,
    *,
    trace: str = "accumulating",
    online: bool = True,
    alpha: float | Schedule = 0.1,
    gamma: float | None = None,
    V0: Any = None,
    max_steps: int = MAX_STEPS,
) -> PredictionResult:
    """TD(lambda), the backward view: e <- gamma lambda e + 1{s = S_t}; V <- V + alpha delta_t e.

    Sutton & Barto (2018), section 12.2, equations (12.5)-(12.7), in the tabular case;
    ``trace="replacing"`` sets e(S_t) = 1 instead of adding 1 (Singh and Sutton 1996).
    ``online=True`` changes V after every step; ``online=False`` (offline TD(lambda))
    accumulates the increments with V held fixed and applies their sum at the end of the
    episode, which for accumulating traces is exactly the offline lambda-return algorithm
    in its summed form (``lambda_return_prediction(..., sequential=False)``;
    ``forward-backward-equivalence``). alpha is
    scheduled by the episode index.
    """
    S, A, g, max_steps = _common(env, n_episodes, rng, gamma, max_steps)
    update = {"accumulating": accumulating_trace, "replacing": replacing_trace}.get(
        trace
    )
    if update is None:
        raise ValueError(f"trace must be 'accumulating' or 'replacing', got {trace!r}")
    if not 0.0 <= float(lambda_) <= 1.0:
        raise ValueError(f"lambda_ must be in [0, 1], got {lambda_!r}")
    cdf = _policy_cdf(policy, S, A)
    step = _schedule(alpha, "alpha")
    V = _table(V0, (S,), "V0")
    episodes = _Episodes(env, rng)
    history, returns, lengths = [V.copy()], [], []
    for k in range(int(n_episodes)):
        a_k = _step_size(step, k)
        s, _ = episodes.reset()
        e, dV = np.zeros(S), np.zeros(S)
        W = V if online else V.copy()  # the values the TD errors are computed with
        total, t = 0.0, 0
        while t < max_steps:
            a = _draw(cdf[s], rng)
            s_next, r, terminated, truncated, _ = episodes.step(a)
            e = update(e, s, g, lambda_)
            delta = float(td_error(W[s], r, g * (1.0 - terminated), W[s_next]))
            if online:
                V += a_k * delta * e
            else:
                dV += a_k * delta * e
            total, t, s = total + r, t + 1, s_next
            if terminated or truncated:
                break
        if not online:
            V += dV
        history.append(V.copy())
        returns.append(total)
        lengths.append(t)
    return PredictionResult(
        V, np.array(history), np.array(returns, dtype=float), np.array(lengths)
    )


def lambda_return_prediction(
    env: Any,
    policy: Any,
    lambda_: float,
    n_episodes: int,
    rng: np.random.Generator,
    *,
    sequential: bool = True,
    alpha: float | Schedule = 0.1,
    gamma: float | None = None,
    V0: Any = None,
    max_steps: int = MAX_STEPS,
) -> PredictionResult:
    """The offline lambda-return algorithm (the forward view of TD(lambda)).

    V is not changed during an episode. At its end the lambda-returns G^lambda_t are
    computed from the values at the start of the episode (:func:`reference.td.lambda_returns`;
    Sutton & Barto 2018, section 12.1, equations (12.2)-(12.4)), and then

    - ``sequential=True`` (S&B 2018, section 12.1, Figure 12.3): the updates
      V(S_t) <- V(S_t) + alpha [G^lambda_t - V(S_t)] are made one after the other,
      t = 0, 1, ..., each with the current V(S_t);
    - ``sequential=False`` (Sutton & Barto 1998, section 7.4): their sum
      V(s) <- V(s) + alpha sum_t 1{S_t = s} [G^lambda_t - V(S_t)], all with the start-of-episode
      V, is applied at once, which is exactly offline TD(lambda) with accumulating traces
      (``forward-backward-equivalence``). A state visited k times moves k alpha of the way,
      so this form diverges for alpha > 2/k where the sequential one stays bounded.

    Departure: S&B's 2018 pseudocode leaves open which values the lambda-returns bootstrap
    from; here they are the start-of-episode values in both forms. alpha is scheduled by the
    episode index.
    """
    S, A, g, max_steps = _common(env, n_episodes, rng, gamma, max_steps)
    if not 0.0 <= float(lambda_) <= 1.0:
        raise ValueError(f"lambda_ must be in [0, 1], got {lambda_!r}")
    cdf = _policy_cdf(policy, S, A)
    step = _schedule(alpha, "alpha")
    V = _table(V0, (S,), "V0")
    episodes = _Episodes(env, rng)
    history, returns, lengths = [V.copy()], [], []
    for k in range(int(n_episodes)):
        a_k = _step_size(step, k)
        states, rewards, dones, _ = _run_policy(episodes, cdf, max_steps)
        if rewards:
            s_t = np.asarray(states)
            discounts = g * (1.0 - np.asarray(dones, dtype=float))
            G = lambda_returns(rewards, discounts, V[s_t[1:]], lambda_)
            if sequential:
                for t, s in enumerate(s_t[:-1]):
                    V[s] += a_k * (G[t] - V[s])
            else:
                dV = np.zeros(S)
                np.add.at(dV, s_t[:-1], G - V[s_t[:-1]])
                V += a_k * dV
        history.append(V.copy())
        returns.append(sum(rewards))
        lengths.append(len(rewards))
    return PredictionResult(
        V, np.array(history), np.array(returns, dtype=float), np.array(lengths)
    )


# ---------------------------------------------------------------------------- control
def _control_setup(
    env: Any,
    n_episodes: Any,
    rng: Any,
    gamma: Any,
    max_steps: Any,
    alpha: Any,
    epsilon: Any,
    Q0: Any,
) -> tuple[int, int, float, int, Schedule, Schedule, np.ndarray]:
    S, A, g, max_steps = _common(env, n_episodes, rng, gamma, max_steps)
    return (
        S,
        A,
        g,
        max_steps,
        _schedule(alpha, "alpha"),
        _schedule(epsilon, "epsilon"),
        _table(Q0, (S, A), "Q0"),
    )


def _td_control(
    env: Any,
    n_episodes: int,
    rng: np.random.Generator,
    target: str,
    alpha: float | Schedule,
    epsilon: float | Schedule,
    gamma: float | None,
    Q0: Any,
    max_steps: int,
) -> ControlResult:
    """The shared one-step loop of SARSA, Expected SARSA and Q-learning (S&B 2018, 6.4-6.6)."""
    S, A, g, max_steps, step, eps_of, Q = _control_setup(
        env, n_episodes, rng, gamma, max_steps, alpha, epsilon, Q0
    )
    N = np.zeros((S, A), dtype=np.int64)
    episodes = _Episodes(env, rng)
    returns, lengths, firsts = [], [], []
    for k in range(int(n_episodes)):
        eps = float(eps_of(k))
        s, info = episodes.reset()
        mask = _mask(info, A)
        a = _draw(np.cumsum(_behaviour(Q[s], eps, mask)), rng)
        firsts.append(a)
        total, t = 0.0, 0
        while t < max_steps:
            s_next, r, terminated, truncated, info = episodes.step(a)
            mask_next = _mask(info, A)
            d = g * (1.0 - terminated)
            # d = 0: the target is r whatever comes next; no action is chosen
            if terminated:
                probs_next, a_next = np.full(A, 1.0 / A), 0
            else:
                probs_next = _behaviour(Q[s_next], eps, mask_next)
                a_next = _draw(np.cumsum(probs_next), rng)
            if target == "sarsa":
                delta = sarsa_td_error(Q[s], a, r, d, Q[s_next], a_next)
            elif target == "expected_sarsa":
                delta = expected_sarsa_target(r, d, Q[s_next], probs_next) - Q[s, a]
            else:
                delta = q_learning_td_error(
                    Q[s], a, r, d, _allowed(Q[s_next], mask_next)
                )
            Q[s, a] += _step_size(step, int(N[s, a])) * float(delta)
            N[s, a] += 1
            total, t, s, a = total + r, t + 1, s_next, a_next
            if terminated or truncated:
                break
        returns.append(total)
        lengths.append(t)
    return ControlResult(
        Q, np.array(returns, dtype=float), np.array(lengths), np.array(firsts)
    )


def sarsa(
    env: Any,
    n_episodes: int,
    rng: np.random.Generator,
    *,
    alpha: float | Schedule = 0.5,
    epsilon: float | Schedule = 0.1,
    gamma: float | None = None,
    Q0: Any = None,
    max_steps: int = MAX_STEPS,
) -> ControlResult:
    """SARSA, on-policy TD control: Q(S, A) <- Q(S, A) + alpha [R + gamma Q(S', A') - Q(S, A)].

    A' is drawn from the epsilon-greedy behaviour policy in S' before the update, and is the
    action taken next (Sutton & Barto 2018, section 6.4, equation (6.7); TD error
    :func:`reference.td.sarsa_td_error`). With GLIE exploration and Robbins-Monro step sizes
    it converges to Q* (Singh et al. 2000).
    """
    return _td_control(
        env, n_episodes, rng, "sarsa", alpha, epsilon, gamma, Q0, max_steps
    )


def expected_sarsa(
    env: Any,
    n_episodes: int,
    rng: np.random.Generator,
    *,
    alpha: float | Schedule = 0.5,
    epsilon: float | Schedule = 0.1,
    gamma: float | None = None,
    Q0: Any = None,
    max_steps: int = MAX_STEPS,
) -> ControlResult:
    """Expected SARSA: Q(S, A) <- Q(S, A) + alpha [R + gamma sum_a pi(a|S') Q(S', a) - Q(S, A)].

    pi is the epsilon-greedy behaviour policy itself (on-policy Expected SARSA; Sutton &
    Barto 2018, section 6.6, equation (6.9); target :func:`reference.td.expected_sarsa_target`).
    """
    return _td_control(
        env, n_episodes, rng, "expected_sarsa", alpha, epsilon, gamma, Q0, max_steps
    )


def q_learning(
    env: Any,
    n_episodes: int,
    rng: np.random.Generator,
    *,
    alpha: float | Schedule = 0.5,
    epsilon: float | Schedule = 0.1,
    gamma: float | None = None,
    Q0: Any = None,
    max_steps: int = MAX_STEPS,
) -> ControlResult:
    """Q-learning, off-policy TD control: Q(S, A) <- Q(S, A) + alpha [R + gamma max_a Q(S', a) - Q(S, A)].

    Watkins (1989); Sutton & Barto (2018), section 6.5, equation (6.8); CS229 notes
    (Q-learning). The behaviour policy is epsilon-greedy in Q; the target is greedy
    (:func:`reference.td.q_learning_td_error`). With every (s, a) visited infinitely often
    and Robbins-Monro step sizes it converges to Q* with probability 1 (Watkins and Dayan
    1992). Checked by ``q-learning-converges``.
    """
    return _td_control(
        env, n_episodes, rng, "q_learning", alpha, epsilon, gamma, Q0, max_steps
    )


def double_q_learning(
    env: Any,
    n_episodes: int,
    rng: np.random.Generator,
    *,
    alpha: float | Schedule = 0.5,
    epsilon: float | Schedule = 0.1,
    gamma: float | None = None,
    Q0: Any = None,
    max_steps: int = MAX_STEPS,
) -> ControlResult:
    """Double Q-learning: with probability 1/2 each step,
    Q_1(S, A) <- Q_1(S, A) + alpha [R + gamma Q_2(S', argmax_a Q_1(S', a)) - Q_1(S, A)],
    else the same with Q_1 and Q_2 exchanged.

    van Hasselt (2010); Sutton & Barto (2018), section 6.7, equation (6.10) and the box
    "Double Q-learning". The behaviour policy is epsilon-greedy in Q_1 + Q_2; the result's
    ``Q`` is (Q_1 + Q_2) / 2. Both tables start at ``Q0``; each keeps its own counts N(s, a)
    for the step-size schedule. TD error: :func:`reference.td.double_q_learning_td_error`.
    """
    S, A, g, max_steps, step, eps_of, Q = _control_setup(
        env, n_episodes, rng, gamma, max_steps, alpha, epsilon, Q0
    )
    tables = (Q.copy(), Q.copy())
    counts = (np.zeros((S, A), dtype=np.int64), np.zeros((S, A), dtype=np.int64))
    episodes = _Episodes(env, rng)
    returns, lengths, firsts = [], [], []
    for k in range(int(n_episodes)):
        eps = float(eps_of(k))
        s, info = episodes.reset()
        mask = _mask(info, A)
        total, t = 0.0, 0
        while t < max_steps:
            a = _draw(
                np.cumsum(_behaviour(tables[0][s] + tables[1][s], eps, mask)), rng
            )
            if t == 0:
                firsts.append(a)
            s_next, r, terminated, truncated, info = episodes.step(a)
            mask_next = _mask(info, A)
            i = int(rng.random() < 0.5)  # update table i, evaluated by table 1 - i
            Qi, Qo = tables[i], tables[1 - i]
            delta = double_q_learning_td_error(
                Qi[s],
                a,
                r,
                g * (1.0 - terminated),
                _allowed(Qo[s_next], mask_next),
                _allowed(Qi[s_next], mask_next),
            )
            Qi[s, a] += _step_size(step, int(counts[i][s, a])) * float(delta)
            counts[i][s, a] += 1
            total, t, s, mask = total + r, t + 1, s_next, mask_next
            if terminated or truncated:
                break
        returns.append(total)
        lengths.append(t)
    Q_mean = (tables[0] + tables[1]) / 2.0
    return ControlResult(
        Q_mean, np.array(returns, dtype=float), np.array(lengths), np.array(firsts)
    )


@dataclass(frozen=True)
class TabularDQNResult(ControlResult):
    """:class:`ControlResult` and ``Q_history`` (n_episodes, S, A): Q after each episode."""

    Q_history: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0)))

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "Q_history", _frozen(self.Q_history))


def tabular_dqn(
    env: Any,
    n_episodes: int,
    rng: np.random.Generator,
    *,
    alpha: float = 0.1,
    epsilon: float | Schedule = 0.1,
    gamma: float | None = None,
    Q0: Any = None,
    max_steps: int = MAX_STEPS,
    batch_size: int = 32,
    buffer_size: int = 10_000,
    target_every: int = 100,
    double: bool = False,
) -> TabularDQNResult:
    """DQN (Mnih et al. 2015, Algorithm 1; CS229 notes, deep-dive) with one-hot features
    phi(s) = e_s, so that the parameters are the table Q: every step

        act epsilon-greedily in Q; store (s, a, r, gamma (1 - terminated), s') in a ring
        buffer of ``buffer_size``; draw ``batch_size`` stored transitions uniformly (with
        replacement); one :func:`reference.dqn.linear_dqn_step` of size ``alpha`` on them,
        with targets from the target table Q^- (Double DQN's with ``double``); and every
        ``target_every`` steps Q^- <- Q.

    Learning starts once ``batch_size`` transitions are stored. With ``batch_size = 1``,
    ``buffer_size = 1`` and ``target_every = 1`` each step is the Q-learning update of the
    transition just seen (``dqn-is-q-learning``), so this is :func:`q_learning` with a
    constant step size. Departure: action masks restrict the behaviour policy, but the
    targets maximize over every action of s' (``linear_dqn_step`` has no mask), so a masked
    action's value must not exceed the allowed ones' (it stays at Q0 if never taken).
    ``Q_history[k]`` is Q after episode k (the book's overestimation figure plots it).
    """
    S, A, g, max_steps = _common(env, n_episodes, rng, gamma, max_steps)
    eps_of, Q = _schedule(epsilon, "epsilon"), _table(Q0, (S, A), "Q0")
    for name, n in (
        ("batch_size", batch_size),
        ("buffer_size", buffer_size),
        ("target_every", target_every),
    ):
        if _count(n, name) < 1:
            raise ValueError(f"{name} must be at least 1, got {n!r}")
    if not isinstance(double, (bool, np.bool_)):
        raise ValueError(f"double must be True or False, got {double!r}")
    if (
        isinstance(alpha, bool)
        or not isinstance(alpha, numbers.Real)
        or not (np.isfinite(alpha) and alpha > 0)
    ):
        raise ValueError(f"alpha must be a positive finite number, got {alpha!r}")
    eye = np.eye(S)  # row s is phi(s)
    fields = [("s", "i8"), ("a", "i8"), ("r", "f8"), ("d", "f8"), ("s1", "i8")]
    buf = np.zeros(buffer_size, dtype=fields)  # (s, a, r, gamma_t, s') in a ring
    Q_target = Q.copy()
    stored = 0  # transitions stored so far, one per environment step
    episodes = _Episodes(env, rng)
    returns, lengths, firsts, history = [], [], [], []
    for k in range(int(n_episodes)):
        eps = float(eps_of(k))
        s, info = episodes.reset()
        mask = _mask(info, A)
        total, t = 0.0, 0
        while t < max_steps:
            a = _draw(np.cumsum(_behaviour(Q[s], eps, mask)), rng)
            if t == 0:
                firsts.append(a)
            s_next, r, terminated, truncated, info = episodes.step(a)
            buf[stored % buffer_size] = (s, a, r, g * (1.0 - terminated), s_next)
            stored += 1
            if stored >= batch_size:
                b = buf[rng.integers(min(stored, buffer_size), size=batch_size)]
                Q = linear_dqn_step(
                    Q, Q_target, eye[b["s"]], b["a"], b["r"], b["d"], eye[b["s1"]],
                    alpha, double=double,
                )  # fmt: skip
            if stored % target_every == 0:
                Q_target = Q.copy()
            total, t, s, mask = total + r, t + 1, s_next, _mask(info, A)
            if terminated or truncated:
                break
        returns.append(total)
        lengths.append(t)
        history.append(Q.copy())
    return TabularDQNResult(
        Q,
        np.array(returns, dtype=float),
        np.array(lengths),
        np.array(firsts),
        np.array(history).reshape(len(history), S, A),
    )


def n_step_sarsa(
    env: Any,
    n: int,
    n_episodes: int,
    rng: np.random.Generator,
    *,
    alpha: float | Schedule = 0.5,
    epsilon: float | Schedule = 0.1,
    gamma: float | None = None,
    Q0: Any = None,
    max_steps: int = MAX_STEPS,
) -> ControlResult:
    """n-step SARSA: Q(S_tau, A_tau) <- Q(S_tau, A_tau) + alpha [G_{tau:tau+n} - Q(S_tau, A_tau)],

    G_{tau:tau+n} = R_{tau+1} + ... + gamma^{n-1} R_{tau+n} + gamma^n Q(S_{tau+n}, A_{tau+n})
    (Sutton & Barto 2018, section 7.2, equations (7.4)-(7.5) and the box "n-step Sarsa"),
    computed as in :func:`n_step_td_prediction`. n = 1 is SARSA.
    """
    S, A, g, max_steps, step, eps_of, Q = _control_setup(
        env, n_episodes, rng, gamma, max_steps, alpha, epsilon, Q0
    )
    if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 1:
        raise ValueError(f"n must be a positive integer, got {n!r}")
    N = np.zeros((S, A), dtype=np.int64)
    episodes = _Episodes(env, rng)
    returns, lengths, firsts = [], [], []
    for k in range(int(n_episodes)):
        eps = float(eps_of(k))
        s, info = episodes.reset()
        states = [s]
        actions = [_draw(np.cumsum(_behaviour(Q[s], eps, _mask(info, A))), rng)]
        firsts.append(actions[0])
        rewards: list[float] = []
        discounts: list[float] = []
        T, t = np.inf, 0
        while True:
            if t < T:
                s_next, r, terminated, truncated, info = episodes.step(actions[t])
                states.append(s_next)
                rewards.append(r)
                discounts.append(g * (1.0 - terminated))
                if terminated:  # no action in a terminal state (its discount is 0)
                    actions.append(0)
                else:
                    actions.append(
                        _draw(
                            np.cumsum(_behaviour(Q[s_next], eps, _mask(info, A))), rng
                        )
                    )
                if terminated or truncated or t + 1 >= max_steps:
                    T = t + 1
            # the episode ended before any update: skip the idle steps
            if t >= T - 1 and t < n - 1:
                t = n - 1
            tau = t - n + 1
            if tau >= 0:
                end = int(min(tau + n, T))
                G = float(
                    discounted_returns(
                        rewards[tau:end],
                        discounts[tau:end],
                        Q[states[end], actions[end]],
                    )[0]
                )
                st, at = states[tau], actions[tau]
                Q[st, at] += _step_size(step, int(N[st, at])) * (G - Q[st, at])
                N[st, at] += 1
            if tau == T - 1:
                break
            t += 1
        returns.append(sum(rewards))
        lengths.append(len(rewards))
    return ControlResult(
        Q, np.array(returns, dtype=float), np.array(lengths), np.array(firsts)
    )


def greedy_rollout(
    env: Any, Q: Any, seed: int | None = None, max_steps: int = 1_000
) -> tuple[list[int], float]:
    """Follow the greedy policy argmax_a Q(s, a) (ties to the lowest action) for one episode.

    Returns (the states visited s_0, s_1, ..., the undiscounted return). Stops at
    termination, truncation or after ``max_steps`` steps. For drawing learned paths.
    """
    S, A = _sizes(env)
    q = _table(Q, (S, A), "Q")
    s, _ = env.reset(seed=seed)
    path, total = [int(s)], 0.0
    for _ in range(_count(max_steps, "max_steps")):
        s, r, terminated, truncated, _ = env.step(int(np.argmax(q[int(s)])))
        path.append(int(s))
        total += float(r)
        if terminated or truncated:
            break
    return path, total
