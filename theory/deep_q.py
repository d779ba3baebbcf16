"""Theorems of deep Q-learning's array math: targets, the Huber loss, the dueling head,
target-network updates, n-step targets, prioritized replay and the C51 projection.

Every check raises TheoremViolation when its statement is false for ``impl``;
``tests/test_deep_q_checks_can_fail.py`` shows each one catching a plausible bug. The
oracles are the equations written out in a few lines of numpy in the check, or
``reference.td.n_step_return`` (itself judged by ``n-step-return-limits``), and each
tolerance is derived next to it. The checks are exact up to rounding: none is statistical.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import reference as ref

from . import oracles
from ._judging import array as _array
from ._judging import call, fmt
from ._judging import sup as _sup
from .learning import _chain, _chain_env, _chain_transitions, _field
from .oracles import transitions
from .registry import TheoremViolation, theorem
from .strategies import gammas, mdps

NOTES = "CS229 notes, deep-dive on DQN and its variants"
MNIH = "Mnih et al. (2015), Human-level control through deep reinforcement learning"
VAN_HASSELT = "van Hasselt, Guez and Silver (2016), Deep reinforcement learning with double Q-learning"
WANG = (
    "Wang et al. (2016), Dueling network architectures for deep reinforcement learning"
)
SCHAUL = "Schaul et al. (2016), Prioritized experience replay"
BELLEMARE = "Bellemare, Dabney and Munos (2017), A distributional perspective on reinforcement learning"

#: Relative tolerance of the rounding-level comparisons: each compared quantity is a sum of
#: at most a few dozen float64 terms, whose rounding error is below 1e-13 of their scale.
RTOL = 1e-9


def _close(
    got: np.ndarray, want: np.ndarray, scale: float, what: str, context: str = ""
) -> None:
    tol = RTOL * (1.0 + scale)
    err = np.abs(np.asarray(got, dtype=float) - np.asarray(want, dtype=float))
    if err.size and float(err.max()) > tol:
        raise TheoremViolation(
            f"{what} = {fmt(got)}, expected {fmt(want)}{context} (tolerance {tol:.3g})"
        )


# ---------------------------------------------------------------------------- strategies
def _values(shape: tuple[int, ...], bound: float = 1e3) -> Any:
    """Arrays of values: small integers (ties are common), or floats from tiny to large."""
    ints = hnp.arrays(np.float64, shape, elements=st.integers(-2, 2).map(float))
    floats = hnp.arrays(
        np.float64, shape, elements=st.floats(-bound, bound, allow_subnormal=False)
    )
    return st.one_of(ints, floats)


discounts = st.one_of(st.sampled_from([0.0, 1.0]), st.floats(0.0, 1.0))


@st.composite
def _q_batches(draw: Any) -> dict[str, Any]:
    B, A = draw(st.integers(1, 4)), draw(st.integers(1, 5))
    return {
        "r_t": draw(_values((B,))),
        "discount_t": draw(hnp.arrays(np.float64, (B,), elements=discounts)),
        "q_t_target": draw(_values((B, A))),
        "q_t_online": draw(_values((B, A))),
    }


@st.composite
def _deltas(draw: Any) -> dict[str, Any]:
    n = draw(st.integers(1, 6))
    delta = draw(_values((n,)))
    kappa = draw(st.one_of(st.just(1.0), st.floats(1e-3, 1e2)))
    if draw(st.booleans()):  # points right at the kinks +-kappa and at 0
        delta = np.concatenate([delta, [kappa, -kappa, 0.0]])
    return {"delta": delta, "kappa": kappa}


@st.composite
def _dueling(draw: Any) -> dict[str, Any]:
    B, A = draw(st.integers(1, 4)), draw(st.integers(1, 5))
    return {
        "v": draw(_values((B,))),
        "adv": draw(_values((B, A))),
        "c": draw(st.floats(-1e3, 1e3)),
    }


@st.composite
def _updates(draw: Any) -> dict[str, Any]:
    shape = (draw(st.integers(1, 3)), draw(st.integers(1, 3)))
    steps = draw(st.integers(1, 12))
    return {
        "target": draw(_values(shape)),
        "online": draw(_values(shape)),
        "tau": draw(st.one_of(st.sampled_from([0.0, 1.0, 0.5]), st.floats(0.0, 1.0))),
        "k": draw(st.integers(1, 8)),
        "period": draw(st.integers(1, 5)),
        "onlines": draw(_values((steps, *shape))),
    }


@st.composite
def _streams(draw: Any) -> dict[str, Any]:
    T, A = draw(st.integers(1, 10)), draw(st.integers(1, 3))
    # each transition ends its episode by termination, by truncation, or not at all
    ends = draw(hnp.arrays(np.int64, (T,), elements=st.sampled_from([0, 0, 1, 2])))
    return {
        "r_t": draw(_values((T,), bound=10.0)),
        "terminated_t": ends == 1,
        "truncated_t": ends == 2,
        "q_next_t": draw(_values((T, A), bound=10.0)),
        "gamma": draw(discounts),
        "n": draw(st.integers(1, 12)),
    }


@st.composite
def _priorities(draw: Any) -> dict[str, Any]:
    N = draw(st.integers(1, 8))
    small = st.integers(1, 4).map(float)  # ties
    wide = st.floats(1e-6, 1e6)
    p = draw(hnp.arrays(np.float64, (N,), elements=st.one_of(small, wide)))
    return {
        "priorities": p,
        "alpha": draw(st.one_of(st.sampled_from([0.0, 1.0, 0.6]), st.floats(0.0, 1.0))),
        "losses": draw(_values((N,))),
    }


@st.composite
def _distributions(draw: Any) -> dict[str, Any]:
    K, B = draw(st.integers(2, 7)), draw(st.integers(1, 4))
    v_min = draw(st.floats(-20, 0))
    v_max = v_min + draw(st.floats(0.5, 40))
    z = np.linspace(v_min, v_max, K)
    w = draw(
        hnp.arrays(
            np.float64, (B, K), elements=st.one_of(st.just(0.0), st.floats(0.0, 1.0))
        )
    )
    w[:, draw(st.integers(0, K - 1))] += 1.0  # every row keeps some mass
    d = draw(hnp.arrays(np.float64, (B,), elements=discounts))
    # a row's shifted atoms r + d z all lie inside [v_min, v_max] iff (1 - d) v_min <= r <= (1 - d) v_max;
    # half the rows are drawn there (where the mean is preserved), the others anywhere
    u = draw(hnp.arrays(np.float64, (B,), elements=st.floats(0.0, 1.0)))
    wide = draw(hnp.arrays(np.float64, (B,), elements=st.floats(-60, 60)))
    inside = draw(hnp.arrays(np.bool_, (B,)))
    r = np.where(inside, (1 - d) * (v_min + u * (v_max - v_min)), wide)
    return {"z": z, "p_t": w / w.sum(axis=1, keepdims=True), "r_t": r, "discount_t": d}


# ---------------------------------------------------------------------------- targets
@theorem(
    id="double-dqn-reduces",
    title="Double DQN's target and when it reduces to DQN's",
    statement=r"""
