"""The input contract of linear value-function approximation: features, TD, MC and LSTD."""

from __future__ import annotations

from typing import Any

import numpy as np
from hypothesis import strategies as st

from .._judging import accepts, refuses
from ..registry import theorem
from ._common import seeded_rng, two_places

SB = "Sutton & Barto (2018)"
SOURCE = (
    "DESIGN.md, the data model: anything invalid raises ValueError naming what is wrong "
    "and where; "
)


# ---------------------------------------------------------------------------- TD and MC
@st.composite
def _trajectory_inputs(draw: Any) -> dict[str, Any]:
    T = draw(st.integers(2, 6))
    p = draw(st.integers(1, 3))
    rng = seeded_rng(draw)
    return {
        "phi": rng.uniform(-1.0, 1.0, (T + 1, p)),
        "r": rng.uniform(-1.0, 1.0, T),
        "discount": rng.uniform(0.0, 1.0, T),
        "alpha": rng.uniform(0.0, 0.5, T),
        "where": draw(two_places(T)),
        "extra": draw(st.sampled_from([1, -1])),
    }


def _bad_alphas(T: int, i: int, j: int, alpha: Any) -> list[tuple[Any, str]]:
    """Step sizes to refuse, with what they are: a negative one, schedules one step too long
    and too short, and a schedule with -0.5 at steps i < j."""
    return [
        (-0.5, "alpha = -0.5"),
        (np.full(T + 1, 0.1), f"an alpha schedule of length {T + 1}"),
        (np.full(T - 1, 0.1), f"an alpha schedule of length {T - 1}"),
        (
            np.where(np.isin(np.arange(T), (i, j)), -0.5, alpha),
            f"alpha[{i}] = alpha[{j}] = -0.5",
        ),
    ]


@theorem(
    id="linear-td-inputs-refused",
    title="Linear TD(0), TD(lambda) and gradient Monte Carlo refuse invalid trajectories",
    statement=r"""
A trajectory is given by the features $\phi$, of shape $(T + 1, p)$, of $s_0, \dots, s_T$,
the rewards $r \in \mathbb{R}^T$ and the discounts $\gamma_t \in [0, 1]$ of shape $(T,)$;
a step size $\alpha \ge 0$ is a number or a schedule of shape $(T,)$; the trace decay is
$\lambda \in [0, 1]$. `semi_gradient_td0` and `td_lambda` raise `ValueError` naming
`phi` when $\phi$ has $T + 2$ or $T$ rows, naming `discount` when the discounts have
$T \pm 1$ entries or two of them are $-0.5$ or $1.5$, and naming `alpha` when
$\alpha = -0.5$, a schedule has $T \pm 1$ entries or two entries $-0.5$; `td_lambda`
names `lambda_` for $\lambda \in \{-0.5, 1.5\}$; `gradient_monte_carlo`, given features of
shape $(T, p)$, names `returns` when the returns have $T \pm 1$ entries, and `alpha` as
above. The edges are valid: $\gamma_t \in \{0, 1\}$, $\alpha = 0$ (a number or a schedule
of zeros), $\lambda \in \{0, 1\}$.
""",
    source=SOURCE + f"{SB}, sections 9.3 and 12.2 (semi-gradient TD(0), TD(lambda))",
    uses=("semi_gradient_td0", "td_lambda", "gradient_monte_carlo"),
    strategy=_trajectory_inputs(),
    chapter="contracts",
)
def check_linear_td_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    phi, r, g, alpha, (i, j) = (
        ex["phi"],
        ex["r"],
        ex["discount"],
        ex["alpha"],
        ex["where"],
    )
    T, p = r.size, phi.shape[1]
    e = ex["extra"]
    td0, lam = "semi_gradient_td0", "td_lambda"

    for fn, extra_args in ((td0, ()), (lam, (0.5,))):
        for rows in (T + 2, T):
            what = f"phi with {rows} rows for T = {T}"
            bad = np.zeros((rows, p))
            refuses(impl, fn, bad, r, g, 0.1, *extra_args, what=what, naming=("phi",))
        for n in (T + 1, T - 1):
            what = f"discount of length {n} for T = {T}"
            bad = np.full(n, 0.5)
            refuses(
                impl, fn, phi, r, bad, 0.1, *extra_args, what=what, naming=("discount",)
            )
        for value in (-0.5, 1.5):
            bad = g.copy()
            bad[[i, j]] = value
            what = f"discount[{i}] = discount[{j}] = {value}"
            refuses(
                impl, fn, phi, r, bad, 0.1, *extra_args, what=what, naming=("discount",)
            )
        edge = g.copy()
        edge[[i, j]] = (0.0, 1.0) if e > 0 else (1.0, 0.0)
        accepts(
            impl, fn, phi, r, edge, 0.1, *extra_args, what=f"discounts {edge.tolist()}"
        )
        for bad_alpha, what in _bad_alphas(T, i, j, alpha):
            refuses(
                impl,
                fn,
                phi,
                r,
                g,
                bad_alpha,
                *extra_args,
                what=what,
                naming=("alpha",),
            )
        accepts(impl, fn, phi, r, g, 0.0, *extra_args, what="alpha = 0")
        accepts(
            impl, fn, phi, r, g, np.zeros(T), *extra_args, what="a schedule of zeros"
        )

    for value in (-0.5, 1.5):
        what = f"lambda_ = {value}"
        refuses(impl, lam, phi, r, g, 0.1, value, what=what, naming=("lambda_",))
    for value in (0.0, 1.0):
        accepts(impl, lam, phi, r, g, 0.1, value, what=f"lambda_ = {value}")

    mc = "gradient_monte_carlo"
    F = phi[:T]
    for n in (T + 1, T - 1):
        what = f"returns of length {n} for {T} states"
        refuses(impl, mc, F, np.zeros(n), 0.1, what=what, naming=("returns",))
    for bad_alpha, what in _bad_alphas(T, i, j, alpha):
        refuses(impl, mc, F, r, bad_alpha, what=what, naming=("alpha",))
    accepts(impl, mc, F, r, 0.0, what="alpha = 0")


