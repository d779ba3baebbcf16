"""Every check of theory/learning.py can fail: each one catches a plausible bug.

Each mutant is the reference with one realistic mistake. ``run_theorem`` runs the
theorem's check on it with a fixed seed, so the outcome is deterministic; the test asserts
that the check fails, and that the counterexample it reports, pasted back into Python,
fails the mutant again while the reference passes it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any
from unittest import mock

import gymnasium as gym
import numpy as np
import pytest
from mutant_harness import assert_caught, edited, theorems_of

import reference as ref
import reference.learning as loops
from reference import ControlResult, PredictionResult


# ---------------------------------------------------------------- returns
def n_step_bootstrap_one_too_far(
    r_t: Any, discount_t: Any, v_t: Any, n: int
) -> np.ndarray:
    """BUG: bootstraps from v_t[i + n] instead of v_t[i + n - 1] (an off-by-one)."""
    r, d, v = (np.asarray(x, dtype=float) for x in (r_t, discount_t, v_t))
    T = r.size
    G = np.zeros(T)
    for i in range(T):
        end = min(i + n, T)
        g = v[min(end, T - 1)]
        for k in range(end - 1, i - 1, -1):
            g = r[k] + d[k] * g
        G[i] = g
    return G


def undiscounted_returns(r_t: Any, discount_t: Any, v_T: float = 0.0) -> np.ndarray:
    """BUG: sums the rewards to go and forgets the discount."""
    return np.cumsum(np.asarray(r_t, dtype=float)[::-1])[::-1] + v_T


def lambda_returns_weights_swapped(
    r_t: Any, discount_t: Any, v_t: Any, lambda_: Any
) -> np.ndarray:
    """BUG: lambda and 1 - lambda exchanged in the recursion."""
    r, d, v = (np.asarray(x, dtype=float) for x in (r_t, discount_t, v_t))
    lam, G, g = float(lambda_), np.zeros(r.size), v[-1]
    for i in range(r.size - 1, -1, -1):
        g = r[i] + d[i] * (lam * v[i] + (1 - lam) * g)
        G[i] = g
    return G


def lambda_returns_truncated_weights(
    r_t: Any, discount_t: Any, v_t: Any, lambda_: Any
) -> np.ndarray:
    """BUG: the forward view (1 - lambda) sum_n lambda^(n-1) G_(t:t+n) without the remaining
    weight lambda^(T-t-1) on the Monte Carlo return, so the weights do not sum to one."""
    r, d, v = (np.asarray(x, dtype=float) for x in (r_t, discount_t, v_t))
    lam, T = float(lambda_), r.size
    G_n = np.array([ref.n_step_return(r, d, v, n) for n in range(1, T + 1)])
    return np.array(
        [
            (1 - lam) * sum(lam ** (n - 1) * G_n[n - 1, t] for n in range(1, T - t + 1))
            for t in range(T)
        ]
    )


def trace_decays_after_increment(
    e_tm1: Any, index: Any, discount_t: Any, lambda_: Any
) -> np.ndarray:
    """BUG: e = gamma lambda (e + 1{s}) -- the increment decays in the step it is made."""
    e = np.array(e_tm1, dtype=float)
    e[index] += 1.0
    return float(discount_t) * float(lambda_) * e


# ---------------------------------------------------------------- errors and targets
def td_error_without_discount(
    v_tm1: Any, r_t: Any, discount_t: Any, v_t: Any
) -> np.ndarray:
    return (
        np.asarray(r_t, dtype=float)
        + np.asarray(v_t, dtype=float)
        - np.asarray(v_tm1, dtype=float)
    )


def expected_sarsa_uniform(
    r_t: Any, discount_t: Any, q_t: Any, probs_t: Any
) -> np.ndarray:
    """BUG: averages q_t uniformly over the actions, ignoring pi."""
    return np.asarray(r_t) + np.asarray(discount_t) * np.asarray(q_t).mean(axis=-1)


# ---------------------------------------------------------------- loops
def td0_without_discount(
    env: Any, policy: Any, n_episodes: int, rng: Any, **kw: Any
) -> PredictionResult:
    """BUG: bootstraps with gamma = 1 whatever the task's discount."""
    kw["gamma"] = 1.0
    return ref.td0_prediction(env, policy, n_episodes, rng, **kw)


