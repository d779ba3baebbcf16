"""The contract of reference/bandits.py and reference/exploration.py that the theorems leave
to the tests: input checks and their messages, documented defaults, frozen results, inputs
left unchanged, the edges of the valid ranges, and the two random draws a Generator can
return that have probability 2^-53 (a uniform of exactly 0).

``make mutate`` plants one-line changes in these modules; each test below fails on the
mutants named in its docstring (the survivors of the theorems in issue 16). The defaults
are the ones the signatures document, shown in the book by the ``literalinclude`` of each
class and function (book/bandits.md) and cited in the docstrings (Sutton & Barto 2018,
section 2.3: the testbed's k = 10, mean 0, sigma 1; Auer et al. 2002: UCB1's c = sqrt 2).
"""

from __future__ import annotations

import dataclasses
import math
import re
import warnings
from typing import Any

import numpy as np
import pytest

import reference as ref
from reference import (
    UCB,
    BanditResult,
    BanditState,
    BernoulliBandit,
    EpsilonGreedy,
    GaussianBandit,
    Softmax,
    ThompsonBeta,
    ThompsonGaussian,
)


class ZeroUniforms(np.random.Generator):
    """A Generator whose uniforms on [0, 1) are all 0.0: a value ``random`` can return."""

    def random(self, size: Any = None, dtype: Any = np.float64, out: Any = None) -> Any:
        return np.zeros(() if size is None else size)


def _rng() -> np.random.Generator:
    return np.random.default_rng(0)


def _exact(message: str) -> str:
    return "^" + re.escape(message) + "$"


# ---------------------------------------------------------------- numbers and counts
@pytest.mark.parametrize("sigma", [True, "1.0", math.inf, math.nan])
def test_sigma_must_be_a_finite_real_number(sigma: Any) -> None:
    """Kills `isinstance(x, bool) and not isinstance(x, numbers.Real)` in _real (True and a
    string then pass the first test)."""
    with pytest.raises(
        ValueError, match=_exact(f"sigma must be a finite real number, got {sigma!r}")
    ):
        GaussianBandit(np.zeros((1, 2)), sigma=sigma)


@pytest.mark.parametrize("sigma", [0.0, -0.5])
def test_sigma_must_be_positive(sigma: float) -> None:
    """Kills `v > -1` for `v > 0` in _positive."""
    with pytest.raises(
        ValueError, match=_exact(f"sigma must be positive, got {sigma!r}")
    ):
        GaussianBandit(np.zeros((1, 2)), sigma=sigma)


@pytest.mark.parametrize("steps", [0, 2.5, True, -3])
def test_steps_must_be_a_positive_integer(steps: Any) -> None:
    """Kills `or` -> `and` in both places of _count (2.5 and True then pass), and its
    default minimum 1 -> 0."""
    bandit = GaussianBandit(np.zeros((2, 2)))
    with pytest.raises(
        ValueError, match=_exact(f"steps must be an integer >= 1, got {steps!r}")
    ):
        ref.run_bandit(bandit, UCB(), steps, _rng())


def test_a_single_step_and_a_single_run_are_accepted() -> None:
    """Kills the default minimum 1 -> 2 of _count."""
    res = ref.run_bandit(GaussianBandit(np.zeros((1, 1))), UCB(), 1, _rng())
    assert res.actions.shape == (1, 1)
    assert ref.ten_armed_testbed(1, _rng(), k=1).means.shape == (1, 1)


@pytest.mark.parametrize("shape", [(3,), (1, 2, 3), (0, 2), (2, 0), ()])
def test_means_must_have_shape_runs_by_k(shape: tuple[int, ...]) -> None:
    """Kills in _means `shape[0] < 0`, `shape[1] < 0`, `shape[1]` / `shape[-1]` for
    `shape[0]`, `ndim > 2` and `ndim != 2 and ...` (which then index a missing axis)."""
    with pytest.raises(
        ValueError,
        match=_exact(f"means must have shape (runs, k) with runs, k >= 1, got {shape}"),
    ):
        GaussianBandit(np.zeros(shape))


# ---------------------------------------------------------------- step sizes
@pytest.mark.parametrize("alpha", [0.0, -0.5, 1.5, -1.5])
def test_alpha_must_be_in_the_half_open_unit_interval(alpha: float) -> None:
    """Kills in _alpha `0.0 != a`, `-1.0 < a`, `0.0 <= a` and `a <= 2.0`."""
    message = f"alpha must be in (0, 1] (or None for sample averages), got {alpha!r}"
    with pytest.raises(ValueError, match=_exact(message)):
        EpsilonGreedy(0.1, alpha=alpha)
    with pytest.raises(ValueError, match=_exact(message)):
        ref.constant_step_update(0.0, 1.0, alpha)


