"""Every bandit theorem's check can fail: each one catches a plausible bug.

Each mutant is the reference with one realistic mistake. ``run_theorem`` runs the check on
it with a fixed seed, so the outcome is deterministic (the statistical checks draw their
randomness from a seed inside the example); the test asserts that the check fails, that
the counterexample it prints rebuilds an input on which the mutant fails again, and that
the reference passes on that input.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
from mutant_harness import assert_caught, edited, theorems_of

import reference as ref
from reference import BanditState


# ---------------------------------------------------------------- action selection
def eps_greedy_explores_the_others(q: Any, epsilon: float) -> np.ndarray:
    """BUG: explores only among the non-greedy actions, eps / (k - 1) each."""
    q = np.asarray(q, dtype=float)
    k = q.shape[-1]
    greedy = ref.greedy_probs(q)
    return (1 - epsilon) * greedy + epsilon * (1 - greedy) / max(k - 1, 1)


def eps_greedy_first_argmax(q: Any, epsilon: float, rng: np.random.Generator) -> Any:
    """BUG: breaks ties towards the first maximizer instead of at random."""
    q = np.asarray(q, dtype=float)
    explore = rng.random(q.shape[:-1]) < epsilon
    return np.where(
        explore, rng.integers(0, q.shape[-1], q.shape[:-1]), q.argmax(axis=-1)
    )


def softmax_times_tau(q: Any, tau: float) -> np.ndarray:
    """BUG: exp(q * tau), the temperature used as an inverse temperature."""
    z = np.asarray(q, dtype=float) * tau
    e = np.exp(z - z.max(axis=-1, keepdims=True))
    return e / e.sum(axis=-1, keepdims=True)


def softmax_normalized_over_the_batch(q: Any, tau: float) -> np.ndarray:
    """BUG: divided by the sum over the whole batch, not over each row's actions."""
    z = np.asarray(q, dtype=float) / tau
    e = np.exp(z - z.max())
    return e / e.sum() * (e.shape[0] if e.ndim == 2 else 1)


def ucb_scores_default_c_two(q: Any, counts: Any, t: Any, c: float = 2.0) -> np.ndarray:
    """BUG: the default exploration constant is 2 (Sutton & Barto's figure) instead of UCB1's sqrt 2."""
    return ref.ucb_scores(q, counts, t, c)


def ucb_scores_first_t_for_all_rows(
    q: Any, counts: Any, t: Any, c: float = 2.0**0.5
) -> np.ndarray:
    """BUG: a batch scored with the first row's t for every row."""
    return ref.ucb_scores(q, counts, np.asarray(t).ravel()[0], c)


#: BUG (a mutant that survived the theorems, issue 16): every arm scored Q + c sqrt(ln t / N),
#: also an untried one, whose score is then NaN where c = 0 or t = 1 (0 * inf, 0 / 0).
ucb_scores_untried_by_formula = edited(
    ref.ucb_scores,
    "np.where(n > 0, arr + bonus, np.inf)",
    "np.where(n >= 0, arr + bonus, np.inf)",
)


def hoeffding_without_range(
    n: Any, epsilon: Any, low: float = 0.0, high: float = 1.0
) -> np.ndarray:
    """BUG: exp(-2 n eps^2), the range (b - a) of the variables forgotten."""
    return np.exp(
        -2.0 * np.asarray(n, dtype=float) * np.asarray(epsilon, dtype=float) ** 2
    )


def ucb_scores_misplaced_sqrt(
    q: Any, counts: Any, t: Any, c: float = math.sqrt(2)
) -> np.ndarray:
    """BUG: c sqrt(ln t) / N(a), the square root closing too early."""
    n = np.asarray(counts, dtype=float)
    with np.errstate(divide="ignore"):
        return np.where(
            n > 0, np.asarray(q, dtype=float) + c * np.sqrt(np.log(t)) / n, np.inf
        )