def q_learning_max_over_current_state(
    env: Any,
    n_episodes: int,
    rng: np.random.Generator,
    *,
    alpha: Any,
    epsilon: float,
    gamma: float,
    **_: Any,
) -> ControlResult:
    """BUG: the target maximizes over Q(s, .) (the state just left) instead of Q(s', .)."""
    S, A = env.observation_space.n, env.action_space.n
    Q, N = np.zeros((S, A)), np.zeros((S, A), dtype=int)
    s, _ = env.reset(seed=int(rng.integers(2**31)))
    lengths, returns, firsts = [], [], []
    for _ in range(n_episodes):
        if lengths:
            s, _ = env.reset()
        done, t, total = False, 0, 0.0
        while not done:
            a = int(rng.integers(A)) if rng.random() < epsilon else int(np.argmax(Q[s]))
            if t == 0:
                firsts.append(a)
            s_next, r, done, _, _ = env.step(a)
            # BUG: Q[s] for Q[s_next]
            target = r + (0.0 if done else gamma) * Q[s].max()
            Q[s, a] += alpha(N[s, a]) * (target - Q[s, a])
            N[s, a] += 1
            s, t, total = s_next, t + 1, total + r
        lengths.append(t)
        returns.append(total)
    return ControlResult(Q, np.array(returns), np.array(lengths), np.array(firsts))


class _EndsAsTruncation(gym.Wrapper):
    """Reports the step that enters a terminal state as a truncation, not a termination, so
    a loop bootstraps from the terminal state's value, as a loop that forgets to zero the
    discount at the end of an episode does."""

    def step(self, action: Any) -> Any:
        s, r, terminated, truncated, info = self.env.step(action)
        return s, r, False, terminated or truncated, info


def bootstraps_from_terminal(loop: Callable[..., Any]) -> Callable[..., Any]:
    """BUG: the loop's target on the last step of an episode is R + gamma V(S_T) (or
    R + gamma max_a Q(S_T, a)), not R: it reads the never-updated value of the terminal state."""

    def wrong(env: Any, *args: Any, **kwargs: Any) -> Any:
        return loop(_EndsAsTruncation(env), *args, **kwargs)

    return wrong


def mc_every_visit_always(
    env: Any, policy: Any, n_episodes: int, rng: Any, **kw: Any
) -> PredictionResult:
    """BUG: first_visit is ignored: every visit of a state is averaged, also when first-visit
    Monte Carlo is asked for."""
    kw["first_visit"] = False
    return ref.mc_prediction(env, policy, n_episodes, rng, **kw)


def mc_first_visit_always(
    env: Any, policy: Any, n_episodes: int, rng: Any, **kw: Any
) -> PredictionResult:
    """BUG: first_visit is ignored: only first visits are averaged, also for every-visit MC."""
    kw["first_visit"] = True
    return ref.mc_prediction(env, policy, n_episodes, rng, **kw)


def mc_undiscounted(
    env: Any, policy: Any, n_episodes: int, rng: Any, **kw: Any
) -> PredictionResult:
    """BUG: the returns sum the rewards, G_t = R_{t+1} + G_{t+1}, whatever gamma is."""
    kw["gamma"] = 1.0
    return ref.mc_prediction(env, policy, n_episodes, rng, **kw)


def with_patched(
    loop: Callable[..., Any], name: str, replacement: Callable[..., Any]
) -> Callable[..., Any]:
    """The reference loop with the function ``name`` it calls replaced (in reference.learning)."""

    def wrong(*args: Any, **kwargs: Any) -> Any:
        with mock.patch.object(loops, name, replacement):
            return loop(*args, **kwargs)

    return wrong


