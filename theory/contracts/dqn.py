"""The input contract of the array math of deep Q-learning (reference/dqn.py): targets,
losses, the linear DQN step, the dueling head, target updates, the C51 projection, the
distributional backup and the noisy layer."""

from __future__ import annotations

from typing import Any

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from .. import strategies as sts
from .._judging import call, fmt, refuses
from ..registry import TheoremViolation, theorem
from ._common import float_arrays, two_places

SOURCE = (
    "DESIGN.md, the data model: anything invalid raises ValueError naming what is wrong "
    "and where; CS229 notes, deep-dive on DQN and its variants"
)

#: Discounts in [0, 1], the ends included often.
_DISCOUNTS = st.one_of(st.sampled_from([0.0, 1.0]), st.floats(0.0, 1.0, width=32))
#: Numbers that are not valid where a positive or unit-interval number is asked for.
_NOT_NUMBERS: tuple[Any, ...] = (True, "0.5", None)


def _lengths(n: int) -> tuple[int, int]:
    """One too few and one too many."""
    return n - 1, n + 1


def _rows(x: np.ndarray, n: int) -> np.ndarray:
    """``x`` with ``n`` rows (the first rows, or the first row repeated at the end)."""
    if n <= x.shape[0]:
        return x[:n].copy()
    return np.concatenate([x, np.repeat(x[:1], n - x.shape[0], axis=0)])


def _columns(x: np.ndarray, n: int) -> np.ndarray:
    """``x`` with ``n`` columns (the first columns, or the first column repeated)."""
    return np.swapaxes(_rows(np.swapaxes(x, 0, 1), n), 0, 1)


# ------------------------------------------------------------------- DQN and Double DQN targets
@st.composite
def _target_batches(draw: Any) -> dict[str, Any]:
    B = draw(st.integers(2, 6))
    A = draw(st.integers(1, 4))
    return {
        "r": draw(float_arrays(B)),
        "discount": draw(float_arrays(B, elements=_DISCOUNTS)),
        "q": draw(float_arrays((B, A))),
        "q_online": draw(float_arrays((B, A))),
        "where": draw(two_places(B)),
        # the first and second bad discount: below 0 or above 1
        "bad": draw(
            st.tuples(st.sampled_from([-0.5, 1.5]), st.sampled_from([-0.5, 1.5]))
        ),
    }


def _refuse_batch(
    impl: Any, name: str, q_name: str, ex: dict[str, Any], *extra: np.ndarray
) -> None:
    """The refusals ``dqn_targets`` and ``double_dqn_targets`` share (through ``_batch``)."""
    r, d, q, (i, j) = ex["r"], ex["discount"], ex["q"], ex["where"]
    B, A = q.shape
    for n in _lengths(B):
        what = f"discount_t of length {n} for r_t of length {B}"
        refuses(
            impl,
            name,
            r,
            d[:n] if n < B else np.append(d, 0.5),
            q,
            *extra,
            what=what,
            naming=("discount_t",),
        )
    for bad_q, shape in [(_rows(q, n), (n, A)) for n in _lengths(B)] + [
        (np.zeros((B, 0)), (B, 0))
    ]:
        what = f"{q_name} of shape {shape} for B = {B}"
        if name == "double_dqn_targets":
            # q_t_online follows q_t_target's shape, so that only q_t_target is wrong
            refuses(impl, name, r, d, bad_q, bad_q, what=what, naming=(q_name,))
        else:
            refuses(impl, name, r, d, bad_q, *extra, what=what, naming=(q_name,))
    for bad in [(-0.5, -0.5), (1.5, 1.5), ex["bad"]]:
        d_bad = d.copy()
        d_bad[[i, j]] = bad
        what = f"discount_t with discount_t[{i}] = {bad[0]}, discount_t[{j}] = {bad[1]}"
        refuses(
            impl, name, r, d_bad, q, *extra, what=what, naming=(f"discount_t[{i}]",)
        )


