"""The input contract of the policy gradients: logits, returns, advantages, PPO and TRPO."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from reference import TabularMDP

from .. import strategies as sts
from .._judging import accepts, refuses
from ..registry import theorem
from ._common import float_arrays, planted, two_places

SOURCE = (
    "DESIGN.md, the data model: anything invalid raises ValueError naming what is wrong "
    "and where; CS229 notes, deep-dive on policy gradients"
)

#: Numbers outside [0, 1] (on both sides, and past -1 and 2), NaN, and a bool.
BAD_UNITS = (-0.5, -1.5, 1.5, 2.5, float("nan"), True)
#: Non-finite entries.
NON_FINITE = (np.nan, np.inf, -np.inf)


def _flag_corruptions(T: int, where: tuple[int, int]) -> list[tuple[Any, str]]:
    """Flag arrays that are not T booleans (or 0/1 integers), each with its description."""
    i, j = where
    two, minus = np.zeros(T, dtype=np.int64), np.zeros(T, dtype=np.int64)
    two[[i, j]], minus[[i, j]] = 2, -1
    return [
        (np.zeros(T - 1, dtype=bool), f"{T - 1} flags for T = {T}"),
        (np.zeros(T + 1, dtype=bool), f"{T + 1} flags for T = {T}"),
        (np.zeros((T, 1), dtype=bool), f"flags of shape ({T}, 1)"),
        (np.zeros(T, dtype=float), "float flags"),
        (np.full(T, "1"), "string flags"),
        (two, f"integer flags {two.tolist()}"),
        (minus, f"integer flags {minus.tolist()}"),
    ]


def _zero_one(T: int, where: tuple[int, int]) -> np.ndarray:
    """Valid 0/1 integer flags holding both values: 1 at both places of ``where``."""
    flags = np.zeros(T, dtype=np.int64)
    flags[list(where)] = 1
    return flags


# ---------------------------------------------------------------------------- softmax
@st.composite
def _softmax_inputs(draw: Any) -> dict[str, Any]:
    S, A = draw(st.integers(1, 5)), draw(st.integers(1, 4))
    return {
        "theta": draw(float_arrays((S, A), 5.0)),
        "bad_value": draw(st.sampled_from(NON_FINITE)),
        "s_past": draw(st.integers(S, S + 2)),
        "a_past": draw(st.integers(A, A + 2)),
        "negative": draw(st.integers(-3, -1)),
    }


@theorem(
    id="softmax-inputs-refused",
    title="The softmax policy and its score refuse empty or non-finite logits and bad indices",
    statement=r"""
The tabular softmax policy $\pi_\theta(a \mid s) \propto \exp \theta_{s, a}$ takes finite
logits $\theta \in \mathbb{R}^{S \times A}$ with $S, A \ge 1$; its score
$\nabla_\theta \log \pi_\theta(a \mid s)$ takes besides integer indices
$0 \le s < S$ and $0 \le a < A$. Given logits of shape $(0, A)$ or $(S, 0)$, of one
dimension, or with non-finite entries, `softmax_policy` and `softmax_score` raise
`ValueError` naming `theta`; given $s$ (or $a$) negative, equal to $S$ (or $A$) or past
it, a float or a bool, `softmax_score` names `s` (or `a`).
""",
    source=SOURCE + " (the softmax policy); Sutton & Barto (2018), equation (13.2)",
    uses=("softmax_policy", "softmax_score"),
    strategy=_softmax_inputs(),
    chapter="contracts",
)
def check_softmax_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    theta = ex["theta"]
    S, A = theta.shape
    bad = theta.copy()
    bad[S - 1, A - 1] = ex["bad_value"]
    for logits, what in [
        (np.zeros((0, A)), f"logits of shape (0, {A})"),
        (np.zeros((S, 0)), f"logits of shape ({S}, 0)"),
        (theta[0], f"logits of shape ({A},)"),
        (bad, f"logits with theta[{S - 1}, {A - 1}] = {ex['bad_value']}"),
    ]:
        refuses(impl, "softmax_policy", logits, what=what, naming=("theta",))
    refuses(
        impl, "softmax_score", np.zeros((0, A)), 0, 0,
        what=f"logits of shape (0, {A})", naming=("theta",),
    )  # fmt: skip
    refuses(
        impl, "softmax_score", bad, 0, 0, what="non-finite logits", naming=("theta",)
    )
    for name, n, past in (("s", S, ex["s_past"]), ("a", A, ex["a_past"])):
        for value in (ex["negative"], -1, n, past, 0.0, float(n - 1), True, False):
            s, a = (value, 0) if name == "s" else (0, value)
            what = (
                f"{name} = {value!r} for {n} {'states' if name == 's' else 'actions'}"
            )
            refuses(impl, "softmax_score", theta, s, a, what=what, naming=(name,))
    accepts(impl, "softmax_score", theta, S - 1, A - 1, what="s = S - 1, a = A - 1")


# ---------------------------------------------------------------------------- returns
@st.composite
def _return_inputs(draw: Any) -> dict[str, Any]:
    T = draw(st.integers(2, 8))
    N, d = draw(st.integers(2, 6)), draw(st.integers(1, 4))
    return {
        "rewards": draw(float_arrays((T,), 5.0)),
        "log_probs": draw(hnp.arrays(np.float64, (T,), elements=st.floats(-5.0, 0.0))),
        "ends": draw(hnp.arrays(np.bool_, (T,))),
        "where": draw(two_places(T)),
        "scores": draw(float_arrays((N, d), 5.0)),
        "returns_n": draw(float_arrays((N,), 5.0)),
        "weights": draw(hnp.arrays(np.float64, (N,), elements=st.floats(0.25, 1.0))),
        "where_n": draw(two_places(N)),
        "bad_value": draw(st.sampled_from(NON_FINITE)),
    }


@theorem(
    id="reinforce-inputs-refused",
    title="Reward to go, the REINFORCE loss and the optimal baseline refuse malformed input",
    statement=r"""