def trace_without_lambda(
    e_tm1: Any, index: Any, discount_t: Any, lambda_: Any
) -> np.ndarray:
    """BUG: e <- gamma e + 1{s = S_t}, lambda dropped from the decay."""
    return ref.accumulating_trace(e_tm1, index, discount_t, 1.0)


#: BUG: td_lambda_prediction(trace="accumulating") replaces its traces.
td_lambda_replaces = with_patched(
    ref.td_lambda_prediction, "accumulating_trace", ref.replacing_trace
)
#: BUG: td_lambda_prediction(trace="replacing") accumulates its traces.
td_lambda_accumulates = with_patched(
    ref.td_lambda_prediction, "replacing_trace", ref.accumulating_trace
)
#: BUG: the eligibility trace decays by gamma alone, lambda dropped.
td_lambda_without_lambda = with_patched(
    ref.td_lambda_prediction, "accumulating_trace", trace_without_lambda
)


def lambda_return_always_sequential(*args: Any, **kw: Any) -> PredictionResult:
    """BUG: sequential=False is ignored: the updates are applied one after the other, each
    with the current V(S_t), instead of summed with the start-of-episode values."""
    kw["sequential"] = True
    return ref.lambda_return_prediction(*args, **kw)


#: BUG (make mutate's survivor): the sequential lambda-return update adds V(S_t) instead of
#: subtracting it.
lambda_return_sequential_sign = edited(
    ref.lambda_return_prediction,
    "V[s] += a_k * (G[t] - V[s])",
    "V[s] += a_k * (G[t] + V[s])",
)


#: BUG (make mutate's survivor): the behaviour policy is epsilon-greedy in Q_1 - Q_2.
double_q_behaviour_difference = edited(
    ref.double_q_learning,
    "np.cumsum(_behaviour(tables[0][s] + tables[1][s], eps, mask)), rng",
    "np.cumsum(_behaviour(tables[0][s] - tables[1][s], eps, mask)), rng",
)
#: BUG (make mutate's survivor): the evaluating table is the updated one, Qo = tables[1 * i].
double_q_evaluates_with_itself = edited(
    ref.double_q_learning,
    "Qi, Qo = tables[i], tables[1 - i]",
    "Qi, Qo = tables[i], tables[1 * i]",
)


def double_q_one_table_td_error(
    q_tm1: Any, a_tm1: Any, r_t: Any, discount_t: Any, q_t_value: Any, q_t_selector: Any
) -> np.ndarray:
    """BUG: the table being updated both selects and values the bootstrap action."""
    return ref.q_learning_td_error(q_tm1, a_tm1, r_t, discount_t, q_t_selector)


#: BUG: Double Q-learning with one table for both selection and evaluation (each table runs
#: Q-learning on its half of the transitions, and keeps the maximization bias).
double_q_one_table = with_patched(
    ref.double_q_learning, "double_q_learning_td_error", double_q_one_table_td_error
)


#: BUG: SARSA bootstraps from Q(S', A), the action just taken, instead of the next one A'.
sarsa_bootstraps_from_the_same_action = with_patched(
    ref.sarsa,
    "_td_control",
    edited(
        loops._td_control,
        "delta = sarsa_td_error(Q[s], a, r, d, Q[s_next], a_next)",
        "delta = sarsa_td_error(Q[s], a, r, d, Q[s_next], a)",
    ),
)
#: BUG: the visit counts grow by 2, so the step size 1/N(s, a) is 1/(2n + 1) at the n-th
#: update: Q(s, a) is no longer the average of its targets.
q_learning_counts_twice = with_patched(
    ref.q_learning,
    "_td_control",
    edited(loops._td_control, "N[s, a] += 1", "N[s, a] += 2"),
)


