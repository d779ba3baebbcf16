"""The input contract of continuous-state MDPs: grids, model learning, fitted value iteration."""

from __future__ import annotations

from typing import Any

import numpy as np
from hypothesis import strategies as st

from .._judging import accepts, refuses
from ..registry import theorem
from ._common import seeded_rng, two_places

NOTES = "CS229 lecture notes, Part XIII"
DESIGN = (
    "DESIGN.md, the data model: anything invalid raises ValueError naming what is wrong "
    "and where; "
)
TINY = float(np.finfo(float).tiny)


def _stay(X: np.ndarray, a: int, m: int, rng: np.random.Generator) -> np.ndarray:
    """A simulator that never moves: m copies of each state, (N, m, d)."""
    return np.repeat(X[:, None, :], m, axis=1)


def _no_reward(X: np.ndarray, a: int) -> np.ndarray:
    return np.zeros(X.shape[0])


# ---------------------------------------------------------------------------- grids
@st.composite
def _grid_inputs(draw: Any) -> dict[str, Any]:
    d = draw(st.integers(1, 3))
    rng = seeded_rng(draw)
    low = rng.uniform(-2.0, 0.0, d)
    return {
        "low": low,
        "high": low + rng.uniform(0.5, 2.0, d),
        "resolution": draw(st.integers(3, 4)),
        "states": rng.uniform(-2.5, 2.5, (draw(st.integers(1, 4)), d)),
        "dim": draw(st.integers(0, d - 1)),
        "n_actions": draw(st.integers(1, 2)),
    }