# ---------------------------------------------------------------------------- features
@st.composite
def _feature_inputs(draw: Any) -> dict[str, Any]:
    d = draw(st.integers(2, 3))
    n = draw(st.integers(1, 4))
    m = draw(st.integers(1, 3))
    rng = seeded_rng(draw)
    low = rng.uniform(-2.0, 0.0, d)
    return {
        "s": rng.uniform(-1.0, 1.0, (n, d)),
        "centers": rng.uniform(-1.0, 1.0, (m, d)),
        "low": low,
        "high": low + rng.uniform(0.5, 2.0, d),
        "where": draw(two_places(d)),
        "tiles": draw(st.integers(1, 3)),
        "n_tilings": draw(st.integers(1, 3)),
    }


@theorem(
    id="feature-maps-inputs-refused",
    title="Polynomial, radial basis and tile-coding features refuse invalid arguments",
    statement=r"""
States are an array $s$ of shape $(n, d)$. `polynomial_features` raises `ValueError`
naming `degree` for degree $-1$ and accepts degree $0$ (the constant feature).
`rbf_features` names `centers` when the centers have $d + 1$ or $d - 1$ columns, and
`width` when $\sigma \le 0$ (0 or $-0.5$, a number or one entry of a vector $\sigma \in
\mathbb{R}^d$). `tile_coding` names `tiles` for $0$ tiles, `n_tilings` for $0$ tilings,
`low` or `high` when it has $d \pm 1$ entries, and both when the box
$[\mathrm{low}, \mathrm{high}]$ is empty in two dimensions ($\mathrm{high}_i =
\mathrm{low}_i$ there, or $\mathrm{high}_i = \mathrm{low}_i - 0.5$); one tile and one tiling are valid.
""",
    source=SOURCE + f"{SB}, section 9.5 (features for linear methods)",
    uses=("polynomial_features", "rbf_features", "tile_coding"),
    strategy=_feature_inputs(),
    chapter="contracts",
)
def check_feature_maps_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    s, C, lo, hi, (i, j) = ex["s"], ex["centers"], ex["low"], ex["high"], ex["where"]
    d = s.shape[1]

    poly = "polynomial_features"
    refuses(impl, poly, s, -1, what="degree -1", naming=("degree",))
    accepts(impl, poly, s, 0, what="degree 0")

    rbf = "rbf_features"
    for cols in (d + 1, d - 1):
        what = f"centers with {cols} columns for d = {d}"
        refuses(impl, rbf, s, np.zeros((2, cols)), 1.0, what=what, naming=("centers",))
    for w in (0.0, -0.5):
        refuses(impl, rbf, s, C, w, what=f"width {w}", naming=("width",))
        widths = np.ones(d)
        widths[i] = w
        what = f"widths {widths.tolist()}"
        refuses(impl, rbf, s, C, widths, what=what, naming=("width",))
    accepts(impl, rbf, s, C, np.full(d, 0.5), what="positive widths")

    tc, k, m = "tile_coding", ex["tiles"], ex["n_tilings"]
    refuses(impl, tc, s, lo, hi, 0, m, what="0 tiles", naming=("tiles",))
    refuses(impl, tc, s, lo, hi, k, 0, what="0 tilings", naming=("n_tilings",))
    for n in (d + 1, d - 1):
        what = f"low of length {n} for d = {d}"
        refuses(impl, tc, s, np.zeros(n) - 3.0, hi, k, m, what=what, naming=("low",))
        what = f"high of length {n} for d = {d}"
        refuses(impl, tc, s, lo, np.zeros(n) + 3.0, k, m, what=what, naming=("high",))
    for gap in (0.0, -0.5):
        bad = hi.copy()
        bad[[i, j]] = lo[[i, j]] + gap
        what = f"high = {bad.tolist()} for low = {lo.tolist()}"
        refuses(impl, tc, s, lo, bad, k, m, what=what, naming=("low", "high"))
    accepts(impl, tc, s, lo, hi, 1, 1, what="one tile and one tiling")