`reward_to_go` takes $T$ finite rewards, $\gamma \in [0, 1]$ and $T$ episode-end flags
(booleans, or integers 0 and 1); `reinforce_loss` $T \ge 1$ finite log-probabilities,
$T$ returns and, if any, $T$ baselines; `optimal_constant_baseline` scores $g$ of shape
$(N, d)$ (or $(N,)$, one number per trajectory), $N \ge 1$, $N$ returns and, if any, $N$
weights $w \ge 0$ with $\sum_n w_n > 0$. Given anything else they raise `ValueError`
naming the argument: non-finite rewards, $\gamma \notin [0, 1]$ (NaN, a bool), flags of
another shape, floats, strings, or integers other than 0 and 1 (`rewards`, `gamma`,
`episode_end`); empty log-probabilities, returns or baselines of another length
(`log_probs`, `returns`, `baseline`); scores of 0 or 3 dimensions or with $N = 0$,
returns of another length, weights of another length, with a negative entry, or all zero
(`scores`, `returns`, `weights`). The edges are valid: $\gamma \in \{0, 1\}$, 0/1 integer
flags, one-dimensional scores.
""",
    source=SOURCE
    + " (REINFORCE and baselines); Williams (1992); Greensmith et al. (2004)",
    uses=("reward_to_go", "reinforce_loss", "optimal_constant_baseline"),
    strategy=_return_inputs(),
    chapter="contracts",
)
def check_reinforce_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    r, ends, (i, j) = ex["rewards"], ex["ends"], ex["where"]
    T = r.size
    rtg = "reward_to_go"
    what = f"rewards with r[{i}] = r[{j}] = {ex['bad_value']}"
    bad_r = planted(r, (i, j), ex["bad_value"])
    refuses(impl, rtg, bad_r, 0.9, ends, what=what, naming=("rewards",))
    for gamma in BAD_UNITS:
        refuses(impl, rtg, r, gamma, ends, what=f"gamma = {gamma!r}", naming=("gamma",))
    for flags, what in _flag_corruptions(T, (i, j)):
        refuses(impl, rtg, r, 0.9, flags, what=what, naming=("episode_end",))
    for gamma in (0.0, 1.0):
        accepts(impl, rtg, r, gamma, _zero_one(T, (i, j)), what=f"gamma = {gamma}")

    lp, G = ex["log_probs"], r
    loss = "reinforce_loss"
    for n in (T - 1, T + 1):
        what = f"{n} returns for {T} log-probabilities"
        refuses(impl, loss, lp, np.zeros(n), what=what, naming=("returns",))
        what = f"{n} baselines for {T} returns"
        refuses(impl, loss, lp, G, np.zeros(n), what=what, naming=("baseline",))
    what = "no log-probabilities"
    refuses(impl, loss, np.zeros(0), np.zeros(0), what=what, naming=("log_probs",))
    bad_lp = planted(lp, (i, j), ex["bad_value"])
    refuses(
        impl,
        loss,
        bad_lp,
        G,
        what="non-finite log-probabilities",
        naming=("log_probs",),
    )

    g, R, w, (k, m) = ex["scores"], ex["returns_n"], ex["weights"], ex["where_n"]
    N, d = g.shape
    base = "optimal_constant_baseline"
    for scores, returns, what in [
        (np.float64(1.0), R, "0-d scores"),
        (g[:, :, None], R, f"scores of shape ({N}, {d}, 1)"),
        (np.zeros((0, d)), np.zeros(0), f"scores of shape (0, {d})"),
    ]:
        refuses(impl, base, scores, returns, what=what, naming=("scores",))
    for n in (N - 1, N + 1):
        what = f"{n} returns for {N} scores"
        refuses(impl, base, g, np.zeros(n), what=what, naming=("returns",))
        what = f"{n} weights for {N} scores"
        refuses(impl, base, g, R, np.full(n, 0.5), what=what, naming=("weights",))
    negative = planted(w, (k, m), -0.5)
    what = f"weights {negative.tolist()}"
    refuses(impl, base, g, R, negative, what=what, naming=("weights",))
    what = "all-zero weights"
    refuses(impl, base, g, R, np.zeros(N), what=what, naming=("weights",))
    accepts(impl, base, g[:, 0], R, what=f"scores of shape ({N},)")
    zero = planted(w, (k, k), 0.0)
    accepts(impl, base, g, R, zero, what=f"weights {zero.tolist()}")


# ---------------------------------------------------------------------------- GAE
@st.composite
def _gae_inputs(draw: Any) -> dict[str, Any]:
    T = draw(st.integers(2, 8))
    return {
        "rewards": draw(float_arrays((T,), 5.0)),
        "values": draw(float_arrays((T,), 5.0)),
        "next_values": draw(float_arrays((T,), 5.0)),
        "ends": draw(hnp.arrays(np.bool_, (T,))),
        "where": draw(two_places(T)),
    }


@theorem(
    id="gae-inputs-refused",
    title="GAE refuses value arrays of the wrong length, bad flags, and terminations "
    "that do not end an episode",
    statement=r"""
