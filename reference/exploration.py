"""Action selection: greedy, epsilon-greedy, softmax (Boltzmann) and UCB, as pure functions.

Shared by the bandit strategies and the TD / Q-learning control loops. Each ``*_probs``
function returns the distribution pi(. | q) over actions along the last axis, so it
vectorizes over any leading batch axes (thousands of bandit runs at once); ``sample``
draws from such distributions with an explicit ``rng``.

Sources: CS229 notes (exploration vs exploitation); Sutton & Barto (2018), sections 2.2
(epsilon-greedy), 2.7 (UCB, equation (2.10)), 2.8 and 13.1 (soft-max, equation (13.2));
Auer, Cesa-Bianchi and Fischer (2002) (UCB1).
"""

from __future__ import annotations

import numbers
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._validate import real_dtype

__all__ = [
    "greedy_probs",
    "epsilon_greedy_probs",
    "softmax_probs",
    "ucb_scores",
    "sample",
    "epsilon_greedy",
    "constant_schedule",
    "linear_schedule",
    "inverse_schedule",
    "ConstantSchedule",
    "LinearSchedule",
    "InverseSchedule",
]


def _q(q: Any, name: str = "q") -> np.ndarray:
    arr = real_dtype(q, name)
    if arr.ndim == 0 or arr.shape[-1] == 0:
        raise ValueError(f"{name} needs a last axis of actions, got shape {arr.shape}")
    if np.any(np.isnan(arr)):
        raise ValueError(f"{name} contains NaN")
    return arr.astype(float, copy=False)


def _probability(x: float, name: str) -> float:
    if (
        isinstance(x, bool)
        or not isinstance(x, numbers.Real)
        or not 0.0 <= float(x) <= 1.0
    ):
        raise ValueError(f"{name} must be a number in [0, 1], got {x!r}")
    return float(x)


def greedy_probs(q: Any) -> np.ndarray:
    """pi(a) = 1 / |argmax q| on the maximizing actions, 0 elsewhere (ties split evenly)."""
    return _greedy(_q(q))


def _greedy(arr: np.ndarray) -> np.ndarray:
    """greedy_probs of a validated array (the episode loops call this once per step)."""
    best = arr == arr.max(axis=-1, keepdims=True)
    return best / best.sum(axis=-1, keepdims=True)


def epsilon_greedy_probs(q: Any, epsilon: float) -> np.ndarray:
    """pi(a) = (1 - epsilon) greedy(a) + epsilon / |A|.

    With a unique maximizer: 1 - epsilon + epsilon/|A| for the greedy action and
    epsilon/|A| for each other one (Sutton & Barto 2018, section 2.2 and equation (5.2)).
    Checked by ``epsilon-greedy-probabilities``.
    """
    eps = _probability(epsilon, "epsilon")
    arr = _q(q)
    return (1.0 - eps) * _greedy(arr) + eps / arr.shape[-1]


def softmax_probs(q: Any, tau: float) -> np.ndarray:
    """pi(a) = exp(q(a) / tau) / sum_b exp(q(b) / tau), the Boltzmann distribution.

    Sutton & Barto (2018), equation (13.2) with preferences h = q / tau. Computed with the
    maximum subtracted first, so large q / tau does not overflow. ``tau > 0``; as tau -> 0
    it tends to greedy, as tau -> infinity to uniform (``softmax-limits``).
    """
    if isinstance(tau, bool) or not isinstance(tau, numbers.Real) or not float(tau) > 0:
        raise ValueError(f"tau must be a positive number, got {tau!r}")
    arr = _q(q)
    if np.any(np.isinf(arr)):
        raise ValueError("q must be finite for softmax")
    z = (arr - arr.max(axis=-1, keepdims=True)) / float(tau)
    e = np.exp(z)
    return e / e.sum(axis=-1, keepdims=True)