# ---------------------------------------------------------------------------- LSTD
@st.composite
def _batch_inputs(draw: Any) -> dict[str, Any]:
    n = draw(st.integers(2, 6))
    p = draw(st.integers(1, 3))
    rng = seeded_rng(draw)
    return {
        "phi_t": rng.uniform(-1.0, 1.0, (n, p)),
        "r_t": rng.uniform(-1.0, 1.0, n),
        "discount_t": rng.uniform(0.0, 0.9, n),
        "phi_tp1": rng.uniform(-1.0, 1.0, (n, p)),
        "theta": rng.uniform(-1.0, 1.0, p),
        "weights": rng.uniform(0.1, 1.0, n),
        "where": draw(two_places(n)),
    }


@theorem(
    id="lstd-inputs-refused",
    title="LSTD and the expected TD(0) step refuse batches whose parts disagree",
    statement=r"""
A batch of $n$ transitions is given by the features $\phi_t$ and $\phi_{t+1}$, both of
shape $(n, p)$, the rewards $r_t$ and the weights $w_t \ge 0$ of shape $(n,)$ (and the
discounts). `lstd` and `batch_td0_update` raise `ValueError` naming `phi_tp1` when it has
$n \pm 1$ rows or $p + 1$ columns, `r_t` when it has $n \pm 1$ entries, and `weights`
when they have $n \pm 1$ entries or two of them are $-0.5$. Zero weights are valid, and so
is an empty batch ($n = 0$, no weights given), on which `batch_td0_update` returns
$\theta$.
""",
    source=SOURCE + f"{SB}, sections 9.4 and 9.8 (the TD fixed point, LSTD)",
    uses=("lstd", "batch_td0_update"),
    strategy=_batch_inputs(),
    chapter="contracts",
)
def check_lstd_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    X, r, g, X1, th, w = (
        ex[k] for k in ("phi_t", "r_t", "discount_t", "phi_tp1", "theta", "weights")
    )
    i, j = ex["where"]
    n, p = X.shape

    def both(what: str, naming: tuple[str, ...], **changed: Any) -> None:
        args = {"phi_t": X, "r_t": r, "discount_t": g, "phi_tp1": X1, "weights": w}
        args.update(changed)
        a = [args[k] for k in ("phi_t", "r_t", "discount_t", "phi_tp1")]
        refuses(impl, "lstd", *a, args["weights"], what=what, naming=naming)
        refuses(
            impl, "batch_td0_update", th, *a, 0.1, args["weights"], what=what,
            naming=naming,
        )  # fmt: skip

    for shape in ((n + 1, p), (n - 1, p), (n, p + 1)):
        both(f"phi_tp1 of shape {shape}", ("phi_tp1",), phi_tp1=np.zeros(shape))
    for k in (n + 1, n - 1):
        both(f"r_t of length {k} for n = {n}", ("r_t",), r_t=np.zeros(k))
        both(f"weights of length {k} for n = {n}", ("weights",), weights=np.ones(k))
    bad = w.copy()
    bad[[i, j]] = -0.5
    both(f"weights[{i}] = weights[{j}] = -0.5", ("weights",), weights=bad)

    edge = w.copy()
    edge[[i, j]] = 0.0
    accepts(impl, "batch_td0_update", th, X, r, g, X1, 0.1, edge, what="zero weights")
    empty = np.zeros((0, p))
    accepts(
        impl, "batch_td0_update", th, empty, np.zeros(0), 0.9, empty, 0.1,
        what="an empty batch",
    )  # fmt: skip