`gae` takes $T$ rewards, values $V(s_t)$ and next values $V(s_{t+1})$, $T$ flags
`terminated` and `episode_end` (booleans, or integers 0 and 1) with
$\text{terminated}_t \Rightarrow \text{episode\_end}_t$, and $\gamma, \lambda \in [0, 1]$.
Given values or next values of length $T \pm 1$ it raises `ValueError` naming `values` or
`next_values`; flags of another shape, floats, strings, or integers other than 0 and 1, naming
`terminated` or `episode_end`; $\gamma$ or $\lambda$ outside $[0, 1]$ (NaN, a bool),
naming `gamma` or `lam`. Of two steps $i < j$ terminated but not ending their episode it
names the first, as `episode_end[i]` (or `terminated[i]`). The edges $\gamma = \lambda =
1$ and $\gamma = \lambda = 0$ are valid, and so are 0/1 integer flags.
""",
    source=SOURCE + " (GAE); Schulman et al. (2016), equations (11)-(16)",
    uses=("gae",),
    strategy=_gae_inputs(),
    chapter="contracts",
)
def check_gae_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    r, v, nv, ends, (i, j) = (
        ex[k] for k in ("rewards", "values", "next_values", "ends", "where")
    )
    T = r.size
    term = np.zeros(T, dtype=bool)
    for n in (T - 1, T + 1):
        what = f"{n} values for {T} rewards"
        refuses(
            impl,
            "gae",
            r,
            np.zeros(n),
            nv,
            term,
            ends,
            0.9,
            0.9,
            what=what,
            naming=("values",),
        )
        what = f"{n} next values for {T} rewards"
        refuses(
            impl, "gae", r, v, np.zeros(n), term, ends, 0.9, 0.9, what=what,
            naming=("next_values",),
        )  # fmt: skip
    for flags, what in _flag_corruptions(T, (i, j)):
        refuses(
            impl,
            "gae",
            r,
            v,
            nv,
            flags,
            ends,
            0.9,
            0.9,
            what=what,
            naming=("terminated",),
        )
        refuses(
            impl,
            "gae",
            r,
            v,
            nv,
            term,
            flags,
            0.9,
            0.9,
            what=what,
            naming=("episode_end",),
        )
    for bad in BAD_UNITS:
        what = f"gamma = {bad!r}"
        refuses(
            impl, "gae", r, v, nv, term, ends, bad, 0.9, what=what, naming=("gamma",)
        )
        what = f"lam = {bad!r}"
        refuses(impl, "gae", r, v, nv, term, ends, 0.9, bad, what=what, naming=("lam",))
    t_bad, e_bad = term.copy(), ends.copy()
    t_bad[[i, j]], e_bad[[i, j]] = True, False
    what = f"steps {i} and {j} terminated, episode_end {e_bad.tolist()}"
    refuses(
        impl, "gae", r, v, nv, t_bad, e_bad, 0.9, 0.9, what=what,
        naming=((f"episode_end[{i}]", f"terminated[{i}]"),),
    )  # fmt: skip
    t_ok = _zero_one(T, (i, j))
    e_ok = np.maximum(t_ok, ends.astype(np.int64))
    for g in (0.0, 1.0):
        accepts(impl, "gae", r, v, nv, t_ok, e_ok, g, g, what=f"gamma = lam = {g}")


# ---------------------------------------------------------------------------- PPO, KL
@st.composite
def _ppo_inputs(draw: Any) -> dict[str, Any]:
    T = draw(st.integers(2, 8))
    N, A = draw(st.integers(2, 4)), draw(st.integers(2, 4))
    return {
        "ratio": draw(hnp.arrays(np.float64, (T,), elements=st.floats(0.0, 3.0))),
        "advantages": draw(float_arrays((T,), 5.0)),
        "where": draw(two_places(T)),
        "p": draw(float_arrays((N, A), 5.0)),
        "q": draw(float_arrays((N, A), 5.0)),
        "bad_value": draw(st.sampled_from(NON_FINITE)),
    }


@theorem(
    id="ppo-inputs-refused",
    title="PPO's clipped objective and the categorical KL refuse mismatched or invalid input",
    statement=r"""