The Double DQN target is $y = r + \gamma_t\, Q(s', a^*; \theta^-)$ with $a^*$ a maximizer of
the *online* values $Q(s', \cdot\,; \theta)$: the online network selects and the target network
evaluates. When the online and target values are equal it is the DQN target
$y = r + \gamma_t \max_a Q(s', a; \theta^-)$.
""",
    source=f"{NOTES}; {VAN_HASSELT}, equation (4); {MNIH}, equation (2)",
    uses=("dqn_targets", "double_dqn_targets"),
    strategy=_q_batches(),
    chapter="dqn",
)
def check_double_dqn_reduces(ex: dict[str, Any], impl: Any) -> None:
    r, d, qt, qo = ex["r_t"], ex["discount_t"], ex["q_t_target"], ex["q_t_online"]
    B, A = qt.shape
    scale = _sup(r) + _sup(qt) + _sup(qo)
    y = _array(
        call(impl, "double_dqn_targets", r.copy(), d.copy(), qt.copy(), qo.copy()),
        (B,),
        "double_dqn_targets",
    )
    # tie-aware: y must be r + d q_target(a) for some maximizer a of the online values
    candidates = np.where(
        qo == qo.max(axis=1, keepdims=True), r[:, None] + d[:, None] * qt, np.inf
    )
    gap = np.min(np.abs(candidates - y[:, None]), axis=1)
    tol = RTOL * (1.0 + scale)
    if np.any(gap > tol):
        b = int(np.argmax(gap))
        raise TheoremViolation(
            f"row {b}: double_dqn_targets = {y[b]!r}, but r + gamma Q_target(s', a) for the online "
            f"maximizers a is {fmt(candidates[b][np.isfinite(candidates[b])])}"
        )
    dqn = r + d * qt.max(axis=1)
    y_same = _array(
        call(impl, "double_dqn_targets", r.copy(), d.copy(), qt.copy(), qt.copy()),
        (B,),
        "double",
    )
    _close(y_same, dqn, scale, "double_dqn_targets with online = target")
    y_dqn = _array(
        call(impl, "dqn_targets", r.copy(), d.copy(), qt.copy()), (B,), "dqn_targets"
    )
    _close(
        y_dqn,
        dqn,
        scale,
        "dqn_targets",
        f" (r + gamma max_a Q_target for q_t = {fmt(qt)})",
    )


# ---------------------------------------------------------------------------- Huber
@theorem(
    id="huber-is-clipped-error",
    title="The Huber loss's gradient is the clipped TD error",
    statement=r"""
The Huber loss $L_\kappa(\delta) = \tfrac12\delta^2$ for $|\delta| \le \kappa$ and
$\kappa(|\delta| - \tfrac12\kappa)$ otherwise is the loss with $L_\kappa(0) = 0$ whose derivative is
the clipped error: $L_\kappa'(\delta) = \operatorname{clip}(\delta, -\kappa, \kappa)$. With
$\kappa = 1$ this is DQN's error clipping; `huber_grad` returns it and central differences
of `huber_loss` agree with it.
""",
    source=f"{NOTES}; {MNIH}, Methods (error clipping); Huber (1964)",
    uses=("huber_loss", "huber_grad"),
    strategy=_deltas(),
    chapter="dqn",
)
def check_huber_is_clipped_error(ex: dict[str, Any], impl: Any) -> None:
    delta, kappa = ex["delta"], ex["kappa"]
    clipped = np.clip(delta, -kappa, kappa)
    g = _array(call(impl, "huber_grad", delta.copy(), kappa), delta.shape, "huber_grad")
    _close(
        g,
        clipped,
        0.0,
        "huber_grad",
        f" (clip(delta, -{kappa}, {kappa}) for delta = {fmt(delta)})",
    )
    zero = _array(call(impl, "huber_loss", np.zeros(1), kappa), (1,), "huber_loss(0)")
    if zero[0] != 0.0:
        raise TheoremViolation(f"huber_loss(0) = {zero[0]!r}, expected 0")
    # Central differences with step h: exact (up to rounding) on each quadratic or linear
    # piece; a step straddling a kink +-kappa errs by at most h / 4 (the curvature jumps by 1
    # over a width h). Rounding: L up to 5e5 (|delta| <= 1e3), so eps * L / h <= 1e-16 * 5e5 / h.
    h = 1e-4 * max(1.0, kappa)
    up = _array(call(impl, "huber_loss", delta + h, kappa), delta.shape, "huber_loss")
    down = _array(call(impl, "huber_loss", delta - h, kappa), delta.shape, "huber_loss")
    fd = (up - down) / (2 * h)
    tol = h / 4 + 1e-16 * (1.0 + float(np.max(delta**2))) / h + 1e-9
    bad = np.abs(fd - clipped) > tol
    if np.any(bad):
        i = int(np.flatnonzero(bad)[0])
        raise TheoremViolation(
            f"central difference of huber_loss at delta = {delta[i]!r} (kappa = {kappa}) is {fd[i]!r}, "
            f"expected the clipped error {clipped[i]!r} (tolerance {tol:.3g})"
        )


# ---------------------------------------------------------------------------- dueling
@theorem(
    id="dueling-identifiability",
    title="The dueling aggregators make the value identifiable",
    statement=r"""
With the mean aggregator $Q(s, a) = V(s) + A(s, a) - \frac{1}{|\mathcal A|}\sum_{a'} A(s, a')$,
the mean of $Q(s, \cdot)$ over the actions is $V(s)$ and adding a constant $c$ to every advantage
leaves $Q$ unchanged; with the max aggregator
$Q(s, a) = V(s) + A(s, a) - \max_{a'} A(s, a')$, $\max_a Q(s, a) = V(s)$, the greedy actions of
$Q$ are those of $A$, and $Q$ is again unchanged by $A + c$.
""",
    source=f"{NOTES}; {WANG}, equations (8) and (9)",
    uses=("dueling_q",),
    strategy=_dueling(),
    chapter="dqn",
)
def check_dueling_identifiability(ex: dict[str, Any], impl: Any) -> None:
    v, adv, c = ex["v"], ex["adv"], ex["c"]
    scale = _sup(v) + 2 * _sup(adv) + abs(c)
    for agg in ("mean", "max"):
        q = _array(
            call(impl, "dueling_q", v.copy(), adv.copy(), agg),
            adv.shape,
            f"dueling_q({agg!r})",
        )
        shifted = _array(
            call(impl, "dueling_q", v.copy(), adv + c, agg),
            adv.shape,
            f"dueling_q({agg!r})",
        )
        _close(
            shifted,
            q,
            scale,
            f"dueling_q(v, adv + {c!r}, {agg!r})",
            f", Q for adv = {fmt(adv)}",
        )
        recovered = q.mean(axis=1) if agg == "mean" else q.max(axis=1)
        _close(
            recovered,
            v,
            scale,
            f"the {agg} over actions of dueling_q(v, adv, {agg!r})",
            " (V)",
        )
        # Q - V is A less its mean (or its max): the advantages are recovered up to the constant,
        # so with max the gaps to the greedy action, hence the greedy actions, are those of A
        base = (
            adv.mean(axis=1, keepdims=True)
            if agg == "mean"
            else adv.max(axis=1, keepdims=True)
        )
        _close(
            q - recovered[:, None],
            adv - base,
            scale,
            f"Q - V ({agg})",
            f" for adv = {fmt(adv)}",
        )


# ---------------------------------------------------------------------------- target updates
@theorem(
    id="target-updates",
    title="Hard and soft target-network updates",
    statement=r"""
The soft update $\theta^- \leftarrow (1-\tau)\theta^- + \tau\theta$ is the hard copy for $\tau = 1$,
the identity for $\tau = 0$, and after $k$ updates towards a fixed $\theta$ leaves
$\theta^- - \theta$ multiplied by $(1-\tau)^k$. The hard update every $C$ steps holds at step $t$ the
online parameters of step $C\lfloor t/C \rfloor$.
""",
    source=f"{NOTES}; {MNIH}, Algorithm 1; Lillicrap et al. (2016), Algorithm 1",
    uses=("polyak_update", "hard_update"),
    strategy=_updates(),
    chapter="dqn",
)
def check_target_updates(ex: dict[str, Any], impl: Any) -> None:
    target, online, tau, k = ex["target"], ex["online"], ex["tau"], ex["k"]
    scale = _sup(target) + _sup(online)
    shape = target.shape
    for t, want in ((1.0, online), (0.0, target)):
        got = _array(
            call(impl, "polyak_update", target.copy(), online.copy(), t),
            shape,
            "polyak_update",
        )
        _close(got, want, scale, f"polyak_update with tau = {t}")
    x = target.copy()
    for _ in range(k):
        x = _array(
            call(impl, "polyak_update", x, online.copy(), tau), shape, "polyak_update"
        )
    _close(
        x - online,
        (1 - tau) ** k * (target - online),
        scale,
        f"{k} polyak updates minus theta (tau = {tau!r})",
    )
    onlines, period = ex["onlines"], ex["period"]
    x = target.copy()
    for step in range(1, len(onlines) + 1):
        x = _array(
            call(impl, "hard_update", x, onlines[step - 1].copy(), step, period),
            shape,
            "hard_update",
        )
        copied = (step // period) * period
        want = target if copied == 0 else onlines[copied - 1]
        _close(
            x,
            want,
            scale,
            f"the target after hard_update at step {step} (period {period})",
        )


# ---------------------------------------------------------------------------- n-step targets
@theorem(
    id="n-step-targets",
    title="Multi-step targets stop at episode ends",
    statement=r"""
On a replay stream spanning several episodes, the $n$-step target of step $i$,
$y_i = \sum_{k=0}^{m-1}\gamma^k r_{i+k} + \gamma^m (1 - \text{terminated}_{i+m-1}) \max_a Q(s'_{i+m-1}, a)$
with $m \le n$ steps that never cross an episode end, equals the $n$-step return $G_{i:i+n}$
of `n_step_return` on each episode (bootstrapping from the last observation at a truncation, not
at a termination); with $n = 1$ it is the DQN target, and with $n \ge T$ on a terminated episode of
$T$ steps the Monte Carlo return.
""",
    source=f"{NOTES}; Sutton & Barto (2018), equation (7.1); Hessel et al. (2018), equation (2)",
    uses=("n_step_targets",),
    strategy=_streams(),
    chapter="dqn",
)
def check_n_step_targets(ex: dict[str, Any], impl: Any) -> None:
    r, term, trunc, q, gamma, n = (
        ex[k] for k in ("r_t", "terminated_t", "truncated_t", "q_next_t", "gamma", "n")
    )
    T = r.size
    v = q.max(axis=1)
    d = gamma * (1.0 - term)
    scale = T * (_sup(r) + _sup(q))

    def targets(steps: int) -> np.ndarray:
        out = call(
            impl,
            "n_step_targets",
            r.copy(),
            term.copy(),
            trunc.copy(),
            q.copy(),
            gamma,
            steps,
        )
        return _array(out, (T,), f"n_step_targets(n={steps})")

    y = targets(n)
    ends = np.flatnonzero(term | trunc | (np.arange(T) == T - 1))
    start = 0
    for end in ends.tolist():  # episode [start, end]
        seg = slice(start, end + 1)
        want = ref.n_step_return(r[seg], d[seg], v[seg], n)
        _close(
            y[seg],
            want,
            scale,
            f"n_step_targets over steps {start}..{end}",
            " (n_step_return of the episode)",
        )
        if term[
            end
        ]:  # the Monte Carlo return, written out, for n >= the episode's length
            mc = targets(T)[seg]
            want_mc = [
                sum(gamma**k * r[i + k] for k in range(end - i + 1))
                for i in range(start, end + 1)
            ]
            _close(
                mc,
                np.array(want_mc),
                scale,
                f"n_step_targets(n={T}) on steps {start}..{end}",
                " (MC return)",
            )
        start = end + 1
    _close(targets(1), r + d * v, scale, "n_step_targets(n=1)", " (the DQN target)")


# ---------------------------------------------------------------------------- prioritized replay
@theorem(
    id="per-probabilities",
    title="Prioritized replay's sampling distribution",
    statement=r"""
$P(i) = p_i^\alpha / \sum_k p_k^\alpha$ is a probability distribution with
$P(i)/P(j) = (p_i/p_j)^\alpha$: it keeps the order of the priorities, $\alpha = 0$ is uniform
replay and $\alpha = 1$ is proportional to the priorities. It depends on the priorities only
through their ratios: scaling every $p_i$ by the same $c > 0$ leaves it unchanged, even where
$p_i^\alpha$ itself overflows or underflows.
""",
    source=f"{NOTES}; {SCHAUL}, equation (1)",
    uses=("per_probabilities",),
    strategy=_priorities(),
    chapter="dqn",
)
def check_per_probabilities(ex: dict[str, Any], impl: Any) -> None:
    p, alpha = ex["priorities"], ex["alpha"]
    N = p.size
    P = _array(
        call(impl, "per_probabilities", p.copy(), alpha), (N,), "per_probabilities"
    )
    if np.any(P <= 0) or abs(P.sum() - 1.0) > 1e-12 * N:
        raise TheoremViolation(
            f"per_probabilities = {fmt(P)} is not a distribution with positive entries"
        )
    # log P_i - log P_j = alpha (log p_i - log p_j); logs of numbers in [1e-6, 1e6], so a
    # relative rounding error of 1e-15 in each P_i gives an absolute one of about 1e-15 here.
    logs = np.log(P) - np.log(P)[0]
    _close(
        logs,
        alpha * (np.log(p) - np.log(p)[0]),
        0.0,
        "log P(i) - log P(0)",
        f" for p = {fmt(p)}",
    )
    uniform = _array(
        call(impl, "per_probabilities", p.copy(), 0.0),
        (N,),
        "per_probabilities(alpha=0)",
    )
    _close(uniform, np.full(N, 1.0 / N), 0.0, "per_probabilities with alpha = 0")
    # P depends on the priorities only through their ratios (the statement's P(i)/P(j) and
    # sum 1 determine it), so P(c p) = P(p) for every c > 0, also when c p reaches the ends of
    # float64's range (huge or tiny |delta|), where p_i^alpha itself overflows or underflows.
    # The ratios span at most 1e12 here, so c p stays within [1e-300, 1e300]; the logs of
    # such numbers are about 690 in size, so each P errs by about 690 eps more: far below 1e-9.
    for c in (1e300 / p.max(), 1e-300 / p.min()):
        scaled = _array(
            call(impl, "per_probabilities", p * c, alpha),
            (N,),
            "per_probabilities(c p)",
        )
        _close(
            scaled,
            P,
            0.0,
            f"per_probabilities(c p) with c = {c:.3g}",
            f" (P(p), for p = {fmt(p)}, alpha = {alpha!r})",
        )


@theorem(
    id="per-weights-unbiased",
    title="Importance weights with beta = 1 correct prioritized sampling",
    statement=r"""
With $w_i = (N P(i))^{-\beta} / \max_k (N P(k))^{-\beta}$ and $\beta = 1$, the weighted expectation of
any per-sample loss under prioritized sampling is its uniform expectation up to the
normalization: $\sum_i P(i)\, w_i L_i = c \cdot \frac1N \sum_i L_i$ with $c = N \min_k P(k)$;
$\max_i w_i = 1$, and $\beta = 0$ gives $w_i = 1$.
""",
    source=f"{NOTES}; {SCHAUL}, section 3.4",
    uses=("per_weights",),
    strategy=_priorities(),
    chapter="dqn",
)
def check_per_weights_unbiased(ex: dict[str, Any], impl: Any) -> None:
    p, alpha, L = ex["priorities"], ex["alpha"], ex["losses"]
    N = p.size
    # any positive distribution: the statement holds for every P
    P = p**alpha / np.sum(p**alpha)
    w = _array(call(impl, "per_weights", P.copy(), 1.0), (N,), "per_weights(beta=1)")
    if abs(w.max() - 1.0) > 1e-12:
        raise TheoremViolation(
            f"per_weights = {fmt(w)} is not normalized by its maximum"
        )
    # exact expectation under P: the sum over all N items
    weighted = float(np.sum(P * w * L))
    uniform = N * P.min() * float(np.mean(L))
    _close(
        np.array([weighted]),
        np.array([uniform]),
        _sup(L),
        "sum_i P(i) w_i L_i",
        " (c times the uniform mean)",
    )
    ones = _array(call(impl, "per_weights", P.copy(), 0.0), (N,), "per_weights(beta=0)")
    _close(ones, np.ones(N), 0.0, "per_weights with beta = 0")


# ---------------------------------------------------------------------------- C51
@theorem(
    id="categorical-projection",
    title="The categorical projection preserves mass and mean",
    statement=r"""
The C51 projection $\Phi\hat{\mathcal T}Z$ of the distribution of $r + \gamma_t Z$ onto the support
$z_1 < \dots < z_K$ is a probability distribution on the support (non-negative, total mass 1), is
the identity on distributions already on it ($r = 0$, $\gamma_t = 1$), and its mean is that of the
shifted atoms clipped to $[V_{\min}, V_{\max}]$: so it preserves the mean $r + \gamma_t \mathbb E Z$
when all shifted atoms $r + \gamma_t z_j$ lie inside $[V_{\min}, V_{\max}]$.
""",
    source=f"{NOTES}; {BELLEMARE}, Algorithm 1 and equation (7)",
    uses=("categorical_projection",),
    strategy=_distributions(),
    chapter="dqn",
)
def check_categorical_projection(ex: dict[str, Any], impl: Any) -> None:
    z, p, r, d = ex["z"], ex["p_t"], ex["r_t"], ex["discount_t"]
    B, K = p.shape
    scale = _sup(z) + _sup(r)
    m = _array(
        call(impl, "categorical_projection", z.copy(), p.copy(), r.copy(), d.copy()),
        (B, K),
        "projection",
    )
    if np.any(m < -1e-12):
        raise TheoremViolation(f"the projection has negative probabilities: {fmt(m)}")
    _close(
        m.sum(axis=1),
        np.ones(B),
        0.0,
        "the projection's total mass",
        f" for r = {fmt(r)}, gamma = {fmt(d)}",
    )
    shifted = np.clip(r[:, None] + d[:, None] * z, z[0], z[-1])
    _close(
        m @ z,
        (p * shifted).sum(axis=1),
        scale,
        "the projection's mean",
        " (the mean of the clipped atoms)",
    )
    same = _array(
        call(
            impl, "categorical_projection", z.copy(), p.copy(), np.zeros(B), np.ones(B)
        ),
        (B, K),
        "projection",
    )
    _close(
        same,
        p,
        0.0,
        "the projection with r = 0, gamma = 1",
        " (the distribution itself)",
    )


# ---------------------------------------------------------------------------- the sum tree
@st.composite
def _tree_operations(draw: Any) -> dict[str, Any]:
    capacity = draw(st.integers(1, 9))
    priority = st.one_of(st.integers(0, 4).map(float), st.floats(0.0, 1e6))
    ops = draw(
        st.lists(
            st.tuples(st.integers(0, capacity - 1), priority), min_size=1, max_size=12
        )
    )
    return {
        "capacity": capacity,
        "operations": ops,
        "batch_size": draw(st.integers(1, 8)),
        "seed": draw(st.integers(0, 2**32 - 1)),
    }


def _tree(impl: Any, capacity: int) -> Any:
    tree = call(impl, "SumTree", capacity)
    for attr in ("update", "find", "nodes", "first_leaf"):
        if not hasattr(tree, attr):
            raise TheoremViolation(f"SumTree has no {attr!r}")
    return tree


@theorem(
    id="sum-tree-invariant",
    title="The sum tree keeps every node the sum of its children",
    statement=r"""
After any sequence of inserts, updates and overwrites of priorities $p_i \ge 0$, every internal
node of the sum tree is the sum of its two children, the leaves are the latest priorities and
the root is the total priority $T = \sum_i p_i$. Its stratified sample of $B$ indices draws
the $k$-th from the stratum $[kT/B, (k+1)T/B)$: an index of positive priority whose interval
$[\sum_{j<i} p_j, \sum_{j \le i} p_j)$ meets that stratum.
""",
    source=f"{NOTES}; {SCHAUL}, appendix B.2.1",
    uses=("SumTree",),
    strategy=_tree_operations(),
    chapter="dqn",
)
def check_sum_tree_invariant(ex: dict[str, Any], impl: Any) -> None:
    capacity = ex["capacity"]
    tree = _tree(impl, capacity)
    latest = np.zeros(capacity)
    L = int(tree.first_leaf)
    if L < capacity or L & (L - 1):
        raise TheoremViolation(
            f"SumTree({capacity}).first_leaf = {L} is not a power of two >= the capacity"
        )
    for step, (i, p) in enumerate(ex["operations"]):
        tree.update(i, p)
        latest[i] = p
        nodes = np.asarray(tree.nodes, dtype=float)
        if nodes.shape != (2 * L,):
            raise TheoremViolation(
                f"SumTree.nodes has shape {nodes.shape}, expected ({2 * L},)"
            )
        if not np.array_equal(nodes[L : L + capacity], latest) or np.any(
            nodes[L + capacity :] != 0
        ):
            raise TheoremViolation(
                f"after operation {step} (p[{i}] = {p!r}) the leaves are {fmt(nodes[L:])}, "
                f"the priorities {fmt(latest)}"
            )
        k = np.arange(1, L)
        # each node is computed as the float sum of its children: equal up to one rounding
        bad = np.abs(nodes[k] - (nodes[2 * k] + nodes[2 * k + 1])) > 1e-15 * (
            1 + nodes[k]
        )
        if np.any(bad):
            j = int(k[bad][0])
            raise TheoremViolation(
                f"after operation {step} node {j} = {nodes[j]!r}, but its children sum to "
                f"{nodes[2 * j] + nodes[2 * j + 1]!r} (nodes {fmt(nodes)})"
            )
        # the root against the exact sum: log2 L roundings of relative size 1e-16 each
        if abs(tree.total - math.fsum(latest)) > 1e-14 * (1 + math.fsum(latest)):
            raise TheoremViolation(
                f"after operation {step} the root is {tree.total!r}, the total {math.fsum(latest)!r}"
            )
    if not np.array_equal(np.asarray(tree.priorities(), dtype=float), latest):
        raise TheoremViolation(
            f"SumTree.priorities() = {fmt(tree.priorities())}, but the priorities are {fmt(latest)}"
        )
    _check_stratified_sample(tree, latest, ex["batch_size"], ex["seed"])
    # and with many narrow strata (64 of them), where each draw is pinned to a small
    # interval of the cumulative priorities
    _check_stratified_sample(tree, latest, 64, ex["seed"])


def _check_stratified_sample(tree: Any, p: np.ndarray, B: int, seed: int) -> None:
    """``tree.sample(B, rng)``'s k-th index has a positive priority and an interval
    [c_i, c_i + p_i) of the cumulative priorities that meets the k-th stratum
    [k T / B, (k + 1) T / B] of the total T (so the indices never decrease)."""
    total = math.fsum(p)
    if total <= 0:
        return
    got = np.asarray(tree.sample(B, np.random.default_rng(seed)))
    if got.shape != (B,) or not np.issubdtype(got.dtype, np.integer):
        raise TheoremViolation(
            f"SumTree.sample({B}, rng) returned {got!r}, not {B} indices"
        )
    cum = np.concatenate([[0.0], np.cumsum(p)])
    slack = 1e-12 * total  # the tree's sums and the strata's bounds, each rounded
    for k, i in enumerate(got.tolist()):
        lo, hi = k * total / B, (k + 1) * total / B
        if not (
            0 <= i < p.size
            and p[i] > 0
            and cum[i] <= hi + slack
            and cum[i + 1] >= lo - slack
        ):
            raise TheoremViolation(
                f"SumTree.sample({B}, rng) drew index {i} for stratum {k} = [{lo:.6g}, {hi:.6g}] of the "
                f"priorities {fmt(p)} (cumulative {fmt(cum)}): its interval does not meet the stratum"
            )


@st.composite
def _integer_priorities(draw: Any) -> dict[str, Any]:
    capacity = draw(st.integers(1, 9))
    p = draw(st.lists(st.integers(0, 5), min_size=capacity, max_size=capacity))
    p[draw(st.integers(0, capacity - 1))] += 1  # a positive total
    # the priorities first inserted, then overwritten by p (as after a learning step)
    first = draw(
        st.lists(
            st.one_of(st.just(0.0), st.floats(0.0, 10.0)),
            min_size=capacity,
            max_size=capacity,
        )
    )
    return {"first": first, "priorities": p, "per_unit": draw(st.integers(1, 4))}


@theorem(
    id="per-sampling-distribution",
    title="Stratified inverse-CDF sampling from the sum tree",
    statement=r"""
After any priorities are overwritten by $p_i$, walking the sum tree from the root with the
masses $u_k = (k + \tfrac12)\,\sum_i p_i / M$, $k = 0, \dots, M-1$, lands on leaf $i$ exactly
$M P(i)$ times, $P(i) = p_i / \sum_k p_k$, whenever these are integers: the tree samples the
prioritized distribution, never a leaf of priority 0, and equal priorities ($\alpha = 0$) give
uniform sampling. A mass on a boundary $u = \sum_{j<i} p_j$ lands on the leaf $k$ whose interval
$[\sum_{j<k} p_j, \sum_{j\le k} p_j)$ holds it, and the total on the last leaf of positive priority.
""",
    source=f"{NOTES}; {SCHAUL}, section 3.3 and appendix B.2.1",
    uses=("SumTree",),
    strategy=_integer_priorities(),
    chapter="dqn",
)
def check_per_sampling_distribution(ex: dict[str, Any], impl: Any) -> None:
    p, per_unit = np.array(ex["priorities"], dtype=float), ex["per_unit"]
    capacity = p.size
    tree = _tree(impl, capacity)
    for i, x in enumerate(ex["first"]):
        tree.update(i, float(x))
    for i, x in enumerate(p):
        tree.update(i, float(x))
    total = int(p.sum())
    M = total * per_unit  # M P(i) = per_unit * p_i: integers
    # the midpoints of M equal strata, u_k = (k + 1/2) / per_unit: at least 1 / (2 per_unit) from every
    # integer prefix sum, so no rounding can move one across a leaf's boundary
    u = (np.arange(M) + 0.5) * (total / M)
    leaves = np.asarray(tree.find(u))
    if (
        leaves.shape != (M,)
        or not np.issubdtype(leaves.dtype, np.integer)
        or np.any((leaves < 0) | (leaves >= capacity))
    ):
        raise TheoremViolation(
            f"SumTree.find returned {fmt(leaves)}, not {M} leaf indices in 0..{capacity - 1}"
        )
    counts = np.bincount(leaves, minlength=capacity)
    if not np.array_equal(counts, per_unit * p.astype(np.int64)):
        raise TheoremViolation(
            f"with priorities {fmt(p)}, {M} stratified masses found the leaves {fmt(counts)} times, "
            f"expected M P(i) = {fmt(per_unit * p)}"
        )
    # Masses on the boundaries of the leaves' intervals, 0 and the total included (where a
    # stratified draw can land after rounding: SumTree.sample clamps to the total): a mass
    # u < total lands on the leaf whose interval [c_i, c_i + p_i) holds it, which has p_i > 0;
    # the total itself on the last leaf of positive priority. Never on a leaf of priority 0,
    # nor on a padding leaf past the capacity. The prefix sums of integer priorities are exact.
    cum = np.concatenate([[0.0], np.cumsum(p)])
    ends = np.asarray(tree.find(cum.copy()))
    if ends.shape != cum.shape or not np.issubdtype(ends.dtype, np.integer):
        raise TheoremViolation(
            f"SumTree.find returned {fmt(ends)}, not {cum.size} leaf indices"
        )
    last = int(np.flatnonzero(p)[-1])
    for u, i in zip(cum.tolist(), ends.tolist(), strict=True):
        inside = 0 <= i < capacity and (
            cum[i] <= u < cum[i + 1] if u < total else i == last
        )
        if not inside:
            raise TheoremViolation(
                f"with priorities {fmt(p)} (cumulative {fmt(cum)}), SumTree.find({u!r}) is leaf "
                f"{i}, expected "
                + (
                    "the leaf whose interval [c_i, c_i + p_i) holds the mass"
                    if u < total
                    else f"the last leaf of positive priority, {last}"
                )
            )
    uniform = _tree(impl, capacity)
    for i in range(capacity):
        uniform.update(i, 1.0)
    counts = np.bincount(
        np.asarray(uniform.find(np.arange(capacity) + 0.5)), minlength=capacity
    )
    if not np.array_equal(counts, np.ones(capacity, dtype=np.int64)):
        raise TheoremViolation(
            f"equal priorities: the leaves were found {fmt(counts)} times, expected once each"
        )


# ---------------------------------------------------------------------------- distributional
@st.composite
def _return_distributions(draw: Any) -> dict[str, Any]:
    from .strategies import mdps, stochastic_policies

    mdp = draw(mdps(max_states=4, max_actions=2, sparse=st.just(False)))
    policy = draw(stochastic_policies(mdp))

    S = mdp.n_states
    ex: dict[str, Any] = {"mdp": mdp, "policy": policy}
    for name in ("Z", "Z2"):  # a law of S rows of k atoms each
        k = draw(st.integers(1, 3))
        w = draw(hnp.arrays(np.float64, (S, k), elements=st.floats(0.05, 1.0)))
        ex[f"{name}_atoms"] = draw(_values((S, k), bound=100.0))
        ex[f"{name}_probs"] = w / w.sum(axis=1, keepdims=True)
    return ex


def _w1(u: Any, u_w: Any, v: Any, v_w: Any) -> float:
    from scipy.stats import wasserstein_distance

    return float(wasserstein_distance(u, v, u_w, v_w))


@theorem(
    id="distributional-contraction",
    title="The distributional Bellman operator is a gamma-contraction",
    statement=r"""
For a fixed policy $\pi$, the distributional Bellman operator
$(\mathcal T^\pi Z)(s) \overset{D}{=} R(s, A) + \gamma Z(S')$, $A \sim \pi(\cdot \mid s)$,
$S' \sim P_{sA}$, maps return distributions to return distributions, the mean of
$(\mathcal T^\pi Z)(s)$ is the Bellman expectation backup of the means, and in the maximal
Wasserstein-1 metric $\bar d_1(Z, Z') = \max_s W_1(Z(s), Z'(s))$ it contracts:
$\bar d_1(\mathcal T^\pi Z, \mathcal T^\pi Z') \le \gamma\, \bar d_1(Z, Z')$.
""",
    source=f"{NOTES}; {BELLEMARE}, Lemma 3",
    uses=("distributional_backup",),
    strategy=_return_distributions(),
    chapter="dqn",
)
def check_distributional_contraction(ex: dict[str, Any], impl: Any) -> None:
    mdp, policy = ex["mdp"], ex["policy"]
    S, g = mdp.n_states, mdp.gamma
    P = transitions(mdp)
    laws = []
    Z1 = (list(ex["Z_atoms"]), list(ex["Z_probs"]))
    Z2 = (list(ex["Z2_atoms"]), list(ex["Z2_probs"]))
    for z, p in (Z1, Z2):
        atoms, probs = call(
            impl,
            "distributional_backup",
            mdp,
            policy.copy(),
            [a.copy() for a in z],
            [q.copy() for q in p],
        )
        if len(atoms) != S or len(probs) != S:
            raise TheoremViolation(
                f"distributional_backup returned {len(atoms)} distributions for {S} states"
            )
        atoms = [np.asarray(a, dtype=float) for a in atoms]
        probs = [np.asarray(q, dtype=float) for q in probs]
        scale = _sup(mdp.R) + max(_sup(a) for a in z)
        for s in range(S):
            if atoms[s].shape != probs[s].shape or np.any(probs[s] < -1e-12):
                raise TheoremViolation(
                    f"(T Z)({s}) is not a distribution: atoms {fmt(atoms[s])}, probs {fmt(probs[s])}"
                )
            _close(
                np.array([probs[s].sum()]),
                np.ones(1),
                0.0,
                f"the total probability of (T Z)({s})",
            )
        means_in = np.array([a @ q for a, q in zip(z, p, strict=True)])
        # sum_a pi(a|s) (R + gamma P mean)
        want = (policy * (mdp.R + g * P @ means_in)).sum(axis=1)
        got = np.array([a @ q for a, q in zip(atoms, probs, strict=True)])
        _close(
            got,
            want,
            scale,
            "the means of T Z",
            " (the Bellman expectation backup of the means)",
        )
        laws.append((atoms, probs))
    (t1, q1), (t2, q2) = laws
    (z1, p1), (z2, p2) = Z1, Z2
    before = max(_w1(z1[s], p1[s], z2[s], p2[s]) for s in range(S))
    after = max(_w1(t1[s], q1[s], t2[s], q2[s]) for s in range(S))
    scale = _sup(mdp.R) + max(_sup(a) for a in z1 + z2)
    if after > g * before + RTOL * (1.0 + scale):
        raise TheoremViolation(
            f"max_s W1(T Z(s), T Z'(s)) = {after!r} > gamma max_s W1(Z(s), Z'(s)) = {g!r} * {before!r}"
        )


# ---------------------------------------------------------------------------- noisy networks
@st.composite
def _noisy_layers(draw: Any) -> dict[str, Any]:
    n_in, n_out = draw(st.integers(1, 4)), draw(st.integers(1, 3))
    batch = draw(st.sampled_from([(), (1,), (3,)]))
    normal = st.floats(-3.0, 3.0, allow_subnormal=False)
    return {
        "x": draw(_values((*batch, n_in), bound=10.0)),
        "mu_w": draw(_values((n_in, n_out), bound=10.0)),
        "sigma_w": draw(
            hnp.arrays(np.float64, (n_in, n_out), elements=st.floats(0.0, 2.0))
        ),
        "mu_b": draw(_values((n_out,), bound=10.0)),
        "sigma_b": draw(hnp.arrays(np.float64, (n_out,), elements=st.floats(0.0, 2.0))),
        "eps_in": draw(hnp.arrays(np.float64, (n_in,), elements=normal)),
        "eps_out": draw(hnp.arrays(np.float64, (n_out,), elements=normal)),
    }


@theorem(
    id="noisy-linear-mean",
    title="A noisy layer's noise averages out, and its sigma moves it",
    statement=r"""
A noisy linear layer $y = x(\mu_w + \sigma_w \odot \varepsilon_w) + \mu_b + \sigma_b \odot
\varepsilon_b$ with factorized noise $\varepsilon_w = f(\varepsilon_{\text{in}})
f(\varepsilon_{\text{out}})^\top$, $\varepsilon_b = f(\varepsilon_{\text{out}})$,
$f(e) = \operatorname{sign}(e)\sqrt{|e|}$, is the mean layer $x\mu_w + \mu_b$ on average:
$f$ is odd, so $y(\varepsilon_{\text{in}}, \varepsilon_{\text{out}}) + y(\varepsilon_{\text{in}},
-\varepsilon_{\text{out}}) = 2(x\mu_w + \mu_b)$ exactly, and with $\sigma = 0$ the layer is the
mean layer. It is linear in $\sigma_w$: $\partial y_j / \partial \sigma_{w,ij} =
x_i f(\varepsilon_{\text{in},i}) f(\varepsilon_{\text{out},j})$, so a learnable $\sigma$ gets
a gradient wherever the input and the noise are nonzero; likewise
$\partial y_j / \partial \sigma_{b,j} = f(\varepsilon_{\text{out},j})$.
""",
    source=f"{NOTES}; Fortunato et al. (2018), Noisy networks for exploration, equations (9)-(11)",
    uses=("noisy_linear",),
    strategy=_noisy_layers(),
    chapter="dqn",
)
def check_noisy_linear_mean(ex: dict[str, Any], impl: Any) -> None:
    x, w, sw, b, sb = ex["x"], ex["mu_w"], ex["sigma_w"], ex["mu_b"], ex["sigma_b"]
    e_in, e_out = ex["eps_in"], ex["eps_out"]
    shape = (*x.shape[:-1], w.shape[1])
    scale = (
        (1.0 + _sup(x)) * (_sup(w) + _sup(sw) * 3.0) * x.shape[-1]
        + _sup(b)
        + 3 * _sup(sb)
    )

    def layer(
        sigma_w: np.ndarray, sigma_b: np.ndarray, eps_out: np.ndarray
    ) -> np.ndarray:
        args = (
            x.copy(),
            w.copy(),
            sigma_w.copy(),
            b.copy(),
            sigma_b.copy(),
            e_in.copy(),
        )
        return _array(
            call(impl, "noisy_linear", *args, eps_out.copy()), shape, "noisy_linear"
        )

    mean = x @ w + b
    y, y_anti = layer(sw, sb, e_out), layer(sw, sb, -e_out)
    _close(
        y + y_anti,
        2 * mean,
        scale,
        "y(eps_in, eps_out) + y(eps_in, -eps_out)",
        " (2 (x mu_w + mu_b))",
    )
    _close(
        layer(0 * sw, 0 * sb, e_out),
        mean,
        scale,
        "the layer with sigma = 0",
        " (x mu_w + mu_b)",
    )
    f_in = np.sign(e_in) * np.sqrt(np.abs(e_in))
    f_out = np.sign(e_out) * np.sqrt(np.abs(e_out))
    i, j = int(np.argmax(np.abs(f_in))), int(np.argmax(np.abs(f_out)))
    bumped = sw.copy()
    bumped[i, j] += 1.0
    want = np.zeros(shape)
    want[..., j] = x[..., i] * f_in[i] * f_out[j]  # y is linear in sigma_w
    _close(
        layer(bumped, sb, e_out) - y,
        want,
        scale,
        f"the change of y when sigma_w[{i}, {j}] grows by 1",
        " (x_i f(eps_in_i) f(eps_out_j) in column j, 0 elsewhere)",
    )
    # and in sigma_b: dy_j / d sigma_b,j = f(eps_out_j), the bias noise of output j
    bumped_b = sb.copy()
    bumped_b[j] += 1.0
    want = np.zeros(shape)
    want[..., j] = f_out[j]
    _close(
        layer(sw, bumped_b, e_out) - y,
        want,
        scale,
        f"the change of y when sigma_b[{j}] grows by 1",
        " (f(eps_out_j) in column j, 0 elsewhere)",
    )


# ---------------------------------------------------------------------------- the DQN step
@st.composite
def _one_hot_steps(draw: Any) -> dict[str, Any]:
    S, A, B = draw(st.integers(1, 6)), draw(st.integers(1, 4)), draw(st.integers(1, 4))
    ends = draw(hnp.arrays(np.bool_, (B,)))
    gamma = draw(discounts)
    return {
        "Q": draw(_values((S, A))),
        "s": draw(hnp.arrays(np.int64, (B,), elements=st.integers(0, S - 1))),
        "a": draw(hnp.arrays(np.int64, (B,), elements=st.integers(0, A - 1))),
        "r": draw(_values((B,))),
        "discount": np.where(
            ends, 0.0, gamma
        ),  # a terminated transition never bootstraps
        "s_next": draw(hnp.arrays(np.int64, (B,), elements=st.integers(0, S - 1))),
        "alpha": draw(st.one_of(st.just(1.0), st.floats(1e-3, 1.0))),
        "kappa": draw(st.one_of(st.none(), st.floats(1e-2, 1e2))),
        "double": draw(st.booleans()),
    }


def _step(
    impl: Any, what: str, theta: np.ndarray, *args: Any, **kwargs: Any
) -> np.ndarray:
    return _array(
        call(impl, "linear_dqn_step", theta.copy(), *args, **kwargs), theta.shape, what
    )


@theorem(
    id="dqn-is-q-learning",
    title="With one-hot features, a DQN step is a Q-learning update",
    statement=r"""
Let $Q(s, a; \theta) = \phi(s)^\top\theta_{\cdot a}$ with one-hot features $\phi(s) = e_s$, so that
$\theta$ is the table $Q$. One DQN step, SGD with step size $\alpha$ on
$L(\theta) = \frac1B\sum_b \tfrac12\delta_b^2$ with the target network synchronized
($\theta^- = \theta$), on the single transition $(s, a, r, s')$, is the Q-learning update
$Q(s, a) \leftarrow Q(s, a) + \alpha\,(r + \gamma_t \max_{a'} Q(s', a') - Q(s, a))$ (with
$\gamma_t = 0$ when the transition terminates), every other entry unchanged; Double DQN's
target gives the same step. On a batch of $B$ transitions the step adds
$\frac{\alpha}{B}\delta_b$ at $(s_b, a_b)$ for each $b$, every $\delta_b$ computed from the
same $Q$; with the Huber loss $\delta_b$ is replaced by $\operatorname{clip}(\delta_b, -\kappa, \kappa)$.
""",
    source=f"{NOTES} (the DQN loss and its gradient; Q-learning); {MNIH}, Algorithm 1; Watkins (1989)",
    uses=("linear_dqn_step",),
    strategy=_one_hot_steps(),
    chapter="dqn",
)
def check_dqn_is_q_learning(ex: dict[str, Any], impl: Any) -> None:
    Q, s, a, r, d, s1 = ex["Q"], ex["s"], ex["a"], ex["r"], ex["discount"], ex["s_next"]
    alpha, kappa, double = ex["alpha"], ex["kappa"], ex["double"]
    S, A = Q.shape
    B = s.shape[0]
    eye = np.eye(S)
    scale = _sup(Q) + _sup(r)

    def clipped(delta: np.ndarray) -> np.ndarray:
        return delta if kappa is None else np.clip(delta, -kappa, kappa)

    delta = r + d * Q[s1].max(axis=1) - Q[s, a]
    # one transition: the Q-learning update of entry (s_0, a_0)
    want = Q.copy()
    want[s[0], a[0]] += alpha * clipped(delta[:1])[0]
    kw = {"double": double, "kappa": kappa}
    got = _step(
        impl,
        "linear_dqn_step",
        Q,
        Q.copy(),
        eye[s[:1]],
        a[:1].copy(),
        r[:1].copy(),
        d[:1].copy(),
        eye[s1[:1]],
        alpha,
        **kw,
    )
    context = (
        f" for the transition (s, a, r, gamma_t, s') = ({s[0]}, {a[0]}, {float(r[0])!r}, {float(d[0])!r}, "
        f"{s1[0]}), Q = {fmt(Q)}, alpha = {alpha!r}, kappa = {kappa!r}, double = {double}"
    )
    _close(got, want, scale, "linear_dqn_step with one-hot features", context)
    # the whole batch: (alpha / B) delta_b added at (s_b, a_b), all from the same Q
    want = Q.copy()
    np.add.at(want, (s, a), alpha * clipped(delta) / B)
    got = _step(
        impl,
        "linear_dqn_step",
        Q,
        Q.copy(),
        eye[s],
        a.copy(),
        r.copy(),
        d.copy(),
        eye[s1],
        alpha,
        **kw,
    )
    _close(
        got,
        want,
        scale,
        f"linear_dqn_step on a batch of {B} one-hot transitions",
        f" (s = {fmt(s)}, a = {fmt(a)}, r = {fmt(r)}, gamma_t = {fmt(d)}, s' = {fmt(s1)}, "
        f"Q = {fmt(Q)}, alpha = {alpha!r}, kappa = {kappa!r}, double = {double})",
    )


@st.composite
def _tabular_dqn(draw: Any) -> dict[str, Any]:
    mdp = draw(mdps(max_states=5, max_actions=3, gamma=gammas(0.9), absorbing=True))
    return {
        "mdp": mdp,
        "Q0": draw(_values((mdp.n_states, mdp.n_actions), bound=100.0)),
        "alpha": draw(st.one_of(st.just(1.0), st.floats(0.05, 1.0))),
        "period": draw(st.integers(1, 6)),
    }


#: Target periods that ``dqn-converges-on-tabular`` runs.
TABULAR_DQN_PERIODS = 12


@theorem(
    id="dqn-converges-on-tabular",
    title="Tabular DQN on the expected replay is relaxed value iteration, and converges to Q*",
    statement=r"""
Take one-hot features (so $\theta$ is the table $Q$), a replay buffer holding every transition
$(s, a, s')$ of a finite MDP with $\gamma < 1$, weighted by $w = B\,P(s' \mid s, a)$ (so the
loss is the expected one), full-batch DQN steps of size $\alpha \in (0, 1]$, and the target
network copied every $C$ steps. Then each target period maps $Q_k$ to
$Q_{k+1} = (1 - c)\,TQ_k + c\,Q_k$ with $c = (1 - \alpha)^C$ and $T$ the Bellman optimality
operator, exactly; hence
$\|Q_{k+1} - Q^*\|_\infty \le \rho\,\|Q_k - Q^*\|_\infty$ with $\rho = 1 - (1 - c)(1 - \gamma) < 1$,
and $Q_k \to Q^*$ from any $Q_0$. $Q^*$ is the independent oracle's (brute force over
deterministic policies, or a linear program).
""",
    source=f"{NOTES} (DQN's target network; value iteration); {MNIH}, Algorithm 1; "
    "Bertsekas and Tsitsiklis (1996), section 2.2 (contraction of T)",
    uses=("linear_dqn_step",),
    strategy=_tabular_dqn(),
    chapter="dqn",
)
def check_dqn_converges_on_tabular(ex: dict[str, Any], impl: Any) -> None:
    mdp, Q, alpha, C = ex["mdp"], ex["Q0"].copy(), ex["alpha"], ex["period"]
    S, A, gamma = mdp.n_states, mdp.n_actions, mdp.gamma
    P, R = transitions(mdp), np.asarray(mdp.R, dtype=float)
    _, Q_star = oracles.optimal(mdp)
    # the buffer: every (s, a, s') once, in the order of P's entries
    s, a, s1 = (
        x.ravel()
        for x in np.meshgrid(np.arange(S), np.arange(A), np.arange(S), indexing="ij")
    )
    B = s.size
    eye = np.eye(S)
    batch = (eye[s], a, R[s, a], np.full(B, gamma), eye[s1], alpha)
    weights = B * P[s, a, s1]
    c = (1.0 - alpha) ** C
    rho = 1.0 - (1.0 - c) * (1.0 - gamma)
    # scale: |Q_k| <= |Q0| + |R| / (1 - gamma) all along; C <= 6 steps of rounding each period
    scale = _sup(Q) + _sup(R) / (1.0 - gamma)
    tol = RTOL * (1.0 + scale)
    err = float(np.max(np.abs(Q - Q_star)))
    for k in range(TABULAR_DQN_PERIODS):
        target = Q.copy()
        y = R + gamma * np.einsum("sat,t->sa", P, target.max(axis=1))  # T Q_k
        for _ in range(C):
            Q = _step(
                impl,
                "linear_dqn_step",
                Q,
                target.copy(),
                *batch,
                weights=weights.copy(),
            )
        _close(
            Q,
            (1.0 - c) * y + c * target,
            scale,
            f"Q after target period {k + 1} (C = {C} steps of alpha = {alpha!r})",
            f", expected (1 - c) T Q_k + c Q_k with c = {c!r}, for Q_k = {fmt(target)}, "
            f"R = {fmt(R)}, gamma = {gamma!r}",
        )
        new_err = float(np.max(np.abs(Q - Q_star)))
        if new_err > rho * err + tol:
            raise TheoremViolation(
                f"period {k + 1}: ||Q - Q*|| went from {err!r} to {new_err!r}, above rho = {rho!r} "
                f"times it; Q = {fmt(Q)}, Q* = {fmt(Q_star)}"
            )
        err = new_err


@st.composite
def _linear_steps(draw: Any) -> dict[str, Any]:
    d, A, B = draw(st.integers(1, 4)), draw(st.integers(1, 3)), draw(st.integers(1, 4))
    feats = st.one_of(
        st.integers(-1, 1).map(float), st.floats(-2.0, 2.0, allow_subnormal=False)
    )
    return {
        "theta": draw(_values((d, A), bound=10.0)),
        "theta_target": draw(_values((d, A), bound=10.0)),
        "phi_tm1": draw(hnp.arrays(np.float64, (B, d), elements=feats)),
        "phi_t": draw(hnp.arrays(np.float64, (B, d), elements=feats)),
        "a": draw(hnp.arrays(np.int64, (B,), elements=st.integers(0, A - 1))),
        "r": draw(_values((B,), bound=10.0)),
        "discount": draw(hnp.arrays(np.float64, (B,), elements=discounts)),
        "weights": draw(
            st.one_of(
                st.none(), hnp.arrays(np.float64, (B,), elements=st.floats(0.0, 3.0))
            )
        ),
        "alpha": draw(st.one_of(st.just(1.0), st.floats(1e-3, 1.0))),
        "kappa": draw(st.one_of(st.none(), st.floats(0.1, 10.0))),
        "double": draw(st.booleans()),
    }


@theorem(
    id="gradients-match-finite-differences",
    title="The DQN step is minus alpha times the loss's gradient",
    statement=r"""
For a linear $Q(s, a; \theta) = \phi(s)^\top\theta_{\cdot a}$ and any features, actions,
rewards, discounts, importance weights $w_b \ge 0$, step size $\alpha$ and loss
$\ell \in \{\tfrac12\delta^2, L_\kappa\}$, the step of `linear_dqn_step` is
$\theta' - \theta = -\alpha\nabla_\theta L(\theta)$ with
$L(\theta) = \frac1B\sum_b w_b\,\ell(y_b - \phi(s_b)^\top\theta_{\cdot a_b})$ and the targets $y_b$
held fixed (computed from the target network $\theta^-$, and for Double DQN with the greedy
actions of $\theta$): each partial derivative agrees with a central difference of $L$.
The jitted losses of the deep agents are checked the same way in float64 with `jax.grad`
(`tests/test_gradients.py`).
""",
    source=f"{NOTES} (the DQN loss and its gradient); {MNIH}, Algorithm 1 and Methods",
    uses=("linear_dqn_step",),
    strategy=_linear_steps(),
    chapter="dqn",
)
def check_gradients_match_finite_differences(ex: dict[str, Any], impl: Any) -> None:
    th, tt, f0, f1 = ex["theta"], ex["theta_target"], ex["phi_tm1"], ex["phi_t"]
    a, r, disc, w = ex["a"], ex["r"], ex["discount"], ex["weights"]
    alpha, kappa, double = ex["alpha"], ex["kappa"], ex["double"]
    B = f0.shape[0]
    ww = np.ones(B) if w is None else w
    q_next = f1 @ tt
    if double:
        best = np.argmax(f1 @ th, axis=1)
        y = r + disc * q_next[np.arange(B), best]
    else:
        y = r + disc * q_next.max(axis=1)

    def loss(theta: np.ndarray) -> float:
        delta = y - (f0 @ theta)[np.arange(B), a]
        if kappa is None:
            ell = 0.5 * delta**2
        else:
            ell = np.where(
                np.abs(delta) <= kappa,
                0.5 * delta**2,
                kappa * (np.abs(delta) - 0.5 * kappa),
            )
        return float(np.sum(ww * ell) / B)

    got = _step(
        impl,
        "linear_dqn_step",
        th,
        tt.copy(),
        f0.copy(),
        a.copy(),
        r.copy(),
        disc.copy(),
        f1.copy(),
        alpha,
        double=double,
        kappa=kappa,
        weights=None if w is None else w.copy(),
    )
    step = (got - th) / alpha
    # Central differences with step h. L is quadratic in each coordinate theta_ia with
    # curvature M_ia = (1/B) sum_{b: a_b = a} w_b phi_b[i]^2 (squared loss), so the difference
    # is exact up to rounding; the Huber loss's curvature jumps between 0 and M_ia at a kink,
    # which bounds the error by M_ia h / 2. Rounding: |L| <= L_max, eps L_max / h per term.
    h = 1e-5
    delta0 = y - (f0 @ th)[np.arange(B), a]
    l_max = float(np.sum(ww * (np.abs(delta0) + 50.0 * h) ** 2) / B)
    for i in range(th.shape[0]):
        for j in range(th.shape[1]):
            e = np.zeros_like(th)
            e[i, j] = h
            fd = (loss(th + e) - loss(th - e)) / (2 * h)
            M = float(np.sum(ww * (a == j) * f0[:, i] ** 2) / B)
            tol = (
                (M * h / 2 if kappa is not None else 0.0)
                + 4e-16 * (1 + l_max) / h
                + 1e-9
            )
            if abs(-step[i, j] - fd) > tol + 1e-9 * abs(fd):
                raise TheoremViolation(
                    f"(theta - linear_dqn_step(...))[{i}, {j}] / alpha = {float(-step[i, j])!r}, but the "
                    f"central difference of the loss is {fd!r} (tolerance {tol:.3g}); theta = {fmt(th)}, "
                    f"phi_tm1 = {fmt(f0)}, a = {fmt(a)}, targets y = {fmt(y)}, weights = {fmt(ww)}, "
                    f"kappa = {kappa!r}"
                )


@st.composite
def _lagged_chains(draw: Any) -> dict[str, Any]:
    """A tagged chain of ``theory.learning`` (its episodes can be read back from a result),
    a constant step size and a target period."""
    ex = draw(_chain())
    ex["alpha"] = draw(st.one_of(st.just(1.0), st.floats(0.01, 1.0)))
    ex["period"] = draw(st.integers(1, 8))
    return ex


#: Episodes that ``tabular-dqn-is-lagged-q-learning`` runs.
TABULAR_DQN_EPISODES = 40


@theorem(
    id="tabular-dqn-is-lagged-q-learning",
    title="Tabular DQN with a one-transition buffer is Q-learning with a lagged target",
    statement=r"""
Run `tabular_dqn` (DQN with one-hot features) with a replay buffer of one transition,
minibatches of one, a constant step size $\alpha$ and the target table copied every $C$
steps. Then after every episode its table is that of Q-learning on the same transitions
whose bootstrap reads the table as it was at the last copy:
$Q(s, a) \leftarrow Q(s, a) + \alpha\,(r + \gamma_t \max_{a'} Q^-(s', a') - Q(s, a))$,
with $\gamma_t = 0$ on the step that ends the episode and $Q^- \leftarrow Q$ after every $C$-th
step. With $C = 1$ it is Q-learning with a constant step size. The check replays, on small
random episodic MDPs, the transitions the run made (its rewards are tagged so that each
episode's reward sum names them) and compares every row of `Q_history`.
""",
    source=f"{NOTES}; {MNIH}, Algorithm 1; Sutton & Barto (2018), section 6.5",
    uses=("tabular_dqn",),
    strategy=_lagged_chains(),
    chapter="dqn",
)
def check_tabular_dqn_is_lagged_q_learning(ex: dict[str, Any], impl: Any) -> None:
    env = _chain_env(ex)
    S, A = env.P.shape[:2]
    n, alpha, C, gamma = TABULAR_DQN_EPISODES, ex["alpha"], ex["period"], ex["gamma"]
    what = "tabular_dqn(...)"
    res = call(
        impl, "tabular_dqn", env, n, np.random.default_rng(ex["seed"]), alpha=alpha,
        epsilon=ex["epsilon"], gamma=gamma, Q0=ex["Q0"].copy(), batch_size=1,
        buffer_size=1, target_every=C,
    )  # fmt: skip
    steps = _chain_transitions(ex, env, res, n, what)
    lengths = np.asarray(_field(res, "episode_lengths", what), dtype=np.int64)
    history = _array(_field(res, "Q_history", what), (n, S, A), f"{what}.Q_history")
    Q, target = ex["Q0"].copy(), ex["Q0"].copy()
    # |Q| stays below max(|Q0|, |r| / (1 - gamma)) <= 10 + 1 / 0.1
    scale = _sup(ex["Q0"]) + 1.0 / (1.0 - gamma)
    t = 0
    for k, T in enumerate(lengths):
        for s, a, r, s_next, terminated in steps[t : t + T]:
            boot = 0.0 if terminated else gamma * target[s_next].max()
            Q[s, a] += alpha * (r + boot - Q[s, a])
            t += 1
            if t % C == 0:
                target = Q.copy()
        _close(
            history[k],
            Q,
            scale,
            f"{what}.Q_history[{k}]",
            f" (Q-learning with the target copied every {C} steps, alpha = {alpha!r}, on the "
            f"run's transitions {steps[:t][-6:]} ...)",
        )
    _close(_array(_field(res, "Q", what), (S, A), f"{what}.Q"), Q, scale, f"{what}.Q")