@theorem(
    id="dqn-targets-inputs-refused",
    title="The DQN and Double DQN targets refuse invalid batches",
    statement=r"""
A batch of $B$ transitions gives the targets $y = r + \gamma_t \max_a Q(s', a)$
(`dqn_targets`) and $y = r + \gamma_t Q^-(s', \arg\max_a Q(s', a))$
(`double_dqn_targets`) a reward vector $r \in \mathbb{R}^B$, a discount vector
$\gamma_t \in [0, 1]^B$ and action values of shape $(B, A)$ with $A \ge 1$; the ends
$\gamma_t = 0$ and $\gamma_t = 1$ are accepted. Given a discount vector of length $B \pm 1$,
action values with $B \pm 1$ rows or no column, or (for Double DQN) online values of
another shape than the target network's, they raise `ValueError` naming the argument
(`discount_t`, `q_t`, `q_t_target`, `q_t_online`); of two discounts $\gamma_t(i)$ and
$\gamma_t(j)$ outside $[0, 1]$, $i < j$, the message names `discount_t[i]`.
""",
    source=SOURCE,
    uses=("dqn_targets", "double_dqn_targets"),
    strategy=_target_batches(),
    chapter="contracts",
)
def check_dqn_targets_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    r, d, q, qo, (i, j) = ex["r"], ex["discount"], ex["q"], ex["q_online"], ex["where"]
    B, A = q.shape
    edges = d.copy()
    edges[[i, j]] = 0.0, 1.0
    call(impl, "dqn_targets", r, edges, q)
    call(impl, "double_dqn_targets", r, edges, q, qo)
    _refuse_batch(impl, "dqn_targets", "q_t", ex)
    _refuse_batch(impl, "double_dqn_targets", "q_t_target", ex, qo)
    shapes = [(B, n) for n in _lengths(A)] + [(n, A) for n in _lengths(B)]
    for shape in shapes:
        what = f"q_t_online of shape {shape} for q_t_target of shape {(B, A)}"
        refuses(
            impl,
            "double_dqn_targets",
            r,
            d,
            q,
            np.zeros(shape),
            what=what,
            naming=("q_t_online",),
        )


# ------------------------------------------------------------------------------ the Huber loss
@st.composite
def _huber_inputs(draw: Any) -> dict[str, Any]:
    shape = draw(hnp.array_shapes(min_dims=1, max_dims=2, max_side=4))
    return {
        "delta": draw(float_arrays(shape)),
        "kappa": draw(st.floats(0.1, 5.0)),
        "bad_value": draw(st.sampled_from([np.nan, np.inf, -np.inf])),
    }


@theorem(
    id="huber-inputs-refused",
    title="The Huber loss and its derivative refuse a threshold that is not positive",
    statement=r"""
The Huber loss $L_\kappa(\delta)$ (`huber_loss`) and its derivative
$\operatorname{clip}(\delta, -\kappa, \kappa)$ (`huber_grad`) take finite errors $\delta$ and
a threshold $\kappa$ that is a finite number $> 0$; called without one, they are the
functions of $\kappa = 1$. Given
$\kappa \le 0$ ($0$ or $-0.5$), $\kappa = \pm\infty$ or NaN, a boolean or something that is
not a number, they raise `ValueError` naming `kappa`; given an error array with NaN or
infinite entries, naming `delta`.
""",
    source=SOURCE,
    uses=("huber_loss", "huber_grad"),
    strategy=_huber_inputs(),
    chapter="contracts",
)
def check_huber_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    delta, kappa = ex["delta"], ex["kappa"]
    bad_delta = delta.copy()
    bad_delta.flat[-1] = ex["bad_value"]
    # errors on both sides of kappa = 1 and of kappa = 2
    probe = np.concatenate([delta.ravel(), [-3.0, -1.5, -0.5, 0.5, 1.5, 3.0]])
    for name in ("huber_loss", "huber_grad"):
        call(impl, name, delta, kappa)
        default = np.asarray(call(impl, name, probe), dtype=float)
        one = np.asarray(call(impl, name, probe, 1.0), dtype=float)
        if default.shape != one.shape or not np.allclose(default, one, rtol=1e-12):
            raise TheoremViolation(
                f"{name}(delta) = {fmt(default)} differs from {name}(delta, 1.0) = "
                f"{fmt(one)} at delta = {fmt(probe)}: the default is not kappa = 1"
            )
        for bad in (0.0, 0, -0.5, np.inf, -np.inf, np.nan, *_NOT_NUMBERS):
            refuses(impl, name, delta, bad, what=f"kappa = {bad!r}", naming=("kappa",))
        what = f"delta with an entry {ex['bad_value']}"
        refuses(impl, name, bad_delta, kappa, what=what, naming=("delta",))