`ppo_clip_objective` takes ratios $r \ge 0$ and advantages $A$ of one shape and a clip
range $\epsilon \in [0, 1)$; `categorical_kl` logits of one shape $(\dots, A)$,
$A \ge 1$, with at least one dimension. Given ratios and advantages of different shapes
(one entry more or fewer, or another number of dimensions) `ppo_clip_objective` raises
`ValueError` naming `ratio` and `advantages`; a negative or non-finite ratio, naming
`ratio`; $\epsilon \notin [0, 1)$ ($-0.5$, $1$, $1.5$, NaN, a bool), naming `epsilon`.
Given logits of different shapes, 0-d logits, or an empty last axis, `categorical_kl`
names `p_logits` and `q_logits`; non-finite logits, the one that holds them. The edges
are valid: $\epsilon = 0$, the default $\epsilon$, one-dimensional logits.
""",
    source=SOURCE + " (PPO and TRPO's KL); Schulman et al. (2017), equation (7)",
    uses=("ppo_clip_objective", "categorical_kl"),
    strategy=_ppo_inputs(),
    chapter="contracts",
)
def check_ppo_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    r, adv, (i, j) = ex["ratio"], ex["advantages"], ex["where"]
    T = r.size
    ppo = "ppo_clip_objective"
    for other, what in [
        (adv[:-1], f"{T - 1} advantages for {T} ratios"),
        (np.append(adv, 0.0), f"{T + 1} advantages for {T} ratios"),
        (adv[None, :], f"advantages of shape (1, {T})"),
    ]:
        refuses(impl, ppo, r, other, what=what, naming=("ratio", "advantages"))
    for bad in (-0.5, ex["bad_value"]):
        what = f"ratios with r[{i}] = r[{j}] = {bad}"
        refuses(impl, ppo, planted(r, (i, j), bad), adv, what=what, naming=("ratio",))
    for eps in (-0.5, 1.0, 1.5, 2.5, float("nan"), True, False):
        refuses(impl, ppo, r, adv, eps, what=f"epsilon = {eps!r}", naming=("epsilon",))
    accepts(impl, ppo, r, adv, 0.0, what="epsilon = 0")
    accepts(impl, ppo, r, adv, what="the default epsilon")

    p, q = ex["p"], ex["q"]
    N, A = p.shape
    kl = "categorical_kl"
    for lp, lq, what in [
        (p, np.zeros((N, A + 1)), f"logits of shapes {(N, A)} and {(N, A + 1)}"),
        (p, np.zeros((N, A - 1)), f"logits of shapes {(N, A)} and {(N, A - 1)}"),
        (p, np.zeros((N + 1, A)), f"logits of shapes {(N, A)} and {(N + 1, A)}"),
        (p, np.zeros((N - 1, A)), f"logits of shapes {(N, A)} and {(N - 1, A)}"),
        (p, q[0], f"logits of shapes {(N, A)} and {(A,)}"),
        (np.float64(0.0), np.float64(0.0), "0-d logits"),
        (np.zeros(0), np.zeros(0), "logits of shape (0,)"),
        (np.zeros((N, 0)), np.zeros((N, 0)), f"logits of shape ({N}, 0)"),
    ]:
        refuses(impl, kl, lp, lq, what=what, naming=("p_logits", "q_logits"))
    bad = p.copy()
    bad[N - 1, A - 1] = ex["bad_value"]
    refuses(impl, kl, bad, q, what="non-finite p_logits", naming=("p_logits",))
    refuses(impl, kl, p, bad, what="non-finite q_logits", naming=("q_logits",))
    accepts(impl, kl, p[0], q[0], what=f"logits of shape ({A},)")


# ---------------------------------------------------------------------------- tabular
@st.composite
def _tabular_inputs(draw: Any) -> dict[str, Any]:
    mdp = draw(sts.mdps(min_states=2, min_actions=2, gamma=st.floats(0.0, 0.95)))
    S, A = mdp.n_states, mdp.n_actions
    u = draw(hnp.arrays(np.float64, (S,), elements=st.floats(0.1, 1.0)))
    return {
        "mdp": mdp,
        "pi": draw(sts.stochastic_policies(mdp)),
        "theta": draw(float_arrays((S, A), 5.0)),
        "rho0": u / u.sum(),
        "where": draw(two_places(S)),
    }


def _bad_starts(rho0: np.ndarray, where: tuple[int, int]) -> list[Any]:
    """Start distributions that are not: of length S - 1 and S + 1, negative at both places
    of ``where`` (still summing to 1), summing to 0.5 or 2, and non-finite."""
    S = rho0.size
    negative = np.array(rho0)
    negative[list(where)] = -0.25
    rest = np.ones(S, dtype=bool)
    rest[list(where)] = False
    negative[rest] = rho0[rest] / rho0[rest].sum() * 1.5 if rest.any() else 0.0
    if not rest.any():  # S = 2: two negative entries cannot sum to 1
        negative = np.array([1.25, -0.25])
    return [
        (rho0[:-1] / rho0[:-1].sum(), f"a start distribution of length {S - 1}"),
        (np.append(rho0, 0.0), f"a start distribution of length {S + 1}"),
        (negative, f"rho0 = {negative.tolist()}"),
        (rho0 * 0.5, "a start distribution summing to 0.5"),
        (rho0 * 2.0, "a start distribution summing to 2"),
        (planted(rho0, where, np.nan), "a start distribution with NaN entries"),
    ]


@theorem(
    id="visitation-inputs-refused",
    title="The visitation, the exact policy gradient and TRPO's surrogate refuse gamma = 1, "
    "bad start distributions and logits",
    statement=r"""