def test_alpha_may_be_one() -> None:
    """Kills `a != 1.0` and `a < 1.0` for `a <= 1.0` in _alpha: alpha = 1 keeps the last reward."""
    assert EpsilonGreedy(0.1, alpha=1.0).alpha == 1.0
    assert ref.constant_step_update(3.0, 5.0, 1.0) == 5.0
    assert ref.constant_step_update(3.0, 5.0, 0.25) == 3.5


def test_constant_step_needs_a_number() -> None:
    with pytest.raises(ValueError, match=_exact("alpha must be a number in (0, 1]")):
        ref.constant_step_update(0.0, 1.0, None)  # type: ignore[arg-type]


# ---------------------------------------------------------------- environments
def test_a_bandit_is_frozen_and_its_means_read_only() -> None:
    """Kills `writeable = True` in _Bandit.__post_init__ and frozen=False of the bandits."""
    means = np.array([[0.2, 0.8], [0.5, 0.1]])
    for bandit in (GaussianBandit(means), BernoulliBandit(means)):
        assert not bandit.means.flags.writeable
        with pytest.raises(ValueError):
            bandit.means[0, 0] = 0.5
        with pytest.raises(dataclasses.FrozenInstanceError):
            bandit.means = means  # type: ignore[misc]
    assert np.array_equal(means, [[0.2, 0.8], [0.5, 0.1]])
    with pytest.raises(dataclasses.FrozenInstanceError):
        GaussianBandit(means).sigma = 2.0  # type: ignore[misc]


def test_gaussian_bandit_default_sigma_is_one() -> None:
    """Kills `sigma: float = 2.0` (GaussianBandit's documented default, rewards N(mu, 1))."""
    assert GaussianBandit(np.zeros((1, 2))).sigma == 1.0


@pytest.mark.parametrize("bad", [1.5, -0.5, 2.5])
def test_bernoulli_means_must_be_probabilities(bad: float) -> None:
    """Kills `(m < 0) & (m > 1)`, `m > 2` and `m < -1` in BernoulliBandit's check."""
    means = np.array([[0.0, 0.5], [1.0, bad]])
    with pytest.raises(
        ValueError,
        match=_exact(f"Bernoulli means must be in [0, 1]; means[1, 1] = {bad}"),
    ):
        BernoulliBandit(means)


@pytest.mark.parametrize(
    ("means", "named"),
    [
        ([[0.0, 0.5, -0.25], [1.5, 1.0, 0.2]], "means[0, 2] = -0.25"),
        ([[0.5, 1.5], [-0.5, 0.2]], "means[0, 1] = 1.5"),
        ([[1.0, 0.0], [0.2, 1.5]], "means[1, 1] = 1.5"),
    ],
)
def test_bernoulli_check_names_the_first_bad_mean(means: Any, named: str) -> None:
    """Kills every change of the message's `np.argwhere((m < 0) | (m > 1))[0]`: `<=`, `>=`,
    `!=`, `==`, `>` for `<`, `<=`, `<` for `>`, the bounds -1, 1, 0, 2 for 0 and 1, and the
    index [1] or [-1] (the first bad mean is not the only one, and a 0 or a 1 comes before
    it)."""
    with pytest.raises(
        ValueError, match=_exact(f"Bernoulli means must be in [0, 1]; {named}")
    ):
        BernoulliBandit(np.array(means))


def test_an_arm_of_mean_zero_never_pays_even_on_a_zero_uniform() -> None:
    """Kills `<=` for `<` in BernoulliBandit.pull: R = 1 exactly when U < mu, with U uniform
    on [0, 1); U = 0 is one of its values, and then an arm of mean 0 must still pay 0."""
    bandit = BernoulliBandit(np.array([[0.0, 1.0], [0.0, 0.5]]))
    rng = ZeroUniforms(np.random.PCG64(0))
    assert np.array_equal(bandit.pull(np.array([0, 1]), rng), [0.0, 1.0])
    assert np.array_equal(bandit.pull(np.array([1, 0]), rng), [1.0, 0.0])


@pytest.mark.parametrize("length", [2, 4, 0])
def test_pull_needs_one_action_per_run(length: int) -> None:
    """Kills `shape > (runs,)` and `shape < (runs,)` for `!=` in _actions."""
    bandit = GaussianBandit(np.zeros((3, 2)))
    with pytest.raises(
        ValueError,
        match=_exact(f"actions must be integers of shape (3,), got int64 ({length},)"),
    ):
        bandit.pull(np.zeros(length, dtype=np.int64), _rng())