# ---------------------------------------------------------------------------- stationary
@st.composite
def _chain_inputs(draw: Any) -> dict[str, Any]:
    S = draw(st.integers(2, 5))
    rng = seeded_rng(draw)
    P = rng.uniform(0.1, 1.0, (S, S))
    return {
        "P": P / P.sum(axis=1, keepdims=True),
        "where": draw(two_places(S)),
        "excess": draw(st.sampled_from([0.5, -0.5])),
    }


def _rows(rng_rows: int, cols: int) -> np.ndarray:
    return np.full((rng_rows, cols), 1.0 / cols)


@theorem(
    id="stationary-distribution-inputs-refused",
    title="The stationary distribution refuses matrices that are not transition matrices",
    statement=r"""
A Markov chain on $S$ states is a matrix $P$ of shape $(S, S)$ with $P(s, s') \ge 0$ and
$\sum_{s'} P(s, s') = 1$. `stationary_distribution` raises `ValueError` naming `P` when
$P$ has shape $(S, S + 1)$ or $(S, S - 1)$ (rows of probabilities all the same), when two
rows sum to $1 \pm 0.5$, and when two rows sum to 1 but hold an entry $-0.5$.
""",
    source=SOURCE
    + "Tsitsiklis and Van Roy (1997), section 2 (the steady-state distribution)",
    uses=("stationary_distribution",),
    strategy=_chain_inputs(),
    chapter="contracts",
)
def check_stationary_distribution_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    P, (i, j) = ex["P"], ex["where"]
    S = P.shape[0]
    sd = "stationary_distribution"
    for cols in (S + 1, S - 1):
        what = f"P of shape {(S, cols)}"
        refuses(impl, sd, _rows(S, cols), what=what, naming=("P",))
    bad = P.copy()
    bad[[i, j]] *= 1.0 + ex["excess"]
    what = f"P with rows {i} and {j} summing to {1.0 + ex['excess']}"
    refuses(impl, sd, bad, what=what, naming=("P",))
    bad = P.copy()
    bad[[i, j], 0] -= 1.0
    bad[[i, j], 1] += 1.0
    what = f"P with P[{i}, 0] = {bad[i, 0]} and P[{j}, 0] = {bad[j, 0]} (rows summing to 1)"
    refuses(impl, sd, bad, what=what, naming=("P",))
