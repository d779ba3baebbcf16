"""Every function a theorem names in ``uses`` is one its check exercises, and no other.

The grader awards a student's function a point for every theorem whose ``uses`` names it,
so a name there is a promise: the check calls that function through the implementation it
is given (never through ``reference`` directly) and fails when the function is wrong. For
every registered theorem and every function it uses, the reference with that one function
replaced must fail the check

(a) when the function raises NotImplementedError, as in a blank starter: the check calls it;
(b) when the function is wrong: by default it returns the reference's output with every
    float x turned into x + 1 + |x|. Where that is not meaningful (integer outputs, classes,
    a loop whose result the checks read only as actions, or a one-sided check, which can
    catch errors in one direction only, where the perturbation errs on the safe side),
    :data:`WRONG` gives a plausible buggy version of the function, and :data:`WRONG_FOR`
    one for a single theorem.

Conversely, (c) the check passes when every public function it does not name raises, so a
bug in one function is never charged to another.

A check runs with ``shrink=False``: these tests only ask whether it fails, and skipping
Hypothesis's search for a smaller counterexample keeps the file fast.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

import mcts_mutants
import numpy as np
import pytest

import reference as ref
import theory
from reference import BanditResult, BanditState, TabularMDP

THEOREMS = list(theory.all_theorems())
PAIRS = [(thm, name) for thm in THEOREMS for name in thm.uses]
PAIR_IDS = [f"{thm.id}:{name}" for thm, name in PAIRS]

#: Examples for (a) and (b): a check that fails stops at its first failing example, so a
#: generous budget costs nothing unless a check cannot fail.
MAX_EXAMPLES = 100
#: Examples for (c), where every check runs its whole budget.
CONVERSE_EXAMPLES = 20


def overlay(**overrides: Any) -> SimpleNamespace:
    """The reference's public API with some names replaced."""
    names = {name: getattr(ref, name) for name in ref.__all__}
    names.update(overrides)
    return SimpleNamespace(**names)


def blank(name: str) -> Callable[..., Any]:
    """The function of a blank starter."""

    def unwritten(*args: Any, **kwargs: Any) -> Any:
        raise NotImplementedError(f"{name} is not written")

    return unwritten


# ---------------------------------------------------------------- the generic wrong version
def _is_float(x: Any) -> bool:
    if isinstance(x, np.ndarray):
        return bool(np.issubdtype(x.dtype, np.floating))
    return isinstance(x, (float, np.floating))


def perturb(out: Any, name: str) -> Any:
    """``out`` with every float x turned into x + 1 + |x|: the value arrays of a result
    dataclass (V and Q, not the policy), each entry of a tuple, the rewards of an MDP."""
    if isinstance(out, TabularMDP):
        return TabularMDP(out.P, perturb(out.R, name), out.gamma)
    if isinstance(out, tuple):
        return tuple(perturb(x, name) for x in out)
    if dataclasses.is_dataclass(out) and not isinstance(out, type):
        values = {f.name: getattr(out, f.name) for f in dataclasses.fields(out)}
        floats = {k: perturb(v, name) for k, v in values.items() if _is_float(v)}
        if floats:
            return dataclasses.replace(out, **floats)
    if _is_float(out):
        return out + 1.0 + np.abs(out)
    raise TypeError(
        f"no generic perturbation of a {type(out).__name__}: give {name} an entry in WRONG"
    )


def perturbed(name: str) -> Callable[..., Any]:
    """The reference's ``name`` with its output perturbed."""
    fn = getattr(ref, name)
    if isinstance(fn, type):
        raise TypeError(
            f"{name} is a class, which has no generic wrong version: give it an entry in WRONG"
        )

    def wrong(*args: Any, **kwargs: Any) -> Any:
        return perturb(fn(*args, **kwargs), name)

    return wrong


# ---------------------------------------------------------------- explicit wrong versions
def greedy_policy_argmin(mdp: TabularMDP, V: Any) -> np.ndarray:
    """BUG: argmin for argmax, the worst action in every state."""
    return np.asarray(ref.q_from_v(mdp, V).argmin(axis=1))


def epsilon_greedy_never_explores(
    q: Any, epsilon: float, rng: np.random.Generator
) -> Any:
    """BUG: epsilon ignored, always the first maximizer."""
    return np.asarray(q, dtype=float).argmax(axis=-1)


def max_estimate_averages(q_hat: Any) -> np.ndarray:
    """BUG: the mean of the estimates over the actions instead of their maximum."""
    return np.asarray(q_hat, dtype=float).mean(axis=-1)