def test_pull_needs_integer_actions() -> None:
    """Kills `and` for `or` in _actions (float actions of the right shape then index)."""
    with pytest.raises(
        ValueError,
        match=_exact("actions must be integers of shape (3,), got float64 (3,)"),
    ):
        GaussianBandit(np.zeros((3, 2))).pull(np.zeros(3), _rng())


@pytest.mark.parametrize("bad", [2, 3, -1])
def test_pull_refuses_an_action_outside_the_arms(bad: int) -> None:
    """Kills `arr == k`, `arr > k` and `arr < -1` in _actions (-1 would pull the last arm)."""
    a = np.array([0, bad, 1])
    with pytest.raises(ValueError, match=re.escape("actions must be in 0..1, got")):
        GaussianBandit(np.zeros((3, 2))).pull(a, _rng())


def test_pull_lists_the_first_five_bad_actions() -> None:
    """Kills every change of the message `0..{k - 1}, got {arr[(arr < 0) | (arr >= k)][:5]}`:
    k + 1, k ** 1, k / 1, k // 1, k - 2, `[:4]`, `[:6]` and each comparison changed (a 0, a
    -1 and an action k among the bad ones, six of them)."""
    a = np.array([0, 3, 1, -1, 4, 5, 6, 7, 2])
    bad = str(np.array([3, -1, 4, 5, 6]))
    with pytest.raises(ValueError, match=_exact(f"actions must be in 0..2, got {bad}")):
        GaussianBandit(np.zeros((9, 3))).pull(a, _rng())


def test_testbed_defaults_are_sutton_and_bartos() -> None:
    """Kills k = 9, mean = -1.0, sigma = 2.0 and sigma = 0.0 for the defaults of
    ten_armed_testbed (Sutton & Barto 2018, section 2.3: k = 10, q*(a) ~ N(0, 1), sigma 1):
    with the same seed the defaults give the bandit of the explicit values."""
    default = ref.ten_armed_testbed(5, np.random.default_rng(7))
    explicit = ref.ten_armed_testbed(
        5, np.random.default_rng(7), k=10, mean=0.0, sigma=1.0
    )
    assert default.means.shape == (5, 10)
    assert np.array_equal(default.means, explicit.means)
    assert default.sigma == 1.0


# ---------------------------------------------------------------- estimates and posteriors
def test_sample_average_needs_a_count_of_at_least_one() -> None:
    """Kills `nn < 0` for `nn < 1` in sample_average_update (n = 0 would divide by 0)."""
    message = "n counts the rewards including R_n, so it must be at least 1"
    with pytest.raises(ValueError, match=_exact(message)):
        ref.sample_average_update(np.array([0.0, 1.0]), np.array([2, 0]), 1.0)
    assert ref.sample_average_update(3.0, 1, 5.0) == 5.0


@pytest.mark.parametrize(("a", "b"), [(0.0, 1.0), (-0.5, 1.0), (1.0, 0.0), (1.0, -0.5)])
def test_beta_parameters_must_be_positive(a: float, b: float) -> None:
    """Kills `aa < 0`, `aa == 0`, `bb < 0`, `bb == 0` and `bb <= -1` in beta_posterior."""
    with pytest.raises(
        ValueError, match=_exact("the Beta parameters a and b must be positive")
    ):
        ref.beta_posterior(np.array([1.0, a]), np.array([1.0, b]), 0, 1)


@pytest.mark.parametrize(("k", "n"), [(-1, 3), (-0.5, 3), (4, 3)])
def test_successes_must_be_between_zero_and_trials(k: float, n: float) -> None:
    """Kills `k < -1` for `k < 0` in beta_posterior."""
    with pytest.raises(
        ValueError, match=_exact("successes must be between 0 and trials")
    ):
        ref.beta_posterior(1.0, 1.0, np.array([0, k]), np.array([1, n]))


def test_beta_posterior_accepts_no_trials_and_all_successes() -> None:
    assert ref.beta_posterior(1.0, 2.0, 0, 0) == (1.0, 2.0)
    assert ref.beta_posterior(1.0, 2.0, 3, 3) == (4.0, 2.0)


@pytest.mark.parametrize(
    ("var0", "noise_var"), [(0.0, 1.0), (-0.5, 1.0), (1.0, 0.0), (1.0, -0.5)]
)
def test_gaussian_variances_must_be_positive(var0: float, noise_var: float) -> None:
    """Kills `v0 <= -1`, `v0 < 0`, `s2 < 0`, `s2 <= -1`, `s2 == 0` and `and` for `or` in
    gaussian_posterior (the bad variance alone, the other one valid)."""
    with pytest.raises(ValueError, match=_exact("var0 and noise_var must be positive")):
        ref.gaussian_posterior(0.0, np.array([1.0, var0]), noise_var, 0.0, 0)


