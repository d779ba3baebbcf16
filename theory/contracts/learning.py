"""The input contract of the episode loops: environments, policies, tables and parameters."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from reference.envs import TabularEnv

from .. import strategies as sts
from .._judging import accepts, refuses
from ..registry import TheoremViolation, theorem
from ._common import two_places

SOURCE = (
    "DESIGN.md, the data model: anything invalid raises ValueError naming what is wrong "
    "and where; Sutton & Barto (2018), chapters 5-7 and 12 (the episode loops of Monte "
    "Carlo, TD, SARSA, Q-learning and their n-step and lambda forms); Mnih et al. (2015), "
    "Algorithm 1; CS229 lecture notes (TD learning and Q-learning)"
)


class _Masked(gym.Wrapper):
    """``env`` whose ``info`` carries ``action_mask``, on every reset and step."""

    def __init__(self, env: gym.Env, mask: np.ndarray) -> None:
        super().__init__(env)
        self.mask = mask

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        s, info = self.env.reset(**kwargs)
        return s, {**info, "action_mask": self.mask}

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        s, r, terminated, truncated, info = self.env.step(action)
        return s, float(r), terminated, truncated, {**info, "action_mask": self.mask}


class _Respaced(gym.Wrapper):
    """``env`` announcing other observation and action spaces."""

    def __init__(self, env: gym.Env, obs: spaces.Space, act: spaces.Space) -> None:
        super().__init__(env)
        self.observation_space = obs
        self.action_space = act


@st.composite
def _episodic_envs(draw: Any) -> dict[str, Any]:
    """A small episodic TabularEnv (the last state terminal, reached from every move with
    probability at least 1/2), a deterministic and a stochastic policy, and a seed."""
    live = draw(st.integers(1, 3))
    S, A = live + 1, draw(st.integers(2, 3))
    stop = draw(hnp.arrays(np.float64, (S, A), elements=st.floats(0.5, 1.0, width=32)))
    P = (1.0 - stop)[:, :, None] * draw(sts.transition_rows(S, A))
    P[:, :, -1] += stop
    P[-1] = 0.0
    P[-1, :, -1] = 1.0
    R = draw(hnp.arrays(np.float64, (S, A, S), elements=st.floats(-5, 5, width=32)))
    R[-1] = 0.0
    initial = np.append(np.full(live, 1.0 / live), 0.0)
    terminal = np.arange(S) == S - 1
    env = TabularEnv(P, R, initial, terminal, draw(st.floats(0.0, 1.0)))
    policy = draw(hnp.arrays(np.int64, (S,), elements=st.integers(0, A - 1)))
    policy[0], policy[-1] = 0, A - 1
    logits = draw(hnp.arrays(np.float64, (S, A), elements=st.floats(-3, 3, width=32)))
    stochastic = np.exp(logits) / np.exp(logits).sum(axis=1, keepdims=True)
    return {
        "env": env,
        "policy": policy,
        "stochastic": stochastic,
        "where": draw(two_places(S)),
        "column": draw(st.integers(0, A - 1)),
        "seed": draw(st.integers(0, 2**32 - 1)),
    }


Run = Callable[..., Any]


def _runner(impl: Any, name: str, seed: int, **fixed: Any) -> Run:
    """Calls of ``impl.name`` with every argument by name: ``accept(what, **kw)`` and
    ``refuse(what, naming, **kw)``, a fresh Generator seeded by ``seed`` each time."""

    def args(kw: dict[str, Any]) -> dict[str, Any]:
        out = {**fixed, "rng": np.random.default_rng(seed), **kw}
        return out

    def run(what: str, naming: tuple[str, ...] | None = None, **kw: Any) -> Any:
        if naming is None:
            return accepts(impl, name, what=what, **args(kw))
        refuses(impl, name, what=what, naming=naming, **args(kw))
        return None

    return run


def _common_refusals(run: Run, env: TabularEnv, S: int, A: int) -> None:
    """What every loop refuses before its first episode: the spaces, the counts, rng, gamma."""
    Box = spaces.Box(0.0, 1.0, (1,))
    for obs, act, what in [
        (Box, spaces.Discrete(A), "a Box observation space"),
        (spaces.Discrete(S), Box, "a Box action space"),
        (spaces.Discrete(S, start=1), spaces.Discrete(A), "observations from 1"),
        (spaces.Discrete(S, start=-1), spaces.Discrete(A), "observations from -1"),
        (spaces.Discrete(S), spaces.Discrete(A, start=1), "actions from 1"),
        (spaces.Discrete(S), spaces.Discrete(A, start=-1), "actions from -1"),
    ]:
        run(what, (), env=_Respaced(env, obs, act), n_episodes=0)
    for n_bad in (-1, 2.0, True):
        run(f"n_episodes = {n_bad!r}", ("n_episodes",), n_episodes=n_bad)
    for m_bad in (0, -1, 1.5, True):
        run(f"max_steps = {m_bad!r}", ("max_steps",), n_episodes=0, max_steps=m_bad)
    for rng_bad in (0, np.random.RandomState(0)):
        run(f"rng = {rng_bad!r}", ("rng",), n_episodes=0, rng=rng_bad)
    for g_bad in (-0.5, 1.5, np.nan, "0.9", True):
        run(f"gamma = {g_bad!r}", ("gamma",), n_episodes=0, gamma=g_bad)
    for a_bad in ("0.1", True, np.nan, np.inf):
        run(f"alpha = {a_bad!r}", ("alpha",), n_episodes=0, alpha=a_bad)


def _endless(A: int) -> TabularEnv:
    """One state that every action keeps, with reward 1: no episode ever terminates."""
    return TabularEnv(
        np.ones((1, A, 1)), np.ones((1, A, 1)), np.ones(1), np.zeros(1, dtype=bool), 0.5
    )


def _common_acceptances(run: Run, A: int, **endless: Any) -> None:
    """The boundary every loop accepts: no episode, gamma in {0, 1}, and ``max_steps``
    of 1 to 3, each episode then lasting exactly ``max_steps`` steps where none ends
    (``endless`` the arguments that fit that one-state environment)."""
    run("n_episodes = 0", n_episodes=0)
    for g in (0.0, 1.0):
        run(f"gamma = {g}", gamma=g)
    for m in (1, 2, 3):
        what = f"max_steps = {m} in an environment that never terminates"
        out = run(what, env=_endless(A), max_steps=m, **endless)
        lengths = np.asarray(out.episode_lengths)
        if not np.all(lengths == m):
            raise TheoremViolation(
                f"under {what} the episodes lasted {lengths.tolist()} steps, not {m}"
            )


def _reproducible(run: Run, table: str, shape: tuple[int, ...]) -> None:
    """Two runs from equal seeds agree, and the initial table passed is not modified."""
    first, second = run("the defaults"), run("the defaults")
    for field in (table, "episode_returns", "episode_lengths"):
        a, b = np.asarray(getattr(first, field)), np.asarray(getattr(second, field))
        if not np.array_equal(a, b):
            raise TheoremViolation(
                f"two runs from rng seeded alike gave {field} {a.tolist()} and "
                f"{b.tolist()}: rng must drive every random choice"
            )
    initial = np.ones(shape)
    run(f"{table}0 = 1", **{f"{table}0": initial})
    if not np.array_equal(initial, np.ones(shape)):
        raise TheoremViolation(
            f"the run changed the {table}0 it was given, to {initial.tolist()}"
        )


def _step_size_refusals(run: Run) -> None:
    """A step size alpha outside (0, 1] is refused when it is used."""
    for a_bad in (0.0, -0.5, 1.5):
        run(f"alpha = {a_bad}", ("alpha",), n_episodes=1, alpha=a_bad)
    run("alpha = 1", alpha=1.0)


# ---------------------------------------------------------------- prediction
PREDICTION = (
    "mc_prediction",
    "td0_prediction",
    "n_step_td_prediction",
    "td_lambda_prediction",
    "lambda_return_prediction",
)


@theorem(
    id="prediction-inputs-refused",
    title="The prediction loops refuse invalid environments, policies and parameters",
    statement=r"""