def hoeffding_bound_n_squared(
    n: Any, epsilon: Any, low: float = 0.0, high: float = 1.0
) -> np.ndarray:
    """BUG: exp(-2 (n eps)^2 / (b - a)^2), the deviation n eps of the sum put in the bound of
    the mean: far too small a bound."""
    n_eps = np.asarray(n, dtype=float) * np.asarray(epsilon, dtype=float)
    return np.exp(-2.0 * n_eps**2 / (high - low) ** 2)


@dataclass(frozen=True)
class BernoulliNextArm(ref.BernoulliBandit):
    """BUG: off by one arm, pulling arm a pays the reward of arm a + 1 (mod k)."""

    def pull(self, a: Any, rng: np.random.Generator) -> np.ndarray:
        return super().pull((np.asarray(a) + 1) % self.n_arms, rng)


@dataclass(frozen=True)
class UCBWithoutEstimates(ref.UCB):
    """BUG: argmax of the bonus c sqrt(ln n / N(a)) alone, the estimate Q(a) forgotten."""

    def select(
        self, state: BanditState, t: int, rng: np.random.Generator
    ) -> np.ndarray:
        return super().select(
            BanditState(np.zeros_like(state.Q), state.N, state.S), t, rng
        )


@dataclass(frozen=True)
class EpsilonGreedyDecaying(ref.EpsilonGreedy):
    """BUG: the constant epsilon divided by t, as if a decreasing schedule were asked for."""

    def select(
        self, state: BanditState, t: int, rng: np.random.Generator
    ) -> np.ndarray:
        return np.asarray(
            ref.sample(ref.epsilon_greedy_probs(state.Q, self.epsilon_at(t) / t), rng)
        )


@dataclass(frozen=True)
class ThompsonSwapped(ref.ThompsonBeta):
    """BUG: successes and failures swapped, theta ~ Beta(a0 + N - S, b0 + S)."""

    def select(
        self, state: BanditState, t: int, rng: np.random.Generator
    ) -> np.ndarray:
        theta = rng.beta(self.a0 + state.N - state.S, self.b0 + state.S)
        return np.asarray(ref.sample(ref.greedy_probs(theta), rng))


@dataclass(frozen=True)
class ThompsonGaussianPosteriorMean(ref.ThompsonGaussian):
    """BUG: plays the arm of largest posterior mean, never a posterior sample (greedy)."""

    def select(
        self, state: BanditState, t: int, rng: np.random.Generator
    ) -> np.ndarray:
        m, _ = ref.gaussian_posterior(
            self.mean0, self.var0, self.noise_var, state.S, state.N
        )
        return np.asarray(ref.sample(ref.greedy_probs(m), rng))


def run_bandit_without_updates(
    bandit: Any, strategy: Any, steps: int, rng: np.random.Generator
) -> Any:
    """BUG: the estimates are never updated: the strategy sees Q = q0 and N = S = 0 at every step."""
    runs, k = bandit.means.shape
    state = BanditState(
        np.full((runs, k), float(strategy.q0)), np.zeros((runs, k)), np.zeros((runs, k))
    )
    rewards, actions = np.empty((runs, steps)), np.empty((runs, steps), dtype=np.int64)
    for t in range(1, steps + 1):
        actions[:, t - 1] = strategy.select(state, t, rng)
        rewards[:, t - 1] = bandit.pull(actions[:, t - 1], rng)
    best = bandit.means == bandit.means.max(axis=1, keepdims=True)
    return BanditResult(
        rewards=rewards,
        actions=actions,
        optimal=np.take_along_axis(best, actions, axis=1),
        pseudo_regret=ref.pseudo_regret(bandit.means, actions),
        regret=ref.realized_regret(bandit.means, rewards),
        Q=state.Q,
        N=state.N,
    )


def backup_with_sign_error(mdp: TabularMDP, V: Any) -> np.ndarray:
    """BUG: max_a [R(s, a) - gamma sum_s' P_sa(s') V(s')], the discounted term subtracted."""
    discounted = ref.q_from_v(mdp, V) - mdp.R
    return np.asarray((mdp.R - discounted).max(axis=1))


def expectation_backup_with_sign_error(
    mdp: TabularMDP, V: Any, policy: Any
) -> np.ndarray:
    """BUG: sum_a pi(a|s) [R(s, a) - gamma sum_s' P_sa(s') V(s')], the discounted term subtracted."""
    discounted = ref.q_from_v(mdp, V) - mdp.R
    return np.asarray(
        np.einsum("sa,sa->s", ref.policy_matrix(mdp, policy), mdp.R - discounted)
    )