@dataclass(frozen=True)
class UCBWithoutLog(ref.UCB):
    """BUG: Q + c sqrt(t / N(a)), the logarithm forgotten."""

    def select(
        self, state: BanditState, t: int, rng: np.random.Generator
    ) -> np.ndarray:
        with np.errstate(divide="ignore"):
            scores = np.where(
                state.N > 0, state.Q + self.c * np.sqrt(t / state.N), np.inf
            )
        return np.asarray(ref.sample(ref.greedy_probs(scores), rng))


@dataclass(frozen=True)
class EpsilonGreedyDecaying(ref.EpsilonGreedy):
    """BUG: divides the constant epsilon by t, as if a decreasing schedule were requested."""

    def select(
        self, state: BanditState, t: int, rng: np.random.Generator
    ) -> np.ndarray:
        return np.asarray(
            ref.sample(ref.epsilon_greedy_probs(state.Q, self.epsilon_at(t) / t), rng)
        )


@dataclass(frozen=True)
class ThompsonSwapped(ref.ThompsonBeta):
    """BUG: successes and failures swapped in the posterior, Beta(a0 + N - S, b0 + S)."""

    def select(
        self, state: BanditState, t: int, rng: np.random.Generator
    ) -> np.ndarray:
        theta = rng.beta(self.a0 + state.N - state.S, self.b0 + state.S)
        return np.asarray(ref.sample(ref.greedy_probs(theta), rng))


def beta_posterior_trials_as_failures(
    a: Any, b: Any, successes: Any, trials: Any
) -> tuple[Any, Any]:
    """BUG: Beta(a + k, b + n), the trials counted as failures."""
    return np.asarray(a) + successes, np.asarray(b) + trials


def sample_average_off_by_one(q_n: Any, n: Any, r_n: Any) -> np.ndarray:
    """BUG: Q + (R - Q) / (n + 1), the count of the new reward added twice."""
    return np.asarray(q_n, dtype=float) + (np.asarray(r_n) - np.asarray(q_n)) / (
        np.asarray(n) + 1
    )


def backup_with_new_count(q_n: Any, n: Any, r_n: Any) -> np.ndarray:
    """BUG: (n Q + r) / (n + 1) with n the count after the visit, where the backup wants N = n - 1."""
    n = np.asarray(n, dtype=float)
    return (n * np.asarray(q_n, dtype=float) + np.asarray(r_n)) / (n + 1)


def constant_step_swapped(q_n: Any, r_n: Any, alpha: float) -> np.ndarray:
    """BUG: alpha Q + (1 - alpha) R, the step size weighing the old estimate."""
    return alpha * np.asarray(q_n, dtype=float) + (1 - alpha) * np.asarray(
        r_n, dtype=float
    )


# ---------------------------------------------------------------- the loop's bookkeeping
def _loop(
    bandit: Any, strategy: Any, steps: int, rng: np.random.Generator, bug: str
) -> ref.BanditResult:
    """run_bandit with one of the bugs below planted (the reference's loop otherwise)."""
    means = np.asarray(bandit.means)
    runs, k = means.shape
    alpha = strategy.alpha
    Q = np.full((runs, k), 0.0 if bug == "q0 ignored" else float(strategy.q0))
    N = np.ones((runs, k)) if bug == "counts start at one" else np.zeros((runs, k))
    S = np.zeros((runs, k))
    rewards, actions = np.empty((runs, steps)), np.empty((runs, steps), dtype=np.int64)
    idx = np.arange(runs)
    for t in range(1, steps + 1):
        a = np.asarray(
            strategy.select(BanditState(Q.copy(), N.copy(), S.copy()), t, rng)
        )
        r = bandit.pull(a, rng)
        N[idx, a] += 1
        S[idx, a] += r
        n = N[idx, a] + 1 if bug == "count incremented twice" else N[idx, a]
        Q[idx, a] += (r - Q[idx, a]) / n if alpha is None else alpha * (r - Q[idx, a])
        rewards[:, t - 1], actions[:, t - 1] = r, a
    best = means == means.max(axis=1, keepdims=True)
    optimal = np.take_along_axis(best, actions, axis=1)
    if bug == "optimal means the first best arm":
        optimal = actions == means.argmax(axis=1, keepdims=True)
    t_axis = np.arange(steps) if bug == "regret from t = 0" else np.arange(1, steps + 1)
    return ref.BanditResult(
        rewards=rewards,
        actions=actions,
        optimal=optimal,
        pseudo_regret=ref.pseudo_regret(means, actions),
        regret=means.max(axis=1, keepdims=True) * t_axis - np.cumsum(rewards, axis=1),
        Q=Q,
        N=N,
    )


