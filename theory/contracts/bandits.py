"""The input contract of the k-armed bandits: environments, estimates, bounds, strategies."""

from __future__ import annotations

import math
from types import SimpleNamespace
from typing import Any

import numpy as np
from hypothesis import strategies as st

from reference import EpsilonGreedy, GaussianBandit

from .._judging import refuses
from ..registry import theorem
from ._common import planted, two_places

SOURCE = (
    "DESIGN.md, the data model: anything invalid raises ValueError naming what is wrong "
    "and where; CS229 notes, exploration vs exploitation (deep-dive on bandits); Sutton & "
    "Barto (2018), chapter 2"
)

#: Scalars that are not finite real numbers: a bool, a string, NaN and infinities.
NOT_REAL: tuple[Any, ...] = (True, "0.5", math.nan, math.inf, -math.inf)
#: Counts that are not integers of at least 1.
NOT_COUNTS: tuple[Any, ...] = (0, -1, True, 1.5)
#: Step sizes outside (0, 1].
NOT_STEP_SIZES: tuple[Any, ...] = (0.0, -0.5, 1.5, *NOT_REAL)


def _bad_shapes(runs: int, k: int) -> list[tuple[int, ...]]:
    """Shapes that are not (runs, k) with runs, k >= 1."""
    return [(), (k,), (runs, k, 1), (0, k), (runs, 0)]


@st.composite
def _sizes(draw: Any) -> dict[str, Any]:
    runs, k = draw(st.integers(1, 4)), draw(st.integers(2, 5))
    return {
        "runs": runs,
        "k": k,
        "means": np.array(
            draw(
                st.lists(
                    st.floats(-3.0, 3.0, allow_subnormal=False),
                    min_size=runs * k,
                    max_size=runs * k,
                )
            )
        ).reshape(runs, k),
        "probabilities": np.array(
            draw(
                st.lists(
                    st.one_of(
                        st.sampled_from([0.0, 1.0, 0.5]),
                        st.floats(0.0, 1.0, allow_subnormal=False),
                    ),
                    min_size=runs * k,
                    max_size=runs * k,
                )
            )
        ).reshape(runs, k),
        "where": draw(two_places(runs * k)),
        "run_where": draw(two_places(runs)) if runs >= 2 else (0, 0),
        "steps": draw(st.integers(1, 4)),
        "seed": draw(st.integers(0, 2**32 - 1)),
    }


# ---------------------------------------------------------------------------- environments
@st.composite
def _environment_inputs(draw: Any) -> dict[str, Any]:
    ex = draw(_sizes())
    ex["bad_mean"] = draw(st.sampled_from([math.nan, math.inf, -math.inf]))
    ex["not_probabilities"] = draw(
        st.tuples(
            st.sampled_from([-0.5, 1.5, -1e-3, 1.0 + 1e-3]),
            st.sampled_from([-0.5, 1.5, -1e-3, 1.0 + 1e-3]),
        )
    )
    ex["bad_actions"] = draw(
        st.tuples(st.sampled_from(["-1", "k", "k+1"]), st.sampled_from(["-1", "k"]))
    )
    return ex


def _first_bad(runs: int, k: int, flat: int) -> str:
    return f"means[{flat // k}, {flat % k}]"


