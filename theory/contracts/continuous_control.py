"""The input contract of continuous control: Gaussian policies, the LQR, soft values."""

from __future__ import annotations

from typing import Any

import numpy as np
from hypothesis import strategies as st

from reference import TabularMDP

from .. import strategies as sts
from .._judging import accepts, refuses
from ..registry import theorem
from ._common import seeded_rng

DESIGN = (
    "DESIGN.md, the data model: anything invalid raises ValueError naming what is wrong "
    "and where; "
)
NOTES = "CS229 notes, deep-dive on continuous control (DDPG, TD3, SAC)"

#: Discounts outside (0, 1] on both sides, and two that are not numbers.
BAD_GAMMAS: tuple[Any, ...] = (0.0, -0.5, 1.5, True, "0.5")
#: Temperatures that are negative, infinite, or not numbers.
BAD_ALPHAS: tuple[Any, ...] = (-0.5, np.inf, True, "1.0")


# ---------------------------------------------------------------------------- Gaussians
@st.composite
def _gaussian_inputs(draw: Any) -> dict[str, Any]:
    k = draw(st.integers(2, 4))
    rng = seeded_rng(draw)
    return {
        "x": rng.normal(size=k),
        "mean": rng.normal(size=k),
        "log_std": rng.uniform(-1.0, 1.0, k),
        "mean_q": rng.normal(size=k),
        "log_std_q": rng.uniform(-1.0, 1.0, k),
        "scalars": tuple(float(v) for v in rng.normal(size=3)),
    }


@theorem(
    id="gaussian-policy-inputs-refused",
    title="The Gaussian and squashed Gaussian policies refuse inputs without an action axis",
    statement=r"""
The arguments of a diagonal Gaussian policy $\mathcal{N}(\mu, \operatorname{diag}
e^{2 \log \sigma})$ broadcast together to a shape whose last axis is the action axis.
`gaussian_log_prob` (of $x$) and `tanh_gaussian_log_prob` (of $u$) raise `ValueError`
naming all three arguments ($x$ or $u$, `mean`, `log_std`) when all are scalars, and
naming `mean` or `log_std` when it has $k + 1$ entries for an action of $k \ge 2$
entries;
`gaussian_entropy` names `log_std` and `tanh_log_det_jacobian` names $u$ when it is a
scalar; `gaussian_kl` names `mean_q` when it has $k + 1$ entries. One action, a vector of
shape $(k,)$ for each argument, is valid for all five, and so is a scalar $x$ with a
vector mean.
""",
    source=DESIGN
    + f"{NOTES}; Haarnoja et al. (2018), Appendix C (the squashed Gaussian)",
    uses=(
        "gaussian_log_prob",
        "gaussian_entropy",
        "gaussian_kl",
        "tanh_log_det_jacobian",
        "tanh_gaussian_log_prob",
    ),
    strategy=_gaussian_inputs(),
    chapter="contracts",
)
def check_gaussian_policy_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    x, mu, ls, mq, lq = (ex[k] for k in ("x", "mean", "log_std", "mean_q", "log_std_q"))
    a, b, c = ex["scalars"]
    k = x.size
    longer = np.zeros(k + 1)
    what = f"x = {a}, mean = {b}, log_std = {c} (no action axis)"
    names = ("x", "mean", "log_std")
    refuses(impl, "gaussian_log_prob", a, b, c, what=what, naming=names)
    what = f"u = {a}, mean = {b}, log_std = {c} (no action axis)"
    names = ("u", "mean", "log_std")
    refuses(impl, "tanh_gaussian_log_prob", a, b, c, what=what, naming=names)
    what = f"mean of shape {(k + 1,)} for actions of shape {(k,)}"
    refuses(impl, "gaussian_log_prob", x, longer, ls, what=what, naming=("mean",))
    what = f"log_std of shape {(k + 1,)} for actions of shape {(k,)}"
    refuses(
        impl, "tanh_gaussian_log_prob", x, mu, longer, what=what, naming=("log_std",)
    )
    what = f"mean_q of shape {(k + 1,)} for Gaussians of shape {(k,)}"
    refuses(impl, "gaussian_kl", mu, ls, longer, lq, what=what, naming=("mean_q",))
    refuses(impl, "gaussian_entropy", c, what=f"log_std = {c}", naming=("log_std",))
    refuses(impl, "tanh_log_det_jacobian", a, what=f"u = {a}", naming=("u",))

    one = f"one action of shape {(k,)}"
    accepts(impl, "gaussian_log_prob", x, mu, ls, what=one)
    accepts(impl, "gaussian_log_prob", a, mu, ls, what="a scalar x with a vector mean")
    accepts(impl, "tanh_gaussian_log_prob", x, mu, ls, what=one)
    accepts(impl, "gaussian_entropy", ls, what=one)
    accepts(impl, "gaussian_kl", mu, ls, mq, lq, what=one)
    accepts(impl, "tanh_log_det_jacobian", x, what=one)