# ---------------------------------------------------------------- estimators
def max_estimate_mean(q_hat: Any) -> np.ndarray:
    """BUG: the average over actions instead of the maximum."""
    return np.asarray(q_hat, dtype=float).mean(axis=-1)


def double_estimate_same_table(q_selector: Any, q_value: Any) -> np.ndarray:
    """BUG: selects and values with the same estimate (the single estimator of half the data)."""
    q = np.asarray(q_selector, dtype=float)
    return q.max(axis=-1)


# ---------------------------------------------------------------- online TD(lambda)
def td_lambda_online_stale(*args: Any, online: bool = True, **kw: Any) -> Any:
    """BUG: online TD(lambda) computing its TD errors with the values of the episode's start
    (the values are updated at every step, but delta reads a copy), which sums to offline's."""
    return ref.td_lambda_prediction(*args, online=False, **kw)


def td_lambda_replacing_accumulates(
    *args: Any, trace: str = "accumulating", **kw: Any
) -> Any:
    """BUG: replacing traces that accumulate (the trace option ignored)."""
    return ref.td_lambda_prediction(*args, trace="accumulating", **kw)


def td_lambda_online_without_lambda(
    env: Any, policy: Any, lambda_: float, *args: Any, **kw: Any
) -> Any:
    """BUG: the trace decays by gamma alone (lambda dropped, so lambda = 1 always)."""
    return ref.td_lambda_prediction(env, policy, 1.0, *args, **kw)


# ---------------------------------------------------------------- TD errors of the control loops
def double_q_roles_swapped(
    q_tm1: Any, a_tm1: Any, r_t: Any, discount_t: Any, q_t_value: Any, q_t_selector: Any
) -> np.ndarray:
    """BUG: the evaluating table selects and the selecting table evaluates."""
    return ref.double_q_learning_td_error(
        q_tm1, a_tm1, r_t, discount_t, q_t_selector, q_t_value
    )


def double_q_ties_to_the_highest(
    q_tm1: Any, a_tm1: Any, r_t: Any, discount_t: Any, q_t_value: Any, q_t_selector: Any
) -> np.ndarray:
    """BUG: ties in the selector go to the highest action (argmax of the reversed row)."""
    sel = np.asarray(q_t_selector, dtype=float)
    A = sel.shape[-1]
    best = A - 1 - np.argmax(sel[..., ::-1], axis=-1)
    value = np.take_along_axis(
        np.asarray(q_t_value, dtype=float), best[..., None], axis=-1
    )[..., 0]
    q0 = np.take_along_axis(
        np.asarray(q_tm1, dtype=float), np.asarray(a_tm1)[..., None], axis=-1
    )
    return np.asarray(r_t) + np.asarray(discount_t) * value - q0[..., 0]


def expected_sarsa_error_negated(
    q_tm1: Any, a_tm1: Any, r_t: Any, discount_t: Any, q_t: Any, probs_t: Any
) -> np.ndarray:
    """BUG: q_tm1[a_tm1] - target, the TD error with its sign flipped."""
    return -ref.expected_sarsa_td_error(q_tm1, a_tm1, r_t, discount_t, q_t, probs_t)


def expected_target_greedy(
    r_t: Any, discount_t: Any, q_t: Any, probs_t: Any
) -> np.ndarray:
    """BUG: the Expected SARSA target with the greedy policy (Q-learning's max), whatever
    the behaviour's epsilon."""
    return np.asarray(r_t) + np.asarray(discount_t) * np.max(np.asarray(q_t), axis=-1)


def expected_target_uniform(
    r_t: Any, discount_t: Any, q_t: Any, probs_t: Any
) -> np.ndarray:
    """BUG: the plain average of Q(S', .), as if epsilon were 1."""
    return np.asarray(r_t) + np.asarray(discount_t) * np.mean(np.asarray(q_t), axis=-1)