def run_bandit_with(bug: str) -> Any:
    def run_bandit(
        bandit: Any, strategy: Any, steps: int, rng: np.random.Generator
    ) -> ref.BanditResult:
        return _loop(bandit, strategy, steps, rng, bug)

    run_bandit.__doc__ = f"BUG: {bug}."
    return run_bandit


def pseudo_regret_exclusive(means: Any, actions: Any) -> np.ndarray:
    """BUG: the regret before step t, sum_{s < t} Delta_{A_s} (an exclusive running sum)."""
    return (
        ref.pseudo_regret(means, actions)
        - (means.max(axis=1, keepdims=True) - means)[
            np.arange(means.shape[0])[:, None], actions
        ]
    )


def realized_regret_from_zero(means: Any, rewards: Any) -> np.ndarray:
    """BUG: (t - 1) mu* - sum_{s <= t} R_s, the step counted from 0."""
    return ref.realized_regret(means, rewards) - means.max(axis=1, keepdims=True)


@dataclass(frozen=True)
class BernoulliFirstRunMeans(ref.BernoulliBandit):
    """BUG: every run pulls with the means of run 0 (a broadcasting slip: means[0, a])."""

    def pull(self, a: Any, rng: np.random.Generator) -> np.ndarray:
        return (rng.random(self.n_runs) < self.means[0, np.asarray(a)]).astype(float)


# ---------------------------------------------------------------- tie rules
@dataclass(frozen=True)
class UCBFirstMaximizer(ref.UCB):
    """BUG: np.argmax of the scores, so ties (and untried arms) go to the lowest index."""

    def select(
        self, state: BanditState, t: int, rng: np.random.Generator
    ) -> np.ndarray:
        return np.asarray(
            ref.ucb_scores(state.Q, state.N, max(t - 1, 1), self.c).argmax(axis=-1)
        )


@dataclass(frozen=True)
class EpsilonGreedyFirstMaximizer(ref.EpsilonGreedy):
    """BUG: exploits with np.argmax Q, so tied maximizers go to the lowest index."""

    def select(
        self, state: BanditState, t: int, rng: np.random.Generator
    ) -> np.ndarray:
        q = np.asarray(state.Q)
        explore = rng.random(q.shape[0]) < self.epsilon_at(t)
        return np.where(
            explore, rng.integers(0, q.shape[1], q.shape[0]), q.argmax(axis=1)
        )


# ---------------------------------------------------------------- Thompson sampling
@dataclass(frozen=True)
class ThompsonGaussianShifted(ref.ThompsonGaussian):
    """BUG (a mutant that survived the theorems, issue 16): theta = m + sqrt(v) + z, the
    posterior's standard deviation added to its mean instead of scaling the noise."""

    select = edited(
        ref.ThompsonGaussian.select, "m + np.sqrt(v) * rng", "m + np.sqrt(v) + rng"
    )


#: BUG (mutants that survived the theorems, issue 16): the best mean of each row taken
#: without keepdims, or the gaps summed over the rows, so a batch of bandits is mixed up.
ucb1_regret_bound_no_keepdims = edited(
    ref.ucb1_regret_bound, "keepdims=True", "keepdims=False"
)
ucb1_regret_bound_sum_over_rows = edited(
    ref.ucb1_regret_bound, "gaps.sum(axis=-1)", "gaps.sum(axis=-0)"
)