@theorem(
    id="bandit-environments-inputs-refused",
    title="The bandit environments refuse invalid means, noise, sizes and actions",
    statement=r"""
A batch of $R$ bandits with $k$ arms has a finite array of means $\mu \in \mathbb{R}^{R
\times k}$ with $R, k \ge 1$; a Bernoulli bandit's means are probabilities,
$\mu_{r,a} \in [0, 1]$; the Gaussian noise $\sigma$ is a finite real $> 0$. Given
anything else, `GaussianBandit` and `BernoulliBandit` raise `ValueError` naming `means`
(an array of any other shape, with $R = 0$ or $k = 0$, or with a non-finite entry) or
`sigma` ($\sigma \le 0$, a non-finite number, a bool or a string); of two Bernoulli means
outside $[0, 1]$, at flat positions $i < j$, the message names the first, `means[r, a]`.
`pull(a, rng)` takes one action $a_r \in \{0, \dots, k - 1\}$ per run, an integer array
of shape $(R,)$, and refuses any other (of another length or shape, of floats, or with an
action $< 0$ or $\ge k$), naming `actions`. `ten_armed_testbed(runs, rng, k, mean, sigma)`
refuses a count $< 1$ or not an integer (naming `runs` or `k`), a `mean` that is not a
finite real and a `sigma` $\le 0$, and accepts its defaults.
""",
    source=SOURCE,
    uses=("GaussianBandit", "BernoulliBandit", "ten_armed_testbed"),
    strategy=_environment_inputs(),
    chapter="contracts",
)
def check_bandit_environments_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    runs, k, means, (i, j) = ex["runs"], ex["k"], ex["means"], ex["where"]
    rng = np.random.default_rng(ex["seed"])

    # means: shapes, non-finite entries
    for shape in _bad_shapes(runs, k):
        bad = np.zeros(shape)
        what = f"means of shape {shape}"
        refuses(impl, "GaussianBandit", bad, what=what, naming=("means",))
        refuses(impl, "BernoulliBandit", bad, what=what, naming=("means",))
    bad = means.copy()
    bad.flat[[i, j]] = ex["bad_mean"]
    what = f"means with two entries {ex['bad_mean']}"
    refuses(impl, "GaussianBandit", bad, what=what, naming=("means",))
    refuses(impl, "BernoulliBandit", bad, what=what, naming=("means",))
    for sigma in (0.0, -0.5, *NOT_REAL):
        what = f"sigma = {sigma!r}"
        refuses(impl, "GaussianBandit", means, sigma, what=what, naming=("sigma",))

    # Bernoulli means outside [0, 1]: the first of two, at flat positions i < j
    p, first = ex["probabilities"], _first_bad(runs, k, i)
    bads = {ex["not_probabilities"], (-0.5, 1.5), (1.5, -0.5), (-0.5, -0.5), (1.5, 1.5)}
    for x, y in sorted(bads):
        bad = p.copy()
        bad.flat[i], bad.flat[j] = x, y
        what = f"Bernoulli means {bad.tolist()}"
        refuses(impl, "BernoulliBandit", bad, what=what, naming=(first,))
    # ... after valid means 0, 1 and in between, in row-major order
    bad = np.array([[0.0, 1.0, 0.5, 1.0, 0.0, 1.5, -0.5]])
    what = f"Bernoulli means {bad.tolist()}"
    refuses(impl, "BernoulliBandit", bad, what=what, naming=("means[0, 5]",))
    bad = np.array([[1.0, 0.0], [0.25, -0.5], [2.0, 1.0]])
    what = f"Bernoulli means {bad.tolist()}"
    refuses(impl, "BernoulliBandit", bad, what=what, naming=("means[1, 1]",))

    # actions: one integer in 0..k-1 per run
    for bandit in (impl.GaussianBandit(means), impl.BernoulliBandit(p)):
        for length in (runs - 1, runs + 1):
            bad_a = np.zeros(length, dtype=np.int64)
            what = f"{length} actions for {runs} runs"
            refuses(bandit, "pull", bad_a, rng, what=what, naming=("actions",))
        for bad_a, what in [
            (np.zeros(runs), "float actions"),
            (np.zeros((runs, 1), dtype=np.int64), f"actions of shape {(runs, 1)}"),
        ]:
            refuses(bandit, "pull", bad_a, rng, what=what, naming=("actions",))
        value = {"-1": -1, "k": k, "k+1": k + 1}
        for x, y in sorted(
            {ex["bad_actions"], ("-1", "-1"), ("k", "k"), ("k+1", "k+1")}
        ):
            a = np.zeros(runs, dtype=np.int64)
            a[ex["run_where"][1]] = value[y]
            a[ex["run_where"][0]] = value[x]
            what = f"actions {a.tolist()} for k = {k}"
            refuses(bandit, "pull", a, rng, what=what, naming=("actions",))

    # the testbed's sizes, mean and noise
    for bad_n in NOT_COUNTS:
        what = f"runs = {bad_n!r}"
        refuses(impl, "ten_armed_testbed", bad_n, rng, what=what, naming=("runs",))
        what = f"k = {bad_n!r}"
        refuses(impl, "ten_armed_testbed", runs, rng, k=bad_n, what=what, naming=("k",))
    for mean in NOT_REAL:
        what = f"mean = {mean!r}"
        refuses(
            impl, "ten_armed_testbed", runs, rng, mean=mean, what=what, naming=("mean",)
        )
    for sigma in (0.0, -0.5, *NOT_REAL):
        what = f"sigma = {sigma!r}"
        refuses(
            impl,
            "ten_armed_testbed",
            runs,
            rng,
            sigma=sigma,
            what=what,
            naming=("sigma",),
        )
    impl.ten_armed_testbed(runs, rng)  # the defaults are valid
    impl.ten_armed_testbed(1, rng, k=1)  # one run of one arm is valid


