"""Every policy-gradient theorem's check can fail: each one catches a plausible bug.

Each mutant is the reference with one realistic mistake of policy-gradient code (forgotten
factors of 1 - gamma, advantages flowing across episode ends, the clip on the wrong
quantity, ...). ``assert_caught`` runs the check on it with a fixed seed, asserts that it
fails, that the counterexample it prints rebuilds an input on which the mutant fails again,
and that the reference passes on that input.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from mutant_harness import assert_caught, edited, theorems_of
from scipy.special import logsumexp

import reference as ref
from reference import TabularMDP


# ---------------------------------------------------------------- the exact gradient
def gradient_without_horizon_factor(
    mdp: TabularMDP, theta: Any, rho0: Any
) -> np.ndarray:
    """BUG: the normalized d^pi without the 1 / (1 - gamma) that undoes its normalization."""
    return (1.0 - mdp.gamma) * ref.exact_policy_gradient(mdp, theta, rho0)


def gradient_with_q_for_advantage(mdp: TabularMDP, theta: Any, rho0: Any) -> np.ndarray:
    """BUG: d(s) pi(a|s) Q(s, a) / (1 - gamma): the softmax's collapsed sum with Q in place of A
    (the -pi(.|s) part of the score dropped)."""
    pi = ref.softmax_policy(theta)
    d = ref.discounted_visitation(mdp, pi, rho0)
    return d[:, None] * pi * ref.policy_q(mdp, pi) / (1.0 - mdp.gamma)


def visitation_untransposed(mdp: TabularMDP, pi: Any, rho0: Any) -> np.ndarray:
    """BUG: (I - gamma P_pi) d = (1 - gamma) rho0, the transpose forgotten (a value-function solve)."""
    P_pi, _ = ref.markov_chain(mdp, pi)
    P_pi = P_pi.toarray() if hasattr(P_pi, "toarray") else P_pi
    S = mdp.n_states
    return np.linalg.solve(
        np.eye(S) - mdp.gamma * P_pi, (1.0 - mdp.gamma) * np.asarray(rho0, dtype=float)
    )


def visitation_unnormalized(mdp: TabularMDP, pi: Any, rho0: Any) -> np.ndarray:
    """BUG: sum_t gamma^t Pr(s_t = s), the factor 1 - gamma forgotten (sums to 1 / (1 - gamma))."""
    return ref.discounted_visitation(mdp, pi, rho0) / (1.0 - mdp.gamma)


# ---------------------------------------------------------------- REINFORCE
def softmax_over_states(theta: Any) -> np.ndarray:
    """BUG: the softmax normalized over the wrong axis (each action's column sums to 1)."""
    t = np.asarray(theta, dtype=float)
    return np.exp(t - logsumexp(t, axis=0, keepdims=True))


def score_without_mean(theta: Any, s: int, a: int) -> np.ndarray:
    """BUG: the score of the logit alone, onehot(a) in row s, the -pi(.|s) term forgotten."""
    g = np.zeros(np.shape(theta))
    g[s, a] = 1.0
    return g


def score_against_uniform(theta: Any, s: int, a: int) -> np.ndarray:
    """BUG: onehot(a) - 1/A, as if the policy were uniform."""
    g = np.zeros(np.shape(theta))
    g[s] = -1.0 / g.shape[1]
    g[s, a] += 1.0
    return g


def reward_to_go_across_episodes(
    rewards: Any, gamma: float, episode_end: Any
) -> np.ndarray:
    """BUG: episode ends ignored, the return of one episode runs on into the next."""
    return ref.reward_to_go(rewards, gamma, np.zeros(len(rewards), dtype=bool))


def reward_to_go_total_return(
    rewards: Any, gamma: float, episode_end: Any
) -> np.ndarray:
    """BUG: every step of an episode weighted by the whole episode's return, discounted from its start."""
    G = ref.reward_to_go(rewards, gamma, episode_end)
    end = np.asarray(episode_end, dtype=bool)
    out = np.empty_like(G)
    start = 0
    for t in range(G.size):
        if t == G.size - 1 or end[t]:
            out[start : t + 1] = G[start]
            start = t + 1
    return out


def reinforce_adds_baseline(
    log_probs: Any, returns: Any, baseline: Any = None
) -> float:
    """BUG: G + b instead of G - b (the sign of the baseline)."""
    b = (
        np.zeros(len(returns))
        if baseline is None
        else -np.asarray(baseline, dtype=float)
    )
    return ref.reinforce_loss(log_probs, returns, b)


def reinforce_normalized(log_probs: Any, returns: Any, baseline: Any = None) -> float:
    """BUG: the weights G - b standardized over the batch (mean 0, std 1), a rescaling that is
    not an unbiased estimate of the gradient."""
    w = np.asarray(returns, dtype=float) - (
        0.0 if baseline is None else np.asarray(baseline, dtype=float)
    )
    w = (w - w.mean()) / (w.std() + 1e-8)
    return ref.reinforce_loss(log_probs, w)


def reinforce_sum(log_probs: Any, returns: Any, baseline: Any = None) -> float:
    """BUG: the sum over the steps instead of the mean."""
    return len(returns) * ref.reinforce_loss(log_probs, returns, baseline)


# ---------------------------------------------------------------- the optimal constant baseline
def baseline_mean_return(scores: Any, returns: Any, weights: Any = None) -> float:
    """BUG: the mean return E[R], the common choice, not the variance minimizer."""
    R = np.asarray(returns, dtype=float)
    w = (
        np.full(R.shape, 1.0 / R.size)
        if weights is None
        else np.asarray(weights, dtype=float)
    )
    return float(w @ R / w.sum())


def baseline_norm_not_squared(scores: Any, returns: Any, weights: Any = None) -> float:
    """BUG: E[|g| R] / E[|g|], the norm not squared."""
    g = np.asarray(scores, dtype=float)
    w = np.asarray(weights, dtype=float)
    n = np.linalg.norm(g, axis=1)
    return float((w * n) @ np.asarray(returns, dtype=float) / max(float(w @ n), 1e-300))


def baseline_unweighted(scores: Any, returns: Any, weights: Any = None) -> float:
    """BUG: the trajectory probabilities ignored (every enumerated trajectory counted once)."""
    return ref.optimal_constant_baseline(scores, returns)


# ---------------------------------------------------------------- GAE
def gae_across_episodes(*args: Any) -> np.ndarray:
    """BUG: the recursion stops only at terminations: after a truncation it runs on into the next episode."""
    r, v, nv, term, end, gamma, lam = args
    return ref.gae(r, v, nv, term, np.asarray(term, dtype=bool), gamma, lam)


def gae_truncation_as_termination(*args: Any) -> np.ndarray:
    """BUG: a time-limit truncation treated as a termination: no bootstrap from the final observation."""
    r, v, nv, term, end, gamma, lam = args
    return ref.gae(r, v, nv, end, end, gamma, lam)


def gae_without_gamma(*args: Any) -> np.ndarray:
    """BUG: A_t = delta_t + lam A_{t+1}, the discount dropped from the recursion."""
    r, v, nv, term, end, gamma, lam = args
    delta = ref.gae(r, v, nv, term, end, gamma, 0.0)
    out, acc = np.empty_like(delta), 0.0
    for t in range(delta.size - 1, -1, -1):
        acc = delta[t] + (0.0 if end[t] else lam * acc)
        out[t] = acc
    return out


def gae_bootstraps_from_next_step(*args: Any) -> np.ndarray:
    """BUG: V(s_{t+1}) read from values[t + 1] (the next step's state, another episode's after an end)."""
    r, v, nv, term, end, gamma, lam = args
    shifted = np.append(np.asarray(v, dtype=float)[1:], 0.0)
    return ref.gae(r, v, shifted, term, end, gamma, lam)


# ---------------------------------------------------------------- trust regions
def policy_q_undiscounted(mdp: TabularMDP, pi: Any) -> np.ndarray:
    """BUG: Q = R + P V, gamma forgotten in the lookahead."""
    V = ref.policy_value(mdp, pi)
    P = mdp.P_matrix @ V
    return np.asarray(mdp.R) + np.asarray(P).reshape(mdp.n_states, mdp.n_actions)


def policy_value_of_greedy(mdp: TabularMDP, pi: Any) -> np.ndarray:
    """BUG: the value of the greedy (most probable action) policy, not of pi."""
    return ref.policy_value(mdp, np.argmax(np.asarray(pi), axis=1).astype(np.int64))


def surrogate_with_new_visitation(
    mdp: TabularMDP, pi_old: Any, pi_new: Any, rho0: Any
) -> float:
    """BUG: the new policy's visitation d^pi' (the exact improvement, not TRPO's surrogate)."""
    d = ref.discounted_visitation(mdp, pi_new, rho0)
    Q, V = ref.policy_q(mdp, pi_old), ref.policy_value(mdp, pi_old)
    return float(d @ np.einsum("sa,sa->s", np.asarray(pi_new), Q - V[:, None])) / (
        1.0 - mdp.gamma
    )


def surrogate_normalized(mdp: TabularMDP, pi_old: Any, pi_new: Any, rho0: Any) -> float:
    """BUG: E_(d^pi, pi')[A^pi] without the 1 / (1 - gamma)."""
    return (1.0 - mdp.gamma) * ref.surrogate_advantage(mdp, pi_old, pi_new, rho0)


def cg_step_without_two(
    fvp: Callable[[np.ndarray], np.ndarray], g: Any, max_kl: float, **kw: Any
) -> np.ndarray:
    """BUG: the step scaled by sqrt(delta / g^T F^-1 g), the 2 of (1/2) s^T F s forgotten."""
    return ref.conjugate_gradient_step(fvp, g, max_kl, **kw) / np.sqrt(2.0)


def cg_step_vanilla(
    fvp: Callable[[np.ndarray], np.ndarray], g: Any, max_kl: float, **kw: Any
) -> np.ndarray:
    """BUG: the plain gradient direction scaled to the constraint, F^-1 never applied."""
    gv = np.asarray(g, dtype=float)
    gFg = float(gv @ fvp(gv))
    return np.zeros_like(gv) if gFg == 0 else np.sqrt(2.0 * max_kl / gFg) * gv


# ---------------------------------------------------------------- PPO
def ppo_max(ratio: Any, advantages: Any, epsilon: float = 0.2) -> np.ndarray:
    """BUG: max instead of min: an optimistic objective."""
    r, A = np.asarray(ratio, dtype=float), np.asarray(advantages, dtype=float)
    return np.maximum(r * A, np.clip(r, 1 - epsilon, 1 + epsilon) * A)


def ppo_clip_only(ratio: Any, advantages: Any, epsilon: float = 0.2) -> np.ndarray:
    """BUG: clip(r) A without the min with r A."""
    return np.clip(
        np.asarray(ratio, dtype=float), 1 - epsilon, 1 + epsilon
    ) * np.asarray(advantages, dtype=float)


def ppo_clips_advantage(
    ratio: Any, advantages: Any, epsilon: float = 0.2
) -> np.ndarray:
    """BUG: the advantage clipped instead of the ratio."""
    r, A = np.asarray(ratio, dtype=float), np.asarray(advantages, dtype=float)
    return np.minimum(r * A, r * np.clip(A, -epsilon, epsilon))


def kl_reversed(p_logits: Any, q_logits: Any) -> np.ndarray:
    """BUG: KL(q || p) for KL(p || q)."""
    return ref.categorical_kl(q_logits, p_logits)


def kl_of_rounded_probabilities(p_logits: Any, q_logits: Any) -> np.ndarray:
    """BUG: log of softmax probabilities, which underflow to 0 (log 0 = -inf) for far-apart logits."""
    p = ref.softmax_policy(np.atleast_2d(p_logits))
    q = ref.softmax_policy(np.atleast_2d(q_logits))
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.sum(p * (np.log(p) - np.log(q)), axis=-1).reshape(
            np.shape(p_logits)[:-1]
        )


#: BUG (a survivor of make mutate): the ratio clipped from below at -eps, not 1 - eps, so the
#: clip never binds for r < 1 - eps and a negative advantage keeps pushing r down.
ppo_no_lower_clip = edited(
    ref.ppo_clip_objective,
    "return np.minimum(r * A, np.clip(r, 1.0 - eps, 1.0 + eps) * A)",
    "return np.minimum(r * A, np.clip(r, 0.0 - eps, 1.0 + eps) * A)",
)
#: BUG (a survivor of make mutate): clipped from above at 2 + eps, so a positive advantage
#: keeps pulling r up to 2 + eps.
ppo_upper_clip_too_far = edited(
    ref.ppo_clip_objective,
    "return np.minimum(r * A, np.clip(r, 1.0 - eps, 1.0 + eps) * A)",
    "return np.minimum(r * A, np.clip(r, 1.0 - eps, 2.0 + eps) * A)",
)


MUTANTS = [
    (
        "policy-gradient-theorem",
        "1/(1-gamma) forgotten",
        {"exact_policy_gradient": gradient_without_horizon_factor},
    ),
    (
        "policy-gradient-theorem",
        "Q for the advantage",
        {"exact_policy_gradient": gradient_with_q_for_advantage},
    ),
    (
        "policy-gradient-theorem",
        "visitation not transposed",
        {"discounted_visitation": visitation_untransposed},
    ),
    (
        "policy-gradient-theorem",
        "visitation not normalized",
        {"discounted_visitation": visitation_unnormalized},
    ),
    (
        "unbiased-baseline",
        "softmax over the states",
        {"softmax_policy": softmax_over_states},
    ),
    ("unbiased-baseline", "score without -pi", {"softmax_score": score_without_mean}),
    (
        "unbiased-baseline",
        "score against the uniform policy",
        {"softmax_score": score_against_uniform},
    ),
    (
        "unbiased-baseline",
        "reward to go across episodes",
        {"reward_to_go": reward_to_go_across_episodes},
    ),
    (
        "unbiased-baseline",
        "total return for reward to go",
        {"reward_to_go": reward_to_go_total_return},
    ),
    (
        "unbiased-baseline",
        "baseline added",
        {"reinforce_loss": reinforce_adds_baseline},
    ),
    (
        "unbiased-baseline",
        "weights standardized",
        {"reinforce_loss": reinforce_normalized},
    ),
    ("unbiased-baseline", "sum for mean", {"reinforce_loss": reinforce_sum}),
    (
        "optimal-constant-baseline",
        "the mean return",
        {"optimal_constant_baseline": baseline_mean_return},
    ),
    (
        "optimal-constant-baseline",
        "norm not squared",
        {"optimal_constant_baseline": baseline_norm_not_squared},
    ),
    (
        "optimal-constant-baseline",
        "probabilities ignored",
        {"optimal_constant_baseline": baseline_unweighted},
    ),
    ("gae-limits", "across episode ends", {"gae": gae_across_episodes}),
    ("gae-limits", "truncation as termination", {"gae": gae_truncation_as_termination}),
    ("gae-limits", "gamma dropped from the recursion", {"gae": gae_without_gamma}),
    (
        "gae-limits",
        "next value from the next step",
        {"gae": gae_bootstraps_from_next_step},
    ),
    (
        "gae-limits",
        "reward to go across episodes",
        {"reward_to_go": reward_to_go_across_episodes},
    ),
    (
        "performance-difference",
        "visitation not normalized",
        {"discounted_visitation": visitation_unnormalized},
    ),
    (
        "performance-difference",
        "visitation not transposed",
        {"discounted_visitation": visitation_untransposed},
    ),
    (
        "performance-difference",
        "gamma forgotten in Q",
        {"policy_q": policy_q_undiscounted},
    ),
    (
        "performance-difference",
        "value of the greedy policy",
        {"policy_value": policy_value_of_greedy},
    ),
    (
        "trpo-lower-bound",
        "new policy's visitation",
        {"surrogate_advantage": surrogate_with_new_visitation},
    ),
    (
        "trpo-lower-bound",
        "1/(1-gamma) forgotten",
        {"surrogate_advantage": surrogate_normalized},
    ),
    (
        "trpo-lower-bound",
        "step without the 2",
        {"conjugate_gradient_step": cg_step_without_two},
    ),
    (
        "trpo-lower-bound",
        "plain gradient direction",
        {"conjugate_gradient_step": cg_step_vanilla},
    ),
    ("ppo-clip", "max for min", {"ppo_clip_objective": ppo_max}),
    ("ppo-clip", "no lower clip", {"ppo_clip_objective": ppo_no_lower_clip}),
    (
        "ppo-clip",
        "upper clip at 2 + eps",
        {"ppo_clip_objective": ppo_upper_clip_too_far},
    ),
    ("ppo-clip", "clip without the min", {"ppo_clip_objective": ppo_clip_only}),
    ("ppo-clip", "advantage clipped", {"ppo_clip_objective": ppo_clips_advantage}),
    ("ppo-clip", "KL reversed", {"categorical_kl": kl_reversed}),
    (
        "ppo-clip",
        "KL of rounded probabilities",
        {"categorical_kl": kl_of_rounded_probabilities},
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
    assert_caught(theorem_id, bug, overrides, max_examples=200)


def test_every_policy_gradient_theorem_has_a_mutant() -> None:
    assert {t for t, _, _ in MUTANTS} == theorems_of("theory.policy_gradient")