A prediction loop runs $n \ge 0$ episodes of an environment with `Discrete` observation
and action spaces starting at $0$ ($S$ states, $A$ actions) under a policy: an integer
vector $\pi \in \{0, \dots, A - 1\}^S$ or a float matrix of distributions
$\pi(\cdot \mid s)$ of shape $(S, A)$; with initial values $V_0 \in \mathbb{R}^S$
finite, $\gamma \in [0, 1]$, step sizes $\alpha_t \in (0, 1]$, $\lambda \in [0, 1]$, an
integer horizon $n \ge 1$ and at most `max_steps` $\ge 1$ steps an episode. Given anything
else, Monte Carlo, TD(0), $n$-step TD, TD($\lambda$) and the $\lambda$-return algorithm
(`mc_prediction`, `td0_prediction`, `n_step_td_prediction`, `td_lambda_prediction`,
`lambda_return_prediction`) raise `ValueError`, before any episode where the argument
alone is wrong: a policy with actions $-1$, $A$ or $A + 1$ at states $i < j$, a float or boolean
vector, an integer or float array of another shape, a row with an entry $-0.25$ or a
sum of $1.5$ names `policy`; $V_0$ one entry too short or too long or with a NaN names
`V0`; $n_{\text{episodes}} \in \{-1, 2.0, \mathrm{True}\}$ names `n_episodes`;
`max_steps` $\in \{0, -1, 1.5, \mathrm{True}\}$ names `max_steps`; an `rng` that is not
a `numpy.random.Generator` names `rng`; $\gamma \in \{-0.5, 1.5, \mathrm{NaN}\}$ or not a
number names `gamma`; $\alpha$ not a finite number or schedule names `alpha`, and a
step size $\alpha \in \{0, -0.5, 1.5\}$ names `alpha` at its first use; $\lambda \in
\{-0.5, 1.5, \mathrm{NaN}\}$ names `lambda_`; $n \in \{0, -1, 2.0, \mathrm{True}\}$ names
`n`; an unknown trace names `trace`. A space that is not `Discrete`, or starts at $\pm 1$,
is refused. The boundary is accepted, every argument by name: the default step size,
$n_{\text{episodes}} = 0$, $\gamma \in \{0, 1\}$ and the environment's own $\gamma$,
`max_steps` $\in \{1, 2, 3\}$, under which every episode of an environment that never
terminates lasts exactly `max_steps` steps, $\alpha = 1$, $\lambda \in \{0, 1\}$, $n = 1$,
a deterministic policy using actions $0$ and $A - 1$, and a stochastic one. Two runs
whose `rng` are seeded alike give the same values and episodes, and the $V_0$ passed is
not modified.
""",
    source=SOURCE,
    uses=PREDICTION,
    strategy=_episodic_envs(),
    chapter="contracts",
)
def check_prediction_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    env, pi, pi_sto, (i, j), c = (
        ex["env"],
        ex["policy"],
        ex["stochastic"],
        ex["where"],
        ex["column"],
    )
    S, A = pi_sto.shape
    bad_policies: list[tuple[Any, str]] = []
    for bad in (-1, A, A + 1):
        p = pi.copy()
        p[[i, j]] = bad
        bad_policies.append((p, f"a policy with actions {p.tolist()} for A = {A}"))
    bad_policies += [
        (pi.astype(float), "a float vector policy"),
        (pi.astype(bool), "a boolean vector policy"),
        (np.zeros(S + 1, dtype=np.int64), f"an integer policy of length {S + 1}"),
        (np.zeros(S - 1, dtype=np.int64), f"an integer policy of length {S - 1}"),
        (np.zeros((S, A), dtype=np.int64), "an integer (S, A) policy"),
        (np.full((S + 1, A), 1.0 / A), f"a policy of shape {(S + 1, A)}"),
        (np.full((S, A - 1), 1.0 / (A - 1)), f"a policy of shape {(S, A - 1)}"),
    ]
    p = pi_sto.copy()
    p[[i, j]] = 0.0
    p[[i, j], c] = 1.25
    p[[i, j], (c + 1) % A] = -0.25
    bad_policies.append((p, f"a policy with pi(.|{i}) = {p[i].tolist()}"))
    p = pi_sto.copy()
    p[[i, j]] *= 1.5
    bad_policies.append((p, f"a policy whose rows {i} and {j} sum to 1.5"))

    for name in PREDICTION:
        extra: dict[str, Any] = {}
        if name == "n_step_td_prediction":
            extra = {"n": 2}
        elif name in ("td_lambda_prediction", "lambda_return_prediction"):
            extra = {"lambda_": 0.5}
        run = _runner(impl, name, ex["seed"], env=env, policy=pi, n_episodes=2, **extra)

        _reproducible(run, "V", (S,))
        run("a stochastic policy", policy=pi_sto)
        _common_acceptances(run, A, policy=np.zeros(1, dtype=np.int64))
        _common_refusals(run, env, S, A)
        _step_size_refusals(run)
        for p_bad, what in bad_policies:
            run(what, ("policy",), policy=p_bad, n_episodes=0)
        for V0, what in [
            (np.zeros(S - 1), f"V0 of length {S - 1}"),
            (np.zeros(S + 1), f"V0 of length {S + 1}"),
            (np.where(np.arange(S) == i, np.nan, 0.0), f"V0 with V0[{i}] = nan"),
        ]:
            run(what, ("V0",), V0=V0, n_episodes=0)
        if name == "n_step_td_prediction":
            run("n = 1", n=1)
            for n_bad in (0, -1, 2.0, True):
                run(f"n = {n_bad!r}", ("n",), n=n_bad, n_episodes=0)
        if "lambda_" in extra:
            for lam in (0.0, 1.0):
                run(f"lambda_ = {lam}", lambda_=lam)
            for lam_bad in (-0.5, 1.5, np.nan):
                run(f"lambda_ = {lam_bad}", ("lambda_",), lambda_=lam_bad, n_episodes=0)
        if name == "td_lambda_prediction":
            run("replacing traces", trace="replacing")
            run("trace = 'dutch'", ("trace",), trace="dutch", n_episodes=0)


# ---------------------------------------------------------------- control
CONTROL = (
    "sarsa",
    "expected_sarsa",
    "q_learning",
    "double_q_learning",
    "n_step_sarsa",
)


def _table_and_mask_checks(run: Run, env: TabularEnv, S: int, A: int, i: int) -> None:
    """Q0, epsilon and action masks, as every control loop checks them."""
    for Q0, what in [
        (np.zeros((S, A + 1)), f"Q0 of shape {(S, A + 1)}"),
        (np.zeros((S + 1, A)), f"Q0 of shape {(S + 1, A)}"),
        (np.zeros(S), f"Q0 of shape {(S,)}"),
        (np.where(np.arange(S)[:, None] == i, np.nan, np.zeros((S, A))), "Q0 with NaN"),
    ]:
        run(what, ("Q0",), Q0=Q0, n_episodes=0)
    for e_bad in ("0.1", True, np.nan):
        run(f"epsilon = {e_bad!r}", ("epsilon",), epsilon=e_bad, n_episodes=0)
    for e_bad in (-0.5, 1.5):
        run(f"epsilon = {e_bad}", ("epsilon",), epsilon=e_bad, n_episodes=1)
    for eps in (0.0, 1.0):
        run(f"epsilon = {eps}", epsilon=eps)
    allowed = np.arange(A) < A - 1
    what = f"action_mask {allowed.tolist()}"
    out = run(what, env=_Masked(env, allowed), epsilon=1.0, n_episodes=4)
    firsts = np.asarray(out.initial_actions)
    if np.any(firsts == A - 1):
        raise TheoremViolation(
            f"under {what} the episodes began with actions {firsts.tolist()}: "
            f"action {A - 1} is not allowed"
        )
    for mask, what in [
        (np.ones(A + 1, dtype=bool), f"an action_mask of length {A + 1}"),
        (np.ones(A - 1, dtype=bool), f"an action_mask of length {A - 1}"),
        (np.zeros(A, dtype=bool), "an action_mask allowing no action"),
    ]:
        run(what, ("action_mask",), env=_Masked(env, mask), n_episodes=1)


@theorem(
    id="control-inputs-refused",
    title="The control loops refuse invalid environments, tables and parameters",
    statement=r"""