The discounted visitation $d^\pi = (1 - \gamma) \rho_0^\top (I - \gamma P_\pi)^{-1}$ needs
$\gamma < 1$ and a start distribution $\rho_0 \in \Delta(S)$; the exact gradient of
$J(\theta) = \rho_0^\top V^{\pi_\theta}$ besides logits $\theta \in \mathbb{R}^{S \times A}$.
Given an MDP with $\gamma = 1$, `discounted_visitation`, `exact_policy_gradient` and
`surrogate_advantage` raise `ValueError` naming `gamma`; given $\rho_0$ of length
$S \pm 1$, with negative entries (summing to 1 nonetheless), summing to $0.5$ or $2$,
or with NaN entries, naming `rho0`; `exact_policy_gradient` given logits of shape
$(S \pm 1, A)$ or $(S, A \pm 1)$ names `theta`.
""",
    source=SOURCE + " (the policy gradient theorem, TRPO); Kakade and Langford (2002)",
    uses=("discounted_visitation", "exact_policy_gradient", "surrogate_advantage"),
    strategy=_tabular_inputs(),
    chapter="contracts",
)
def check_visitation_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    mdp, pi, theta, rho0 = ex["mdp"], ex["pi"], ex["theta"], ex["rho0"]
    S, A = mdp.n_states, mdp.n_actions
    undiscounted = TabularMDP(mdp.P, mdp.R, 1.0)
    calls: list[tuple[str, Callable[[Any, Any], tuple[Any, ...]]]] = [
        ("discounted_visitation", lambda m, rho: (m, pi, rho)),
        ("exact_policy_gradient", lambda m, rho: (m, theta, rho)),
        ("surrogate_advantage", lambda m, rho: (m, pi, pi, rho)),
    ]
    for name, args in calls:
        refuses(
            impl, name, *args(undiscounted, rho0), what="gamma = 1", naming=("gamma",)
        )
        for rho, what in _bad_starts(rho0, ex["where"]):
            refuses(impl, name, *args(mdp, rho), what=what, naming=("rho0",))
    for shape in ((S + 1, A), (S - 1, A), (S, A + 1), (S, A - 1)):
        refuses(
            impl, "exact_policy_gradient", mdp, np.zeros(shape), rho0,
            what=f"logits of shape {shape} for (S, A) = {(S, A)}", naming=("theta",),
        )  # fmt: skip


# ---------------------------------------------------------------------------- CG
@st.composite
def _cg_inputs(draw: Any) -> dict[str, Any]:
    n = draw(st.integers(1, 5))
    M = draw(float_arrays((n, n), 5.0))
    return {
        "F": M @ M.T + np.eye(n),
        "g": draw(float_arrays((n,), 5.0)),
        "magnitude": draw(hnp.arrays(np.float64, (n,), elements=st.floats(0.1, 5.0))),
        "bad_value": draw(st.sampled_from(NON_FINITE)),
    }


@theorem(
    id="conjugate-gradient-inputs-refused",
    title="TRPO's conjugate gradient step refuses an empty gradient, a bad KL radius and an "
    "indefinite F",
    statement=r"""