def greedy_actions_worst(
    states: Any,
    n_actions: int,
    sample_next: Any,
    features: Any,
    theta: Any,
    rng: Any,
    k: int = 1,
) -> np.ndarray:
    """BUG: argmin for argmax, the action of the worst expected next value."""
    values = []
    for a in range(n_actions):
        s, done = sample_next(states, a, k, rng)
        v = (features(s.reshape(-1, s.shape[2])) @ theta).reshape(done.shape)
        values.append(np.where(done, 0.0, v).mean(axis=1))
    return np.argmin(np.stack(values, axis=1), axis=1).astype(np.int64)


def nearest_vertex_floor(
    states: Any, low: Any, high: Any, resolution: Any
) -> np.ndarray:
    """BUG: the vertex below (floor), not the nearest one (rint)."""
    lo, hi = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
    res = np.broadcast_to(np.asarray(resolution), lo.shape)
    h = (hi - lo) / (res - 1)
    c = np.clip(
        np.floor((np.clip(states, lo, hi) - lo) / h).astype(np.int64), 0, res - 1
    )
    return np.ravel_multi_index(tuple(c.T), tuple(res))


# ---------------------------------------------------------------- deep Q-learning's array math
# Plausible bugs, sharper than the generic perturbation (which these checks also catch).
def dqn_targets_bootstrap_terminal(r_t: Any, discount_t: Any, q_t: Any) -> np.ndarray:
    """BUG: r + max_a q_t, the discount (and so the terminal mask) dropped."""
    return np.asarray(r_t, dtype=float) + np.asarray(q_t, dtype=float).max(axis=1)


def double_dqn_target_selects(
    r_t: Any, discount_t: Any, q_t_target: Any, q_t_online: Any
) -> np.ndarray:
    """BUG: the target network selects the action as well as valuing it."""
    return ref.dqn_targets(r_t, discount_t, q_t_target)


def huber_loss_squared(delta: Any, kappa: float = 1.0) -> np.ndarray:
    """BUG: the squared loss delta^2 / 2 everywhere (no linear tails)."""
    return 0.5 * np.asarray(delta, dtype=float) ** 2


def huber_grad_unclipped(delta: Any, kappa: float = 1.0) -> np.ndarray:
    """BUG: the raw TD error, not clipped to [-kappa, kappa]."""
    return np.array(delta, dtype=float)


def dueling_q_naive_sum(v: Any, adv: Any, aggregator: str = "mean") -> np.ndarray:
    """BUG: Q = V + A, no baseline subtracted."""
    return np.asarray(v, dtype=float)[..., None] + np.asarray(adv, dtype=float)


def polyak_update_swapped(target: Any, online: Any, tau: float) -> np.ndarray:
    """BUG: tau weights the old target: tau theta^- + (1 - tau) theta."""
    return ref.polyak_update(online, target, tau)


def hard_update_every_step(
    target: Any, online: Any, step: int, period: int
) -> np.ndarray:
    """BUG: the period ignored, the target copied at every step."""
    return np.array(online, dtype=float)


def n_step_targets_across_ends(
    r_t: Any, terminated_t: Any, truncated_t: Any, q_next_t: Any, gamma: float, n: int
) -> np.ndarray:
    """BUG: truncations ignored: the window runs on into the next episode."""
    return ref.n_step_targets(
        r_t, terminated_t, np.zeros(len(r_t), dtype=bool), q_next_t, gamma, n
    )


def per_probabilities_alpha_ignored(priorities: Any, alpha: float) -> np.ndarray:
    """BUG: P(i) = p_i / sum_k p_k, alpha ignored."""
    p = np.asarray(priorities, dtype=float)
    return p / p.sum()


def per_weights_unnormalized(probs: Any, beta: float) -> np.ndarray:
    """BUG: (N P(i))^-beta, not divided by the maximum weight."""
    P = np.asarray(probs, dtype=float)
    return (P.size * P) ** -beta


def categorical_projection_leaks(
    z: Any, p_t: Any, r_t: Any, discount_t: Any
) -> np.ndarray:
    """BUG: atoms shifted outside [V_min, V_max] dropped, not clipped onto the edges."""
    atoms = np.asarray(z, dtype=float)
    Tz = (
        np.asarray(r_t, dtype=float)[:, None]
        + np.asarray(discount_t, dtype=float)[:, None] * atoms
    )
    hat = np.clip(
        1.0 - np.abs(Tz[:, None, :] - atoms[None, :, None]) / (atoms[1] - atoms[0]),
        0.0,
        1.0,
    )
    return np.einsum("bij,bj->bi", hat, np.asarray(p_t, dtype=float))