@theorem(
    id="discretization-inputs-refused",
    title="The grids of a discretization refuse empty or degenerate boxes and bad resolutions",
    statement=r"""
A grid is a box $[\mathrm{low}, \mathrm{high}] \subset \mathbb{R}^d$, $d \ge 1$, with
$\mathrm{low}_i < \mathrm{high}_i$, and $k_i \ge 2$ vertices per dimension (an integer
`resolution`) whose spacing $h_i = (\mathrm{high}_i - \mathrm{low}_i) / (k_i - 1)$ is a
finite normal float. `grid_points` raises `ValueError` naming `low` and `high` when `high`
has $d \pm 1$ entries, when both are empty, when $\mathrm{high}_i = \mathrm{low}_i$ or
$\mathrm{high}_i = \mathrm{low}_i - 0.5$ in one dimension $i$, and when $h_i$ is
subnormal ($h_i = \mathrm{tiny} / 2$, $\mathrm{tiny} = 2^{-1022}$) or infinite
($[-10^{308}, 10^{308}]$); it names `resolution` when it is a float ($k = 3.0$ or
$4.0$); $h_i = \mathrm{tiny}$ is valid. `nearest_vertex` names `states` when they have
$d \pm 1$ columns. `grid_policy` names `policy` when it is not a vector of integers (a 0-d or
$(N, 2)$ integer array, a float vector). `discretize_by_sampling` names `n_samples` for
$m = 0$ samples, and `sample_next` when the simulator returns $m \pm 1$ next states per
vertex; $m = 1$ is valid. `discretization_cost` names `resolution` for $k = 1$, `dim` for
$d = 0$ and `n_actions` for $A = 0$; $k = 2$, $d = 1$, $A = 1$ is valid.
""",
    source=DESIGN + f"{NOTES}, section 4.1 (discretization); Munos and Moore (2002)",
    uses=(
        "grid_points",
        "nearest_vertex",
        "grid_policy",
        "discretize_by_sampling",
        "discretization_cost",
    ),
    strategy=_grid_inputs(),
    chapter="contracts",
)
def check_discretization_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    lo, hi, k, s = ex["low"], ex["high"], ex["resolution"], ex["states"]
    d, i = lo.size, ex["dim"]
    box = ("low", "high")
    gp = "grid_points"

    for n in (d + 1, d - 1):
        what = f"high of length {n} for low of length {d}"
        refuses(impl, gp, lo, np.ones(n), k, what=what, naming=box)
    refuses(impl, gp, np.zeros(0), np.zeros(0), k, what="an empty box", naming=box)
    for gap in (0.0, -0.5):
        bad = hi.copy()
        bad[i] = lo[i] + gap
        what = f"high[{i}] = low[{i}] + {gap}"
        refuses(impl, gp, lo, bad, k, what=what, naming=box)

    def spaced(width: float) -> tuple[np.ndarray, np.ndarray]:
        low, high = lo.copy(), hi.copy()
        low[i], high[i] = 0.0, width
        return low, high

    what = f"a grid spacing of tiny / 2 in dimension {i}"
    refuses(impl, gp, *spaced(TINY * (k - 1) / 2), k, what=what, naming=box)
    accepts(
        impl, gp, *spaced(TINY * (k - 1)), k, what=f"a spacing of tiny in dimension {i}"
    )
    low, high = lo.copy(), hi.copy()
    low[i], high[i] = -1e308, 1e308
    what = f"an infinite spacing in dimension {i}"
    refuses(impl, gp, low, high, k, what=what, naming=box)
    refuses(
        impl, gp, lo, hi, float(k), what="a float resolution", naming=("resolution",)
    )

    nv = "nearest_vertex"
    for cols in (d + 1, d - 1):
        what = f"states with {cols} columns for d = {d}"
        bad = np.zeros((s.shape[0], cols))
        refuses(impl, nv, bad, lo, hi, k, what=what, naming=("states",))

    N = k**d
    policy = np.arange(N, dtype=np.int64) % 2
    for bad, what in (
        (np.array(0), "a 0-d policy"),
        (np.zeros((N, 2), dtype=np.int64), f"a policy of shape {(N, 2)}"),
        (policy.astype(float), "a float policy"),
    ):
        refuses(impl, "grid_policy", bad, s, lo, hi, k, what=what, naming=("policy",))
    accepts(impl, "grid_policy", policy, s, lo, hi, k, what="an integer policy")

    A = ex["n_actions"]
    dbs = "discretize_by_sampling"
    rng = np.random.default_rng(0)
    what = "n_samples = 0"
    refuses(
        impl, dbs, _stay, _no_reward, lo, hi, k, A, 0.5, 0, rng, what=what,
        naming=("n_samples",),
    )  # fmt: skip
    for extra in (1, -1):

        def wrong(X: np.ndarray, a: int, m: int, r: Any, e: int = extra) -> np.ndarray:
            return _stay(X, a, m + e, r)

        what = f"a simulator returning {2 + extra} next states for n_samples = 2"
        refuses(
            impl, dbs, wrong, _no_reward, lo, hi, k, A, 0.5, 2, rng, what=what,
            naming=("sample_next",),
        )  # fmt: skip
    accepts(
        impl, dbs, _stay, _no_reward, lo, hi, k, A, 0.5, 1, rng, what="n_samples = 1"
    )

    cost = "discretization_cost"
    for args, name in (
        ((1, 1, 1), "resolution"),
        ((2, 0, 1), "dim"),
        ((2, 1, 0), "n_actions"),
    ):
        what = "resolution, dim, n_actions = {}, {}, {}".format(*args)
        refuses(impl, cost, *args, what=what, naming=(name,))
    accepts(impl, cost, 2, 1, 1, what="resolution 2, dim 1, one action")


# ---------------------------------------------------------------------------- model learning
@st.composite
def _model_inputs(draw: Any) -> dict[str, Any]:
    d = draw(st.integers(1, 3))
    m = draw(st.integers(1, 2))
    n = draw(st.integers(d + m + 2, d + m + 6))
    rng = seeded_rng(draw)
    trajectories = draw(st.integers(1, 3))
    lengths = [draw(st.integers(1, 4)) for _ in range(trajectories)]
    return {
        "s_t": rng.normal(size=(n, d)),
        "a_t": rng.normal(size=(n, m)),
        "s_tp1": rng.normal(size=(n, d)),
        "states": [rng.normal(size=(T + 1, d)) for T in lengths],
        "actions": [rng.normal(size=(T, m)) for T in lengths],
        "bad_trajectory": draw(st.integers(0, trajectories - 1)),
    }


