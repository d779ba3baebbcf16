"""Theorems of exploration and bandits (the notes' exploration vs exploitation section).

Every check raises TheoremViolation when its statement is false for ``impl``;
``tests/test_bandit_checks_can_fail.py`` shows each one catching a plausible bug.

Statistical checks draw their randomness from a seed in the example, so a counterexample
replays exactly, and each bounds its false-failure probability per example by
``DELTA = 1e-9``: over the 60 examples of the ``ci`` profile, or the 1000 of ``thorough``,
a correct implementation fails with probability at most 1e-6 (union bound).
"""

from __future__ import annotations

import functools
import itertools
import math
from typing import Any

import numpy as np
import scipy.stats
import sympy
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import reference as ref

from . import symbolic_bandits as sb
from ._judging import call, fmt
from ._judging import sup as _sup
from .registry import TheoremViolation, theorem

NOTES = "CS229 notes, exploration vs exploitation (deep-dive on bandits)"
AUER = "Auer, Cesa-Bianchi and Fischer (2002), Finite-time analysis of the multiarmed bandit problem"
#: False-failure probability of each statistical check, per example.
DELTA = 1e-9


# ---------------------------------------------------------------------------- statistics
def lower_confidence_bound(
    x: np.ndarray, low: float, high: float, delta: float = DELTA
) -> float:
    """A (1 - delta) lower confidence bound on E X from iid samples ``x`` in [low, high].

    Maurer and Pontil (2009), Theorem 4 (empirical Bernstein), applied to (high - X) / (high - low):
    P(E X < mean - sqrt(2 V ln(2/delta) / R) - 7 B ln(2/delta) / (3 (R - 1))) <= delta, with
    V the sample variance, B = high - low, R = len(x) >= 2.
    """
    R, B = len(x), high - low
    if B <= 0:
        return float(np.mean(x))
    log_term = math.log(2.0 / delta)
    var = float(np.var(x, ddof=1))
    return (
        float(np.mean(x))
        - math.sqrt(2.0 * var * log_term / R)
        - 7.0 * B * log_term / (3.0 * (R - 1))
    )


def upper_confidence_bound(
    x: np.ndarray, low: float, high: float, delta: float = DELTA
) -> float:
    """The mirror of :func:`lower_confidence_bound`: P(E X > bound) <= delta."""
    return -lower_confidence_bound(-np.asarray(x), -high, -low, delta)


def _gaps(means: np.ndarray) -> np.ndarray:
    return means.max() - means


def _played(
    impl: Any, bandit: Any, strategy: Any, steps: int, rng: np.random.Generator
) -> np.ndarray:
    """The actions the implementation chose, validated, shape (runs, steps)."""
    res = call(impl, "run_bandit", bandit, strategy, steps, rng)
    runs, k = bandit.means.shape
    return _result_actions(res, runs, k, steps)


def _result_actions(res: Any, runs: int, k: int, steps: int) -> np.ndarray:
    """``res.actions`` of a run_bandit result, validated: ints in 0..k-1 of shape (runs, steps)."""
    actions = np.asarray(getattr(res, "actions", None))
    if actions.shape != (runs, steps) or not np.issubdtype(actions.dtype, np.integer):
        raise TheoremViolation(
            f"run_bandit(...).actions must be ints of shape ({runs}, {steps}), got {actions.shape}"
        )
    if np.any((actions < 0) | (actions >= k)):
        raise TheoremViolation(f"run_bandit chose actions outside 0..{k - 1}")
    return actions


def _regret_curves(means: np.ndarray, actions: np.ndarray) -> np.ndarray:
    """Pseudo-regret per run and step, computed here from the actions (not trusted from impl)."""
    return np.cumsum(_gaps(means)[actions], axis=1)


# ---------------------------------------------------------------------------- strategies
@st.composite
def _action_values(draw: Any) -> dict[str, Any]:
    k = draw(st.integers(1, 6))
    batch = draw(st.integers(1, 3))
    if draw(st.booleans()):  # small integers: ties between maximizers are common
        q = np.array(
            draw(st.lists(st.integers(-2, 2), min_size=batch * k, max_size=batch * k)),
            float,
        )
    else:
        q = np.array(
            draw(st.lists(st.floats(-5, 5), min_size=batch * k, max_size=batch * k))
        )
    return {
        "q": q.reshape(batch, k),
        "epsilon": draw(st.floats(0.0, 1.0)),
        "seed": draw(st.integers(0, 2**32 - 1)),
    }


@st.composite
def _hoeffding_examples(draw: Any) -> dict[str, Any]:
    low = draw(st.floats(-3, 3))
    width = draw(st.floats(0.1, 4))
    size = draw(st.integers(2, 5))
    u = np.array(draw(st.lists(st.floats(0, 1), min_size=size, max_size=size)))
    w = -np.log1p(
        -np.minimum(
            np.array(draw(st.lists(st.floats(0, 0.999), min_size=size, max_size=size))),
            0.999,
        )
    )
    w = w + 1e-3
    return {
        "low": low,
        "high": low + width,
        "values": low + width * np.concatenate([[0.0, 1.0], u])[:size],
        "probs": w / w.sum(),
        "n": draw(st.integers(1, 30)),
        "epsilon": draw(st.floats(0.01, 1.0)) * width,
        "seed": draw(st.integers(0, 2**32 - 1)),
    }


@st.composite
def _bernoulli_means(draw: Any, min_gap: float = 0.0, max_k: int = 4) -> np.ndarray:
    """k Bernoulli means on the grid 0, 0.05, ..., 1: one best arm, the others at least
    ``min_gap`` below it (a coarse grid keeps counterexamples readable and shrinking short)."""
    k = draw(st.integers(2, max_k))
    lo = math.ceil(round(min_gap * 20, 9))
    best = draw(st.integers(lo, 20))
    others = [best - draw(st.integers(lo, best)) for _ in range(k - 1)]
    means = np.array([best, *others], dtype=float) / 20
    return means[np.argsort(draw(st.permutations(list(range(k)))))]


@st.composite
def _ucb_examples(draw: Any) -> dict[str, Any]:
    # Gaps drawn down to 0 (the bound is then loose) and up to 0.8 (where it is tight enough
    # to tell UCB1 from heavier exploration).
    return {
        "means": draw(_bernoulli_means(min_gap=draw(st.integers(0, 16)) / 20)),
        "n": draw(st.integers(2, 60)) * 10,
        "seed": draw(st.integers(0, 2**32 - 1)),
    }


@st.composite
def _eps_examples(draw: Any) -> dict[str, Any]:
    k = draw(st.integers(2, 5))
    means = np.array(draw(st.lists(st.integers(0, 20), min_size=k, max_size=k))) / 20
    return {
        "means": means,
        "gaussian": draw(st.booleans()),
        "epsilon": draw(st.floats(0.05, 1.0)),
        "T": draw(st.integers(50, 300)),
        "seed": draw(st.integers(0, 2**32 - 1)),
    }


# ---------------------------------------------------------------------------- schedules
@st.composite
def _schedule_examples(draw: Any) -> dict[str, Any]:
    return {
        "start": draw(st.floats(0.0, 1.0)),
        "end": draw(st.floats(0.0, 1.0)),
        "steps": draw(st.integers(1, 1000)),
        "scale": draw(st.floats(0.01, 100.0)),
        "offset": draw(st.floats(0.01, 100.0)),
        "times": draw(st.lists(st.integers(0, 3000), min_size=1, max_size=20)),
    }


def _plain_data(schedule: Any, name: str) -> None:
    """A schedule is plain data: equal to a copy of itself, hashable, and printed as Python."""
    cls = type(schedule)
    try:
        again = eval(repr(schedule), {cls.__name__: cls})  # noqa: S307 - the schedule's own repr
        hash(schedule)
    except Exception as err:
        raise TheoremViolation(
            f"{name} returned {schedule!r}, which is not plain data ({type(err).__name__}: {err})"
        ) from None
    if again != schedule or hash(again) != hash(schedule):
        raise TheoremViolation(
            f"{name}: {schedule!r} printed as Python and read back is not equal to itself"
        )