class SumTreeStaleAncestors(ref.SumTree):
    """BUG: an update adds the new priority to the ancestors instead of the change."""

    def update(self, index: int, priority: float) -> None:
        k = self.first_leaf + int(index)
        self.nodes[k] = float(priority)
        while k > 1:
            k //= 2
            self.nodes[k] += float(priority)


#: The wrong version of a function, where perturbing the reference's output is not
#: meaningful: it returns integers, it is a class, the checks read only its actions, or
#: the perturbation errs on the safe side of a one-sided check.
def distributional_backup_undiscounted(
    mdp: Any, policy: Any, atoms: Any, probs: Any
) -> Any:
    """the successors' returns not discounted (R + Z(S'))"""
    return ref.distributional_backup(
        ref.TabularMDP(mdp.P, mdp.R, 1.0), policy, atoms, probs
    )


WRONG: dict[str, Callable[..., Any]] = {
    "greedy_policy": greedy_policy_argmin,
    "epsilon_greedy": epsilon_greedy_never_explores,
    # The perturbation raises the single estimator, which maximization-bias bounds from below.
    "max_estimate": max_estimate_averages,
    # The perturbation loosens the bound, which hoeffding-inequality only bounds from below.
    "hoeffding_bound": hoeffding_bound_n_squared,
    "BernoulliBandit": BernoulliNextArm,
    "UCB": UCBWithoutEstimates,
    "EpsilonGreedy": EpsilonGreedyDecaying,
    "ThompsonBeta": ThompsonSwapped,
    "ThompsonGaussian": ThompsonGaussianPosteriorMean,
    "run_bandit": run_bandit_without_updates,
    "greedy_actions": greedy_actions_worst,
    "nearest_vertex": nearest_vertex_floor,
    # Tree search (tests/mcts_mutants.py): these return lists, nodes, moves and classes.
    "mcts_backup": mcts_mutants.backup_same_sign,
    "MDPGame": mcts_mutants.MDPGameUndiscounted,
    "worst_case": mcts_mutants.worst_case_best_reply,
    "worst_cases": mcts_mutants.worst_cases_one_perfect,
    "reachable_states": mcts_mutants.reachable_states_twice,
    "uct_search": mcts_mutants.uct_same_sign,
    "puct_search": mcts_mutants.puct_same_sign,
    "best_action": mcts_mutants.best_action_least_visited,
    "optimal_actions": mcts_mutants.optimal_actions_first_only,
    "TicTacToe": mcts_mutants.TicTacToeNoDiagonals,
    "nim_sum": mcts_mutants.nim_sum_or,
    "grundy": mcts_mutants.grundy_max_plus_one,
    "Nim": mcts_mutants.NimTakesOneLess,
    "ConnectFour": mcts_mutants.ConnectFourNoAntiDiagonal,
    "advance": mcts_mutants.advance_fresh,
    # each corner given the weight of the opposite corner
    "interpolation_weights": lambda *args: (
        (out := ref.interpolation_weights(*args))[0],
        out[1][:, ::-1],
    ),
    # the temperature inverted: exp(Q tau) for exp(Q / tau)
    "Softmax": lambda tau=0.1, alpha=None, q0=0.0: ref.Softmax(1.0 / tau, alpha, q0),
    # the nonzeros of an (S, A) model counted per state instead of per (state, action)
    "discretization_cost": lambda resolution, dim, n_actions, successors=None: {
        **ref.discretization_cost(resolution, dim, n_actions, successors),
        "nonzeros": int(resolution) ** int(dim)
        * (2 ** int(dim) if successors is None else successors),
    },
    "dqn_targets": dqn_targets_bootstrap_terminal,
    "double_dqn_targets": double_dqn_target_selects,
    "huber_loss": huber_loss_squared,
    "huber_grad": huber_grad_unclipped,
    "dueling_q": dueling_q_naive_sum,
    "polyak_update": polyak_update_swapped,
    "hard_update": hard_update_every_step,
    "n_step_targets": n_step_targets_across_ends,
    "per_probabilities": per_probabilities_alpha_ignored,
    "per_weights": per_weights_unnormalized,
    "categorical_projection": categorical_projection_leaks,
    "distributional_backup": distributional_backup_undiscounted,
    "SumTree": SumTreeStaleAncestors,
}

#: The wrong version of a function for one theorem, whose check is one-sided and on whose
#: safe side the function's usual wrong version errs.
WRONG_FOR: dict[tuple[str, str], Callable[..., Any]] = {
    # x + 1 + |x| is nondecreasing, so the perturbed backups are still monotone.
    ("bellman-monotonicity", "bellman_optimality_backup"): backup_with_sign_error,
    (
        "bellman-monotonicity",
        "bellman_expectation_backup",
    ): expectation_backup_with_sign_error,
    # On a depth-one tree only player 0 moves, so the sign of the backup cannot show.
    ("uct-at-the-root-is-ucb1", "uct_search"): mcts_mutants.uct_log_child,
}