@theorem(
    id="model-learning-inputs-refused",
    title="Model learning refuses transitions whose parts do not line up",
    statement=r"""
Transitions $(s_t, a_t, s_{t+1})$ are arrays of $n$ rows: $s_t$ and $s_{t+1}$ of shape
$(n, d)$, $a_t$ of shape $(n, m)$. `fit_linear_model` raises `ValueError` naming the
argument ($s_t$, $a_t$ or $s_{t+1}$) that has $n \pm 1$ rows, and naming $s_{t+1}$ when
it has $d \pm 1$ columns. `fit_feature_model` names $s_{t+1}$ when it has one row more or
fewer than the features $\phi(s_t, a_t)$. `noise_covariance` names `residuals` when there
are no more residuals than fitted parameters ($p = n$ or $p = n + 1$); $p = n - 1$ is
valid. `transitions_from_trajectories` names `actions` when a trajectory of $T + 1$ states
comes with $T + 1$ or $T - 1$ actions.
""",
    source=DESIGN + f"{NOTES}, section 4.2.1 (model learning)",
    uses=(
        "transitions_from_trajectories",
        "fit_linear_model",
        "fit_feature_model",
        "noise_covariance",
    ),
    strategy=_model_inputs(),
    chapter="contracts",
)
def check_model_learning_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    s, a, y = ex["s_t"], ex["a_t"], ex["s_tp1"]
    n, d = s.shape
    args = {"s_t": s, "a_t": a, "s_tp1": y}
    flm = "fit_linear_model"
    for name in ("s_t", "a_t", "s_tp1"):
        for rows in (n + 1, n - 1):
            bad = np.zeros((rows, args[name].shape[1]))
            new = {**args, name: bad}
            what = f"{name} with {rows} rows for n = {n}"
            refuses(
                impl,
                flm,
                new["s_t"],
                new["a_t"],
                new["s_tp1"],
                what=what,
                naming=(name,),
            )
    for cols in (d + 1, d - 1):
        what = f"s_tp1 with {cols} columns for d = {d}"
        refuses(impl, flm, s, a, np.zeros((n, cols)), what=what, naming=("s_tp1",))

    phi = np.hstack([s, a])
    for rows in (n + 1, n - 1):
        what = f"s_tp1 with {rows} rows for {n} rows of features"
        refuses(
            impl,
            "fit_feature_model",
            phi,
            np.zeros((rows, d)),
            what=what,
            naming=("s_tp1",),
        )

    nc = "noise_covariance"
    for p in (n, n + 1):
        what = f"{n} residuals for p = {p} parameters"
        refuses(impl, nc, y, p, what=what, naming=("residuals",))
    accepts(impl, nc, y, n - 1, what=f"{n} residuals for p = {n - 1} parameters")

    states, actions, b = ex["states"], ex["actions"], ex["bad_trajectory"]
    T = actions[b].shape[0]
    for length in (T + 1, T - 1):
        short_or_long = list(actions)
        short_or_long[b] = np.zeros((length, a.shape[1]))
        what = f"trajectory {b}: {T + 1} states and {length} actions"
        refuses(
            impl, "transitions_from_trajectories", states, short_or_long, what=what,
            naming=("actions",),
        )  # fmt: skip


# ---------------------------------------------------------------------------- LQR
@st.composite
def _lqr_inputs(draw: Any) -> dict[str, Any]:
    d = draw(st.integers(1, 3))
    m = draw(st.integers(1, 2))
    rng = seeded_rng(draw)
    # dyadic numbers, so that R - gamma B M B is exactly 0 or -1/2
    b = draw(st.sampled_from([0.5, 1.0, 2.0]))
    g = draw(st.sampled_from([0.25, 0.5]))
    r = draw(st.sampled_from([0.5, 1.0, 2.0]))
    return {
        "A": rng.uniform(-0.3, 0.3, (d, d)),
        "B": rng.uniform(-1.0, 1.0, (d, m)),
        "Q": np.eye(d),
        "R": np.eye(m),
        "theta_d": draw(st.integers(0, 3)),
        "scalar": (b, g, r),
        "states": rng.uniform(-1.0, 1.0, (draw(st.integers(3, 5)), 1)),
    }