# ----------------------------------------------------------------------- the linear DQN step
@st.composite
def _linear_steps(draw: Any) -> dict[str, Any]:
    d = draw(st.integers(2, 4))
    A = draw(st.integers(2, 4))
    B = draw(st.integers(2, 5))
    w = draw(float_arrays(B, elements=st.floats(0.0, 2.0, width=32)))
    w[draw(st.integers(0, B - 1))] = 0.0
    return {
        "theta": draw(float_arrays((d, A))),
        "theta_target": draw(float_arrays((d, A))),
        "phi_tm1": draw(float_arrays((B, d))),
        "phi_t": draw(float_arrays((B, d))),
        "a_tm1": draw(hnp.arrays(np.int64, B, elements=st.integers(0, A - 1))),
        "r": draw(float_arrays(B)),
        "discount": draw(float_arrays(B, elements=_DISCOUNTS)),
        "alpha": draw(st.floats(0.01, 1.0)),
        "weights": w,
        "where": draw(two_places(B)),
    }


@theorem(
    id="linear-dqn-step-inputs-refused",
    title="The linear DQN step refuses invalid parameters, features, actions and weights",
    statement=r"""
One DQN step for a linear $Q(s, a; \theta) = \phi(s)^\top \theta_{:, a}$ takes parameters
$\theta$ and $\theta^-$ of one shape $(d, A)$, features $\phi_{t-1}$ and $\phi_t$ of shape
$(B, d)$ with $B \ge 1$, $B$ integer actions $a_{t-1} \in \{0, \dots, A - 1\}$, a finite
step size $\alpha > 0$ and $B$ importance weights $w \ge 0$ (a weight $0$ is accepted).
`linear_dqn_step` raises `ValueError` naming the argument when $\theta^-$ has another
shape (`theta_target`), a feature matrix has $d \pm 1$ columns (`phi_tm1`, `phi_t`),
$\phi_t$ has $B \pm 1$ rows (`phi_t`), the batch is empty (`phi_tm1`), the actions are
$B \pm 1$, not integers, or one of them is $-1$, $A$ or $A + 1$ (`a_tm1`), $\alpha$ is
$0$, $-0.5$, infinite, NaN or not a number (`alpha`), the weights are $B \pm 1$ or one is
negative (`weights`); of two discounts $\gamma_t(i)$ and $\gamma_t(j)$ outside $[0, 1]$,
$i < j$, it names `discount_t[i]`.
""",
    source=SOURCE,
    uses=("linear_dqn_step",),
    strategy=_linear_steps(),
    chapter="contracts",
)
def check_linear_dqn_step_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    th, tt, f0, f1 = ex["theta"], ex["theta_target"], ex["phi_tm1"], ex["phi_t"]
    a, r, disc, alpha, w = (
        ex["a_tm1"],
        ex["r"],
        ex["discount"],
        ex["alpha"],
        ex["weights"],
    )
    i, j = ex["where"]
    d, A = th.shape
    B = f0.shape[0]
    step = "linear_dqn_step"

    def refused(what: str, token: str, *args: Any, **kwargs: Any) -> None:
        args = args + (th, tt, f0, a, r, disc, f1)[len(args) :]
        kwargs.setdefault("alpha", alpha)
        refuses(impl, step, *args, what=what, naming=(token,), **kwargs)

    # the alpha is passed by name, as the signature allows
    call(impl, step, th, tt, f0, a, r, disc, f1, alpha=alpha, weights=w)
    for shape in [(d, n) for n in _lengths(A)] + [(n, A) for n in _lengths(d)]:
        refused(
            f"theta_target of shape {shape} for theta {th.shape}",
            "theta_target",
            th,
            np.zeros(shape),
        )
    for n in _lengths(d):
        refused(
            f"phi_tm1 with {n} columns for d = {d}", "phi_tm1", th, tt, _columns(f0, n)
        )
        refused(
            f"phi_t with {n} columns for d = {d}",
            "phi_t",
            th,
            tt,
            f0,
            a,
            r,
            disc,
            _columns(f1, n),
        )
    for n in _lengths(B):
        refused(
            f"phi_t with {n} rows for B = {B}",
            "phi_t",
            th,
            tt,
            f0,
            a,
            r,
            disc,
            _rows(f1, n),
        )
    empty = np.zeros(0)
    refused(
        "an empty batch",
        "phi_tm1",
        th,
        tt,
        np.zeros((0, d)),
        np.zeros(0, dtype=np.int64),
        empty,
        empty,
        np.zeros((0, d)),
    )
    for n in _lengths(B):
        refused(f"{n} actions for B = {B}", "a_tm1", th, tt, f0, _rows(a, n))
    refused("float actions", "a_tm1", th, tt, f0, a.astype(np.float64))
    for bad in (-1, A, A + 1):
        a_bad = a.copy()
        a_bad[[i, j]] = bad
        refused(f"actions {a_bad.tolist()} for A = {A}", "a_tm1", th, tt, f0, a_bad)
    for bad_alpha in (0.0, 0, -0.5, np.inf, np.nan, *_NOT_NUMBERS):
        refused(f"alpha = {bad_alpha!r}", "alpha", alpha=bad_alpha)
    for n in _lengths(B):
        refused(f"{n} weights for B = {B}", "weights", weights=_rows(w, n))
    w_bad = w.copy()
    w_bad[[i, j]] = -0.5
    refused(f"weights {w_bad.tolist()}", "weights", weights=w_bad)
    d_bad = disc.copy()
    d_bad[[i, j]] = 1.5, -0.5
    refuses(
        impl,
        step,
        th,
        tt,
        f0,
        a,
        r,
        d_bad,
        f1,
        alpha=alpha,
        what=f"discount_t with discount_t[{i}] = 1.5, discount_t[{j}] = -0.5",
        naming=(f"discount_t[{i}]",),
    )