@theorem(
    id="step-size-schedules",
    title="The schedules give the step sizes and exploration rates they name",
    statement=r"""
For every $t \ge 0$: `constant_schedule(v)` gives $v$; `linear_schedule(a, b, n)` gives
$a + (b - a)\min(t, n)/n$, so it starts at $a$, reaches $b$ at $t = n$ and stays there, and
never leaves the interval between $a$ and $b$; `inverse_schedule(c, k_0)` gives
$\min(1, c/(t + k_0))$, non-increasing in $t$. With $c = k_0 = 1$, its defaults, that is
$\alpha_t = 1/(t + 1)$, which satisfies the Robbins-Monro conditions
$\sum_t \alpha_t = \infty$ and $\sum_t \alpha_t^2 = \pi^2/6 < \infty$ (sympy sums both).
Each schedule is plain data, so that the grader can send it to another process: equal to a
copy of itself, hashable, and printed as Python that reads back as an equal schedule.
""",
    source="Sutton & Barto (2018), section 2.5, equation (2.7); Robbins and Monro (1951); "
    "Singh, Jaakkola, Littman and Szepesvari (2000), GLIE exploration",
    uses=("constant_schedule", "linear_schedule", "inverse_schedule"),
    strategy=_schedule_examples(),
    chapter="bandits",
)
def check_step_size_schedules(ex: dict[str, Any], impl: Any) -> None:
    a, b, n, c, k0 = ex["start"], ex["end"], ex["steps"], ex["scale"], ex["offset"]
    schedules = {
        f"constant_schedule({a!r})": (
            call(impl, "constant_schedule", a), lambda t: a,
        ),
        f"linear_schedule({a!r}, {b!r}, {n})": (
            call(impl, "linear_schedule", a, b, n), lambda t: a + (b - a) * min(t, n) / n,
        ),
        f"inverse_schedule({c!r}, {k0!r})": (
            call(impl, "inverse_schedule", c, k0), lambda t: min(1.0, c / (t + k0)),
        ),
    }  # fmt: skip
    times = sorted(set(ex["times"]) | {0, n})
    for name, (schedule, formula) in schedules.items():
        _plain_data(schedule, name)
        values = [float(schedule(t)) for t in times]
        for t, v in zip(times, values, strict=True):
            if not math.isclose(v, formula(t), rel_tol=1e-12, abs_tol=1e-15):
                raise TheoremViolation(
                    f"{name}({t}) = {v!r}, but the formula gives {formula(t)!r}"
                )
    lo, hi = min(a, b), max(a, b)
    linear = schedules[f"linear_schedule({a!r}, {b!r}, {n})"][0]
    if not all(lo - 1e-15 <= float(linear(t)) <= hi + 1e-15 for t in times):
        raise TheoremViolation(
            f"linear_schedule({a!r}, {b!r}, {n}) leaves [{lo}, {hi}]"
        )
    inverse = schedules[f"inverse_schedule({c!r}, {k0!r})"][0]
    if any(
        float(inverse(t1)) < float(inverse(t2)) for t1, t2 in itertools.pairwise(times)
    ):
        raise TheoremViolation(
            f"inverse_schedule({c!r}, {k0!r}) increases somewhere in {times}"
        )
    rm = call(impl, "inverse_schedule", 1.0, 1.0)
    if any(float(rm(t)) != 1.0 / (t + 1) for t in times):
        raise TheoremViolation("inverse_schedule(1, 1) is not 1/(t + 1)")
    default = call(impl, "inverse_schedule")
    if any(float(default(t)) != 1.0 / (t + 1) for t in times):
        raise TheoremViolation(
            f"inverse_schedule() = {default!r}: its defaults are not c = k0 = 1 (1/(t + 1))"
        )
    total, squares = _robbins_monro_sums()
    if total != sympy.oo or squares != sympy.pi**2 / 6:
        raise TheoremViolation(
            f"sum 1/(t + 1) = {total} and sum 1/(t + 1)^2 = {squares}: not Robbins-Monro"
        )


@functools.cache
def _robbins_monro_sums() -> tuple[Any, Any]:
    """sympy's sums of 1/(t + 1) and 1/(t + 1)^2 over t >= 0 (computed once: a second each)."""
    t = sympy.symbols("t", integer=True, nonnegative=True)
    return (
        sympy.summation(1 / (t + 1), (t, 0, sympy.oo)),
        sympy.summation(1 / (t + 1) ** 2, (t, 0, sympy.oo)),
    )


# ---------------------------------------------------------------------------- strategies and testbed
@st.composite
def _strategy_examples(draw: Any) -> dict[str, Any]:
    k = draw(st.integers(1, 6))
    if draw(st.booleans()):  # small integers: ties between maximizers
        q = np.array(
            draw(st.lists(st.integers(-2, 2), min_size=k, max_size=k)), dtype=float
        )
    else:
        q = np.array(draw(st.lists(st.floats(-3, 3), min_size=k, max_size=k)))
    return {
        "q": q,
        "epsilon": draw(st.floats(0.0, 1.0)),
        "schedule": draw(st.booleans()),
        "t": draw(st.integers(0, 50)),
        "tau": draw(st.floats(0.05, 5.0)),
        "seed": draw(st.integers(0, 2**32 - 1)),
    }


@theorem(
    id="strategies-choose-by-their-probabilities",
    title="The epsilon-greedy and softmax strategies choose arms with their probabilities",
    statement=r"""
At step $t$, with estimates $Q_t$ over $k$ arms of which $m$ are maximizers, `EpsilonGreedy`
chooses each maximizer with probability $(1 - \varepsilon_t)/m + \varepsilon_t/k$ and every
other arm with probability $\varepsilon_t/k$, where $\varepsilon_t$ is its $\varepsilon$, or
its schedule at $t$; `Softmax` chooses arm $a$ with probability
$e^{Q_t(a)/\tau} / \sum_b e^{Q_t(b)/\tau}$. Checked on 4000 draws of each strategy's `select`
from the same state, against these formulas written in the check, with false-failure
probability at most $10^{-9}$ for each (Hoeffding with a union bound over the arms).
""",
    source=f"{NOTES}; Sutton & Barto (2018), sections 2.2 and 2.8, equation (13.2)",
    uses=("EpsilonGreedy", "Softmax"),
    strategy=_strategy_examples(),
    chapter="bandits",
)
def check_strategies_choose_by_their_probabilities(
    ex: dict[str, Any], impl: Any
) -> None:
    q, eps, t, tau = ex["q"], ex["epsilon"], ex["t"], ex["tau"]
    k, M = q.size, 4000
    state = ref.BanditState(np.tile(q, (M, 1)), np.ones((M, k)), np.tile(q, (M, 1)))
    rng = np.random.default_rng(ex["seed"])
    if ex["schedule"]:
        scale = 1.0 + 10 * eps
        strategy = call(impl, "EpsilonGreedy", ref.inverse_schedule(scale, 1.0))
        eps_t = min(1.0, scale / (t + 1.0))
    else:
        strategy, eps_t = call(impl, "EpsilonGreedy", eps), eps
    best = q == q.max()
    greedy = (1.0 - eps_t) * best / best.sum() + eps_t / k
    z = np.exp((q - q.max()) / tau)
    # Hoeffding for each of the k frequencies, union bound: total probability DELTA
    radius = math.sqrt(math.log(2 * k / DELTA) / (2 * M))
    where = f"Q = {fmt(q)}"
    for what, chosen, probs in (
        (f"EpsilonGreedy (epsilon_t = {eps_t:.4g})", strategy, greedy),
        (f"Softmax(tau = {tau!r})", call(impl, "Softmax", tau), z / z.sum()),
    ):
        draws = np.asarray(chosen.select(state, t, rng))
        _frequencies_match(what, draws, M, probs, radius, where)


@st.composite
def _testbed_examples(draw: Any) -> dict[str, Any]:
    return {
        "runs": draw(st.integers(50, 400)),
        "k": draw(st.integers(1, 10)),
        "mean": draw(st.floats(-3.0, 3.0)),
        "sigma": draw(st.floats(0.1, 3.0)),
        "seed": draw(st.integers(0, 2**32 - 1)),
    }


@theorem(
    id="ten-armed-testbed",
    title="The testbed draws q*(a) ~ N(mean, 1) and rewards R ~ N(q*(a), sigma^2)",
    statement=r"""
`ten_armed_testbed(runs, rng, k, mean, sigma)` is a bandit of `runs` independent rows of $k$
arms whose true values $q_*(a)$ are independent draws from $N(\text{mean}, 1)$, and whose
rewards are $R \sim N(q_*(a), \sigma^2)$ (Sutton & Barto's 10-armed testbed at $k = 10$,
mean 0, $\sigma = 1$). Checked by Kolmogorov-Smirnov tests (`scipy.stats.kstest`) of the
standardized values and of the standardized rewards of one pull of random arms, each at
level $10^{-9}$.
""",
    source="Sutton & Barto (2018), section 2.3 (the 10-armed testbed; Figures 2.1, 2.2 and 2.4)",
    uses=("ten_armed_testbed",),
    strategy=_testbed_examples(),
    chapter="bandits",
)
def check_ten_armed_testbed(ex: dict[str, Any], impl: Any) -> None:
    runs, k, mean, sigma = ex["runs"], ex["k"], ex["mean"], ex["sigma"]
    rng = np.random.default_rng(ex["seed"])
    bandit = call(impl, "ten_armed_testbed", runs, rng, k=k, mean=mean, sigma=sigma)
    q = np.asarray(bandit.means, dtype=float)
    if q.shape != (runs, k):
        raise TheoremViolation(
            f"ten_armed_testbed({runs}, rng, k={k}) has means of shape {q.shape}"
        )
    p = scipy.stats.kstest((q - mean).ravel(), "norm").pvalue
    if p < DELTA:
        raise TheoremViolation(
            f"the testbed's q*(a) - mean are not N(0, 1): Kolmogorov-Smirnov p = {p:.2e} < {DELTA} "
            f"(sample mean {q.mean():.4f}, standard deviation {q.std():.4f}; mean = {mean!r})"
        )
    a = rng.integers(k, size=runs)
    r = np.asarray(bandit.pull(a, rng), dtype=float)
    z = (r - q[np.arange(runs), a]) / sigma
    p = scipy.stats.kstest(z, "norm").pvalue
    if p < DELTA:
        raise TheoremViolation(
            f"the testbed's rewards minus q*(A) are not N(0, sigma^2 = {sigma**2:.4g}): "
            f"Kolmogorov-Smirnov p = {p:.2e} < {DELTA} (their standard deviation {np.std(z) * sigma:.4f})"
        )