@theorem(
    id="lqr-inputs-refused",
    title="The LQR solver, the quadratic form and fitted LQR value iteration refuse invalid input",
    statement=r"""
`discounted_lqr` raises `ValueError` naming `gamma` for $\gamma \in \{0, -0.5, 1.5\}$ and
accepts $\gamma = 1$ (on a stable system). `quadratic_form` names `theta` when, for
$d \in \{0, \dots, 3\}$ (and always for $d = 0$), it has one entry more or fewer than
$1 + d(d + 1)/2$. `lqr_fitted_value_iteration` needs $\gamma \in [0, 1)$ and names
`gamma` for $\gamma = 1$; with the value $V(s) = M s^2$ of $\theta_0 = (0, M)$ on a scalar
system ($d = m = 1$), it names $R$ when $R - \gamma B^\top M B$ is $0$ or $-1/2$, not
positive definite, so that $\max_a$ is unbounded.
""",
    source=DESIGN
    + f"{NOTES}, section 4.2.2 (fitted value iteration); Bertsekas (2017), "
    "section 3.1 (the Riccati equation)",
    uses=("discounted_lqr", "quadratic_form", "lqr_fitted_value_iteration"),
    strategy=_lqr_inputs(),
    chapter="contracts",
)
def check_lqr_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    A, B, Q, R = ex["A"], ex["B"], ex["Q"], ex["R"]
    for g in (0.0, -0.5, 1.5):
        refuses(
            impl,
            "discounted_lqr",
            A,
            B,
            Q,
            R,
            g,
            what=f"gamma = {g}",
            naming=("gamma",),
        )
    accepts(impl, "discounted_lqr", A, B, Q, R, 1.0, what="gamma = 1")

    for d in sorted({0, ex["theta_d"]}):
        size = 1 + d * (d + 1) // 2
        for n in (size + 1, size - 1):
            what = f"theta with {n} entries for d = {d}"
            refuses(
                impl, "quadratic_form", np.zeros(n), d, what=what, naming=("theta",)
            )

    b, g, r = ex["scalar"]
    S = ex["states"]
    one = (np.array([[0.5]]), np.array([[b]]), np.eye(1), np.array([[r]]))
    lfvi = "lqr_fitted_value_iteration"
    refuses(impl, lfvi, *one, 1.0, S, 1, what="gamma = 1", naming=("gamma",))
    for H in (0.0, -0.5):
        M = (r - H) / (g * b * b)
        what = f"theta0 = (0, {M}), for which R - gamma B M B = {H}"
        refuses(
            impl,
            lfvi,
            *one,
            g,
            S,
            1,
            theta0=np.array([0.0, M]),
            what=what,
            naming=("R",),
        )


# ---------------------------------------------------------------------------- fitted VI
def _affine(S: np.ndarray) -> np.ndarray:
    """phi(s) = (1, s): p = d + 1 features."""
    return np.hstack([np.ones((S.shape[0], 1)), S])


def _state_reward(S: np.ndarray) -> np.ndarray:
    return -np.sum(S**2, axis=1)