def ucb_scores(q: Any, counts: Any, t: Any, c: float = 2.0**0.5) -> np.ndarray:
    """q(a) + c sqrt(ln t / N(a)), and +infinity where N(a) = 0 (try every arm once).

    Sutton & Barto (2018), equation (2.10); with c = sqrt(2) it is UCB1 of Auer,
    Cesa-Bianchi and Fischer (2002), whose radius sqrt(2 ln t / n) comes from Hoeffding's
    inequality at confidence t^-4 (``ucb-radius``). ``t`` is the number of plays so far
    (scalar or one per leading batch entry).
    """
    arr = _q(q)
    n = np.asarray(counts, dtype=float)
    if n.shape != arr.shape:
        raise ValueError(f"counts must have the shape of q {arr.shape}, got {n.shape}")
    if np.any(n < 0):
        raise ValueError("counts must be nonnegative")
    if not c >= 0:
        raise ValueError(f"c must be nonnegative, got {c!r}")
    t_arr = np.asarray(t, dtype=float)
    if np.any(t_arr < 1):
        raise ValueError(f"t must be at least 1, got {t!r}")
    log_t = np.log(t_arr)[..., None] if t_arr.ndim else np.log(t_arr)
    with np.errstate(divide="ignore", invalid="ignore"):
        bonus = c * np.sqrt(log_t / n)
    return np.where(n > 0, arr + bonus, np.inf)


def sample(probs: Any, rng: np.random.Generator) -> Any:
    """One action per row of ``probs`` (..., A), by inverse-CDF with one uniform per row."""
    p = np.asarray(probs, dtype=float)
    if (
        p.ndim == 0
        or np.any(p < 0)
        or not np.allclose(p.sum(axis=-1), 1.0, rtol=0.0, atol=1e-9)
    ):
        raise ValueError("probs must be distributions along the last axis")
    u = rng.random(p.shape[:-1] + (1,))  # uniform on [0, 1)
    cdf = np.cumsum(p, axis=-1)
    cdf /= cdf[
        ..., -1:
    ]  # exactly 1 at the end, so a zero-probability action is never drawn
    a = (cdf <= u).sum(axis=-1)
    return int(a) if a.ndim == 0 else a


def epsilon_greedy(q: Any, epsilon: float, rng: np.random.Generator) -> Any:
    """An action drawn from :func:`epsilon_greedy_probs` (ties broken at random)."""
    return sample(epsilon_greedy_probs(q, epsilon), rng)


Schedule = Callable[[int], float]


# A schedule is a small frozen dataclass that is called like a function: plain data, so it
# can be compared, printed as Python, and sent to the grader's sandbox worker.
@dataclass(frozen=True)
class ConstantSchedule:
    """t -> value."""

    value: float

    def __call__(self, t: int) -> float:
        return float(self.value)


@dataclass(frozen=True)
class LinearSchedule:
    """t -> start + (end - start) min(t, steps) / steps: linear decay, then constant."""

    start: float
    end: float
    steps: int

    def __call__(self, t: int) -> float:
        return float(
            self.start
            + (self.end - self.start) * min(max(t, 0), self.steps) / self.steps
        )


@dataclass(frozen=True)
class InverseSchedule:
    """t -> min(1, scale / (t + offset)): the decreasing epsilon_t ~ 1/t of GLIE exploration,
    and with scale = offset = 1 the Robbins-Monro step size 1/(t + 1)."""

    scale: float
    offset: float

    def __call__(self, t: int) -> float:
        return float(min(1.0, self.scale / (max(t, 0) + self.offset)))


def constant_schedule(value: float) -> Schedule:
    """t -> value."""
    return ConstantSchedule(float(value))


def linear_schedule(start: float, end: float, steps: int) -> Schedule:
    """t -> start + (end - start) min(t, steps) / steps: linear decay, then constant."""
    if steps < 1:
        raise ValueError(f"steps must be at least 1, got {steps!r}")
    return LinearSchedule(float(start), float(end), int(steps))


def inverse_schedule(scale: float = 1.0, offset: float = 1.0) -> Schedule:
    """t -> scale / (t + offset): the decreasing epsilon_t ~ 1/t of GLIE exploration."""
    if not offset > 0:
        raise ValueError(f"offset must be positive, got {offset!r}")
    return InverseSchedule(float(scale), float(offset))