# ---------------------------------------------------------------- the normal posterior
def gaussian_posterior_precision_subtracted(
    mean0: Any, var0: Any, noise_var: Any, total: Any, count: Any
) -> tuple[np.ndarray, np.ndarray]:
    """BUG: the data's precision subtracted from the prior's (a sign slip in 1/v0 + n/s2)."""
    v = 1.0 / (1.0 / np.asarray(var0, float) - np.asarray(count, float) / noise_var)
    return v * (
        np.asarray(mean0, float) / var0 + np.asarray(total, float) / noise_var
    ), v


def gaussian_posterior_mean_unweighted(
    mean0: Any, var0: Any, noise_var: Any, total: Any, count: Any
) -> tuple[np.ndarray, np.ndarray]:
    """BUG: the posterior mean as the plain average of the prior mean and the rewards."""
    _, v = ref.gaussian_posterior(mean0, var0, noise_var, total, count)
    return (np.asarray(mean0, float) + np.asarray(total, float)) / (
        1.0 + np.asarray(count, float)
    ), v


def greedy_probs_first_only(q: Any) -> np.ndarray:
    """BUG: all the mass on the first maximizer (np.argmax) instead of the even split."""
    arr = np.asarray(q, dtype=float)
    out = np.zeros_like(arr)
    np.put_along_axis(out, np.argmax(arr, axis=-1)[..., None], 1.0, axis=-1)
    return out


# ---------------------------------------------------------------- strategies and testbed
@dataclass(frozen=True)
class EpsilonGreedyExploresOthers(ref.EpsilonGreedy):
    """BUG: exploring picks one of the k - 1 non-greedy arms, never the greedy one."""

    def select(
        self, state: BanditState, t: int, rng: np.random.Generator
    ) -> np.ndarray:
        Q = np.asarray(state.Q, dtype=float)
        runs, k = Q.shape
        greedy = np.argmax(Q, axis=1)
        if k == 1:
            return greedy
        other = (greedy + 1 + rng.integers(k - 1, size=runs)) % k
        return np.where(rng.random(runs) < self.epsilon_at(t), other, greedy)


@dataclass(frozen=True)
class SoftmaxTimesTau(ref.Softmax):
    """BUG: exp(Q tau) instead of exp(Q / tau): a high temperature makes it greedier."""

    def select(
        self, state: BanditState, t: int, rng: np.random.Generator
    ) -> np.ndarray:
        return np.asarray(ref.sample(ref.softmax_probs(state.Q, 1.0 / self.tau), rng))


@dataclass(frozen=True)
class EpsilonGreedyScheduleAtZero(ref.EpsilonGreedy):
    """BUG: a schedule read at t = 0 at every step."""

    def epsilon_at(self, t: int) -> float:
        return super().epsilon_at(0)


def mean_ignored_testbed(runs, rng, k=10, mean=0.0, sigma=1.0):
    """BUG: the true values drawn around 0, whatever the mean."""
    return ref.ten_armed_testbed(runs, rng, k=k, mean=0.0, sigma=sigma)


def variance_for_sigma_testbed(runs, rng, k=10, mean=0.0, sigma=1.0):
    """BUG: sigma^2 passed where the standard deviation sigma is expected."""
    return ref.ten_armed_testbed(runs, rng, k=k, mean=mean, sigma=sigma**2)


# ---------------------------------------------------------------- schedules
@dataclass
class MutableLinearSchedule:
    """BUG: the linear schedule as a plain (unfrozen) dataclass: unhashable, so the grader
    cannot send it to the sandbox as plain data."""

    start: float
    end: float
    steps: int

    def __call__(self, t: int) -> float:
        return self.start + (self.end - self.start) * min(t, self.steps) / self.steps


def linear_schedule_mutable(start: float, end: float, steps: int) -> Any:
    return MutableLinearSchedule(float(start), float(end), int(steps))


class NeverStops(ref.exploration.LinearSchedule):
    """BUG: the decay goes on past t = steps (no min), below the end value."""

    def __call__(self, t: int) -> float:
        return self.start + (self.end - self.start) * t / self.steps