A control loop runs $n \ge 0$ episodes of an environment with `Discrete` observation and
action spaces starting at $0$ ($S$ states, $A$ actions), from a finite table
$Q_0 \in \mathbb{R}^{S \times A}$, with $\gamma \in [0, 1]$, step sizes
$\alpha_t \in (0, 1]$, exploration $\epsilon_k \in [0, 1]$, at most `max_steps` $\ge 1$
steps an episode, and, where the environment's `info` has one, an `action_mask` of
shape $(A,)$ allowing some action. Given anything else, SARSA, Expected SARSA,
Q-learning, Double Q-learning and $n$-step SARSA (`sarsa`, `expected_sarsa`,
`q_learning`, `double_q_learning`, `n_step_sarsa`) raise `ValueError` naming the
argument: $Q_0$ of shape $(S, A + 1)$, $(S + 1, A)$ or $(S,)$, or with a NaN, names
`Q0`; $\epsilon$ not a finite number or schedule names `epsilon` before any episode,
and $\epsilon \in \{-0.5, 1.5\}$ at its first use; a mask one action too long or too
short, or allowing none, names `action_mask`; $n \in \{0, -1, 2.0, \mathrm{True}\}$
names `n`; the episode count, `max_steps`, `rng`, $\gamma$ and $\alpha$ are refused as
in the prediction loops, and so are the spaces. The greedy rollout (`greedy_rollout`)
names `Q` for a table of another shape or with a NaN, and `max_steps` for $-1$ or
`True`. The boundary is accepted, every argument by name: the default step size and
exploration, $\epsilon \in \{0, 1\}$, $\alpha = 1$, $\gamma \in \{0, 1\}$,
$n_{\text{episodes}} = 0$, `max_steps` $\in \{1, 2, 3\}$, under which every episode of an
environment that never terminates lasts exactly `max_steps` steps, $n = 1$, and a mask
allowing all actions but the last, which then begins no episode (under $\epsilon = 1$).
The rollout steps from the start state until the episode terminates, and stays at the
start state under `max_steps` $= 0$. Two runs whose `rng` are seeded alike give the same
$Q$ and episodes, and the $Q_0$ passed is not modified.
""",
    source=SOURCE,
    uses=(*CONTROL, "greedy_rollout"),
    strategy=_episodic_envs(),
    chapter="contracts",
)
def check_control_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    env, (i, _) = ex["env"], ex["where"]
    S, A = ex["stochastic"].shape
    for name in CONTROL:
        extra = {"n": 2} if name == "n_step_sarsa" else {}
        run = _runner(impl, name, ex["seed"], env=env, n_episodes=2, **extra)
        _reproducible(run, "Q", (S, A))
        _common_acceptances(run, A)
        _common_refusals(run, env, S, A)
        _step_size_refusals(run)
        _table_and_mask_checks(run, env, S, A, i)
        if name == "n_step_sarsa":
            run("n = 1", n=1)
            for n_bad in (0, -1, 2.0, True):
                run(f"n = {n_bad!r}", ("n",), n=n_bad, n_episodes=0)

    Q = np.arange(S * A, dtype=float).reshape(S, A)
    what = "a valid Q"
    path, _ = accepts(impl, "greedy_rollout", env=env, Q=Q, seed=ex["seed"], what=what)
    if len(path) < 2 or not env.terminal[path[-1]] or env.terminal[path[-2]]:
        raise TheoremViolation(
            f"greedy_rollout visited {path}: it must step from the start state until the "
            f"episode terminates, in one of the states {np.flatnonzero(env.terminal)}"
        )
    path, _ = accepts(impl, "greedy_rollout", env, Q, max_steps=0, what="max_steps = 0")
    if len(path) != 1:
        raise TheoremViolation(f"greedy_rollout visited {path} under max_steps = 0")
    for Q_bad, what in [
        (Q[:, :-1], f"Q of shape {(S, A - 1)}"),
        (Q[:-1], f"Q of shape {(S - 1, A)}"),
        (np.where(Q == Q[i, 0], np.nan, Q), f"Q with Q[{i}, 0] = nan"),
    ]:
        refuses(impl, "greedy_rollout", env, Q_bad, what=what, naming=("Q",))
    for m_bad in (-1, True):
        what = f"max_steps = {m_bad!r}"
        refuses(
            impl,
            "greedy_rollout",
            env,
            Q,
            max_steps=m_bad,
            what=what,
            naming=("max_steps",),
        )


# ---------------------------------------------------------------- tabular DQN
@theorem(
    id="tabular-dqn-inputs-refused",
    title="Tabular DQN refuses invalid buffer sizes, step sizes and flags",
    statement=r"""