@pytest.mark.parametrize("count", [-1, -0.5])
def test_gaussian_count_must_be_nonnegative(count: float) -> None:
    with pytest.raises(ValueError, match=_exact("count must be nonnegative")):
        ref.gaussian_posterior(0.0, 1.0, 1.0, 0.0, np.array([0, count]))


def test_gaussian_posterior_of_no_rewards_is_the_prior() -> None:
    m, v = ref.gaussian_posterior(0.5, 2.0, 1.0, 0.0, 0)
    assert (float(m), float(v)) == (0.5, 2.0)


# ---------------------------------------------------------------- bounds
def test_hoeffding_needs_one_draw_and_a_nonnegative_epsilon() -> None:
    """Kills `nn < 0` for `nn < 1` and `eps < -1` for `eps < 0` in hoeffding_bound."""
    with pytest.raises(ValueError, match=_exact("n must be at least 1")):
        ref.hoeffding_bound(np.array([1, 0]), 0.1)
    with pytest.raises(ValueError, match=_exact("epsilon must be nonnegative")):
        ref.hoeffding_bound(1, np.array([0.1, -0.5]))
    assert ref.hoeffding_bound(1, 0.0) == 1.0


@pytest.mark.parametrize(("low", "high"), [(1.0, 1.0), (2.0, 1.0)])
def test_hoeffding_needs_low_below_high(low: float, high: float) -> None:
    """Kills `width != 0` and `width >= 0` for `width > 0` in hoeffding_bound."""
    with pytest.raises(
        ValueError, match=_exact(f"need low < high, got [{low}, {high}]")
    ):
        ref.hoeffding_bound(1, 0.1, low, high)


@pytest.mark.parametrize("shape", [(0,), (2, 0)])
def test_ucb1_regret_bound_needs_arms(shape: tuple[int, ...]) -> None:
    """Kills `shape[-1] < 0` and `shape[-0]` for `shape[-1] < 1` in ucb1_regret_bound."""
    with pytest.raises(
        ValueError, match=_exact(f"means needs a last axis of arms, got shape {shape}")
    ):
        ref.ucb1_regret_bound(np.zeros(shape), 10)
    with pytest.raises(
        ValueError, match=_exact("means needs a last axis of arms, got shape ()")
    ):
        ref.ucb1_regret_bound(0.5, 10)


def test_ucb1_regret_bound_of_one_arm_and_one_play() -> None:
    """Kills `shape[-1] == 1` and `< 2` for `< 1` (one arm is valid: no gap, bound 0), and
    `nn <= 1` and `nn < 2` for `nn < 1` (one play is valid: ln 1 = 0)."""
    assert ref.ucb1_regret_bound(np.array([[0.5]]), 10) == 0.0
    gaps = np.array([0.0, 0.5])
    assert ref.ucb1_regret_bound(np.array([0.9, 0.4]), 1) == pytest.approx(
        (1 + math.pi**2 / 3) * gaps.sum(), rel=1e-12
    )
    with pytest.raises(ValueError, match=_exact("n must be at least 1")):
        ref.ucb1_regret_bound(np.array([0.9, 0.4]), np.array([1, 0]))


def test_ucb1_regret_bound_warns_about_nothing() -> None:
    """Kills the fallback divisor 0.0 for 1.0 and `gaps > -1` for `gaps > 0` in
    ucb1_regret_bound: the best arm's gap is 0, and dividing by it is what the inner
    np.where avoids (the function suppresses only the overflow of a tiny gap)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        bound = ref.ucb1_regret_bound(np.array([[0.9, 0.4, 0.9], [0.1, 0.2, 0.3]]), 100)
    assert np.all(np.isfinite(bound))


# ---------------------------------------------------------------- regret curves
@pytest.mark.parametrize(
    "actions",
    [
        np.zeros((2, 3, 1), dtype=np.int64),
        np.zeros(2, dtype=np.int64),
        np.zeros((1, 4), dtype=np.int64),
        np.zeros((3, 4), dtype=np.int64),
        np.zeros((2, 4)),
    ],
)
def test_pseudo_regret_needs_integer_actions_per_run(actions: np.ndarray) -> None:
    """Kills `ndim < 2`, `ndim > 2`, `shape[0] > runs`, `shape[0] < runs`, `and` for `or`,
    and `mu.shape[1]` for `mu.shape[0]` in the message (2 runs of 3 arms)."""
    message = (
        f"actions must be integers of shape (2, T), got {actions.dtype} {actions.shape}"
    )
    with pytest.raises(ValueError, match=_exact(message)):
        ref.pseudo_regret(np.zeros((2, 3)), actions)


@pytest.mark.parametrize("bad", [3, -1, 4])
def test_pseudo_regret_refuses_an_action_outside_the_arms(bad: int) -> None:
    """Kills `a < -1`, `a > k` and `&` for `|` in the check, and every change of the
    message's `k - 1` (k = 3: not 3, 0, 1, 4)."""
    actions = np.array([[0, 1, 2], [2, bad, 0]])
    with pytest.raises(ValueError, match=_exact("actions must be in 0..2")):
        ref.pseudo_regret(np.zeros((2, 3)), actions)