# ---------------------------------------------------------------------------- action selection
@theorem(
    id="epsilon-greedy-probabilities",
    title="Epsilon-greedy's action probabilities",
    statement=r"""
With $k = |\mathcal{A}|$ actions and $m$ maximizers of $Q$, epsilon-greedy chooses each
maximizer with probability $(1-\varepsilon)/m + \varepsilon/k$ and every other action with
probability $\varepsilon/k$: with a unique greedy action, $1 - \varepsilon + \varepsilon/k$
and $\varepsilon/k$. `epsilon_greedy` samples from this distribution (checked on 4000 draws
per example, with false-failure probability at most $10^{-9}$ by Hoeffding's inequality).
At $\varepsilon = 0$ it is `greedy_probs`, the even split over the $m$ maximizers.
""",
    source=f"{NOTES}; Sutton & Barto (2018), section 2.2 and equation (5.2)",
    uses=("epsilon_greedy_probs", "epsilon_greedy", "greedy_probs"),
    strategy=_action_values(),
    chapter="bandits",
)
def check_epsilon_greedy_probabilities(ex: dict[str, Any], impl: Any) -> None:
    q, eps = ex["q"], ex["epsilon"]
    batch, k = q.shape
    best = q == q.max(axis=1, keepdims=True)
    expected = (1 - eps) * best / best.sum(axis=1, keepdims=True) + eps / k
    probs = np.asarray(call(impl, "epsilon_greedy_probs", q.copy(), eps), dtype=float)
    if probs.shape != q.shape:
        raise TheoremViolation(
            f"epsilon_greedy_probs returned shape {probs.shape}, expected {q.shape}"
        )
    if not np.allclose(probs, expected, rtol=0, atol=1e-12):
        raise TheoremViolation(
            f"pi = {fmt(probs)}, expected {fmt(expected)} for q = {fmt(q)}, eps = {eps}"
        )
    greedy = np.asarray(call(impl, "greedy_probs", q.copy()), dtype=float)
    even = best / best.sum(axis=1, keepdims=True)
    if greedy.shape != q.shape or not np.allclose(greedy, even, rtol=0, atol=1e-12):
        raise TheoremViolation(
            f"greedy_probs(q) = {fmt(greedy)}, but the even split over the maximizers of "
            f"q = {fmt(q)} is {fmt(even)}"
        )
    M = 4000
    rng = np.random.default_rng(ex["seed"])
    draws = np.asarray(
        call(impl, "epsilon_greedy", np.broadcast_to(q, (M, batch, k)).copy(), eps, rng)
    )
    if draws.shape != (M, batch) or np.any((draws < 0) | (draws >= k)):
        raise TheoremViolation(
            f"epsilon_greedy returned shape {draws.shape} or actions outside 0..{k - 1}"
        )
    freq = (draws[..., None] == np.arange(k)).mean(axis=0)
    # Hoeffding for each of the batch * k frequencies, union bound: total probability DELTA.
    radius = math.sqrt(math.log(2 * batch * k / DELTA) / (2 * M))
    worst = np.unravel_index(np.argmax(np.abs(freq - expected)), freq.shape)
    if abs(freq[worst] - expected[worst]) > radius:
        raise TheoremViolation(
            f"epsilon_greedy chose action {worst[1]} of row {worst[0]} with frequency {freq[worst]:.4f} "
            f"in {M} draws; its probability is {expected[worst]:.4f} (tolerance {radius:.4f})"
        )


@theorem(
    id="softmax-limits",
    title="Softmax tends to greedy as the temperature falls and to uniform as it rises",
    statement=r"""
For $\pi_\tau(a) = e^{Q(a)/\tau} / \sum_b e^{Q(b)/\tau}$ with $k$ actions, $m$ maximizers,
gap $\Delta = \max Q - \max_{a:\,Q(a) < \max Q} Q(a)$ and range $r = \max Q - \min Q$:
the maximizers share equal probability, the other actions together have probability at
most $\frac{k-m}{m} e^{-\Delta/\tau} \to 0$ as $\tau \to 0$ (greedy), and
$|\pi_\tau(a) - 1/k| \le (e^{r/\tau} - 1)/k \to 0$ as $\tau \to \infty$ (uniform).
""",
    source=f"{NOTES}; Sutton & Barto (2018), section 2.8 and equation (13.2)",
    uses=("softmax_probs",),
    strategy=_action_values(),
    chapter="bandits",
)
def check_softmax_limits(ex: dict[str, Any], impl: Any) -> None:
    # The rows of a batch are distributions of their own: one call on the whole batch gives,
    # row by row, what one call per row gives.
    if ex["q"].ndim == 2 and ex["q"].shape[0] > 1:
        whole = np.asarray(
            call(impl, "softmax_probs", ex["q"].copy(), 1.0), dtype=float
        )
        rows = np.array(
            [
                np.asarray(call(impl, "softmax_probs", q.copy(), 1.0), dtype=float)
                for q in ex["q"]
            ]
        )
        if whole.shape != rows.shape or not np.allclose(
            whole, rows, rtol=1e-9, atol=1e-15
        ):
            raise TheoremViolation(
                f"softmax_probs of the batch q = {fmt(ex['q'])} is {fmt(whole)}, "
                f"but row by row it is {fmt(rows)}"
            )
    for q in ex["q"]:
        k = q.size
        best = q == q.max()
        m = int(best.sum())
        gap = float(q.max() - q[~best].max()) if m < k else math.inf
        spread = float(q.max() - q.min())
        for tau in 10.0 ** np.arange(-3.0, 4.0):
            p = np.asarray(
                call(impl, "softmax_probs", q.copy(), float(tau)), dtype=float
            )
            if (
                p.shape != q.shape
                or not np.all(np.isfinite(p))
                or abs(p.sum() - 1) > 1e-9
            ):
                raise TheoremViolation(
                    f"softmax_probs(q, {tau}) = {fmt(p)} is not a distribution"
                )
            if np.ptp(p[best]) > 1e-12:
                raise TheoremViolation(
                    f"tied maximizers get unequal probabilities {fmt(p[best])} at tau = {tau}"
                )
            rest = float(p[~best].sum())
            if rest > (k - m) / m * math.exp(-gap / tau) + 1e-12:
                raise TheoremViolation(
                    f"at tau = {tau} the non-greedy actions have probability {rest:.6g} > "
                    f"{(k - m) / m * math.exp(-gap / tau):.6g}; q = {fmt(q)}"
                )
            far = float(np.max(np.abs(p - 1 / k)))
            if far > math.expm1(min(spread / tau, 700)) / k + 1e-12:
                raise TheoremViolation(
                    f"at tau = {tau}, max |pi - 1/k| = {far:.6g} > (e^(r/tau) - 1)/k; q = {fmt(q)}"
                )


# ---------------------------------------------------------------------------- Hoeffding and UCB
@theorem(
    id="hoeffding-inequality",
    title="Hoeffding's inequality for bounded rewards",
    statement=r"""
For $n$ independent draws $X_i \in [a, b]$ with mean $\mu$ and sample mean $\bar X_n$,
$P(\bar X_n - \mu \ge \varepsilon) \le e^{-2 n \varepsilon^2 / (b-a)^2}$, and the same for
$P(\mu - \bar X_n \ge \varepsilon)$. Checked exactly (binomial tails) for two-point
distributions and by 20000 simulated sample means for distributions on up to five points,
with false-failure probability at most $10^{-9}$ per example (an exact binomial test).
""",
    source="Hoeffding (1963), Theorem 2; " + NOTES,
    uses=("hoeffding_bound",),
    strategy=_hoeffding_examples(),
    chapter="bandits",
)
def check_hoeffding(ex: dict[str, Any], impl: Any) -> None:
    low, high, n, eps = ex["low"], ex["high"], ex["n"], ex["epsilon"]
    width = high - low
    bound = float(np.asarray(call(impl, "hoeffding_bound", n, eps, low, high)))
    # Two-point law on {low, high} with P(high) = p: mean - mu >= eps iff successes >= n (p + eps/width).
    for p in (0.5, float(ex["probs"][1]), float(ex["probs"][0])):
        for side in (1, -1):
            need = n * (p + side * eps / width)
            tail = (
                scipy.stats.binom.sf(math.ceil(need - 1e-9) - 1, n, p)
                if side == 1
                else scipy.stats.binom.cdf(math.floor(need + 1e-9), n, p)
            )
            if tail > bound + 1e-12:
                raise TheoremViolation(
                    f"two-point law on [{low}, {high}] with P(high) = {p}: P(|mean - mu| >= {eps:.4g}, "
                    f"{'upper' if side == 1 else 'lower'} side) = {tail:.6g} > hoeffding_bound = "
                    f"{bound:.6g} (n = {n})"
                )
    if bound >= 1:
        return
    values, probs = ex["values"], ex["probs"]
    mu = float(values @ probs)
    M = 20_000
    rng = np.random.default_rng(ex["seed"])
    means = rng.choice(values, size=(M, n), p=probs).mean(axis=1)
    hits = int(np.sum(means - mu >= eps))
    # Under the theorem hits ~ Binomial(M, p_true) with p_true <= bound, so P(hits >= observed) <= sf.
    p_value = float(scipy.stats.binom.sf(hits - 1, M, bound))
    if p_value < DELTA:
        raise TheoremViolation(
            f"{hits} of {M} sample means of n = {n} draws exceeded mu by {eps:.4g}: frequency "
            f"{hits / M:.4g} against hoeffding_bound = {bound:.4g} (binomial p-value {p_value:.2g})"
        )


@st.composite
def _radius_examples(draw: Any) -> dict[str, Any]:
    k = draw(st.integers(1, 5))
    return {
        "q": np.array(draw(st.lists(st.floats(-3, 3), min_size=k, max_size=k))),
        "counts": np.array(
            draw(st.lists(st.integers(1, 10**6), min_size=k, max_size=k)), dtype=float
        ),
        "t": draw(st.integers(2, 10**7)),
    }