# --------------------------------------------------------------------------- the dueling head
@st.composite
def _dueling_inputs(draw: Any) -> dict[str, Any]:
    shape = draw(hnp.array_shapes(min_dims=0, max_dims=2, max_side=3))
    A = draw(st.integers(1, 4))
    B = draw(st.integers(2, 4))
    return {
        "v": draw(float_arrays(shape)),
        "adv": draw(float_arrays((*shape, A))),
        "v_batch": draw(float_arrays(B)),
        "adv_batch": draw(float_arrays((B, A))),
    }


@theorem(
    id="dueling-q-inputs-refused",
    title="The dueling head refuses advantages of the wrong shape and unknown aggregators",
    statement=r"""
The dueling head $Q(s, a) = V(s) + A(s, a) - b(s)$ (`dueling_q`) takes a value stream $v$
of any shape (a scalar included), an advantage stream of shape `v.shape + (A,)` with
$A \ge 1$, and the aggregator `"mean"` or `"max"` for the baseline $b$. Given a scalar
advantage, advantages with no action ($A = 0$), advantages of shape $(B \pm 1, A)$ for
$v$ of shape $(B,)$ or values with NaN entries, it raises `ValueError` naming the argument
(`adv`, `v`); given another aggregator (`"sum"`, `"maximum"`, `"avg"`), naming
`aggregator`.
""",
    source=SOURCE,
    uses=("dueling_q",),
    strategy=_dueling_inputs(),
    chapter="contracts",
)
def check_dueling_q_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    v, adv, vb, ab = ex["v"], ex["adv"], ex["v_batch"], ex["adv_batch"]
    B, A = ab.shape
    for aggregator in ("mean", "max"):
        call(impl, "dueling_q", v, adv, aggregator)
        # one state: a scalar value and a vector of advantages
        call(impl, "dueling_q", vb[0], ab[0], aggregator)
        call(impl, "dueling_q", vb, ab, aggregator)
    refuses(impl, "dueling_q", vb[0], ab[0, 0], what="a scalar adv", naming=("adv",))
    refuses(
        impl,
        "dueling_q",
        vb,
        np.zeros((B, 0)),
        what="adv with no action",
        naming=("adv",),
    )
    for n in _lengths(B):
        refuses(
            impl,
            "dueling_q",
            vb,
            _rows(ab, n),
            what=f"adv of shape {(n, A)} for v of shape {(B,)}",
            naming=("adv",),
        )
    v_bad = vb.copy()
    v_bad[-1] = np.nan
    refuses(impl, "dueling_q", v_bad, ab, what="v with a NaN entry", naming=("v",))
    for aggregator in ("sum", "maximum", "avg"):
        refuses(
            impl,
            "dueling_q",
            vb,
            ab,
            aggregator,
            what=f"aggregator {aggregator!r}",
            naming=("aggregator",),
        )