@pytest.mark.parametrize(
    "rewards",
    [np.zeros((2, 3, 1)), np.zeros(2), np.zeros((1, 4)), np.zeros((3, 4))],
)
def test_realized_regret_needs_rewards_per_run(rewards: np.ndarray) -> None:
    """Kills `ndim < 2`, `ndim > 2`, `and` for `or`, `shape[0] <` and `>` for `!=`, and
    `mu.shape[1]` / `mu.shape[-1]` for `mu.shape[0]` in the message (2 runs of 3 arms)."""
    with pytest.raises(
        ValueError,
        match=_exact(f"rewards must have shape (2, T), got {rewards.shape}"),
    ):
        ref.realized_regret(np.zeros((2, 3)), rewards)


# ---------------------------------------------------------------- strategies
def test_strategies_and_states_are_frozen() -> None:
    """Kills frozen=False of BanditState, EpsilonGreedy, Softmax, UCB, ThompsonBeta,
    ThompsonGaussian and BanditResult."""
    z = np.zeros((1, 2))
    objects = [
        (BanditState(z, z, z), "Q"),
        (EpsilonGreedy(), "epsilon"),
        (Softmax(), "tau"),
        (UCB(), "c"),
        (ThompsonBeta(), "a0"),
        (ThompsonGaussian(), "mean0"),
        (ref.run_bandit(GaussianBandit(z), UCB(), 2, _rng()), "Q"),
    ]
    for obj, field in objects:
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(obj, field, 1.0)


def test_strategy_defaults() -> None:
    """Kills every changed default of the strategies: EpsilonGreedy's epsilon 0.1 (Sutton &
    Barto's Figure 2.2), Softmax's tau 0.1, UCB's c = sqrt 2 (UCB1, Auer et al. 2002), the
    Beta(1, 1) prior of ThompsonBeta, the N(0, 1) prior and unit noise of ThompsonGaussian,
    alpha None (sample averages) and q0 = 0 for all."""
    assert EpsilonGreedy() == EpsilonGreedy(0.1, None, 0.0)
    assert Softmax() == Softmax(0.1, None, 0.0)
    assert UCB() == UCB(math.sqrt(2.0), None, 0.0)
    assert ThompsonBeta() == ThompsonBeta(1.0, 1.0, None, 0.0)
    assert ThompsonGaussian() == ThompsonGaussian(0.0, 1.0, 1.0, None, 0.0)
    for strategy in (
        EpsilonGreedy(),
        Softmax(),
        UCB(),
        ThompsonBeta(),
        ThompsonGaussian(),
    ):
        assert strategy.alpha is None and strategy.q0 == 0.0
    assert UCB().c == math.sqrt(2.0) and EpsilonGreedy().epsilon == 0.1


def test_thompson_strategies_take_their_priors_as_arguments() -> None:
    """Kills the removal of @dataclass(frozen=True) from ThompsonBeta and ThompsonGaussian
    (then they take no arguments, and their checks never run)."""
    assert (ThompsonBeta(2.0, 3.0).a0, ThompsonBeta(2.0, 3.0).b0) == (2.0, 3.0)
    g = ThompsonGaussian(0.5, 2.0, 3.0)
    assert (g.mean0, g.var0, g.noise_var) == (0.5, 2.0, 3.0)
    with pytest.raises(ValueError, match=_exact("a0 must be positive, got 0.0")):
        ThompsonBeta(0.0)
    with pytest.raises(ValueError, match=_exact("var0 must be positive, got -1.0")):
        ThompsonGaussian(var0=-1.0)


@pytest.mark.parametrize("epsilon", [1.5, -0.5, 2.5, -1.5])
def test_epsilon_must_be_in_the_unit_interval(epsilon: float) -> None:
    """Kills `e <= 2.0` and `-1.0 <= e` for the bounds of EpsilonGreedy's epsilon."""
    with pytest.raises(
        ValueError, match=_exact(f"epsilon must be in [0, 1], got {epsilon!r}")
    ):
        EpsilonGreedy(epsilon)