# ---------------------------------------------------------------------------- estimates
@st.composite
def _estimate_inputs(draw: Any) -> dict[str, Any]:
    m = draw(st.integers(2, 5))
    floats = st.floats(-3.0, 3.0, allow_subnormal=False)
    trials = np.array(draw(st.lists(st.integers(0, 6), min_size=m, max_size=m)))
    return {
        "m": m,
        "where": draw(two_places(m)),
        "q": np.array(draw(st.lists(floats, min_size=m, max_size=m))),
        "r": np.array(draw(st.lists(floats, min_size=m, max_size=m))),
        "n": np.array(draw(st.lists(st.integers(1, 6), min_size=m, max_size=m))),
        "trials": trials,
        "successes": np.array([draw(st.integers(0, int(t))) for t in trials]),
        "positive": np.array(
            draw(
                st.lists(
                    st.floats(0.1, 5.0, allow_subnormal=False), min_size=m, max_size=m
                )
            )
        ),
        "not_positive": draw(st.sampled_from([0.0, -0.5, -2.0])),
        "not_finite": draw(st.sampled_from([math.nan, math.inf, -math.inf])),
    }


@theorem(
    id="bandit-estimates-inputs-refused",
    title="The bandit estimates and posteriors refuse invalid counts, step sizes and priors",
    statement=r"""
The sample average $Q_{n+1} = Q_n + \frac{1}{n}(R_n - Q_n)$ needs finite $Q_n$, $R_n$ and
a count $n \ge 1$; the constant step $Q_n + \alpha (R_n - Q_n)$ an $\alpha \in (0, 1]$;
the Beta posterior $\mathrm{Beta}(a + k, b + n - k)$ parameters $a, b > 0$ and
$0 \le k \le n$; the normal posterior variances $v_0, \sigma^2 > 0$ and counts $\ge 0$.
Given anything else, `sample_average_update`, `constant_step_update`, `beta_posterior`
and `gaussian_posterior` raise `ValueError` naming the argument: `n`, `q_n` or `r_n`
(non-finite); `alpha` ($\alpha \le 0$, $\alpha > 1$, `None`, not a finite real);
`a` or `b` (an entry $\le 0$), `successes` ($k < 0$ or $k > n$); `var0` or
`noise_var` (an entry $\le 0$), `count` (an entry $< 0$). The boundary $\alpha = 1$ is
accepted.
""",
    source=SOURCE
    + ", equations (2.3) and (2.5); Russo et al. (2018), sections 3 and 4",
    uses=(
        "sample_average_update",
        "constant_step_update",
        "beta_posterior",
        "gaussian_posterior",
    ),
    strategy=_estimate_inputs(),
    chapter="contracts",
)
def check_bandit_estimates_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    q, r, n, w = ex["q"], ex["r"], ex["n"], ex["where"]
    bad_count = ex["not_positive"]

    sau = "sample_average_update"
    for bad in (planted(n, w, bad_count), planted(n, w, 0.5)):
        what = f"counts n = {bad.tolist()}"
        refuses(impl, sau, q, bad, r, what=what, naming=("n",))
    what = f"Q_n with two entries {ex['not_finite']}"
    refuses(
        impl, sau, planted(q, w, ex["not_finite"]), n, r, what=what, naming=("q_n",)
    )
    what = f"R_n with two entries {ex['not_finite']}"
    refuses(
        impl, sau, q, n, planted(r, w, ex["not_finite"]), what=what, naming=("r_n",)
    )

    csu = "constant_step_update"
    for alpha in (*NOT_STEP_SIZES, None):
        what = f"alpha = {alpha!r}"
        refuses(impl, csu, q, r, alpha, what=what, naming=("alpha",))
    impl.constant_step_update(q, r, 1.0)  # alpha = 1 is valid
    what = f"R_n with two entries {ex['not_finite']}"
    refuses(
        impl, csu, q, planted(r, w, ex["not_finite"]), 0.5, what=what, naming=("r_n",)
    )

    beta = "beta_posterior"
    ab, k, trials = ex["positive"], ex["successes"], ex["trials"]
    for bad_ab in (
        planted(ab, w, bad_count),
        planted(ab, w, -0.5),
        planted(ab, w, 0.0),
    ):
        what = f"a = {bad_ab.tolist()}"
        refuses(impl, beta, bad_ab, ab, k, trials, what=what, naming=("a",))
        what = f"b = {bad_ab.tolist()}"
        refuses(impl, beta, ab, bad_ab, k, trials, what=what, naming=("b",))
    for bad_k in (planted(k, w, -0.5), planted(k, w, -2.0)):
        what = f"successes {bad_k.tolist()} of trials {trials.tolist()}"
        refuses(impl, beta, ab, ab, bad_k, trials, what=what, naming=("successes",))
    bad_k = k.astype(float)
    bad_k[list(w)] = trials[list(w)] + 1
    what = f"successes {bad_k.tolist()} of trials {trials.tolist()}"
    refuses(impl, beta, ab, ab, bad_k, trials, what=what, naming=("successes",))

    gauss = "gaussian_posterior"
    counts = n - 1
    for bad_v in (
        planted(ab, w, bad_count),
        planted(ab, w, -0.5),
        planted(ab, w, 0.0),
    ):
        what = f"var0 = {bad_v.tolist()}"
        refuses(impl, gauss, q, bad_v, ab, r, counts, what=what, naming=("var0",))
        what = f"noise_var = {bad_v.tolist()}"
        refuses(impl, gauss, q, ab, bad_v, r, counts, what=what, naming=("noise_var",))
    for bad_c in (planted(counts, w, -0.5), planted(counts, w, -2.0)):
        what = f"count = {bad_c.tolist()}"
        refuses(impl, gauss, q, ab, ab, r, bad_c, what=what, naming=("count",))