Tabular DQN reads, besides what the control loops read (a finite $Q_0 \in
\mathbb{R}^{S \times A}$, $\epsilon_k \in [0, 1]$, action masks of shape $(A,)$, the
episode count, `max_steps`, `rng`, $\gamma$), a minibatch size, a buffer size and a
target period, each an integer $\ge 1$, a step size $\alpha > 0$ finite, and a flag
`double` $\in \{\mathrm{True}, \mathrm{False}\}$. Given anything else, `tabular_dqn`
raises `ValueError` naming the argument: `batch_size`, `buffer_size` or `target_every`
$\in \{0, -1, 2.0, \mathrm{True}\}$ names it; $\alpha \in \{0, -0.5, \infty,
\mathrm{NaN}, \mathrm{True}\}$ or not a number names `alpha`; `double` $= 1$ names
`double`; and the others as in the control loops. The boundary is accepted, every argument
by name: the defaults, `batch_size` $=$ `buffer_size` $=$ `target_every` $= 1$,
$\alpha \in \{1, 1.5\}$ (a step of the squared loss, not a mixing weight), `double`,
$\epsilon \in \{0, 1\}$, $\gamma \in \{0, 1\}$, $n_{\text{episodes}} = 0$, and, as in
the control loops, `max_steps` $\in \{1, 2, 3\}$, a mask allowing all actions but the last,
equal results from equally seeded `rng`, and $Q_0$ left as it was passed.
""",
    source=SOURCE,
    uses=("tabular_dqn",),
    strategy=_episodic_envs(),
    chapter="contracts",
)
def check_tabular_dqn_inputs_refused(ex: dict[str, Any], impl: Any) -> None:
    env, (i, _) = ex["env"], ex["where"]
    S, A = ex["stochastic"].shape
    run = _runner(impl, "tabular_dqn", ex["seed"], env=env, n_episodes=2)
    _reproducible(run, "Q", (S, A))
    run("one-transition buffers", batch_size=1, buffer_size=1, target_every=1)
    run("double", double=True, batch_size=1)
    for a_ok in (1.0, 1.5):
        run(f"alpha = {a_ok}", alpha=a_ok, batch_size=1)
    _common_acceptances(run, A)
    _common_refusals(run, env, S, A)
    _table_and_mask_checks(run, env, S, A, i)
    for field in ("batch_size", "buffer_size", "target_every"):
        for n_bad in (0, -1, 2.0, True):
            run(f"{field} = {n_bad!r}", (field,), n_episodes=0, **{field: n_bad})
    for a_bad in (0.0, -0.5, np.inf, np.nan, True, "0.1"):
        run(f"alpha = {a_bad!r}", ("alpha",), n_episodes=0, alpha=a_bad)
    run("double = 1", ("double",), n_episodes=0, double=1)