def lenient(name: str) -> Callable[..., Any]:
    """The reference's ``name``, accepting what it refuses: the wrong version of a function
    for an input contract (:mod:`theory.contracts`), whose checks feed invalid input only."""
    fn = getattr(ref, name)

    def accepting(*args: Any, **kwargs: Any) -> Any:
        """BUG: invalid input accepted, None returned in place of a ValueError."""
        try:
            return fn(*args, **kwargs)
        except ValueError:
            return None

    return accepting


def mute(name: str) -> Callable[..., Any]:
    """The reference's ``name``, refusing with a message that names nothing."""
    fn = getattr(ref, name)

    def refusing(*args: Any, **kwargs: Any) -> Any:
        """BUG: a ValueError that does not say what is wrong or where."""
        try:
            return fn(*args, **kwargs)
        except ValueError:
            raise ValueError("invalid input") from None

    return refusing


def wrong_version(theorem_id: str, name: str) -> Callable[..., Any]:
    if (theorem_id, name) in WRONG_FOR:
        return WRONG_FOR[theorem_id, name]
    if theory.registry.is_contract(theory.get(theorem_id)):
        return lenient(name)
    return WRONG.get(name) or perturbed(name)


# ---------------------------------------------------------------- the tests
@pytest.mark.parametrize(("thm", "name"), PAIRS, ids=PAIR_IDS)
def test_check_calls_the_function(thm: theory.Theorem, name: str) -> None:
    impl = overlay(**{name: blank(name)})
    result = theory.run_theorem(
        thm, impl, max_examples=MAX_EXAMPLES, seed_value=0, shrink=False
    )
    assert not result.passed, (
        f"{thm.id} lists {name} in uses, but passes {result.examples} examples when {name} raises "
        f"NotImplementedError: its check never calls impl.{name}"
    )
    assert f"NotImplementedError: {name} is not written" in str(result.error), (
        result.error
    )


@pytest.mark.parametrize(("thm", "name"), PAIRS, ids=PAIR_IDS)
def test_check_catches_a_wrong_function(thm: theory.Theorem, name: str) -> None:
    wrong = wrong_version(thm.id, name)
    impl = overlay(**{name: wrong})
    result = theory.run_theorem(
        thm, impl, max_examples=MAX_EXAMPLES, seed_value=0, shrink=False
    )
    assert not result.passed, (
        f"{thm.id} lists {name} in uses, but passes {result.examples} examples with a wrong {name} "
        f"({(wrong.__doc__ or 'the output perturbed').strip()})"
    )
    # Failing because there is no wrong version to run proves nothing.
    assert "no generic perturbation" not in str(result.error), result.error


CONTRACT_PAIRS = [
    (thm, name) for thm, name in PAIRS if theory.registry.is_contract(thm)
]


@pytest.mark.parametrize(
    ("thm", "name"), CONTRACT_PAIRS, ids=[f"{t.id}:{n}" for t, n in CONTRACT_PAIRS]
)
def test_contract_reads_the_message(thm: theory.Theorem, name: str) -> None:
    """An input contract fails a function that refuses with a message naming nothing."""
    impl = overlay(**{name: mute(name)})
    result = theory.run_theorem(
        thm, impl, max_examples=MAX_EXAMPLES, seed_value=0, shrink=False
    )
    assert not result.passed, (
        f"{thm.id} passes {result.examples} examples when {name} refuses with the "
        "message 'invalid input': it never asks what the message names"
    )
    assert "does not name" in str(result.error), result.error


@pytest.mark.parametrize("thm", THEOREMS, ids=[t.id for t in THEOREMS])
def test_check_calls_only_the_functions_it_uses(thm: theory.Theorem) -> None:
    impl = overlay(
        **{name: blank(name) for name in ref.__all__ if name not in thm.uses}
    )
    result = theory.run_theorem(
        thm, impl, max_examples=CONVERSE_EXAMPLES, seed_value=0, shrink=False
    )
    assert result.passed, (
        f"{thm.id} calls a function it does not list in uses: {result.error}"
    )


def test_every_wrong_version_is_used() -> None:
    used = {name for _, name in PAIRS}
    assert set(WRONG) <= used, (
        f"WRONG has entries no theorem uses: {sorted(set(WRONG) - used)}"
    )
    assert set(WRONG_FOR) <= {(thm.id, name) for thm, name in PAIRS}