#: BUG: Expected SARSA bootstraps from the greedy value (it is then Q-learning).
expected_sarsa_greedy_target = with_patched(
    ref.expected_sarsa, "expected_sarsa_target", expected_target_greedy
)
#: BUG: Expected SARSA bootstraps from the average over the actions.
expected_sarsa_uniform_target = with_patched(
    ref.expected_sarsa, "expected_sarsa_target", expected_target_uniform
)


# ---------------------------------------------------------------- n-step loops and traces
def returns_through_the_end(r_t: Any, discount_t: Any, v_T: float = 0.0) -> np.ndarray:
    """BUG: a zero discount (the step that ends the episode) read as 1, so the return
    bootstraps from the terminal state's value."""
    d = np.asarray(discount_t, dtype=float)
    return ref.discounted_returns(r_t, np.where(d == 0.0, 1.0, d), v_T)


def n_step_td_window_one_short(
    env: Any, policy: Any, n: int, *args: Any, **kw: Any
) -> Any:
    """BUG: the window holds n - 1 rewards (an off-by-one in tau = t - n + 1)."""
    return ref.n_step_td_prediction(env, policy, max(n - 1, 1), *args, **kw)


def n_step_sarsa_window_one_short(env: Any, n: int, *args: Any, **kw: Any) -> Any:
    """BUG: the window holds n - 1 rewards."""
    return ref.n_step_sarsa(env, max(n - 1, 1), *args, **kw)


#: BUG: n-step TD's returns forget the discount.
n_step_td_undiscounted = with_patched(
    ref.n_step_td_prediction, "discounted_returns", undiscounted_returns
)
#: BUG: n-step TD bootstraps from the terminal state at the end of an episode.
n_step_td_through_the_end = with_patched(
    ref.n_step_td_prediction, "discounted_returns", returns_through_the_end
)
#: BUG: n-step SARSA's returns forget the discount.
n_step_sarsa_undiscounted = with_patched(
    ref.n_step_sarsa, "discounted_returns", undiscounted_returns
)
#: BUG: n-step SARSA bootstraps from the terminal state at the end of an episode.
n_step_sarsa_through_the_end = with_patched(
    ref.n_step_sarsa, "discounted_returns", returns_through_the_end
)


def replacing_trace_without_decay(
    e_tm1: Any, index: Any, discount_t: Any, lambda_: Any
) -> np.ndarray:
    """BUG: the replacing trace sets e(S_t) = 1 but never decays the other entries."""
    e = np.array(e_tm1, dtype=float)
    e[index] = 1.0
    return e


def replacing_trace_forgets_the_others(
    e_tm1: Any, index: Any, discount_t: Any, lambda_: Any
) -> np.ndarray:
    """BUG: e = 1{S_t}: every other entry reset to 0 (TD(0)'s trace)."""
    e = np.zeros_like(np.asarray(e_tm1, dtype=float))
    e[index] = 1.0
    return e