# ---------------------------------------------------------------------- target-network updates
@st.composite
def _target_updates(draw: Any) -> dict[str, Any]:
    n = draw(st.integers(2, 5))
    return {
        "target": draw(float_arrays(n)),
        "online": draw(float_arrays(n)),
        "tau": draw(st.floats(0.0, 1.0)),
        "step": draw(st.integers(0, 50)),
        "period": draw(st.integers(1, 10)),
    }


@theorem(
    id="target-updates-inputs-refused",
    title="The target-network updates refuse mismatched parameters and invalid schedules",
    statement=r"""
The soft update $\theta^- \leftarrow (1 - \tau) \theta^- + \tau \theta$ (`polyak_update`)
takes $\tau \in [0, 1]$, the ends included; the hard update (`hard_update`) copies
$\theta$ when the step $t \ge 0$ is a multiple of the period $C \ge 1$ (integers both; $t = 0$
and $C = 1$ are accepted). Both take target and online parameters of one shape. Given
parameters of lengths $n$ and $n \pm 1$, they raise `ValueError` naming `target` and
`online`; given $\tau \in \{-0.5, 1.5\}$, NaN, a boolean or not a number, naming `tau`;
given $t = -1$, a boolean or a non-integer step, naming `step`; given $C \in \{0, -1\}$, a
boolean or a non-integer period, naming `period`.
""",
    source=SOURCE,
    uses=("polyak_update", "hard_update"),
    strategy=_target_updates(),
    chapter="contracts",
)
def check_target_updates_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    t, o, step, period = ex["target"], ex["online"], ex["step"], ex["period"]
    for tau in (0.0, 1.0, 0, 1, ex["tau"]):
        call(impl, "polyak_update", t, o, tau)
    call(impl, "hard_update", t, o, 0, period)
    call(impl, "hard_update", t, o, step, 1)
    for n in _lengths(t.size):
        what = f"online of length {n} for target of length {t.size}"
        refuses(
            impl,
            "polyak_update",
            t,
            _rows(o, n),
            ex["tau"],
            what=what,
            naming=("target", "online"),
        )
        refuses(
            impl,
            "hard_update",
            t,
            _rows(o, n),
            step,
            period,
            what=what,
            naming=("target", "online"),
        )
    for tau in (-0.5, 1.5, np.nan, *_NOT_NUMBERS):
        refuses(
            impl, "polyak_update", t, o, tau, what=f"tau = {tau!r}", naming=("tau",)
        )
    for bad in (-1, True, 1.5, "3"):
        refuses(
            impl,
            "hard_update",
            t,
            o,
            bad,
            period,
            what=f"step = {bad!r}",
            naming=("step",),
        )
    for bad in (0, -1, True, 2.0, "3"):
        refuses(
            impl,
            "hard_update",
            t,
            o,
            step,
            bad,
            what=f"period = {bad!r}",
            naming=("period",),
        )


# ------------------------------------------------------------------ the categorical projection
@st.composite
def _projections(draw: Any) -> dict[str, Any]:
    K = draw(st.integers(3, 7))
    B = draw(st.integers(2, 5))
    weights = draw(float_arrays((B, K), elements=st.floats(0.0, 1.0, width=32)))
    weights[
        np.arange(B), draw(hnp.arrays(np.int64, B, elements=st.integers(0, K - 1)))
    ] += 1.0
    return {
        "v_min": draw(st.floats(-10.0, 0.0, width=32)),
        # a spacing below 1, so that a shift by a fraction of it is below 1 too
        "spacing": draw(st.floats(0.125, 0.875, width=32)),
        "shift": draw(st.sampled_from([-0.3, 0.3])),
        "interior": draw(st.integers(1, K - 2)),
        "p": weights / weights.sum(axis=1, keepdims=True),
        "r": draw(float_arrays(B)),
        "discount": draw(float_arrays(B, elements=_DISCOUNTS)),
        "where": draw(two_places(B)),
        "column": draw(st.integers(0, K - 1)),
    }