# ---------------------------------------------------------------------------- bounds, regret
@theorem(
    id="bandit-bounds-inputs-refused",
    title="Hoeffding's bound, UCB1's regret bound and the regrets refuse invalid input",
    statement=r"""
Hoeffding's bound $e^{-2 n \epsilon^2 / (b - a)^2}$ needs $n \ge 1$, $\epsilon \ge 0$ and
finite $a < b$; UCB1's regret bound needs means with a last axis of $k \ge 1$ arms and
$n \ge 1$ plays; the regrets of $R$ runs need means of shape $(R, k)$ and actions
$A_{r,t} \in \{0, \dots, k - 1\}$ (an integer array) or finite rewards of shape
$(R, T)$. Given anything else, `hoeffding_bound`, `ucb1_regret_bound`, `pseudo_regret`
and `realized_regret` raise `ValueError` naming the argument: `n` ($n < 1$), `epsilon`
($\epsilon < 0$), `low` and `high` ($a \ge b$), `means` (a scalar or no arms),
`actions` (not 2-d, another number of rows, floats, an action $< 0$ or $\ge k$),
`rewards` (not 2-d, another number of rows, a non-finite entry). The boundaries $k = 1$
and $n = 1$ of UCB1's bound are accepted.
""",
    source=SOURCE + "; Hoeffding (1963), Theorem 2; Auer, Cesa-Bianchi and Fischer "
    "(2002), Theorem 1",
    uses=("hoeffding_bound", "ucb1_regret_bound", "pseudo_regret", "realized_regret"),
    strategy=_sizes(),
    chapter="contracts",
)
def check_bandit_bounds_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    runs, k, means, T = ex["runs"], ex["k"], ex["means"], ex["steps"]

    hb = "hoeffding_bound"
    for n in (0, 0.5, -1):
        refuses(impl, hb, np.array([1, n]), 0.1, what=f"n = {n}", naming=("n",))
    for eps in (-0.5, -2.0):
        what = f"epsilon = {eps}"
        refuses(impl, hb, 3, np.array([0.1, eps]), what=what, naming=("epsilon",))
    for low, high in [(0.0, 0.0), (1.0, 0.0), (0.5, 0.0), (3.0, 1.0)]:
        what = f"[low, high] = [{low}, {high}]"
        refuses(impl, hb, 3, 0.1, low, high, what=what, naming=("low", "high"))
    for x in NOT_REAL:
        refuses(impl, hb, 3, 0.1, x, 1.0, what=f"low = {x!r}", naming=("low",))
        refuses(impl, hb, 3, 0.1, 0.0, x, what=f"high = {x!r}", naming=("high",))

    ub = "ucb1_regret_bound"
    for shape in [(), (0,), (runs, 0)]:
        what = f"means of shape {shape}"
        refuses(impl, ub, np.zeros(shape), 5, what=what, naming=("means",))
    for n in (0, 0.5, -1):
        refuses(impl, ub, means, np.array([2, n]), what=f"n = {n}", naming=("n",))
    impl.ucb1_regret_bound(means[:, :1], 1)  # one arm and one play are valid

    pr = "pseudo_regret"
    actions = np.zeros((runs, T), dtype=np.int64)
    for bad, what in [
        (np.zeros(T, dtype=np.int64), "1-d actions"),
        (np.zeros((runs, T, 1), dtype=np.int64), "3-d actions"),
        (np.zeros((runs - 1, T), dtype=np.int64), f"actions of {runs - 1} runs"),
        (np.zeros((runs + 1, T), dtype=np.int64), f"actions of {runs + 1} runs"),
        (np.zeros((runs, T)), "float actions"),
    ]:
        refuses(
            impl, pr, means, bad, what=f"{what} for {runs} runs", naming=("actions",)
        )
    for value in (-1, k, k + 1):
        bad = actions.copy()
        bad[runs - 1, T - 1] = value
        what = f"an action {value} for k = {k}"
        refuses(impl, pr, means, bad, what=what, naming=("actions",))
    for shape in _bad_shapes(runs, k):
        what = f"means of shape {shape}"
        refuses(impl, pr, np.zeros(shape), actions, what=what, naming=("means",))

    rr = "realized_regret"
    for bad, what in [
        (np.zeros(T), "1-d rewards"),
        (np.zeros((runs, T, 1)), "3-d rewards"),
        (np.zeros((runs - 1, T)), f"rewards of {runs - 1} runs"),
        (np.zeros((runs + 1, T)), f"rewards of {runs + 1} runs"),
    ]:
        refuses(
            impl, rr, means, bad, what=f"{what} for {runs} runs", naming=("rewards",)
        )
    bad = np.zeros((runs, T))
    bad[runs - 1, T - 1] = math.nan
    refuses(impl, rr, means, bad, what="a NaN reward", naming=("rewards",))
    for shape in _bad_shapes(runs, k):
        what = f"means of shape {shape}"
        refuses(impl, rr, np.zeros(shape), bad, what=what, naming=("means",))