MUTANTS = [
    (
        "expected-sarsa-loop",
        "greedy target",
        {"expected_sarsa": expected_sarsa_greedy_target},
    ),
    (
        "expected-sarsa-loop",
        "uniform target",
        {"expected_sarsa": expected_sarsa_uniform_target},
    ),
    ("expected-sarsa-loop", "is SARSA", {"expected_sarsa": ref.sarsa}),
    (
        "expected-sarsa-and-double-q-td-errors",
        "Double Q with one table",
        {"double_q_learning_td_error": double_q_one_table_td_error},
    ),
    (
        "expected-sarsa-and-double-q-td-errors",
        "Double Q roles swapped",
        {"double_q_learning_td_error": double_q_roles_swapped},
    ),
    (
        "expected-sarsa-and-double-q-td-errors",
        "Double Q ties to the highest action",
        {"double_q_learning_td_error": double_q_ties_to_the_highest},
    ),
    (
        "expected-sarsa-and-double-q-td-errors",
        "Expected SARSA TD error negated",
        {"expected_sarsa_td_error": expected_sarsa_error_negated},
    ),
    (
        "n-step-td-loop",
        "undiscounted returns",
        {"n_step_td_prediction": n_step_td_undiscounted},
    ),
    (
        "n-step-td-loop",
        "bootstraps from the terminal state",
        {"n_step_td_prediction": n_step_td_through_the_end},
    ),
    (
        "n-step-td-loop",
        "window one reward short",
        {"n_step_td_prediction": n_step_td_window_one_short},
    ),
    (
        "n-step-sarsa-loop",
        "undiscounted returns",
        {"n_step_sarsa": n_step_sarsa_undiscounted},
    ),
    (
        "n-step-sarsa-loop",
        "bootstraps from the terminal state",
        {"n_step_sarsa": n_step_sarsa_through_the_end},
    ),
    (
        "n-step-sarsa-loop",
        "window one reward short",
        {"n_step_sarsa": n_step_sarsa_window_one_short},
    ),
    (
        "eligibility-traces-closed-form",
        "replacing traces accumulate",
        {"replacing_trace": ref.accumulating_trace},
    ),
    (
        "eligibility-traces-closed-form",
        "accumulating traces replace",
        {"accumulating_trace": ref.replacing_trace},
    ),
    (
        "eligibility-traces-closed-form",
        "replacing trace without decay",
        {"replacing_trace": replacing_trace_without_decay},
    ),
    (
        "eligibility-traces-closed-form",
        "replacing trace forgets the other entries",
        {"replacing_trace": replacing_trace_forgets_the_others},
    ),
    (
        "eligibility-traces-closed-form",
        "accumulating trace without lambda",
        {"accumulating_trace": trace_without_lambda},
    ),
    (
        "online-td-lambda-loop",
        "TD errors of the episode's start",
        {"td_lambda_prediction": td_lambda_online_stale},
    ),
    (
        "online-td-lambda-loop",
        "replacing traces accumulate",
        {"td_lambda_prediction": td_lambda_replacing_accumulates},
    ),
    (
        "online-td-lambda-loop",
        "lambda dropped",
        {"td_lambda_prediction": td_lambda_online_without_lambda},
    ),
    (
        "n-step-return-limits",
        "bootstrap one step too far",
        {"n_step_return": n_step_bootstrap_one_too_far},
    ),
    (
        "n-step-return-limits",
        "undiscounted returns",
        {"discounted_returns": undiscounted_returns},
    ),
    (
        "lambda-return-limits",
        "lambda and 1 - lambda swapped",
        {"lambda_returns": lambda_returns_weights_swapped},
    ),
    (
        "lambda-return-weights",
        "weights not summing to one",
        {"lambda_returns": lambda_returns_truncated_weights},
    ),
    (
        "forward-backward-equivalence",
        "trace decays after increment",
        {"accumulating_trace": trace_decays_after_increment},
    ),
    ("td-error-mean-zero", "missing discount", {"td_error": td_error_without_discount}),
    (
        "td-targets-are-backups",
        "Expected SARSA ignores pi",
        {"expected_sarsa_target": expected_sarsa_uniform},
    ),
    ("td0-converges", "missing discount", {"td0_prediction": td0_without_discount}),
    (
        "td0-converges",
        "bootstraps from the terminal state",
        {"td0_prediction": bootstraps_from_terminal(ref.td0_prediction)},
    ),
    (
        "mc-sample-average",
        "every-visit in place of first-visit",
        {"mc_prediction": mc_every_visit_always},
    ),
    (
        "mc-sample-average",
        "first-visit in place of every-visit",
        {"mc_prediction": mc_first_visit_always},
    ),
    ("mc-sample-average", "undiscounted returns", {"mc_prediction": mc_undiscounted}),
    ("mc-converges", "undiscounted returns", {"mc_prediction": mc_undiscounted}),
    (
        "offline-td-lambda-loop",
        "lambda dropped from the trace",
        {"td_lambda_prediction": td_lambda_without_lambda},
    ),
    (
        "offline-td-lambda-loop",
        "replacing traces that accumulate",
        {"td_lambda_prediction": td_lambda_replaces},
    ),
    (
        "offline-td-lambda-loop",
        "bootstraps from the terminal state",
        {"td_lambda_prediction": bootstraps_from_terminal(ref.td_lambda_prediction)},
    ),
    (
        "lambda-return-loop",
        "summed form made sequential",
        {"lambda_return_prediction": lambda_return_always_sequential},
    ),
    (
        "lambda-return-loop",
        "bootstraps from the terminal state",
        {
            "lambda_return_prediction": bootstraps_from_terminal(
                ref.lambda_return_prediction
            )
        },
    ),
    (
        "lambda-return-loop",
        "sequential update with the sign of V(S_t) flipped",
        {"lambda_return_prediction": lambda_return_sequential_sign},
    ),
    (
        "td-one-is-monte-carlo",
        "replacing traces that accumulate",
        {"td_lambda_prediction": td_lambda_accumulates},
    ),
    (
        "td-one-is-monte-carlo",
        "accumulating traces that replace",
        {"td_lambda_prediction": td_lambda_replaces},
    ),
    (
        "q-learning-converges",
        "max over the current state",
        {"q_learning": q_learning_max_over_current_state},
    ),
    (
        "q-learning-converges",
        "bootstraps from the terminal state",
        {"q_learning": bootstraps_from_terminal(ref.q_learning)},
    ),
    (
        "q-learning-converges",
        "visit counts grow by 2",
        {"q_learning": q_learning_counts_twice},
    ),
    (
        "sarsa-converges",
        "bootstraps from the action just taken",
        {"sarsa": sarsa_bootstraps_from_the_same_action},
    ),
    (
        "sarsa-converges",
        "bootstraps from the terminal state",
        {"sarsa": bootstraps_from_terminal(ref.sarsa)},
    ),
    (
        "double-q-two-estimators",
        "one table selects and evaluates",
        {"double_q_learning": double_q_one_table},
    ),
    (
        "double-q-two-estimators",
        "behaviour epsilon-greedy in Q_1 - Q_2",
        {"double_q_learning": double_q_behaviour_difference},
    ),
    (
        "double-q-two-estimators",
        "the updated table evaluates its own choice",
        {"double_q_learning": double_q_evaluates_with_itself},
    ),
    (
        "double-q-two-estimators",
        "bootstraps from the terminal state",
        {"double_q_learning": bootstraps_from_terminal(ref.double_q_learning)},
    ),
    (
        "double-q-learning-converges",
        "bootstraps from the terminal state",
        {"double_q_learning": bootstraps_from_terminal(ref.double_q_learning)},
    ),
    ("max-of-two-normals", "mean instead of max", {"max_estimate": max_estimate_mean}),
    (
        "maximization-bias",
        "double estimator on one table",
        {"double_max_estimate": double_estimate_same_table},
    ),
    ("maximization-bias", "mean instead of max", {"max_estimate": max_estimate_mean}),
]

EXAMPLE_KEYS = {
    "r_t", "discount_t", "v_t", "lambda_", "n", "states", "V", "alpha",
    "mdp", "policy", "Q", "seed", "epsilon", "mu", "tie",
    "stop", "r_next", "r_stop", "labels", "gamma", "V0", "first_visit", "n_episodes",
    "split", "eighths", "Q0", "epsilon_scale", "epsilon_offset", "sigma",
    "shape", "visits", "e0",
}  # fmt: skip


@pytest.mark.parametrize(
    ("theorem_id", "bug", "overrides"), MUTANTS, ids=[f"{t}:{b}" for t, b, _ in MUTANTS]
)
def test_check_catches_the_bug(
    theorem_id: str, bug: str, overrides: dict[str, Any]
) -> None:
    assert_caught(theorem_id, bug, overrides, max_examples=300)


def test_every_learning_theorem_has_a_mutant() -> None:
    assert {t for t, _, _ in MUTANTS} == theorems_of("theory.learning")