`conjugate_gradient_step` solves $F x = g$, for $F$ symmetric positive definite (given
by its products `fisher_vector_product`) and a non-empty finite vector $g$, and scales
$x$ to the KL radius $\delta$, a positive finite number. Given $g$ empty, of two
dimensions or with non-finite entries it raises `ValueError` naming `g`; given
$\delta \in \{0, -0.5, -1.5, \infty, \text{NaN}\}$ or a bool, naming `max_kl`; given a
negative definite $F$ and $g$ of positive (or of negative) entries, for which
$g^\top F^{-1} g < 0$, naming $F$ (as `fisher_vector_product` or `F`). The edge $g = 0$
is valid: its step is 0.
""",
    source=SOURCE + " (TRPO's step); Schulman et al. (2015), Appendix C",
    uses=("conjugate_gradient_step",),
    strategy=_cg_inputs(),
    chapter="contracts",
)
def check_conjugate_gradient_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    F, g = ex["F"], ex["g"]
    n = g.size

    def fvp(v: np.ndarray) -> np.ndarray:
        return F @ v

    cg = "conjugate_gradient_step"
    bad = g.copy()
    bad[n - 1] = ex["bad_value"]
    for vec, what in [
        (np.zeros(0), "an empty g"),
        (g[None, :], f"g of shape (1, {n})"),
        (bad, f"g with g[{n - 1}] = {ex['bad_value']}"),
    ]:
        refuses(impl, cg, fvp, vec, 0.01, what=what, naming=("g",))
    for delta in (0.0, -0.5, -1.5, np.inf, np.nan, True):
        refuses(impl, cg, fvp, g, delta, what=f"max_kl = {delta!r}", naming=("max_kl",))

    def negative_fvp(v: np.ndarray) -> np.ndarray:
        return -(F @ v)

    for sign in (1.0, -1.0):
        vec = sign * ex["magnitude"]
        what = f"F = -(M M^T + I), negative definite, and g = {vec.tolist()}"
        refuses(
            impl, cg, negative_fvp, vec, 0.01, what=what,
            naming=(("fisher_vector_product", "F"),),
        )  # fmt: skip
    accepts(impl, cg, fvp, np.zeros(n), 0.01, what="g = 0")