@theorem(
    id="ucb-radius",
    title="The UCB1 radius follows from Hoeffding's inequality",
    statement=r"""
Setting Hoeffding's bound for rewards in $[0, 1]$ after $n$ plays equal to $t^{-4}$,
$e^{-2 n \varepsilon^2} = t^{-4}$, and solving for $\varepsilon > 0$ gives
$\varepsilon = \sqrt{2 \ln t / n}$: UCB1's score is $Q(a) + \sqrt{2 \ln t / N(a)}$, which
is `ucb_scores` with $c = \sqrt 2$, its default. An arm never played scores $+\infty$, for
every $c \ge 0$ and $t \ge 1$ (also $c = 0$, and $t = 1$ where $\ln t = 0$, when the others
score their estimates), and in a batch each row is scored with its own $t$.
""",
    source=f"{AUER}, Figure 1 and the proof of Theorem 1; Sutton & Barto (2018), equation (2.10)",
    uses=("ucb_scores", "hoeffding_bound"),
    strategy=_radius_examples(),
    chapter="bandits",
)
def check_ucb_radius(ex: dict[str, Any], impl: Any) -> None:
    derived, closed = sb.ucb_radius()
    if sympy.simplify(derived - closed) != 0:
        raise TheoremViolation(f"sympy derived the radius {derived}, not {closed}")
    q, counts, t = ex["q"], ex["counts"], ex["t"]
    radius = np.array([float(derived.subs({sb.n: int(c), sb.t: t})) for c in counts])
    scores = np.asarray(
        call(impl, "ucb_scores", q.copy(), counts.copy(), t, math.sqrt(2.0)),
        dtype=float,
    )
    if scores.shape != q.shape or not np.allclose(
        scores - q, radius, rtol=1e-9, atol=1e-12
    ):
        raise TheoremViolation(
            f"ucb_scores - q = {fmt(scores - q)}, the radius sqrt(2 ln t / n) = {fmt(radius)}"
        )
    default = np.asarray(
        call(impl, "ucb_scores", q.copy(), counts.copy(), t), dtype=float
    )
    if default.shape != q.shape or not np.allclose(default, scores, rtol=1e-12, atol=0):
        raise TheoremViolation(
            f"ucb_scores without c gives {fmt(default)}, with c = sqrt 2 {fmt(scores)}"
        )
    # A batch of two rows, the second with one arm never played and its own t.
    unplayed = counts.copy()
    unplayed[0] = 0.0
    batch_t = np.array([t, t + 1])
    both = np.asarray(
        call(
            impl,
            "ucb_scores",
            np.stack([q, q]),
            np.stack([counts, unplayed]),
            batch_t,
            math.sqrt(2.0),
        ),
        dtype=float,
    )
    second = q + np.sqrt(2 * math.log(t + 1) / np.where(unplayed > 0, unplayed, 1.0))
    second[0] = np.inf
    if (
        both.shape != (2, q.size)
        or not np.allclose(both[0], scores, rtol=1e-12, atol=0)
        or not np.array_equal(np.isinf(both[1]), np.isinf(second))
        or not np.allclose(both[1][1:], second[1:], rtol=1e-9, atol=1e-12)
    ):
        raise TheoremViolation(
            f"ucb_scores of the batch (t = {batch_t.tolist()}, counts {fmt(np.stack([counts, unplayed]))}) "
            f"is {fmt(both)}; row by row it is {fmt(np.stack([scores, second]))}"
        )
    # The edges: at t = 1 (ln t = 0) and at c = 0 every played arm scores its estimate, and
    # an untried one still +inf (not c * sqrt(0 / 0) or 0 * inf, which are NaN).
    edge = np.where(unplayed > 0, q, np.inf)
    for t_edge, c_edge in ((1, math.sqrt(2.0)), (t, 0.0)):
        got = np.asarray(
            call(impl, "ucb_scores", q.copy(), unplayed.copy(), t_edge, c_edge),
            dtype=float,
        )
        if got.shape != q.shape or not np.array_equal(got, edge):
            raise TheoremViolation(
                f"ucb_scores(q = {fmt(q)}, counts = {fmt(unplayed)}, t = {t_edge}, "
                f"c = {c_edge}) = {fmt(got)}, but it is {fmt(edge)}"
            )
    conf = np.asarray(call(impl, "hoeffding_bound", counts, radius), dtype=float)
    if not np.allclose(conf, float(t) ** -4, rtol=1e-7, atol=0):
        raise TheoremViolation(
            f"hoeffding_bound(n, radius) = {fmt(conf)}, expected t^-4 = {float(t) ** -4:.6g}"
        )