@theorem(
    id="categorical-projection-inputs-refused",
    title="The C51 projection refuses invalid supports, distributions and discounts",
    statement=r"""
The projection $\Phi \mathcal{T} z$ (`categorical_projection`) takes a support of $K \ge 2$
evenly spaced increasing atoms $z_1 < \dots < z_K$, a $(B, K)$ array of distributions
$p_t \ge 0$ whose rows sum to 1, rewards $r_t \in \mathbb{R}^B$ and discounts
$\gamma_t \in [0, 1]^B$ (the ends accepted). Given a support of one atom, a decreasing or
constant support or one whose interior atom is moved by $0.3 \Delta z$, it raises
`ValueError` naming `z`; given distributions with $K \pm 1$ columns or $B \pm 1$ rows, with
a negative entry in rows that sum to 1 or rows that sum to $1.5$, naming `p_t`; given
$B \pm 1$ rewards, naming `r_t`; given $B \pm 1$ discounts or discounts $-0.5$ or $1.5$,
naming `discount_t`.
""",
    source=SOURCE,
    uses=("categorical_projection",),
    strategy=_projections(),
    chapter="contracts",
)
def check_categorical_projection_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    p, r, disc, (i, j) = ex["p"], ex["r"], ex["discount"], ex["where"]
    B, K = p.shape
    z = ex["v_min"] + ex["spacing"] * np.arange(K)
    proj = "categorical_projection"
    edges = disc.copy()
    edges[[i, j]] = 0.0, 1.0
    call(impl, proj, z, p, r, edges)

    uneven = z.copy()
    uneven[ex["interior"]] += ex["shift"] * ex["spacing"]
    for bad_z, what in [
        (z[:1], "a support of one atom"),
        (z[::-1].copy(), "a decreasing support"),
        (np.full(K, z[0]), "a constant support"),
        (uneven, f"a support whose atom {ex['interior']} is moved off the grid"),
    ]:
        refuses(impl, proj, bad_z, p, r, disc, what=what, naming=("z",))
    for n in _lengths(K):
        cols = np.full((B, n), 1.0 / n)
        refuses(
            impl,
            proj,
            z,
            cols,
            r,
            disc,
            what=f"p_t with {n} columns for K = {K}",
            naming=("p_t",),
        )
    batch = {"p_t": p, "r_t": r, "discount_t": disc}
    for n in _lengths(B):
        for name in batch:  # one of the batch's arrays with n rows, for B
            args = {**batch, name: _rows(batch[name], n)}
            refuses(
                impl,
                proj,
                z,
                *args.values(),
                what=f"{name} with {n} rows for B = {B}",
                naming=(name,),
            )
    c = ex["column"]
    negative = p.copy()
    negative[[i, j], c] -= 0.5 + negative[[i, j], c]
    negative[[i, j], (c + 1) % K] += 0.5 + p[[i, j], c]
    refuses(
        impl,
        proj,
        z,
        negative,
        r,
        disc,
        what=f"p_t with p_t[{i}, {c}] = -0.5",
        naming=("p_t",),
    )
    heavy = p.copy()
    heavy[[i, j]] *= 1.5
    refuses(
        impl,
        proj,
        z,
        heavy,
        r,
        disc,
        what=f"p_t whose rows {i} and {j} sum to 1.5",
        naming=("p_t",),
    )
    for bad in (-0.5, 1.5):
        d_bad = disc.copy()
        d_bad[[i, j]] = bad
        refuses(
            impl,
            proj,
            z,
            p,
            r,
            d_bad,
            what=f"discounts {d_bad.tolist()}",
            naming=("discount_t",),
        )