def test_epsilon_may_be_zero_or_one() -> None:
    assert EpsilonGreedy(0.0).epsilon_at(3) == 0.0
    assert EpsilonGreedy(1.0).epsilon_at(3) == 1.0


@pytest.mark.parametrize("c", [-0.5, -1.5])
def test_ucb_c_must_be_nonnegative(c: float) -> None:
    """Kills `< -1` for `< 0` in UCB's check of c."""
    with pytest.raises(ValueError, match=_exact(f"c must be nonnegative, got {c!r}")):
        UCB(c)
    assert UCB(0.0).c == 0.0


def test_a_tie_is_broken_by_the_largest_key_even_a_zero_one() -> None:
    """Kills the key -0.0 for -1.0 of the arms that are not maximizers in _greedy: the keys
    of the maximizers are uniforms on [0, 1), which can be 0 exactly, and a non-maximizer
    must still lose to them (UCB of the scores below picks arm 1 or 2, never arm 0)."""
    Q = np.array([[0.0, 1.0, 1.0], [1.0, 0.0, 0.0]])
    N = np.ones_like(Q)
    state = BanditState(Q, N, Q * N)
    a = UCB(0.0).select(state, 4, ZeroUniforms(np.random.PCG64(0)))
    assert a[0] in (1, 2) and a[1] == 0


def test_run_bandit_starts_a_strategy_without_q0_at_zero() -> None:
    """Kills the fallback 1.0 for 0.0 of `getattr(strategy, "q0", 0.0)` in run_bandit: a
    strategy need only have select; its estimates start at Q_1 = 0."""

    class FirstArm:
        def select(self, state: BanditState, t: int, rng: np.random.Generator) -> Any:
            return np.zeros(state.Q.shape[0], dtype=np.int64)

    res = ref.run_bandit(GaussianBandit(np.zeros((2, 3))), FirstArm(), 4, _rng())
    assert np.array_equal(res.Q[:, 1:], np.zeros((2, 2)))
    assert np.array_equal(res.N, [[4, 0, 0], [4, 0, 0]])


def test_run_bandit_leaves_its_inputs_unchanged() -> None:
    means = np.array([[0.2, 0.8], [0.5, 0.1]])
    bandit = BernoulliBandit(means)
    strategy = EpsilonGreedy(0.1, alpha=0.5, q0=1.0)
    res = ref.run_bandit(bandit, strategy, 5, _rng())
    assert isinstance(res, BanditResult)
    assert np.array_equal(bandit.means, means)
    assert strategy == EpsilonGreedy(0.1, alpha=0.5, q0=1.0)


def test_a_strategy_sees_a_read_only_state() -> None:
    """Kills `writeable = True` in run_bandit's _read_only: the loop's own Q, N and S are
    shown to the strategy, which must not be able to change them."""
    seen: list[bool] = []

    class Writer:
        def select(self, state: BanditState, t: int, rng: np.random.Generator) -> Any:
            for x in (state.Q, state.N, state.S):
                try:
                    x[0, 0] = 99.0
                    seen.append(True)
                except ValueError:
                    seen.append(False)
            return np.zeros(state.Q.shape[0], dtype=np.int64)

    res = ref.run_bandit(BernoulliBandit(np.array([[0.0, 1.0]])), Writer(), 3, _rng())
    assert seen == [False] * 9
    assert np.array_equal(res.N, [[3, 0]]) and np.array_equal(res.Q, [[0.0, 0.0]])


class _PullOnly:
    def pull(self, a: Any, rng: np.random.Generator) -> Any:
        return np.zeros(1)


class _MeansOnly:
    means = np.zeros((1, 2))


@pytest.mark.parametrize("bandit", [_PullOnly(), _MeansOnly()])
def test_run_bandit_needs_a_bandit_with_means_and_pull(bandit: Any) -> None:
    """Kills `and` for `or` in run_bandit's check of the bandit."""
    with pytest.raises(
        ValueError,
        match=_exact(
            "bandit must be a GaussianBandit or BernoulliBandit, got "
            f"{type(bandit).__name__}"
        ),
    ):
        ref.run_bandit(bandit, UCB(), 2, _rng())


# ---------------------------------------------------------------- exploration.py
@pytest.mark.parametrize("q", [np.float64(1.0), np.zeros((2, 0)), np.zeros(0)])
def test_action_values_need_a_last_axis_of_actions(q: Any) -> None:
    """Kills the changes of `arr.ndim == 0 or arr.shape[-1] == 0` in _q."""
    shape = np.shape(q)
    with pytest.raises(
        ValueError, match=_exact(f"q needs a last axis of actions, got shape {shape}")
    ):
        ref.greedy_probs(q)