# ---------------------------------------------------------------------------- strategies
@theorem(
    id="bandit-strategies-inputs-refused",
    title="The bandit strategies and their loop refuse invalid parameters",
    statement=r"""
A strategy's parameters are finite reals: $\epsilon \in [0, 1]$ (or a schedule), a
temperature $\tau > 0$, a confidence weight $c \ge 0$, Beta prior parameters
$a_0, b_0 > 0$, prior and noise variances $v_0, \sigma^2 > 0$, a step size
$\alpha \in (0, 1]$ or `None` (`None` only, for Thompson sampling), and a finite initial
estimate $q_0$. Given anything else (a number out of range, NaN, an infinity, a bool, a
string), `EpsilonGreedy`, `Softmax`, `UCB`, `ThompsonBeta` and `ThompsonGaussian` raise
`ValueError` naming the parameter (`epsilon`, `tau`, `c`, `a0`, `b0`, `mean0`, `var0`,
`noise_var`, `alpha`, `q0`); their defaults and the boundaries $\epsilon \in \{0, 1\}$,
$\alpha = 1$, $c = 0$ are accepted. `run_bandit(bandit, strategy, steps, rng)` refuses a
number of steps that is not an integer $\ge 1$ (naming `steps`), a bandit without `pull`
or without `means` (naming `bandit`) and a strategy without `select` (naming `strategy`).
""",
    source=SOURCE + ", sections 2.2, 2.4, 2.6 and 2.7; Russo et al. (2018)",
    uses=(
        "EpsilonGreedy",
        "Softmax",
        "UCB",
        "ThompsonBeta",
        "ThompsonGaussian",
        "run_bandit",
    ),
    strategy=_sizes(),
    chapter="contracts",
)
def check_bandit_strategies_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    rng = np.random.default_rng(ex["seed"])
    not_positive = (0.0, -0.5, *NOT_REAL)

    for cls in ("EpsilonGreedy", "Softmax", "UCB"):
        for alpha in NOT_STEP_SIZES:
            what = f"{cls}(alpha={alpha!r})"
            refuses(impl, cls, alpha=alpha, what=what, naming=("alpha",))
        for q0 in NOT_REAL:
            refuses(impl, cls, q0=q0, what=f"{cls}(q0={q0!r})", naming=("q0",))
        getattr(impl, cls)()  # the defaults are valid
        getattr(impl, cls)(alpha=1.0)  # alpha = 1 is valid
    for eps in (-0.5, 1.5, *NOT_REAL):
        what = f"EpsilonGreedy(epsilon={eps!r})"
        refuses(impl, "EpsilonGreedy", eps, what=what, naming=("epsilon",))
    impl.EpsilonGreedy(0.0)
    impl.EpsilonGreedy(1.0)
    for tau in not_positive:
        refuses(impl, "Softmax", tau, what=f"Softmax(tau={tau!r})", naming=("tau",))
    for c in (-0.5, -2.0, *NOT_REAL):
        refuses(impl, "UCB", c, what=f"UCB(c={c!r})", naming=("c",))
    impl.UCB(0.0)

    for name in ("a0", "b0"):
        for x in not_positive:
            what = f"ThompsonBeta({name}={x!r})"
            refuses(impl, "ThompsonBeta", what=what, naming=(name,), **{name: x})
    for name in ("var0", "noise_var"):
        for x in not_positive:
            what = f"ThompsonGaussian({name}={x!r})"
            refuses(impl, "ThompsonGaussian", what=what, naming=(name,), **{name: x})
    for x in NOT_REAL:
        what = f"ThompsonGaussian(mean0={x!r})"
        refuses(impl, "ThompsonGaussian", mean0=x, what=what, naming=("mean0",))
    for cls in ("ThompsonBeta", "ThompsonGaussian"):
        what = f"{cls}(alpha=0.5)"
        refuses(impl, cls, alpha=0.5, what=what, naming=("alpha",))
        getattr(impl, cls)()  # the defaults are valid

    bandit, strategy = GaussianBandit(ex["means"]), EpsilonGreedy()
    for steps in NOT_COUNTS:
        what = f"steps = {steps!r}"
        refuses(
            impl,
            "run_bandit",
            bandit,
            strategy,
            steps,
            rng,
            what=what,
            naming=("steps",),
        )
    for bad_bandit, what in [
        (SimpleNamespace(means=ex["means"]), "a bandit without pull"),
        (SimpleNamespace(pull=bandit.pull), "a bandit without means"),
        (ex["means"], "an array for a bandit"),
    ]:
        refuses(
            impl,
            "run_bandit",
            bad_bandit,
            strategy,
            2,
            rng,
            what=what,
            naming=("bandit",),
        )
    what = "a strategy without select"
    bad_strategy = SimpleNamespace(alpha=None, q0=0.0)
    refuses(
        impl,
        "run_bandit",
        bandit,
        bad_strategy,
        2,
        rng,
        what=what,
        naming=("strategy",),
    )