# ------------------------------------------------------------------ the distributional backup
@st.composite
def _distributional_inputs(draw: Any) -> dict[str, Any]:
    mdp = draw(sts.mdps(min_states=2, max_states=4, max_actions=2))
    S = mdp.n_states
    sizes = draw(st.lists(st.integers(1, 3), min_size=S, max_size=S))
    atoms = [draw(float_arrays(k)) for k in sizes]
    probs = []
    for k in sizes:
        w = draw(float_arrays(k, elements=st.floats(0.0, 1.0, width=32)))
        w[draw(st.integers(0, k - 1))] += 1.0
        probs.append(w / w.sum())
    return {
        "mdp": mdp,
        "policy": draw(sts.deterministic_policies(mdp)),
        "atoms": atoms,
        "probs": probs,
        "where": draw(two_places(S)),
    }


def _planted(xs: list[np.ndarray], i: int, j: int, bad: Any) -> list[np.ndarray]:
    """``xs`` with entries i and j replaced by ``bad(xs[i])`` and ``bad(xs[j])``."""
    out = list(xs)
    out[i], out[j] = bad(xs[i]), bad(xs[j])
    return out


@theorem(
    id="distributional-backup-inputs-refused",
    title="The distributional Bellman backup refuses invalid return distributions",
    statement=r"""
The distributional backup $\mathcal{T}^\pi Z$ (`distributional_backup`) takes a
`TabularMDP`, a policy, and for each of the $S$ states a discrete distribution: atoms
$z(s) \in \mathbb{R}^{k_s}$ and probabilities $p(s) \ge 0$ of the same length $k_s \ge 1$
summing to 1 (zero probabilities accepted). Given something other than a `TabularMDP`, it
raises `ValueError` naming `mdp`; given $S \pm 1$ supports or $S \pm 1$ distributions,
naming `atoms` or `probs`. Of two states $i < j$ whose atoms and probabilities differ in
length, it names `atoms[i]` and `probs[i]`; of two whose supports are empty, `atoms[i]`; of
two whose probabilities have a negative entry or sum to $1.5$, `probs[i]`.
""",
    source=SOURCE + "; Bellemare, Dabney and Munos (2017), equation (1)",
    uses=("distributional_backup",),
    strategy=_distributional_inputs(),
    chapter="contracts",
)
def check_distributional_backup_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    mdp, pi, atoms, probs, (i, j) = (
        ex["mdp"],
        ex["policy"],
        ex["atoms"],
        ex["probs"],
        ex["where"],
    )
    S = mdp.n_states
    backup = "distributional_backup"
    call(impl, backup, mdp, pi, atoms, probs)
    # zero probabilities are accepted
    pairs = [np.array([z[0], z[0] + 1.0]) for z in atoms]
    pair_probs = [np.array([1.0, 0.0])] * S
    call(impl, backup, mdp, pi, pairs, pair_probs)

    refuses(
        impl,
        backup,
        {"P": mdp.P, "R": mdp.R, "gamma": mdp.gamma},
        pi,
        atoms,
        probs,
        what="a dict for the mdp",
        naming=("mdp",),
    )
    for n in _lengths(S):
        refuses(
            impl,
            backup,
            mdp,
            pi,
            _listed(atoms, n),
            probs,
            what=f"{n} supports for S = {S}",
            naming=("atoms",),
        )
        refuses(
            impl,
            backup,
            mdp,
            pi,
            atoms,
            _listed(probs, n),
            what=f"{n} distributions for S = {S}",
            naming=("probs",),
        )
    longer = _planted(atoms, i, j, lambda z: np.append(z, z[-1] + 1.0))
    refuses(
        impl,
        backup,
        mdp,
        pi,
        longer,
        probs,
        what=f"atoms[{i}] and atoms[{j}] one longer than their probabilities",
        naming=(f"atoms[{i}]", f"probs[{i}]"),
    )
    wider = _planted(probs, i, j, lambda p: np.append(p, 0.0))
    refuses(
        impl,
        backup,
        mdp,
        pi,
        atoms,
        wider,
        what=f"probs[{i}] and probs[{j}] one longer than their atoms",
        naming=(f"atoms[{i}]", f"probs[{i}]"),
    )
    empty = np.zeros(0)
    refuses(
        impl,
        backup,
        mdp,
        pi,
        _planted(atoms, i, j, lambda z: empty),
        _planted(probs, i, j, lambda p: empty),
        what=f"empty distributions at states {i} and {j}",
        naming=(f"atoms[{i}]",),
    )
    negative = _planted(pair_probs, i, j, lambda p: np.array([1.5, -0.5]))
    refuses(
        impl,
        backup,
        mdp,
        pi,
        pairs,
        negative,
        what=f"probs[{i}] = probs[{j}] = [1.5, -0.5]",
        naming=(f"probs[{i}]",),
    )
    heavy = _planted(probs, i, j, lambda p: 1.5 * p)
    refuses(
        impl,
        backup,
        mdp,
        pi,
        atoms,
        heavy,
        what=f"probs[{i}] and probs[{j}] summing to 1.5",
        naming=(f"probs[{i}]",),
    )