# ---------------------------------------------------------------------------- LQR
@st.composite
def _lqr_inputs(draw: Any) -> dict[str, Any]:
    d = draw(st.integers(2, 3))
    m = draw(st.integers(1, 2))
    rng = seeded_rng(draw)
    # ||A + B K||_inf <= 0.6 + 0.3 < 1: the closed loop is stable for every gamma <= 1
    return {
        "A": rng.uniform(-0.2, 0.2, (d, d)),
        "B": rng.uniform(-1.0, 1.0, (d, m)),
        "Q": np.eye(d),
        "R": np.eye(m),
        "K": rng.uniform(-0.05, 0.05, (m, d)),
        "gamma": draw(st.floats(0.05, 1.0)),
        # a dyadic A, so that A + (C - A) is exactly C
        "A_dyadic": rng.integers(-2, 3, (d, d)) / 8.0,
    }


@theorem(
    id="linear-policy-inputs-refused",
    title="The value of a linear policy on the LQR refuses shapes, discounts and unstable gains",
    statement=r"""
The discounted LQR with a linear policy $a = K s$ has $A \in \mathbb{R}^{d \times d}$,
$B \in \mathbb{R}^{d \times m}$, $Q \in \mathbb{R}^{d \times d}$, $R \in \mathbb{R}^{m
\times m}$, $K \in \mathbb{R}^{m \times d}$ (with $d$ and $m$ read from $B$), a discount
$\gamma \in (0, 1]$, and the value is finite only when $\sqrt{\gamma}(A + BK)$ has spectral
radius $\rho < 1$. `linear_policy_value` raises `ValueError` naming $A$, $Q$, $R$ or $K$
when it has one column too many or too few, naming `gamma` for $\gamma \in \{0, -0.5,
1.5\}$ and for a $\gamma$ that is not a number (`True`, the string `"0.5"`), and naming
$K$ when $\rho = 1$ exactly or $\rho = 1.5$; $\gamma = 1$ is valid when $\rho < 1$.
`linear_policy_objective` names `Sigma0` when the second moment $\Sigma_0 =
\mathbb{E}[s_0 s_0^\top]$ has shape $(d \pm 1, d \pm 1)$, is not symmetric
($\Sigma_0 = 2I$ but for $(\Sigma_0)_{01} = 1$, $(\Sigma_0)_{10} = 0.6$), or is symmetric
with an eigenvalue $-0.5$; $\Sigma_0 = I$ is valid, and so is a $\Sigma_0$ symmetric up to
rounding, $(\Sigma_0)_{01} = 1/4$ and $(\Sigma_0)_{10}$ the next float above it.
""",
    source=DESIGN
    + "Silver et al. (2014), section 3.2 (the deterministic policy gradient objective); "
    "Bertsekas (2017), section 3.1",
    uses=("linear_policy_value", "linear_policy_objective"),
    strategy=_lqr_inputs(),
    chapter="contracts",
)
def check_linear_policy_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    A, B, Q, R, K, g = (ex[k] for k in ("A", "B", "Q", "R", "K", "gamma"))
    d, m = B.shape
    value = "linear_policy_value"
    args = {"A": A, "B": B, "Q": Q, "R": R, "gamma": g, "K": K}

    def value_of(**changed: Any) -> tuple[Any, ...]:
        new = {**args, **changed}
        return tuple(new[k] for k in ("A", "B", "Q", "R", "gamma", "K"))

    for name, rows in (("A", d), ("Q", d), ("R", m), ("K", m)):
        cols = args[name].shape[1]
        for shape in ((rows, cols + 1), (rows, cols - 1)):
            bad = np.zeros(shape)
            what = f"{name} of shape {shape} for d = {d}, m = {m}"
            refuses(impl, value, *value_of(**{name: bad}), what=what, naming=(name,))
    for bad_g in BAD_GAMMAS:
        what = f"gamma = {bad_g!r}"
        refuses(impl, value, *value_of(gamma=bad_g), what=what, naming=("gamma",))
    accepts(
        impl, value, *value_of(gamma=1.0), what="gamma = 1 with a stable closed loop"
    )

    # A + B K = C = diag(rho, 1/2, ...) exactly: B = I (m = d), K = C - A
    A2 = ex["A_dyadic"]
    for rho in (1.0, 1.5):
        C = np.diag([rho] + [0.5] * (d - 1))
        unstable = (A2, np.eye(d), np.eye(d), np.eye(d), 1.0, C - A2)
        what = f"a gain K for which A + B K has spectral radius {rho}"
        refuses(impl, value, *unstable, what=what, naming=("K",))

    objective = "linear_policy_objective"
    asymmetric = 2.0 * np.eye(d)
    asymmetric[0, 1], asymmetric[1, 0] = 1.0, 0.6
    indefinite = np.eye(d)
    indefinite[1, 1] = -0.5
    for S0, what in (
        (np.eye(d + 1), f"Sigma0 of shape {(d + 1, d + 1)} for d = {d}"),
        (np.eye(d - 1), f"Sigma0 of shape {(d - 1, d - 1)} for d = {d}"),
        (asymmetric, f"an asymmetric Sigma0 = {asymmetric.tolist()}"),
        (indefinite, f"a Sigma0 with an eigenvalue -0.5: {indefinite.tolist()}"),
    ):
        refuses(impl, objective, A, B, Q, R, g, K, S0, what=what, naming=("Sigma0",))
    accepts(impl, objective, A, B, Q, R, g, K, np.eye(d), what="Sigma0 = I")
    # symmetric up to rounding: one ulp apart across the diagonal
    rounded = np.eye(d)
    rounded[0, 1], rounded[1, 0] = 0.25, np.nextafter(0.25, 1.0)
    what = f"Sigma0 symmetric up to one ulp: {rounded.tolist()}"
    accepts(impl, objective, A, B, Q, R, g, K, rounded, what=what)