def test_action_values_must_not_be_nan() -> None:
    with pytest.raises(ValueError, match=_exact("q contains NaN")):
        ref.epsilon_greedy_probs(np.array([[0.0, 1.0], [2.0, np.nan]]), 0.1)


def test_infinite_action_values_are_greedy_but_not_softmax() -> None:
    """An infinite value is a valid maximizer (an untried arm's UCB score); softmax, which
    divides by the sum of exponentials, refuses it by name."""
    q = np.array([0.0, np.inf, np.inf])
    assert np.array_equal(ref.greedy_probs(q), [0.0, 0.5, 0.5])
    assert np.allclose(ref.epsilon_greedy_probs(-q, 0.3), [0.8, 0.1, 0.1])
    with pytest.raises(ValueError, match=_exact("q must be finite for softmax")):
        ref.softmax_probs(np.array([0.0, 1.0, -np.inf]), 1.0)


@pytest.mark.parametrize("epsilon", [True, "0.5", -0.1, 1.1, math.nan, None])
def test_epsilon_of_the_probabilities_must_be_a_number_in_the_unit_interval(
    epsilon: Any,
) -> None:
    """Kills the changes of `isinstance(x, bool) or not isinstance(x, numbers.Real) or not
    0.0 <= float(x) <= 1.0` in _probability."""
    with pytest.raises(
        ValueError, match=_exact(f"epsilon must be a number in [0, 1], got {epsilon!r}")
    ):
        ref.epsilon_greedy_probs(np.array([0.0, 1.0]), epsilon)


def test_epsilon_of_the_probabilities_may_be_zero_or_one() -> None:
    q = np.array([0.0, 1.0, 0.5, 1.0])
    assert np.array_equal(ref.epsilon_greedy_probs(q, 0.0), [0.0, 0.5, 0.0, 0.5])
    assert np.array_equal(ref.epsilon_greedy_probs(q, 1), [0.25] * 4)


@pytest.mark.parametrize("tau", [0.0, -1.0, True, "1.0", math.nan, None])
def test_softmax_needs_a_positive_temperature(tau: Any) -> None:
    with pytest.raises(
        ValueError, match=_exact(f"tau must be a positive number, got {tau!r}")
    ):
        ref.softmax_probs(np.array([0.0, 1.0]), tau)


def test_softmax_accepts_an_integer_temperature() -> None:
    assert np.allclose(ref.softmax_probs(np.array([0.0, 0.0]), 1), [0.5, 0.5])


@pytest.mark.parametrize("length", [3, 1])
def test_ucb_scores_need_counts_of_the_shape_of_q(length: int) -> None:
    """Kills `>` and `<` for `!=` in the shape check (a count of shape (1,) broadcasts)."""
    with pytest.raises(
        ValueError,
        match=_exact(f"counts must have the shape of q (2,), got ({length},)"),
    ):
        ref.ucb_scores(np.zeros(2), np.ones(length), 3)


def test_ucb_scores_need_nonnegative_counts() -> None:
    """Kills `n < -1` for `n < 0` (a count of -1 would give a NaN score)."""
    with pytest.raises(ValueError, match=_exact("counts must be nonnegative")):
        ref.ucb_scores(np.zeros(3), np.array([1.0, 2.0, -1.0]), 3)


@pytest.mark.parametrize("c", [-0.5, -1.5, math.nan])
def test_ucb_scores_need_a_nonnegative_c(c: float) -> None:
    with pytest.raises(ValueError, match=_exact(f"c must be nonnegative, got {c!r}")):
        ref.ucb_scores(np.zeros(2), np.ones(2), 3, c)


@pytest.mark.parametrize("t", [0, -1, 0.5])
def test_ucb_scores_need_t_of_at_least_one(t: float) -> None:
    with pytest.raises(ValueError, match=_exact(f"t must be at least 1, got {t!r}")):
        ref.ucb_scores(np.zeros(2), np.ones(2), t)
    with pytest.raises(ValueError, match="t must be at least 1"):
        ref.ucb_scores(np.zeros((2, 2)), np.ones((2, 2)), np.array([3, t]))