def _stay_done(
    S: np.ndarray, a: int, k: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    return np.repeat(S[:, None, :] * 0.5, k, axis=1), np.zeros((S.shape[0], k), bool)


@st.composite
def _fitted_inputs(draw: Any) -> dict[str, Any]:
    d = draw(st.integers(1, 2))
    n = draw(st.integers(d + 2, 6))
    A = draw(st.integers(1, 3))
    k = draw(st.integers(1, 2))
    p = draw(st.integers(1, 3))
    rng = seeded_rng(draw)
    return {
        "states": rng.uniform(-1.0, 1.0, (n, d)),
        "r_s": rng.uniform(-1.0, 1.0, n),
        "v_next": rng.uniform(-1.0, 1.0, (n, A, k)),
        "phi_sa": rng.uniform(-1.0, 1.0, (n, p)),
        "phi_next": rng.uniform(-1.0, 1.0, (n, A, p)),
        "discount_t": rng.uniform(0.0, 0.9, n),
        "where": draw(two_places(n)),
    }


@theorem(
    id="fitted-vi-inputs-refused",
    title="Fitted value and Q iteration refuse discounts, counts and shapes that do not fit",
    statement=r"""
Fitted value iteration on $n$ sampled states needs $\gamma \in [0, 1)$, $A \ge 1$ actions,
$k \ge 1$ next states per action, $K \ge 0$ iterations. `fitted_vi_targets` raises
`ValueError` naming `gamma` for $\gamma \in \{-0.5, 1, 1.5\}$ (and accepts $\gamma = 0$),
and naming `r_s` when it has $n \pm 1$ rows or, as an $(n, A')$ array, $A' = A + 1$
columns. `fit_values` names $y$ when it has $n \pm 1$ entries. `fitted_value_iteration`
names `n_actions` for $A = 0$, $k$ for $k = 0$ and `n_iterations` for $K = -1$, and
`sample_next` when the model returns $k \pm 1$ next states; $A = k = K = 1$ is valid with
$n \ne p$ features. `fitted_q_iteration` names `r_t`, `discount_t` or `phi_next` when it
has $n \pm 1$ rows, `phi_next` when it has $p \pm 1$ features, and `discount_t` when two
discounts are $-0.5$, $1$ or $1.5$ (each must be in $[0, 1)$); discounts $0$ are valid.
""",
    source=DESIGN
    + f"{NOTES}, section 4.2.2 (fitted value iteration); Ernst, Geurts and "
    "Wehenkel (2005)",
    uses=(
        "fitted_vi_targets",
        "fit_values",
        "fitted_value_iteration",
        "fitted_q_iteration",
    ),
    strategy=_fitted_inputs(),
    chapter="contracts",
)
def check_fitted_vi_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    S, r, v = ex["states"], ex["r_s"], ex["v_next"]
    n, A, k = v.shape
    targets = "fitted_vi_targets"
    for g in (-0.5, 1.0, 1.5):
        refuses(impl, targets, r, v, g, what=f"gamma = {g}", naming=("gamma",))
    accepts(impl, targets, r, v, 0.0, what="gamma = 0")
    for bad, what in (
        (np.zeros(n + 1), f"r_s of length {n + 1} for n = {n}"),
        (np.zeros(n - 1), f"r_s of length {n - 1} for n = {n}"),
        (np.zeros((n, A + 1)), f"r_s of shape {(n, A + 1)} for A = {A}"),
    ):
        refuses(impl, targets, bad, v, 0.5, what=what, naming=("r_s",))

    X = _affine(S)
    for m in (n + 1, n - 1):
        refuses(
            impl, "fit_values", X, np.zeros(m), what=f"y of length {m}", naming=("y",)
        )

    fvi = "fitted_value_iteration"
    rng = np.random.default_rng(0)
    base = (S, 1, _stay_done, _state_reward, _affine, 0.5, 1, rng)
    for index, bad_value, name in ((1, 0, "n_actions"), (6, -1, "n_iterations")):
        call = list(base)
        call[index] = bad_value
        what = f"{name} = {bad_value}"
        refuses(impl, fvi, *call, what=what, naming=(name,))
    refuses(impl, fvi, *base, k=0, what="k = 0", naming=("k",))
    for extra in (1, -1):

        def wrong(
            states: np.ndarray, a: int, kk: int, g: Any, e: int = extra
        ) -> tuple[np.ndarray, np.ndarray]:
            return _stay_done(states, a, kk + e, g)

        call = list(base)
        call[2] = wrong
        what = f"a model returning {2 + extra} next states for k = 2"
        refuses(impl, fvi, *call, k=2, what=what, naming=("sample_next",))
    accepts(impl, fvi, *base, what=f"one action, k = 1, one iteration, n = {n} states")

    fqi = "fitted_q_iteration"
    phi, F, disc = ex["phi_sa"], ex["phi_next"], ex["discount_t"]
    rt = r
    p = phi.shape[1]
    args = {"r_t": rt, "discount_t": disc, "phi_next": F}

    def q_call(**changed: Any) -> tuple[Any, ...]:
        new = {**args, **changed}
        return (phi, new["r_t"], new["phi_next"], new["discount_t"], 1)

    for m in (n + 1, n - 1):
        for name, bad in (
            ("r_t", np.zeros(m)),
            ("discount_t", np.zeros(m)),
            ("phi_next", np.zeros((m, A, p))),
        ):
            what = f"{name} with {m} rows for n = {n}"
            refuses(impl, fqi, *q_call(**{name: bad}), what=what, naming=(name,))
    for q in (p + 1, p - 1):
        what = f"phi_next with {q} features for p = {p}"
        refuses(
            impl,
            fqi,
            *q_call(phi_next=np.zeros((n, A, q))),
            what=what,
            naming=("phi_next",),
        )
    i, j = ex["where"]
    for value in (-0.5, 1.0, 1.5):
        bad = disc.copy()
        bad[[i, j]] = value
        what = f"discount_t[{i}] = discount_t[{j}] = {value}"
        refuses(impl, fqi, *q_call(discount_t=bad), what=what, naming=("discount_t",))
    accepts(impl, fqi, *q_call(discount_t=np.zeros(n)), what="discounts 0")


# ---------------------------------------------------------------------------- averagers
@st.composite
def _averager_inputs(draw: Any) -> dict[str, Any]:
    n = draw(st.integers(2, 5))
    d = draw(st.integers(1, 3))
    A = draw(st.integers(1, 2))
    k = draw(st.integers(1, 2))
    rng = seeded_rng(draw)
    W = rng.uniform(0.0, 1.0, (n, A, k, n))
    return {
        "x": rng.uniform(-1.0, 1.0, (n, d)),
        "centers": rng.uniform(-1.0, 1.0, (draw(st.integers(1, 4)), d)),
        "v": rng.uniform(-1.0, 1.0, n),
        "r_s": rng.uniform(-1.0, 1.0, n),
        "w_next": W / W.sum(axis=3, keepdims=True),
        "bandwidth": draw(st.floats(0.1, 2.0)),
    }


@theorem(
    id="averager-inputs-refused",
    title="Kernel weights and the averager backup refuse bandwidths and value vectors that do not fit",
    statement=r"""
Kernel weights $w_j(x) \propto \exp(-\lVert x - c_j \rVert^2 / (2 b^2))$ need a bandwidth
$b > 0$ and centers with as many coordinates $d$ as the points. `kernel_weights` raises
`ValueError` naming `bandwidth` for $b \in \{0, -0.5\}$ and `centers` when they have
$d \pm 1$ columns. `averager_backup`, with weights `w_next` of shape $(n, A, k, n)$ over
the $n$ values, names $v$ when it has $n \pm 1$ entries, and `gamma` for $\gamma = 1$.
""",
    source=DESIGN + f"{NOTES}, section 4.2.2; Gordon (1995), Theorem 4.1 (averagers)",
    uses=("kernel_weights", "averager_backup"),
    strategy=_averager_inputs(),
    chapter="contracts",
)
def check_averager_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    x, C, b = ex["x"], ex["centers"], ex["bandwidth"]
    d = x.shape[1]
    kw = "kernel_weights"
    for bad in (0.0, -0.5):
        refuses(impl, kw, x, C, bad, what=f"bandwidth {bad}", naming=("bandwidth",))
    for cols in (d + 1, d - 1):
        what = f"centers with {cols} columns for d = {d}"
        refuses(impl, kw, x, np.zeros((2, cols)), b, what=what, naming=("centers",))
    accepts(impl, kw, x, C, b, what=f"bandwidth {b}")

    v, r, W = ex["v"], ex["r_s"], ex["w_next"]
    n = v.size
    for m in (n + 1, n - 1):
        what = f"v of length {m} for w_next over {n} values"
        refuses(
            impl, "averager_backup", np.zeros(m), r, W, 0.5, what=what, naming=("v",)
        )
    refuses(impl, "averager_backup", v, r, W, 1.0, what="gamma = 1", naming=("gamma",))