# ---------------------------------------------------------------------------- soft values
@st.composite
def _soft_inputs(draw: Any) -> dict[str, Any]:
    mdp = draw(sts.mdps(max_states=4))
    k = draw(st.integers(1, 4))
    rng = seeded_rng(draw)
    return {
        "mdp": mdp,
        "q": rng.uniform(-1.0, 1.0, k),
        "q_scalar": float(rng.uniform(-1.0, 1.0)),
        "alpha": draw(st.floats(0.1, 2.0)),
    }


@theorem(
    id="soft-values-inputs-refused",
    title="The soft maximum, soft policy, soft backup and soft value iteration refuse invalid input",
    statement=r"""
A Q-function has an action axis, the last, with at least one action; a temperature is a
finite number $\alpha \ge 0$; maximum-entropy values need $\gamma < 1$; a tolerance is a
number $\epsilon > 0$. `soft_value` and `soft_greedy_policy` raise `ValueError` naming $q$
when it is a scalar or has zero actions (shape $(0,)$ or $(2, 0)$), and naming `alpha` for
$\alpha \in \{-0.5, \infty\}$ and for an $\alpha$ that is not a number (`True`, the string
`"1.0"`); a vector of shape $(k,)$ is valid, with $\alpha > 0$ and with $\alpha = 0$.
`soft_bellman_backup` names `gamma` on an MDP with $\gamma = 1$, and $Q$ when it has shape
$(S, A \pm 1)$. `soft_value_iteration` names `tol` for $\epsilon \in \{0, -0.5\}$ (on an
MDP with $\gamma = 0$, where one sweep is exact), and accepts that MDP with
`max_iterations=1`.
""",
    source=DESIGN + f"{NOTES}; Haarnoja et al. (2017), Theorems 1 and 2",
    uses=(
        "soft_value",
        "soft_greedy_policy",
        "soft_bellman_backup",
        "soft_value_iteration",
    ),
    strategy=_soft_inputs(),
    chapter="contracts",
)
def check_soft_values_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    mdp, q, alpha = ex["mdp"], ex["q"], ex["alpha"]
    S, A = mdp.n_states, mdp.n_actions
    for fn in ("soft_value", "soft_greedy_policy"):
        for bad, what in (
            (ex["q_scalar"], f"q = {ex['q_scalar']} (no action axis)"),
            (np.zeros(0), "q with no actions, shape (0,)"),
            (np.zeros((2, 0)), "q with no actions, shape (2, 0)"),
        ):
            refuses(impl, fn, bad, alpha, what=what, naming=("q",))
        for bad_alpha in BAD_ALPHAS:
            what = f"alpha = {bad_alpha!r}"
            refuses(impl, fn, q, bad_alpha, what=what, naming=("alpha",))
        accepts(impl, fn, q, alpha, what=f"q of shape {q.shape}, alpha = {alpha}")
        accepts(impl, fn, q, 0.0, what=f"q of shape {q.shape}, alpha = 0")

    backup = "soft_bellman_backup"
    undiscounted = TabularMDP(mdp.P, mdp.R, 1.0)
    Q = np.zeros((S, A))
    refuses(impl, backup, undiscounted, Q, alpha, what="gamma = 1", naming=("gamma",))
    for shape in ((S, A + 1), (S, A - 1)):
        what = f"Q of shape {shape} for (S, A) = {(S, A)}"
        refuses(impl, backup, mdp, np.zeros(shape), alpha, what=what, naming=("Q",))

    svi = "soft_value_iteration"
    myopic = TabularMDP(mdp.P, mdp.R, 0.0)
    for tol in (0.0, -0.5):
        refuses(impl, svi, myopic, alpha, tol, what=f"tol = {tol}", naming=("tol",))
    accepts(
        impl, svi, myopic, alpha, max_iterations=1,
        what="max_iterations = 1 under gamma = 0",
    )  # fmt: skip