def test_ucb_scores_at_the_edges_c_zero_t_one_and_an_untried_arm() -> None:
    """At t = 1, ln t = 0: the played arms score their estimates; c = 0 is greedy; an
    untried arm scores +inf (no warning of the division by its count 0)."""
    q, n = np.array([0.5, -1.0, 2.0]), np.array([1.0, 0.0, 4.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        s = ref.ucb_scores(q, n, 1)
        s0 = ref.ucb_scores(q, n, 10, 0.0)
    assert np.array_equal(s, [0.5, np.inf, 2.0])
    assert np.array_equal(s0, [0.5, np.inf, 2.0])
    assert np.allclose(
        ref.ucb_scores(q, n, 10),
        [
            0.5 + math.sqrt(2 * math.log(10)),
            np.inf,
            2.0 + math.sqrt(2 * math.log(10) / 4),
        ],
    )


@pytest.mark.parametrize(
    "probs",
    [
        np.float64(1.0),
        np.array([0.5, 0.6]),
        np.array([[0.5, 0.5], [1.5, -0.5]]),
        np.array([0.5, 0.5 - 1e-4]),
    ],
)
def test_sample_needs_distributions(probs: np.ndarray) -> None:
    with pytest.raises(
        ValueError, match=_exact("probs must be distributions along the last axis")
    ):
        ref.sample(probs, _rng())


def test_sample_accepts_a_rounding_error_below_1e_9() -> None:
    assert ref.sample(np.array([0.5, 0.5 + 1e-10]), _rng()) in (0, 1)


def test_sample_returns_an_int_for_one_distribution_and_an_array_for_a_batch() -> None:
    a = ref.sample(np.array([0.0, 1.0]), _rng())
    assert type(a) is int and a == 1
    b = ref.sample(np.array([[0.0, 1.0], [1.0, 0.0]]), _rng())
    assert isinstance(b, np.ndarray) and np.array_equal(b, [1, 0])


def test_sample_skips_a_leading_impossible_action_on_a_zero_uniform() -> None:
    """Inverse-CDF with U uniform on [0, 1): the first action a with U < F(a). At U = 0 a
    leading action of probability 0 (F = 0) must be skipped."""
    rng = ZeroUniforms(np.random.PCG64(0))
    assert ref.sample(np.array([0.0, 0.0, 1.0]), rng) == 2
    assert np.array_equal(ref.sample(np.array([[0.0, 1.0], [0.5, 0.5]]), rng), [1, 0])
    assert ref.epsilon_greedy(np.array([0.0, 1.0]), 0.0, rng) == 1


def test_schedules_clamp_negative_times_to_zero() -> None:
    """A time before the first step reads the schedule at t = 0 (the max(t, 0) of both)."""
    linear = ref.linear_schedule(1.0, 0.0, 10)
    inverse = ref.inverse_schedule(2.0, 4.0)
    for t in (-1, -5):
        assert linear(t) == 1.0
        assert inverse(t) == 0.5
    assert linear(5) == 0.5 and linear(20) == 0.0 and inverse(4) == 0.25


def test_schedule_arguments_are_checked() -> None:
    with pytest.raises(ValueError, match=_exact("steps must be at least 1, got 0")):
        ref.linear_schedule(1.0, 0.0, 0)
    assert ref.linear_schedule(1.0, 0.0, 1)(1) == 0.0
    for offset in (0.0, -1.0):
        with pytest.raises(
            ValueError, match=_exact(f"offset must be positive, got {offset!r}")
        ):
            ref.inverse_schedule(1.0, offset)


def test_schedule_defaults_and_types() -> None:
    """inverse_schedule() is the Robbins-Monro 1/(t + 1) (scale = offset = 1, its documented
    defaults); each schedule is a frozen dataclass holding floats and an int."""
    assert ref.inverse_schedule() == ref.exploration.InverseSchedule(1.0, 1.0)
    assert ref.constant_schedule(1) == ref.exploration.ConstantSchedule(1.0)
    constant: Any = ref.constant_schedule(1)
    assert type(constant.value) is float
    linear: Any = ref.linear_schedule(1, 0, 4.0)  # type: ignore[arg-type]
    assert (type(linear.start), type(linear.end), type(linear.steps)) == (
        float,
        float,
        int,
    )
    schedules: list[Any] = [constant, linear, ref.inverse_schedule()]
    for schedule in schedules:
        with pytest.raises(dataclasses.FrozenInstanceError):
            schedule.value = 1.0


def test_sample_refuses_rows_that_miss_one_by_more_than_1e_9() -> None:
    """The tolerance on a row's sum is absolute, 1e-9 (np.allclose's default rtol of 1e-5
    used to let a row summing to 1 - 1e-6 through); 1 - 1e-10 is accepted."""
    rng = np.random.default_rng(0)
    with pytest.raises(
        ValueError, match="probs must be distributions along the last axis"
    ):
        ref.exploration.sample(np.array([0.5, 0.5 - 1e-6]), rng)
    assert ref.exploration.sample(np.array([0.5, 0.5 - 1e-10]), rng) in (0, 1)