@theorem(
    id="ucb-regret",
    title="UCB1's expected regret is at most the bound of Auer, Cesa-Bianchi and Fischer",
    statement=r"""
For $k$ arms with rewards in $[0, 1]$, means $\mu_j$ and gaps $\Delta_j = \mu^* - \mu_j$,
UCB1's expected pseudo-regret after $n$ plays satisfies
$\mathbb{E}\big[\sum_{t \le n} \Delta_{A_t}\big] \le
8 \sum_{j:\,\Delta_j > 0} \frac{\ln n}{\Delta_j} + \big(1 + \frac{\pi^2}{3}\big) \sum_j \Delta_j$
for every $n$; `ucb1_regret_bound(means, n)` is this bound, row by row for a batch of
bandits (means of shape (rows, k)) with one $n$ per row.
Checked on Bernoulli bandits with 1000 vectorized runs at $n/4$, $n/2$ and $n$: it fails
only if a lower confidence bound on the expected regret (empirical Bernstein, Maurer and
Pontil 2009) exceeds the bound; false-failure probability at most $10^{-9}$ per example.
""",
    source=f"{AUER}, Theorem 1; {NOTES}",
    uses=("run_bandit", "UCB", "BernoulliBandit", "ucb1_regret_bound"),
    strategy=_ucb_examples(),
    chapter="bandits",
)
def check_ucb_regret(ex: dict[str, Any], impl: Any) -> None:
    means, n = ex["means"], ex["n"]
    # A batch of k + 1 bandits (so that rows and arms differ in number), each with its own n.
    k = means.size
    rows = np.array([np.roll(means, i) * (1.0 - 0.1 * i) for i in range(k + 1)])
    plays = np.arange(1, k + 2) * max(1, n // 4)
    batch = np.asarray(
        call(impl, "ucb1_regret_bound", rows.copy(), plays.copy()), dtype=float
    )
    row_gaps = rows.max(axis=1, keepdims=True) - rows
    row_inv = np.array([sum(1.0 / g for g in row if g > 0) for row in row_gaps])
    row_exact = 8 * np.log(plays) * row_inv + (1 + math.pi**2 / 3) * row_gaps.sum(
        axis=1
    )
    if batch.shape != row_exact.shape or not np.allclose(
        batch, row_exact, rtol=1e-9, atol=1e-12
    ):
        raise TheoremViolation(
            f"ucb1_regret_bound of the batch {fmt(rows)} with n = {plays.tolist()} is "
            f"{fmt(batch)}; row by row the bound is {fmt(row_exact)}"
        )
    runs = 1000
    gaps = _gaps(means)
    rng = np.random.default_rng(ex["seed"])
    bandit = call(impl, "BernoulliBandit", np.tile(means, (runs, 1)))
    actions = _played(impl, bandit, call(impl, "UCB"), n, rng)
    regret = _regret_curves(means, actions)
    for t in sorted({max(1, n // 4), max(1, n // 2), n}):
        bound = float(np.asarray(call(impl, "ucb1_regret_bound", means.copy(), t)))
        inv = sum(1.0 / g for g in gaps if g > 0)
        exact = 8 * math.log(t) * inv + (1 + math.pi**2 / 3) * gaps.sum()
        if not math.isclose(bound, exact, rel_tol=1e-9, abs_tol=1e-12):
            raise TheoremViolation(
                f"ucb1_regret_bound(means, {t}) = {bound:.6g}, the theorem's bound is {exact:.6g}"
            )
        lcb = lower_confidence_bound(
            regret[:, t - 1], 0.0, t * float(gaps.max()), DELTA / 3
        )
        if lcb > bound:
            raise TheoremViolation(
                f"after {t} plays of means {fmt(means)} UCB's mean regret over {runs} runs is "
                f"{regret[:, t - 1].mean():.4g} (lower confidence bound {lcb:.4g}) > the bound {bound:.4g}"
            )


@theorem(
    id="epsilon-greedy-linear-regret",
    title="Constant-epsilon greedy has linear regret",
    statement=r"""
Epsilon-greedy with a constant $\varepsilon$ explores uniformly with probability
$\varepsilon$ at every step, so its expected pseudo-regret grows at least linearly:
$\mathbb{E}[\mathrm{Regret}(T)] \ge \varepsilon\, \bar\Delta\, T$ with
$\bar\Delta = \frac1k \sum_a \Delta_a$ the mean gap. Checked on 400 runs with the
Azuma-Hoeffding margin $\Delta_{\max} \sqrt{T \ln(1/\delta) / (2 \cdot 400)}$,
$\delta = 10^{-9}$.
""",
    source=f"{NOTES} (the regret table); {AUER}, section 3; Lattimore and Szepesvari (2020), section 6",
    uses=("EpsilonGreedy",),
    strategy=_eps_examples(),
    chapter="bandits",
)
def check_epsilon_greedy_linear_regret(ex: dict[str, Any], impl: Any) -> None:
    means, eps, T = ex["means"], ex["epsilon"], ex["T"]
    runs = 400
    gaps = _gaps(means)
    rng = np.random.default_rng(ex["seed"])
    tiled = np.tile(means, (runs, 1))
    # The bound holds whatever the rewards and for any loop that plays the strategy's
    # choices, so only the strategy is judged: the bandit and the loop are the reference's.
    bandit = ref.GaussianBandit(tiled) if ex["gaussian"] else ref.BernoulliBandit(tiled)
    actions = _played(ref, bandit, call(impl, "EpsilonGreedy", eps), T, rng)
    regret = _regret_curves(means, actions)[:, -1].mean()
    # Given the past, E[Delta_{A_t}] >= eps * mean gap; the sum over runs * T steps of
    # Delta_{A_t} minus its conditional means is a martingale with increments in an
    # interval of length max gap: Azuma-Hoeffding gives the margin below.
    margin = float(gaps.max()) * math.sqrt(T * math.log(1 / DELTA) / (2 * runs))
    floor = eps * float(gaps.mean()) * T
    if regret < floor - margin:
        raise TheoremViolation(
            f"epsilon = {eps}, T = {T}, means {fmt(means)}: mean regret {regret:.4g} over {runs} runs "
            f"< eps * mean gap * T = {floor:.4g} (margin {margin:.3g})"
        )


@st.composite
def _sublinear_examples(draw: Any) -> dict[str, Any]:
    return {
        "means": draw(_bernoulli_means(min_gap=0.4, max_k=3)),
        "thompson": draw(st.booleans()),
        "seed": draw(st.integers(0, 2**32 - 1)),
    }


@theorem(
    id="sublinear-regret",
    title="UCB1 and Thompson sampling have sublinear regret",
    statement=r"""
UCB1 and Beta-Bernoulli Thompson sampling have $\mathbb{E}[\mathrm{Regret}(T)] = O(\ln T)$
on bandits with a positive gap, so $\mathrm{Regret}(T)/T \to 0$. A limit is not a
finite-sample statement; the check tests the slowdown it implies on Bernoulli bandits with
gaps at least $0.4$ and $T = 300$: the expected regret accrued over steps $T/2+1, \dots, T$
is at most half of that accrued over steps $1, \dots, T/2$ (a linear-regret strategy accrues
the same in both halves). It fails only if a lower confidence bound (empirical Bernstein,
400 runs) on the difference exceeds zero: false-failure probability at most $10^{-9}$.
""",
    source=f"{AUER}, Theorem 1; Agrawal and Goyal (2012), Analysis of Thompson sampling, Theorem 2; {NOTES}",
    uses=("run_bandit", "UCB", "ThompsonBeta", "BernoulliBandit"),
    strategy=_sublinear_examples(),
    chapter="bandits",
)
def check_sublinear_regret(ex: dict[str, Any], impl: Any) -> None:
    means = ex["means"]
    runs, T = 400, 300
    gaps = _gaps(means)
    rng = np.random.default_rng(ex["seed"])
    name = "ThompsonBeta" if ex["thompson"] else "UCB"
    bandit = call(impl, "BernoulliBandit", np.tile(means, (runs, 1)))
    regret = _regret_curves(means, _played(impl, bandit, call(impl, name), T, rng))
    first, second = regret[:, T // 2 - 1], regret[:, -1] - regret[:, T // 2 - 1]
    x = second - 0.5 * first  # in [-(T/2) max gap / 2, (T/2) max gap]
    half = T / 2 * float(gaps.max())
    lcb = lower_confidence_bound(x, -0.5 * half, half)
    if lcb > 0:
        raise TheoremViolation(
            f"{name} on means {fmt(means)}: regret {first.mean():.4g} over the first {T // 2} steps and "
            f"{second.mean():.4g} over the next {T // 2} (lower confidence bound on second - first/2: "
            f"{lcb:.3g} > 0)"
        )


# ---------------------------------------------------------------------------- the run loop's bookkeeping
#: Machine epsilon of float64 (twice the unit roundoff u: the tolerances below are conservative).
EPS = float(np.finfo(float).eps)


@st.composite
def _bookkeeping_examples(draw: Any) -> dict[str, Any]:
    runs = draw(st.integers(1, 4))
    k = draw(st.integers(1, 5))
    bernoulli = draw(st.booleans())
    # Means on the grid 0, 1/4, ..., 1 (Bernoulli) or -2, -1, ..., 2 (Gaussian): ties between
    # best arms are common, and Bernoulli arms of mean 0 or 1 pay deterministic rewards.
    grid = np.array(
        draw(st.lists(st.integers(0, 4), min_size=runs * k, max_size=runs * k)), float
    )
    means = (grid / 4 if bernoulli else grid - 2).reshape(runs, k)
    name = draw(st.sampled_from(["epsilon-greedy", "softmax", "ucb", "thompson"]))
    sample_average = name == "thompson" or draw(st.booleans())
    param = {
        "epsilon-greedy": st.floats(0.0, 1.0),
        "softmax": st.floats(0.05, 2.0),
        "ucb": st.floats(0.0, 2.0),
        "thompson": st.just(0.0),
    }[name]
    return {
        "means": means,
        "bernoulli": bernoulli,
        "sigma": draw(st.sampled_from([0.5, 1.0, 2.0])),
        "strategy": name,
        "param": draw(param),
        "alpha": None if sample_average else draw(st.floats(0.05, 1.0)),
        "q0": 0.0
        if name == "thompson"
        else draw(st.sampled_from([0.0, -1.0, 0.5, 5.0])),
        "steps": draw(st.integers(1, 60)),
        "seed": draw(st.integers(0, 2**32 - 1)),
    }


def _reference_strategy(ex: dict[str, Any]) -> Any:
    """The example's strategy, built by the reference (the loop, not the strategy, is judged)."""
    name, p, alpha, q0 = ex["strategy"], ex["param"], ex["alpha"], ex["q0"]
    if name == "epsilon-greedy":
        return ref.EpsilonGreedy(p, alpha, q0)
    if name == "softmax":
        return ref.Softmax(p, alpha, q0)
    if name == "ucb":
        return ref.UCB(p, alpha, q0)
    return ref.ThompsonBeta() if ex["bernoulli"] else ref.ThompsonGaussian()


def _field(res: Any, name: str, shape: tuple[int, int]) -> np.ndarray:
    out = np.asarray(getattr(res, name, None))
    if (
        out.shape != shape
        or not np.issubdtype(out.dtype, np.number)
        or not np.all(np.isfinite(out))
    ):
        raise TheoremViolation(
            f"run_bandit(...).{name} must be finite numbers of shape {shape}, got {fmt(out)}"
        )
    return out.astype(float)


def _estimates(
    actions: np.ndarray, rewards: np.ndarray, k: int, alpha: float | None, q0: float
) -> np.ndarray:
    """Q(a) of each run from its own actions and rewards: the sample mean of a's rewards (q0 if
    never played), or with a constant step size (1 - alpha)^n q0 + sum_i alpha (1 - alpha)^(n-i) R_i."""
    Q = np.full((actions.shape[0], k), q0)
    for i in range(actions.shape[0]):
        for a in range(k):
            x = rewards[i, actions[i] == a]
            n = x.size
            if n == 0:
                continue
            if alpha is None:
                Q[i, a] = x.mean()
            else:
                Q[i, a] = (1 - alpha) ** n * q0 + float(
                    alpha * (1 - alpha) ** (n - 1 - np.arange(n)) @ x
                )
    return Q


@theorem(
    id="bandit-bookkeeping",
    title="The bandit loop's counts, estimates and regret are those of the actions it played",
    statement=r"""
Let $A_1, \dots, A_T$ and $R_1, \dots, R_T$ be the actions and rewards a run returns. Then its
counts are $N(a) = \#\{t \le T : A_t = a\}$ (so $\sum_a N(a) = T$); its estimates are the
sample means $Q(a) = \frac{1}{N(a)} \sum_{t:\,A_t = a} R_t$ (and $Q_1$ for an arm never played)
for sample-average strategies, and
$Q(a) = (1-\alpha)^{n} Q_1 + \sum_{i=1}^{n} \alpha (1-\alpha)^{n-i} R_{t_i}$ over the $n = N(a)$
plays $t_1 < \dots < t_n$ of $a$ for a constant step size $\alpha$; its pseudo-regret is
$\sum_{s \le t} \Delta_{A_s}$ and its realized regret $t \mu^* - \sum_{s \le t} R_s$ for every
$t$; $A_t$ is marked optimal exactly when $\mu_{A_t} = \mu^*$ (every arm tied for the best
mean counts); an arm of mean 0 or 1 of a Bernoulli bandit pays exactly its mean; and the same
seed gives the same run. `pseudo_regret` and `realized_regret` compute the same curves.
""",
    source="Sutton & Barto (2018), section 2.4 (the simple bandit algorithm) and equations (2.3), "
    "(2.6); Lattimore and Szepesvari (2020), section 4.5 (pseudo- and realized regret); "
    + NOTES,
    uses=("run_bandit", "BernoulliBandit", "pseudo_regret", "realized_regret"),
    strategy=_bookkeeping_examples(),
    chapter="bandits",
)
def check_bandit_bookkeeping(ex: dict[str, Any], impl: Any) -> None:
    means, steps, alpha, q0 = ex["means"], ex["steps"], ex["alpha"], ex["q0"]
    runs, k = means.shape

    def play() -> Any:
        if ex["bernoulli"]:
            bandit = call(impl, "BernoulliBandit", means.copy())
        else:  # rewards N(mu, sigma^2) cannot be checked exactly: the bandit is not judged here
            bandit = ref.GaussianBandit(means.copy(), ex["sigma"])
        return call(
            impl,
            "run_bandit",
            bandit,
            _reference_strategy(ex),
            steps,
            np.random.default_rng(ex["seed"]),
        )

    res = play()
    actions = _result_actions(res, runs, k, steps)
    rewards = _field(res, "rewards", (runs, steps))
    idx = np.arange(runs)[:, None]
    mu = means[idx, actions]
    if ex["bernoulli"]:
        fixed = (mu == 0) | (mu == 1)
        if np.any((rewards != 0) & (rewards != 1)) or np.any(
            rewards[fixed] != mu[fixed]
        ):
            t = np.argwhere(
                ((rewards != 0) & (rewards != 1)) | (fixed & (rewards != mu))
            )[0]
            raise TheoremViolation(
                f"run {t[0]}, step {t[1] + 1}: arm {actions[t[0], t[1]]} of Bernoulli mean "
                f"{float(mu[t[0], t[1]])} paid {float(rewards[t[0], t[1]])!r}; means {fmt(means)}"
            )
    # Floating-point error (u = EPS, M a bound on every |reward|, |Q_1| and |mu|):
    # one incremental update Q + (R - Q)/n or Q + alpha (R - Q) errs by at most 4 u M and
    # shrinks earlier errors by 1 - 1/n or 1 - alpha <= 1, so after at most T updates the
    # estimate is within 4 u M T of its exact value, as is the mean computed here; a running
    # sum of T terms of size M errs by at most u T^2 M. The tolerances take 4 times these.
    M = (
        1.0
        + float(np.max(np.abs(rewards), initial=0.0))
        + abs(q0)
        + float(np.max(np.abs(means)))
    )
    tol_q = 16 * EPS * M * steps
    tol_sum = 16 * EPS * M * steps * steps
    counts = (actions[..., None] == np.arange(k)).sum(axis=1).astype(float)
    N = _field(res, "N", (runs, k))
    if np.any(N != counts):
        i = int(np.argwhere(N != counts)[0][0])
        raise TheoremViolation(
            f"run {i}: N = {fmt(N[i])} (summing to {N[i].sum():g}), but the {steps} actions played "
            f"{fmt(actions[i])} count {fmt(counts[i])}"
        )
    Q, Q_exact = _field(res, "Q", (runs, k)), _estimates(actions, rewards, k, alpha, q0)
    if _sup(Q - Q_exact) > tol_q:
        i, a = (
            int(x) for x in np.unravel_index(np.argmax(np.abs(Q - Q_exact)), Q.shape)
        )
        rule = (
            "sample mean"
            if alpha is None
            else f"constant-step (alpha = {alpha}) average"
        )
        raise TheoremViolation(
            f"run {i}: Q({a}) = {float(Q[i, a])!r}, but the {rule} of its rewards "
            f"{fmt(rewards[i, actions[i] == a])} from Q_1 = {q0} is {float(Q_exact[i, a])!r}"
        )
    gaps = means.max(axis=1, keepdims=True) - means
    pseudo = np.cumsum(gaps[idx, actions], axis=1)
    realized = means.max(axis=1, keepdims=True) * np.arange(1, steps + 1) - np.cumsum(
        rewards, axis=1
    )
    curves = [
        (
            "run_bandit(...).pseudo_regret",
            _field(res, "pseudo_regret", (runs, steps)),
            pseudo,
        ),
        ("run_bandit(...).regret", _field(res, "regret", (runs, steps)), realized),
        (
            "pseudo_regret(means, actions)",
            call(impl, "pseudo_regret", means.copy(), actions.copy()),
            pseudo,
        ),
        (
            "realized_regret(means, rewards)",
            call(impl, "realized_regret", means.copy(), rewards.copy()),
            realized,
        ),
    ]
    for what, got, exact in curves:
        got = np.asarray(got, dtype=float)
        if got.shape != exact.shape or not _sup(got - exact) <= tol_sum:
            raise TheoremViolation(
                f"{what} = {fmt(got)}, but recomputed from the actions {fmt(actions)} and rewards "
                f"{fmt(rewards)} it is {fmt(exact)}; means {fmt(means)}"
            )
    optimal = np.asarray(getattr(res, "optimal", None))
    if optimal.shape != (runs, steps) or np.any(
        optimal.astype(bool) != (gaps[idx, actions] == 0)
    ):
        raise TheoremViolation(
            f"run_bandit(...).optimal = {fmt(optimal)}, but the arms of mean mu* (ties included) give "
            f"{fmt(gaps[idx, actions] == 0)} for the actions {fmt(actions)}; means {fmt(means)}"
        )
    again = play()
    for name in ("actions", "rewards", "Q", "N"):
        if not np.array_equal(
            np.asarray(getattr(again, name, None)), np.asarray(getattr(res, name))
        ):
            raise TheoremViolation(
                f"two runs with the same seed {ex['seed']} returned different {name}"
            )


@st.composite
def _tie_examples(draw: Any) -> dict[str, Any]:
    k = draw(st.integers(2, 5))
    return {  # small integers: ties between maximizers are common
        "Q": np.array(
            draw(st.lists(st.integers(-1, 1), min_size=k, max_size=k)), float
        ),
        "N": np.array(draw(st.lists(st.integers(0, 3), min_size=k, max_size=k)), float),
        "c": draw(st.sampled_from([0.0, 0.5, 1.0, math.sqrt(2.0), 2.0])),
        "epsilon": draw(st.floats(0.0, 1.0)),
        "t": draw(st.integers(1, 50)),
        "seed": draw(st.integers(0, 2**32 - 1)),
    }


def _frequencies_match(
    what: str,
    draws: np.ndarray,
    M: int,
    expected: np.ndarray,
    radius: float,
    state: str,
) -> None:
    k = expected.size
    if draws.shape != (M,) or np.any((draws < 0) | (draws >= k)):
        raise TheoremViolation(
            f"{what}.select returned shape {draws.shape} or actions outside 0..{k - 1}"
        )
    freq = (draws[:, None] == np.arange(k)).mean(axis=0)
    never = (expected == 0) & (freq > 0)
    if np.any(never) or np.max(np.abs(freq - expected)) > radius:
        a = int(
            np.argmax(never) if np.any(never) else np.argmax(np.abs(freq - expected))
        )
        raise TheoremViolation(
            f"{what} chose arm {a} with frequency {freq[a]:.4f} in {draws.size} draws from {state}; "
            f"its probability is {expected[a]:.4f} (tolerance {radius:.4f}); all frequencies {fmt(freq)}"
        )


@theorem(
    id="bandit-tie-rules",
    title="UCB plays untried arms first, and UCB and epsilon-greedy break ties uniformly at random",
    statement=r"""
UCB's score of an arm is $+\infty$ while $N(a) = 0$ and $Q(a) + c \sqrt{\ln n / N(a)}$ after,
with $n = \max(t - 1, 1)$ the plays so far; it plays an arm of maximal score, each of the $m$
maximizers with probability $1/m$ (so every untried arm comes first, in random order).
Epsilon-greedy plays each of the $m$ maximizers of $Q$ with probability
$(1-\varepsilon)/m + \varepsilon/k$ and every other arm with probability $\varepsilon/k$.
Checked on 4000 draws per state: no arm outside the maximizers is ever chosen where its
probability is 0, and every frequency is within the Hoeffding radius of its probability,
with false-failure probability at most $10^{-9}$ per example.
""",
    source=f"{AUER}, Figure 1 (UCB1: play each machine once, then the maximal index); Sutton & Barto "
    "(2018), sections 2.2 and 2.7, equation (2.10) (ties broken randomly); " + NOTES,
    uses=("UCB", "EpsilonGreedy"),
    strategy=_tie_examples(),
    chapter="bandits",
)
def check_bandit_tie_rules(ex: dict[str, Any], impl: Any) -> None:
    Q, N, c, eps = ex["Q"], ex["N"], ex["c"], ex["epsilon"]
    k, M = Q.size, 4000
    rng = np.random.default_rng(ex["seed"])
    # Hoeffding for each of the 2k frequencies (two strategies), union bound: total DELTA.
    radius = math.sqrt(math.log(2 * 2 * k / DELTA) / (2 * M))

    def state() -> ref.BanditState:
        # BanditState is plain data: the implementation's select reads its Q, N and S.
        return ref.BanditState(
            np.tile(Q, (M, 1)), np.tile(N, (M, 1)), np.tile(Q * N, (M, 1))
        )

    # step t comes after the sum N(a) plays that the counts record
    t = int(N.sum()) + ex["t"]
    log_n = math.log(max(t - 1, 1))
    # N = 0 is an untried arm: score +inf
    with np.errstate(divide="ignore", invalid="ignore"):
        bonus = c * np.sqrt(log_n / N)
    scores = np.where(N > 0, Q + bonus, np.inf)
    best = (
        scores == scores.max()
        if np.isinf(scores.max())
        else scores >= scores.max() - 1e-9
    )
    draws = np.asarray(call(impl, "UCB", c).select(state(), t, rng))
    where = f"Q = {fmt(Q)}, N = {fmt(N)} at t = {t} (scores {fmt(scores)}, c = {c})"
    # Arms of equal (Q, N) have equal scores (equal Q alone when the bonus c sqrt(ln n / N) is
    # 0); two arms whose scores differ by under 1e-9 without that would be a near-tie whose
    # winner rounding decides: then only the choice of a near-maximal arm is checked.
    keys = {
        (float(q), float(n) if c * log_n > 0 else 0.0)
        for q, n in zip(Q[best], N[best], strict=True)
    }
    if np.all(N[best] == 0) or len(keys) == 1:
        _frequencies_match("UCB", draws, M, best / best.sum(), radius, where)
    elif draws.shape != (M,) or not np.all(best[np.clip(draws, 0, k - 1)]):
        raise TheoremViolation(
            f"UCB chose an arm of less than maximal score from {where}"
        )
    greedy = Q == Q.max()
    expected = (1 - eps) * greedy / greedy.sum() + eps / k
    draws = np.asarray(call(impl, "EpsilonGreedy", eps).select(state(), ex["t"], rng))
    _frequencies_match(
        "EpsilonGreedy",
        draws,
        M,
        expected,
        radius,
        f"Q = {fmt(Q)} (epsilon = {eps}, t = {ex['t']})",
    )


# ---------------------------------------------------------------------------- Bayes and averages
@st.composite
def _beta_examples(draw: Any) -> dict[str, Any]:
    m = draw(st.integers(0, 60))
    return {
        "a": draw(st.floats(0.1, 20)),
        "b": draw(st.floats(0.1, 20)),
        "m": m,
        "k": draw(st.integers(0, m)),
    }


@theorem(
    id="beta-bernoulli-conjugacy",
    title="The Beta prior is conjugate to Bernoulli rewards",
    statement=r"""
With a $\mathrm{Beta}(a, b)$ prior on an arm's success probability $\theta$ and $k$
successes in $m$ trials, the posterior is $\mathrm{Beta}(a + k,\, b + m - k)$:
$\frac{\theta^{a-1}(1-\theta)^{b-1}}{B(a,b)}\, \theta^k (1-\theta)^{m-k}
\propto \theta^{a+k-1} (1-\theta)^{b+m-k-1}$ (derived in sympy; checked numerically as
Bayes' rule, posterior / (prior x likelihood) constant in $\theta$).
""",
    source="Russo, Van Roy, Kazerouni, Osband and Wen (2018), A tutorial on Thompson sampling, section 3; "
    + NOTES,
    uses=("beta_posterior",),
    strategy=_beta_examples(),
    chapter="bandits",
)
def check_beta_bernoulli(ex: dict[str, Any], impl: Any) -> None:
    _, _, ratio = sb.beta_bernoulli_posterior()
    if sympy.diff(ratio, sb.theta) != 0:
        raise TheoremViolation(
            f"sympy: posterior / Beta(a+k, b+m-k) kernel = {ratio} depends on theta"
        )
    a, b, m, k = ex["a"], ex["b"], ex["m"], ex["k"]
    out = call(impl, "beta_posterior", a, b, k, m)
    try:
        a_post, b_post = (float(np.asarray(v)) for v in out)
    except (TypeError, ValueError) as exc:
        raise TheoremViolation(
            f"beta_posterior returned {out!r}, not two numbers"
        ) from exc
    if not (a_post > 0 and b_post > 0):
        raise TheoremViolation(
            f"beta_posterior({a}, {b}, {k}, {m}) = ({a_post}, {b_post}) is not a Beta law"
        )
    grid = np.linspace(0.05, 0.95, 7)
    log_prior_lik = (
        scipy.stats.beta.logpdf(grid, a, b) + scipy.stats.binom.logpmf(k, m, grid)
        if m
        else scipy.stats.beta.logpdf(grid, a, b)
    )
    log_ratio = scipy.stats.beta.logpdf(grid, a_post, b_post) - log_prior_lik
    if np.ptp(log_ratio) > 1e-7 * (1 + np.max(np.abs(log_ratio))):
        raise TheoremViolation(
            f"Beta({a_post:.6g}, {b_post:.6g}) is not proportional to prior x likelihood for a = {a}, "
            f"b = {b}, k = {k}, m = {m}: log ratio varies by {np.ptp(log_ratio):.3g} over theta"
        )


@st.composite
def _normal_examples(draw: Any) -> dict[str, Any]:
    n = draw(st.integers(0, 60))
    rewards = draw(
        hnp.arrays(np.float64, (n,), elements=st.floats(-10.0, 10.0, width=32))
    )
    return {
        "mean0": draw(st.floats(-10.0, 10.0)),
        "var0": draw(st.floats(0.01, 100.0)),
        "noise_var": draw(st.floats(0.01, 100.0)),
        "rewards": rewards,
    }


@theorem(
    id="normal-normal-conjugacy",
    title="The normal prior is conjugate to Gaussian rewards of known variance",
    statement=r"""
With a $\mathcal N(m_0, v_0)$ prior on an arm's mean $\theta$ and $n$ rewards
$r_i \sim \mathcal N(\theta, \sigma^2)$ of known variance summing to $s$, the posterior is
$\mathcal N(m, v)$ with $1/v = 1/v_0 + n/\sigma^2$ and $m = v\,(m_0/v_0 + s/\sigma^2)$: as a
function of $\theta$, the log ratio of the posterior to the prior times the likelihood,
$\log\mathcal N(\theta; m, v) - \log\mathcal N(\theta; m_0, v_0)$ minus
$\sum_i \log\mathcal N(r_i; \theta, \sigma^2)$, is constant (Bayes' rule, checked on a grid of
$\theta$ with `scipy.stats.norm`), and updating on the rewards one at a time gives the same
posterior as updating on all of them at once.
""",
    source="Russo, Van Roy, Kazerouni, Osband and Wen (2018), A tutorial on Thompson sampling, "
    "section 4; Bishop (2006), equations (2.141)-(2.142); " + NOTES,
    uses=("gaussian_posterior",),
    strategy=_normal_examples(),
    chapter="bandits",
)
def check_normal_normal(ex: dict[str, Any], impl: Any) -> None:
    m0, v0, s2, r = ex["mean0"], ex["var0"], ex["noise_var"], ex["rewards"]
    n, total = r.size, float(r.sum())

    def posterior(mean: float, var: float, s: float, count: int) -> tuple[float, float]:
        out = call(impl, "gaussian_posterior", mean, var, s2, s, count)
        try:
            m, v = (float(np.asarray(x)) for x in out)
        except (TypeError, ValueError) as exc:
            raise TheoremViolation(
                f"gaussian_posterior returned {out!r}, not two numbers"
            ) from exc
        if not (np.isfinite(m) and v > 0):
            raise TheoremViolation(
                f"gaussian_posterior({mean}, {var}, {s2}, {s}, {count}) = ({m}, {v}) is not a normal law"
            )
        return m, v

    m, v = posterior(m0, v0, total, n)
    # Bayes' rule on a grid around the posterior: the log ratio is a quadratic in theta whose
    # coefficients vanish; its spread over the grid is rounding, a few eps times the terms
    # (each below (|theta| + 10)^2 n / sigma^2 + theta^2 / v0 in size).
    grid = m + np.sqrt(v) * np.linspace(-3.0, 3.0, 7)
    log_lik = scipy.stats.norm.logpdf(r[:, None], grid[None, :], np.sqrt(s2)).sum(
        axis=0
    )
    log_ratio = (
        scipy.stats.norm.logpdf(grid, m, np.sqrt(v))
        - scipy.stats.norm.logpdf(grid, m0, np.sqrt(v0))
        - log_lik
    )
    size = float(np.max((np.abs(grid) + 10.0) ** 2)) * (n / s2 + 1.0 / v0 + 1.0 / v)
    if np.ptp(log_ratio) > 1e-9 * (1.0 + size):
        raise TheoremViolation(
            f"N({m:.6g}, {v:.6g}) is not proportional to prior x likelihood for m0 = {m0}, v0 = {v0}, "
            f"sigma^2 = {s2} and the {n} rewards {fmt(r)}: the log ratio varies by "
            f"{np.ptp(log_ratio):.3g} over theta"
        )
    # one reward at a time
    mk, vk = m0, v0
    for x in r:
        mk, vk = posterior(mk, vk, float(x), 1)
    if not (
        abs(mk - m) <= 1e-9 * (1.0 + abs(m) + abs(m0) + float(np.abs(r).max(initial=0)))
        and abs(vk - v) <= 1e-9 * v
    ):
        raise TheoremViolation(
            f"updating on the {n} rewards {fmt(r)} one at a time gives N({mk!r}, {vk!r}), "
            f"all at once N({m!r}, {v!r}) (m0 = {m0}, v0 = {v0}, sigma^2 = {s2})"
        )


@st.composite
def _thompson_examples(draw: Any) -> dict[str, Any]:
    k = draw(st.integers(2, 4))
    N = np.array(draw(st.lists(st.integers(0, 8), min_size=k, max_size=k)), float)
    # successes S(a) <= N(a) for the Beta posterior; reward sums of Gaussian arms are any reals
    wins = np.array([draw(st.integers(0, int(n))) for n in N], float)
    totals = np.array(
        draw(st.lists(st.floats(-3.0, 3.0), min_size=k, max_size=k))
    ) * np.maximum(N, 1.0)
    return {
        "N": N,
        "wins": wins,
        "totals": totals,
        "a0": draw(st.floats(0.5, 5.0)),
        "b0": draw(st.floats(0.5, 5.0)),
        "mean0": draw(st.floats(-2.0, 2.0)),
        "var0": draw(st.floats(0.1, 4.0)),
        "noise_var": draw(st.floats(0.1, 4.0)),
        "t": draw(st.integers(1, 50)),
        "seed": draw(st.integers(0, 2**32 - 1)),
    }


#: Grid size of :func:`_prob_best`: its error is at most 1 / (2 QUAD_POINTS).
QUAD_POINTS = 4000


def _prob_best(laws: list[Any]) -> np.ndarray:
    """P(theta_a = max_b theta_b) for independent continuous theta_b ~ ``laws`` (scipy
    distributions). With u = F_a(theta_a) uniform on (0, 1) it is the integral over u of
    f(u) = prod_{b != a} F_b(F_a^{-1}(u)), a nondecreasing function from [0, 1] to [0, 1]: its
    integral lies between the left and right Riemann sums on n equal steps, which differ by
    (f(1) - f(0)) / n <= 1 / n, so their average is within 1 / (2n) of it."""
    u = np.linspace(0.0, 1.0, QUAD_POINTS + 1)
    out = np.empty(len(laws))
    for a, law in enumerate(laws):
        x = law.ppf(u)
        f = np.prod([other.cdf(x) for b, other in enumerate(laws) if b != a], axis=0)
        out[a] = (f[:-1].sum() + f[1:].sum()) / (2 * QUAD_POINTS)
    return out


@theorem(
    id="thompson-probability-matching",
    title="Thompson sampling plays each arm with its posterior probability of being the best",
    statement=r"""
Thompson sampling draws $\theta_a$ from each arm's posterior and plays $\arg\max_a \theta_a$,
so it plays arm $a$ with probability
$p_a = P(\theta_a = \max_b \theta_b) = \int_0^1 \prod_{b \ne a} F_b(F_a^{-1}(u))\,du$,
with $F_b$ the posterior distribution function of arm $b$. For `ThompsonBeta(a0, b0)` the
posterior of an arm with $S(a)$ successes in $N(a)$ plays is
$\mathrm{Beta}(a_0 + S(a),\, b_0 + N(a) - S(a))$; for `ThompsonGaussian(mean0, var0,
noise_var)`, with reward sum $S(a)$, it is $\mathcal N(m_a, v_a)$ with
$1/v_a = 1/v_0 + N(a)/\sigma^2$ and $m_a = v_a (m_0/v_0 + S(a)/\sigma^2)$. Checked on 4000
draws of each strategy's `select` from the same state, against $p_a$ computed by a
Riemann sum on 4000 steps (within $1.25 \cdot 10^{-4}$, the integrand being monotone), with
false-failure probability at most $10^{-9}$ per example
(Hoeffding with a union bound over the arms of both strategies).
""",
    source="Thompson (1933); Russo, Van Roy, Kazerouni, Osband and Wen (2018), A tutorial on "
    "Thompson sampling, sections 3 and 4 (Algorithm 2); Agrawal and Goyal (2012, 2013); "
    + NOTES,
    uses=("ThompsonBeta", "ThompsonGaussian"),
    strategy=_thompson_examples(),
    chapter="bandits",
)
def check_thompson_probability_matching(ex: dict[str, Any], impl: Any) -> None:
    N, wins, totals, t = ex["N"], ex["wins"], ex["totals"], ex["t"]
    a0, b0, m0, v0, s2 = ex["a0"], ex["b0"], ex["mean0"], ex["var0"], ex["noise_var"]
    k, M = N.size, 4000
    rng = np.random.default_rng(ex["seed"])
    # Hoeffding for each of the 2k frequencies (two strategies), union bound: total DELTA;
    # the quadrature's error (at most 1 / (2 QUAD_POINTS) per probability) is added to it.
    radius = math.sqrt(math.log(2 * 2 * k / DELTA) / (2 * M)) + 1 / (2 * QUAD_POINTS)
    betas = [scipy.stats.beta(a0 + w, b0 + n - w) for w, n in zip(wins, N, strict=True)]
    v = 1.0 / (1.0 / v0 + N / s2)
    m = v * (m0 / v0 + totals / s2)
    normals = [scipy.stats.norm(mi, math.sqrt(vi)) for mi, vi in zip(m, v, strict=True)]
    for what, strategy, S, laws in (
        (
            f"ThompsonBeta({a0!r}, {b0!r})",
            call(impl, "ThompsonBeta", a0, b0),
            wins,
            betas,
        ),
        (
            f"ThompsonGaussian({m0!r}, {v0!r}, {s2!r})",
            call(impl, "ThompsonGaussian", m0, v0, s2),
            totals,
            normals,
        ),
    ):
        probs = _prob_best(laws)
        state = ref.BanditState(
            np.zeros((M, k)), np.tile(N, (M, 1)), np.tile(S, (M, 1))
        )
        draws = np.asarray(strategy.select(state, t, rng))
        where = f"N = {fmt(N)}, S = {fmt(S)} (posterior probabilities {fmt(probs)})"
        _frequencies_match(what, draws, M, probs, radius, where)


@st.composite
def _reward_sequences(draw: Any) -> dict[str, Any]:
    n = draw(st.integers(1, 60))
    return {
        "rewards": np.array(
            draw(st.lists(st.floats(-100, 100), min_size=n, max_size=n))
        ),
        "q1": draw(st.floats(-100, 100)),
        "alpha": draw(st.floats(0.01, 1.0)),
    }


@theorem(
    id="incremental-mean",
    title="The incremental update computes the sample mean",
    statement=r"""
From any $Q_1$, the updates $Q_{n+1} = Q_n + \frac1n (R_n - Q_n)$, $n = 1, 2, \dots$, give
$Q_{n+1} = \frac1n \sum_{i=1}^n R_i$, the sample average, using constant memory.
""",
    source="Sutton & Barto (2018), section 2.4, equation (2.3); " + NOTES,
    uses=("sample_average_update",),
    strategy=_reward_sequences(),
    chapter="bandits",
)
def check_incremental_mean(ex: dict[str, Any], impl: Any) -> None:
    rewards = ex["rewards"]
    Q = ex["q1"]
    for i, r in enumerate(rewards, start=1):
        Q = float(np.asarray(call(impl, "sample_average_update", Q, i, float(r))))
        mean = float(np.mean(rewards[:i]))
        if abs(Q - mean) > 1e-9 * (1 + np.max(np.abs(rewards[:i]))):
            raise TheoremViolation(
                f"after {i} rewards {fmt(rewards[:i])}: Q = {Q!r}, sample mean {mean!r}"
            )


@theorem(
    id="constant-step-size-weights",
    title="A constant step size weights rewards exponentially by recency",
    statement=r"""
The updates $Q_{n+1} = Q_n + \alpha (R_n - Q_n)$ give
$Q_{n+1} = (1-\alpha)^n Q_1 + \sum_{i=1}^n \alpha (1-\alpha)^{n-i} R_i$, a weighted average
whose weights $(1-\alpha)^n + \sum_i \alpha(1-\alpha)^{n-i}$ sum to 1.
""",
    source="Sutton & Barto (2018), section 2.5, equations (2.5) and (2.6)",
    uses=("constant_step_update",),
    strategy=_reward_sequences(),
    chapter="bandits",
)
def check_constant_step(ex: dict[str, Any], impl: Any) -> None:
    rewards, q1, alpha = ex["rewards"], ex["q1"], ex["alpha"]
    Q = q1
    for r in rewards:
        Q = float(np.asarray(call(impl, "constant_step_update", Q, float(r), alpha)))
    n = len(rewards)
    weights = alpha * (1 - alpha) ** (n - np.arange(1, n + 1))
    closed = (1 - alpha) ** n * q1 + float(weights @ rewards)
    if abs(Q - closed) > 1e-9 * (1 + abs(q1) + np.max(np.abs(rewards))):
        raise TheoremViolation(
            f"Q_(n+1) = {Q!r}, the weighted average (2.6) is {closed!r} (alpha = {alpha})"
        )


@st.composite
def _backup_examples(draw: Any) -> dict[str, Any]:
    ex = draw(_reward_sequences())
    ex["N"] = draw(st.integers(0, 10**6))
    return ex


@theorem(
    id="mcts-backup-incremental-mean",
    title="The MCTS backup is the incremental mean",
    statement=r"""
The notes' MCTS backup $Q \leftarrow (N Q + r)/(N + 1)$, $N \leftarrow N + 1$ equals the
incremental mean $Q + (r - Q)/(N+1)$ (derived in sympy), so a node's value after its visits
is the average of the returns backed up through it.
""",
    source=f"{NOTES} (Monte Carlo tree search, the backup step); Browne et al. (2012), section 3.1; "
    "Sutton & Barto (2018), equation (2.3)",
    uses=("sample_average_update",),
    strategy=_backup_examples(),
    chapter="bandits",
)
def check_mcts_backup(ex: dict[str, Any], impl: Any) -> None:
    if sb.mcts_backup_identity() != 0:
        raise TheoremViolation(
            f"sympy: (N Q + r)/(N + 1) - incremental mean = {sb.mcts_backup_identity()}"
        )
    N, Q, r = ex["N"], ex["q1"], float(ex["rewards"][0])
    got = float(np.asarray(call(impl, "sample_average_update", Q, N + 1, r)))
    backup = (N * Q + r) / (N + 1)
    if abs(got - backup) > 1e-9 * (1 + abs(Q) + abs(r)):
        raise TheoremViolation(
            f"with N = {N}, Q = {Q!r}, r = {r!r}: update {got!r}, backup (NQ + r)/(N+1) = {backup!r}"
        )
    value, visits = 0.0, 0
    for ret in ex["rewards"]:
        value = float(
            np.asarray(
                call(impl, "sample_average_update", value, visits + 1, float(ret))
            )
        )
        visits += 1
    mean = float(np.mean(ex["rewards"]))
    if abs(value - mean) > 1e-9 * (1 + np.max(np.abs(ex["rewards"]))):
        raise TheoremViolation(
            f"after backing up {fmt(ex['rewards'])}: Q = {value!r}, the average {mean!r}"
        )