def linear_schedule_never_stops(start: float, end: float, steps: int) -> Any:
    return NeverStops(float(start), float(end), int(steps))


class OffByOne(ref.exploration.InverseSchedule):
    """BUG: c / (t + k0 + 1): the first step size is not 1 at c = k0 = 1."""

    def __call__(self, t: int) -> float:
        return min(1.0, self.scale / (t + self.offset + 1))


def inverse_schedule_off_by_one(scale: float = 1.0, offset: float = 1.0) -> Any:
    return OffByOne(float(scale), float(offset))


#: BUG (a mutant that survived the theorems, issue 16): the default scale 2, so that
#: inverse_schedule() is min(1, 2 / (t + 1)) and not Robbins-Monro's 1 / (t + 1).
inverse_schedule_default_scale_two = edited(
    ref.inverse_schedule, "scale: float = 1.0", "scale: float = 2.0"
)


def constant_schedule_decays(value: float) -> Any:
    """BUG: a "constant" schedule that halves after the first step."""
    return ref.linear_schedule(value, value / 2, 1)


MUTANTS = [
    (
        "strategies-choose-by-their-probabilities",
        "exploring never picks the greedy arm",
        {"EpsilonGreedy": EpsilonGreedyExploresOthers},
    ),
    (
        "strategies-choose-by-their-probabilities",
        "softmax multiplies by tau",
        {"Softmax": SoftmaxTimesTau},
    ),
    (
        "strategies-choose-by-their-probabilities",
        "schedule read at t = 0",
        {"EpsilonGreedy": EpsilonGreedyScheduleAtZero},
    ),
    ("ten-armed-testbed", "mean ignored", {"ten_armed_testbed": mean_ignored_testbed}),
    (
        "ten-armed-testbed",
        "variance for sigma",
        {"ten_armed_testbed": variance_for_sigma_testbed},
    ),
    (
        "epsilon-greedy-probabilities",
        "greedy on the first maximizer",
        {"greedy_probs": greedy_probs_first_only},
    ),
    (
        "step-size-schedules",
        "unfrozen dataclass",
        {"linear_schedule": linear_schedule_mutable},
    ),
    (
        "step-size-schedules",
        "decay never stops",
        {"linear_schedule": linear_schedule_never_stops},
    ),
    (
        "step-size-schedules",
        "inverse off by one",
        {"inverse_schedule": inverse_schedule_off_by_one},
    ),
    (
        "step-size-schedules",
        "default scale 2",
        {"inverse_schedule": inverse_schedule_default_scale_two},
    ),
    (
        "step-size-schedules",
        "constant decays",
        {"constant_schedule": constant_schedule_decays},
    ),
    (
        "normal-normal-conjugacy",
        "data precision subtracted",
        {"gaussian_posterior": gaussian_posterior_precision_subtracted},
    ),
    (
        "normal-normal-conjugacy",
        "mean not precision-weighted",
        {"gaussian_posterior": gaussian_posterior_mean_unweighted},
    ),
    (
        "epsilon-greedy-probabilities",
        "explores only the others",
        {"epsilon_greedy_probs": eps_greedy_explores_the_others},
    ),
    (
        "epsilon-greedy-probabilities",
        "first maximizer on ties",
        {"epsilon_greedy": eps_greedy_first_argmax},
    ),
    (
        "softmax-limits",
        "tau as inverse temperature",
        {"softmax_probs": softmax_times_tau},
    ),
    (
        "hoeffding-inequality",
        "range forgotten",
        {"hoeffding_bound": hoeffding_without_range},
    ),
    ("ucb-radius", "misplaced square root", {"ucb_scores": ucb_scores_misplaced_sqrt}),
    ("ucb-radius", "default c = 2", {"ucb_scores": ucb_scores_default_c_two}),
    (
        "ucb-radius",
        "untried arm scored by the formula",
        {"ucb_scores": ucb_scores_untried_by_formula},
    ),
    (
        "ucb-radius",
        "one t for the batch",
        {"ucb_scores": ucb_scores_first_t_for_all_rows},
    ),
    (
        "softmax-limits",
        "normalized over the batch",
        {"softmax_probs": softmax_normalized_over_the_batch},
    ),
    ("ucb-regret", "logarithm forgotten", {"UCB": UCBWithoutLog}),
    (
        "ucb-regret",
        "bound of a batch without keepdims",
        {"ucb1_regret_bound": ucb1_regret_bound_no_keepdims},
    ),
    (
        "ucb-regret",
        "bound of a batch summed over the rows",
        {"ucb1_regret_bound": ucb1_regret_bound_sum_over_rows},
    ),
    (
        "thompson-probability-matching",
        "Gaussian posterior sample m + sqrt(v) + z",
        {"ThompsonGaussian": ThompsonGaussianShifted},
    ),
    (
        "thompson-probability-matching",
        "successes and failures swapped",
        {"ThompsonBeta": ThompsonSwapped},
    ),
    (
        "epsilon-greedy-linear-regret",
        "epsilon decayed as 1/t",
        {"EpsilonGreedy": EpsilonGreedyDecaying},
    ),
    (
        "sublinear-regret",
        "successes and failures swapped",
        {"ThompsonBeta": ThompsonSwapped},
    ),
    ("sublinear-regret", "UCB without the logarithm", {"UCB": UCBWithoutLog}),
    (
        "beta-bernoulli-conjugacy",
        "trials counted as failures",
        {"beta_posterior": beta_posterior_trials_as_failures},
    ),
    (
        "incremental-mean",
        "off by one",
        {"sample_average_update": sample_average_off_by_one},
    ),
    (
        "constant-step-size-weights",
        "alpha on the old estimate",
        {"constant_step_update": constant_step_swapped},
    ),
    (
        "mcts-backup-incremental-mean",
        "count after the visit",
        {"sample_average_update": backup_with_new_count},
    ),
    (
        "bandit-bookkeeping",
        "counts start at one",
        {"run_bandit": run_bandit_with("counts start at one")},
    ),
    (
        "bandit-bookkeeping",
        "count incremented twice",
        {"run_bandit": run_bandit_with("count incremented twice")},
    ),
    ("bandit-bookkeeping", "q0 ignored", {"run_bandit": run_bandit_with("q0 ignored")}),
    (
        "bandit-bookkeeping",
        "realized regret from t = 0",
        {"run_bandit": run_bandit_with("regret from t = 0")},
    ),
    (
        "bandit-bookkeeping",
        "optimal means the first best arm",
        {"run_bandit": run_bandit_with("optimal means the first best arm")},
    ),
    (
        "bandit-bookkeeping",
        "exclusive pseudo-regret",
        {"pseudo_regret": pseudo_regret_exclusive},
    ),
    (
        "bandit-bookkeeping",
        "realized regret off by one",
        {"realized_regret": realized_regret_from_zero},
    ),
    (
        "bandit-bookkeeping",
        "means of run 0",
        {"BernoulliBandit": BernoulliFirstRunMeans},
    ),
    ("bandit-tie-rules", "UCB ties to the lowest arm", {"UCB": UCBFirstMaximizer}),
    (
        "bandit-tie-rules",
        "epsilon-greedy ties to the lowest arm",
        {"EpsilonGreedy": EpsilonGreedyFirstMaximizer},
    ),
]


@pytest.mark.parametrize(
    ("theorem_id", "bug", "overrides"),
    MUTANTS,
    ids=[f"{t}: {b}" for t, b, _ in MUTANTS],
)
def test_check_catches_the_bug(
    theorem_id: str, bug: str, overrides: dict[str, Any]
) -> None:
    assert_caught(theorem_id, bug, overrides, max_examples=60)


def test_every_bandit_theorem_has_a_mutant() -> None:
    assert {t for t, _, _ in MUTANTS} == theorems_of("theory.bandits")