def _listed(xs: list[np.ndarray], n: int) -> list[np.ndarray]:
    """``xs`` cut to ``n`` entries or padded with copies of its first."""
    return xs[:n] if n <= len(xs) else xs + [xs[0]] * (n - len(xs))


# ---------------------------------------------------------------------------- the noisy layer
@st.composite
def _noisy_inputs(draw: Any) -> dict[str, Any]:
    n_in = draw(st.integers(2, 4))
    n_out = draw(st.integers(2, 4))
    batch = draw(hnp.array_shapes(min_dims=0, max_dims=2, max_side=3))
    return {
        "x": draw(float_arrays((*batch, n_in))),
        "mu_w": draw(float_arrays((n_in, n_out))),
        "sigma_w": draw(float_arrays((n_in, n_out))),
        "mu_b": draw(float_arrays(n_out)),
        "sigma_b": draw(float_arrays(n_out)),
        "eps_in": draw(float_arrays(n_in)),
        "eps_out": draw(float_arrays(n_out)),
    }


_NOISY_ARGS = ("x", "mu_w", "sigma_w", "mu_b", "sigma_b", "eps_in", "eps_out")


@theorem(
    id="noisy-linear-inputs-refused",
    title="The noisy linear layer refuses inputs and parameters of the wrong shapes",
    statement=r"""
The noisy layer $y = x (\mu_w + \sigma_w \odot \varepsilon_w) + \mu_b + \sigma_b \odot
\varepsilon_b$ (`noisy_linear`) takes inputs $x$ of shape $(\dots, n_{in})$ (at least one
dimension), $\mu_w$ and $\sigma_w$ of shape $(n_{in}, n_{out})$, $\mu_b$ and $\sigma_b$ of
shape $(n_{out},)$ and noise $\varepsilon_{in} \in \mathbb{R}^{n_{in}}$,
$\varepsilon_{out} \in \mathbb{R}^{n_{out}}$. Given a scalar $x$ or one with $n_{in} \pm 1$
columns, $\sigma_w$ with $n_{in} \pm 1$ rows or $n_{out} \pm 1$ columns, or a bias or noise
vector one entry too short or too long, it raises `ValueError` naming that argument (`x`,
`sigma_w`, `mu_b`, `sigma_b`, `eps_in`, `eps_out`).
""",
    source=SOURCE + "; Fortunato et al. (2018), Noisy networks for exploration",
    uses=("noisy_linear",),
    strategy=_noisy_inputs(),
    chapter="contracts",
)
def check_noisy_linear_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    args = [ex[name] for name in _NOISY_ARGS]
    n_in, n_out = ex["mu_w"].shape
    call(impl, "noisy_linear", *args)

    def refused(name: str, bad: np.ndarray) -> None:
        k = _NOISY_ARGS.index(name)
        what = f"{name} of shape {bad.shape}"
        refuses(
            impl,
            "noisy_linear",
            *args[:k],
            bad,
            *args[k + 1 :],
            what=what,
            naming=(name,),
        )

    refused("x", np.asarray(ex["x"].flat[0]))
    x2 = ex["x"].reshape(-1, n_in)
    for n in _lengths(n_in):
        refused("x", _columns(x2, n))
        refused("sigma_w", _rows(ex["sigma_w"], n))
        refused("eps_in", _rows(ex["eps_in"], n))
    for n in _lengths(n_out):
        refused("sigma_w", _columns(ex["sigma_w"], n))
        for name in ("mu_b", "sigma_b", "eps_out"):
            refused(name, _rows(ex[name], n))
