"""The contracts of reference/learning.py and reference/td.py that no theorem states.

Episode limits (``max_steps``), the conversion of inputs to float arrays, the shapes of
action indices, the handling of actions a policy never takes, the exact error messages of
the input checks (each names the offending entry, and the bad entry is never the first, so
that an index mutated from [0] to [1] or [-1] is told apart), the edges of the valid ranges
and the documented defaults. Each test says which survivor of ``make mutate`` it kills.
"""

from __future__ import annotations

import dataclasses
import inspect
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import reference as ref
from reference.envs import TabularEnv


# ---------------------------------------------------------------- episode limits
def _self_loop_env(A: int = 1) -> TabularEnv:
    """One nonterminal state that loops on itself with reward 1 whatever the action."""
    P = np.ones((1, A, 1))
    return TabularEnv(P, np.ones((1, A, 1)), np.ones(1), np.zeros(1, dtype=bool), 0.5)


_POLICY = np.zeros(1, dtype=np.int64)
LOOPS: dict[str, Callable[[TabularEnv, int], Any]] = {
    "mc_prediction": lambda env, m: ref.mc_prediction(
        env, _POLICY, 3, np.random.default_rng(0), max_steps=m
    ),
    "td0_prediction": lambda env, m: ref.td0_prediction(
        env, _POLICY, 3, np.random.default_rng(0), max_steps=m
    ),
    "n_step_td_prediction": lambda env, m: ref.n_step_td_prediction(
        env, _POLICY, 2, 3, np.random.default_rng(0), max_steps=m
    ),
    "td_lambda_prediction": lambda env, m: ref.td_lambda_prediction(
        env, _POLICY, 0.5, 3, np.random.default_rng(0), max_steps=m
    ),
    "lambda_return_prediction": lambda env, m: ref.lambda_return_prediction(
        env, _POLICY, 0.5, 3, np.random.default_rng(0), max_steps=m
    ),
    "sarsa": lambda env, m: ref.sarsa(env, 3, np.random.default_rng(0), max_steps=m),
    "expected_sarsa": lambda env, m: ref.expected_sarsa(
        env, 3, np.random.default_rng(0), max_steps=m
    ),
    "q_learning": lambda env, m: ref.q_learning(
        env, 3, np.random.default_rng(0), max_steps=m
    ),
    "double_q_learning": lambda env, m: ref.double_q_learning(
        env, 3, np.random.default_rng(0), max_steps=m
    ),
    "n_step_sarsa": lambda env, m: ref.n_step_sarsa(
        env, 2, 3, np.random.default_rng(0), max_steps=m
    ),
    "tabular_dqn": lambda env, m: ref.tabular_dqn(
        env, 3, np.random.default_rng(0), max_steps=m, batch_size=1
    ),
}


@pytest.mark.parametrize("name", sorted(LOOPS))
@pytest.mark.parametrize("max_steps", [1, 2, 3])
def test_max_steps_truncates_every_episode_at_that_length(
    name: str, max_steps: int
) -> None:
    """On a state that never terminates, every episode lasts exactly ``max_steps`` steps
    (the module docstring: ``max_steps`` reached is a truncation). Kills ``t + 1 >= max_steps``
    mutated to ``t - 1``, ``t * 1``, ... in the n-step loops."""
    res = LOOPS[name](_self_loop_env(), max_steps)
    np.testing.assert_array_equal(res.episode_lengths, [max_steps] * 3)
    np.testing.assert_array_equal(res.episode_returns, [float(max_steps)] * 3)


def test_greedy_rollout_stops_after_max_steps() -> None:
    path, total = ref.greedy_rollout(_self_loop_env(), np.zeros((1, 1)), 0, max_steps=3)
    assert path == [0, 0, 0, 0] and total == 3.0


# ---------------------------------------------------------------- td.py: inputs as floats
def test_integer_inputs_give_float_results() -> None:
    """Integer arrays are converted to floats (``_real``): a return of integer rewards with
    discount 1/2 is not truncated to an integer. G_1 = 1, G_0 = 1 + 0.5 * 1 = 1.5."""
    G = ref.discounted_returns(np.array([1, 1]), np.array([0.5, 0.5]))
    np.testing.assert_array_equal(G, [1.5, 1.0])
    assert G.dtype == np.float64
    lam = ref.lambda_returns(
        np.array([1, 1]), np.array([0.5, 0.5]), np.array([2, 2]), 1
    )
    np.testing.assert_array_equal(lam, [2.0, 2.0])  # 1 + 0.5 (1 + 0.5 * 2) = 2
    np.testing.assert_array_equal(
        ref.td_target(np.array([1, 2]), np.array([1, 0]), np.array([3, 3])), [4.0, 2.0]
    )


def test_float32_inputs_are_computed_in_float64() -> None:
    """float32 arrays are converted too: 1 + 2^-30 is not a float32."""
    r = np.array([1.0, 0.0], dtype=np.float32)
    d = np.array([2.0**-30, 0.0], dtype=np.float32)
    G = ref.discounted_returns(r, d, 0.0)
    assert G.dtype == np.float64
    out = ref.td_target(r, d, np.array([1.0, 0.0], dtype=np.float32))
    assert out.dtype == np.float64 and out[0] == 1.0 + 2.0**-30


@pytest.mark.parametrize(
    "call",
    [
        lambda: ref.td_target(np.array([1 + 0j]), np.array([1.0]), np.array([1.0])),
        lambda: ref.td_error(np.array([1.0]), np.array([1.0]), 1.0, np.array([1j])),
        lambda: ref.discounted_returns(np.array([1.0, 1j]), np.array([0.5, 0.5])),
        lambda: ref.max_estimate(np.array([[1.0, 1j]])),
    ],
)
def test_complex_inputs_are_refused(call: Any) -> None:
    with pytest.raises(ValueError, match="must be real numbers, got dtype complex"):
        call()


# ---------------------------------------------------------------- td.py: actions
def test_one_row_and_an_action_outside_it() -> None:
    """A 1-D row of action values with one int action (the loops' common case) checks it."""
    q = np.array([1.0, 2.0, 3.0])
    assert ref.sarsa_td_error(q, 1, 0.0, 1.0, q, 2) == 3.0 - 2.0
    with pytest.raises(ValueError, match=r"^a_t = 3 is not an action in 0\.\.2$"):
        ref.sarsa_td_error(q, 1, 0.0, 1.0, q, 3)
    with pytest.raises(ValueError, match=r"^a_tm1 = -1 is not an action in 0\.\.2$"):
        ref.q_learning_td_error(q, -1, 0.0, 1.0, q)


def test_rows_with_one_scalar_action_are_refused() -> None:
    """A batch of rows (2, 3) needs one action per row: a single int is not broadcast."""
    q = np.arange(6.0).reshape(2, 3)
    with pytest.raises(ValueError, match=r"a_t must have shape \(2,\)"):
        ref.sarsa_td_error(q, np.array([0, 1]), np.zeros(2), np.ones(2), q, 1)
    with pytest.raises(ValueError, match=r"a_tm1 must have shape \(2,\)"):
        ref.q_learning_td_error(q, 0, np.zeros(2), np.ones(2), q)


def test_batches_whose_second_axis_is_not_the_actions() -> None:
    """Actions index the *last* axis: rows (2, 3, 4) take actions (2, 3) in 0..3."""
    q = np.arange(24.0).reshape(2, 3, 4)
    a = np.array([[0, 1, 2], [3, 3, 0]])
    picked = np.take_along_axis(q, a[..., None], axis=-1)[..., 0]
    out = ref.sarsa_td_error(q, a, np.zeros((2, 3)), np.zeros((2, 3)), q, a)
    np.testing.assert_array_equal(out, -picked)
    np.testing.assert_array_equal(
        ref.double_max_estimate(q, q), q.max(axis=-1)
    )  # the argmax of the last axis of q, valued by q
    with pytest.raises(ValueError, match=r"has actions outside 0\.\.3"):
        ref.sarsa_td_error(q, a + 1, np.zeros((2, 3)), np.zeros((2, 3)), q, a)


@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")
def test_actions_never_taken_may_hold_minus_infinity() -> None:
    """Expected SARSA sums p(a) q(a) over the actions with p(a) > 0 only (td.py, line "one
    never taken may hold -inf"): 0 * (-inf) would be nan."""
    out = ref.expected_sarsa_target(
        1.0, 0.5, np.array([-np.inf, 2.0]), np.array([0, 1.0])
    )
    assert out == 2.0


# ---------------------------------------------------------------- learning.py: when actions are chosen
def _stay_or_leave_env() -> TabularEnv:
    """State 0: action 0 stays in 0 with reward -10, action 1 ends the episode (state 1) with
    reward 0; gamma = 1/2."""
    P, R = np.zeros((2, 2, 2)), np.zeros((2, 2, 2))
    P[0, 0, 0], R[0, 0, 0] = 1.0, -10.0
    P[0, 1, 1] = 1.0
    P[1, :, 1] = 1.0
    return TabularEnv(P, R, np.array([1.0, 0.0]), np.array([False, True]), 0.5)


_STAY = np.array([[1.0, 0.0], [0.0, 0.0]])


@pytest.mark.parametrize(
    "algo",
    [
        lambda env, **kw: ref.sarsa(env, 1, np.random.default_rng(0), **kw),
        lambda env, **kw: ref.n_step_sarsa(env, 1, 1, np.random.default_rng(0), **kw),
    ],
    ids=["sarsa", "n_step_sarsa"],
)
def test_sarsa_draws_the_next_action_before_its_update(algo: Any) -> None:
    """Greedy (epsilon = 0), alpha = 1, from Q(0) = (1, 0). A_0 = 0 (stay, R = -10); A_1 is
    drawn from Q(0) = (1, 0) *before* Q(0, 0) is updated, so A_1 = 0 again; then
    Q(0, 0) <- -10 + 0.5 Q(0, A_1) = -9.5, so A_2 = 1 (leave, R = 0); Q(0, 0) <- -10 + 0.5 Q(0, 1)
    = -10 and Q(0, 1) <- 0. Three steps, return -20 (S&B's box "Sarsa"; "n-step Sarsa", whose
    update of S_tau comes after A_{tau+n} is drawn). Kills tau = t - n + 1 mutated to t - n - 1,
    t - n: updates that come late leave the stale Q(0, 0) = 1 greedy for longer."""
    res = algo(_stay_or_leave_env(), alpha=1.0, epsilon=0.0, Q0=_STAY.copy())
    np.testing.assert_array_equal(res.episode_lengths, [3])
    np.testing.assert_array_equal(res.episode_returns, [-20.0])
    np.testing.assert_array_equal(res.Q, [[-10.0, 0.0], [0.0, 0.0]])


# ---------------------------------------------------------------- learning.py: signatures and sampling
@pytest.mark.parametrize("name", ref.learning.__all__)
def test_options_are_keyword_only_and_the_data_positional_or_keyword(name: str) -> None:
    """The loops' signatures (a contract: students write functions with the reference's
    names and signatures, DESIGN.md "Grading"): the environment, the policy or n, the number
    of episodes and rng may be passed by name; everything after them only by name."""
    fn = getattr(ref, name)
    if isinstance(fn, type) or name == "greedy_rollout":
        return
    params = list(inspect.signature(fn).parameters.values())
    data = [p for p in params if p.kind is inspect.Parameter.POSITIONAL_OR_KEYWORD]
    options = [p for p in params if p.kind is inspect.Parameter.KEYWORD_ONLY]
    assert [p.name for p in data][-2:] == ["n_episodes", "rng"]
    assert data + options == params and options
    assert all(p.default is not inspect.Parameter.empty for p in options)


def test_the_loops_accept_their_data_by_name() -> None:
    env, rng = _self_loop_env(), np.random.default_rng(0)
    res = ref.td0_prediction(
        env=env, policy=_POLICY, n_episodes=1, rng=rng, max_steps=2
    )
    assert res.episode_lengths.tolist() == [2]
    res_q = ref.q_learning(env=env, n_episodes=1, rng=rng, max_steps=2)
    assert res_q.episode_lengths.tolist() == [2]
    with pytest.raises(TypeError):
        ref.q_learning(env, 1, rng, 0.5)  # type: ignore[call-arg]


def test_actions_are_drawn_in_proportion_to_a_row_that_sums_to_almost_one() -> None:
    """A policy row may sum to 1 within the validation's tolerance (1e-8); an action is drawn
    by inverse CDF at u * (the row's total), u = rng.random(). With the row (u, c - u) and
    c = 1 - 1e-9, u * c < u: action 0 (u / c > u would give action 1)."""
    u = np.random.default_rng(7).random()
    c = 1.0 - 1e-9
    cdf = np.cumsum([u, c - u])
    assert ref.learning._draw(cdf, np.random.default_rng(7)) == 0


# ---------------------------------------------------------------- learning.py: policies
def _two_step_env() -> TabularEnv:
    """0 -> 1 -> 2 (terminal) whatever the action, rewards: action a of state s pays s + a."""
    P, R = np.zeros((3, 2, 3)), np.zeros((3, 2, 3))
    P[0, :, 1] = P[1, :, 2] = P[2, :, 2] = 1.0
    R[0, :, 1], R[1, :, 2] = [0.0, 1.0], [1.0, 2.0]
    return TabularEnv(P, R, np.eye(3)[0], np.array([False, False, True]), 0.5)


@pytest.mark.parametrize(
    "loop", ["mc_prediction", "td0_prediction", "td_lambda_prediction"]
)
def test_a_deterministic_policy_is_its_one_hot_stochastic_policy(loop: str) -> None:
    """A policy of (S,) ints is the policy of (S, A) rows with a 1 at those actions: the same
    seed gives the same result (both are drawn by inverse CDF from the same rng)."""
    env, det = _two_step_env(), np.array([1, 0, 1])
    one_hot = np.eye(2)[det]
    args = (0.5,) if loop == "td_lambda_prediction" else ()
    fn = getattr(ref, loop)
    a = fn(env, *(det,) + args, 4, np.random.default_rng(3), alpha=0.5)
    b = fn(env, *(one_hot,) + args, 4, np.random.default_rng(3), alpha=0.5)
    np.testing.assert_array_equal(a.history, b.history)
    # action 1 in state 0, action 0 in state 1: rewards 1 + 1
    np.testing.assert_array_equal(a.episode_returns, [2.0] * 4)


@pytest.mark.parametrize(
    ("policy", "message"),
    [
        (np.array([0, 2, 1]), r"^policy has actions outside 0\.\.1$"),
        (np.array([0, 3, 1]), r"^policy has actions outside 0\.\.1$"),  # not only A
        (np.array([0, -1, 1]), r"^policy has actions outside 0\.\.1$"),
        (
            np.array([[1.0, 0.0], [0.5, 0.6], [1.0, 0.0]]),
            "^a stochastic policy must have rows that are probability distributions$",
        ),
        (
            np.array([[1.0, 0.0], [1.5, -0.5], [1.0, 0.0]]),
            "^a stochastic policy must have rows that are probability distributions$",
        ),
        (
            np.array([True, False, True]),
            r"^policy must be \(S,\) = \(3,\) ints or \(S, A\) = \(3, 2\) floats, got \(3,\)$",
        ),
        (
            np.array([0, 1]),
            r"^policy must be \(S,\) = \(3,\) ints or \(S, A\) = \(3, 2\) floats, got \(2,\)$",
        ),
        (
            np.ones((3, 1)),
            r"^policy must be \(S,\) = \(3,\) ints or \(S, A\) = \(3, 2\) floats, got \(3, 1\)$",
        ),
        (
            np.full((3, 3), 1.0 / 3.0),
            r"^policy must be \(S,\) = \(3,\) ints or \(S, A\) = \(3, 2\) floats, got \(3, 3\)$",
        ),
        (
            np.zeros((3, 2), dtype=np.int64),
            r"^policy must be \(S,\) = \(3,\) ints or \(S, A\) = \(3, 2\) floats, got \(3, 2\)$",
        ),
    ],
)
def test_bad_policies_are_refused(policy: np.ndarray, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        ref.td0_prediction(_two_step_env(), policy, 1, np.random.default_rng(0))


def test_a_stochastic_policy_that_sums_to_one_within_1e_8_is_accepted() -> None:
    pol = np.array([[1.0, 0.0], [0.5, 0.5 - 9e-9], [0.0, 1.0]])
    res = ref.td0_prediction(_two_step_env(), pol, 2, np.random.default_rng(0))
    assert res.episode_lengths.tolist() == [2, 2]


# ---------------------------------------------------------------- learning.py: action masks
class _MaskedEnv(TabularEnv):
    """_two_step_env with info["action_mask"]: in state 1 only action 0 is allowed."""

    def _with_mask(self, s: int, info: dict[str, Any]) -> dict[str, Any]:
        return {**info, "action_mask": np.array([1, 0] if s == 1 else [1, 1], np.int8)}

    def reset(self, *, seed: Any = None, options: Any = None) -> Any:
        s, info = super().reset(seed=seed, options=options)
        return s, self._with_mask(s, info)

    def step(self, action: Any) -> Any:
        s, r, term, trunc, info = super().step(action)
        return s, r, term, trunc, self._with_mask(s, info)


def _masked_env() -> _MaskedEnv:
    base = _two_step_env()
    return _MaskedEnv(base.P, base.R_sas, np.eye(3)[0], base.terminal, 0.5)


@pytest.mark.parametrize("name", ["q_learning", "sarsa", "expected_sarsa"])
def test_masked_actions_are_neither_taken_nor_bootstrapped_from(name: str) -> None:
    """Greedy, alpha = 1, Q0(1, 1) = 100 > Q0(1, 0) = 0, but action 1 is masked in state 1:
    A_0 is either action (Q0(0, .) ties), then A_1 = 0 in state 1, and every
    target maximizes (or averages) over the allowed action 0 only: Q(0, A_0) <- R + 0.5 Q0(1, 0)
    = A_0, and Q(1, 0) <- 1 (the last step's reward)."""
    Q0 = np.zeros((3, 2))
    Q0[1, 1] = 100.0
    res = getattr(ref, name)(
        _masked_env(), 1, np.random.default_rng(0), alpha=1.0, epsilon=0.0, Q0=Q0
    )
    a0 = int(res.initial_actions[0])
    assert res.episode_returns.tolist() == [a0 + 1.0]  # A_1 = 0 pays 1
    assert res.Q[0, a0] == float(a0) and res.Q[1, 0] == 1.0 and res.Q[1, 1] == 100.0


def test_double_q_learning_respects_masks() -> None:
    Q0 = np.zeros((3, 2))
    Q0[1, 1] = 100.0
    res = ref.double_q_learning(
        _masked_env(), 1, np.random.default_rng(0), alpha=1.0, epsilon=0.0, Q0=Q0
    )
    a0 = int(res.initial_actions[0])
    assert res.episode_returns.tolist() == [a0 + 1.0]
    # each step updated one of the two tables (Q is their mean): by a0 / 2 or 0 at (0, a0),
    # by 1 / 2 at (1, 0); Q0(1, 1) = 100 never entered a target
    assert res.Q[0, a0] in (a0 / 2, 0.0) and res.Q[1, 0] == 0.5 and res.Q[1, 1] == 100.0


@pytest.mark.parametrize(
    "mask",
    [np.array([0, 0], np.int8), np.array([1, 0, 1], np.int8), np.array([1], np.int8)],
    ids=str,
)
def test_bad_action_masks_are_refused(mask: np.ndarray) -> None:
    class Bad(_MaskedEnv):
        def _with_mask(self, s: int, info: dict[str, Any]) -> dict[str, Any]:
            return {**info, "action_mask": mask}

    base = _two_step_env()
    env = Bad(base.P, base.R_sas, np.eye(3)[0], base.terminal, 0.5)
    with pytest.raises(
        ValueError,
        match=r"info\['action_mask'\] must be a nonempty mask of shape \(2,\)",
    ):
        ref.q_learning(env, 1, np.random.default_rng(0))


# ---------------------------------------------------------------- learning.py: seeding
def test_the_environment_is_seeded_once_from_rng() -> None:
    """The first reset gets a seed drawn from rng (module docstring: "the environment's seed
    (the first reset is seeded from rng)"), from the whole 63-bit range, so that distinct
    rng seeds give distinct environment streams; later resets get None."""
    seen: list[Any] = []

    class Recording(TabularEnv):
        def reset(self, *, seed: Any = None, options: Any = None) -> Any:
            seen.append(seed)
            return super().reset(seed=seed, options=options)

    base = _two_step_env()
    env = Recording(base.P, base.R_sas, np.eye(3)[0], base.terminal, 0.5)
    firsts = []
    for k in range(20):
        seen.clear()
        ref.td0_prediction(env, np.array([0, 0, 0]), 3, np.random.default_rng(k))
        assert seen[1:] == [None, None] and isinstance(seen[0], int)
        # the first draw of rng, from the whole 63-bit range: the book's seeded runs (and
        # their printed numbers) stay the same from one version of the reference to the next
        assert seen[0] == int(np.random.default_rng(k).integers(2**63))
        firsts.append(seen[0])
    assert len(set(firsts)) == 20 and max(firsts) > 2**62 // 16


# ---------------------------------------------------------------- learning.py: gamma
@pytest.mark.parametrize(
    ("gamma", "expected"), [(None, 0.5), (0.9, 0.9), (1.0, 1.0), (0.0, 0.0)]
)
def test_gamma_defaults_to_the_environments_and_an_explicit_one_wins(
    gamma: float | None, expected: float
) -> None:
    """``gamma`` defaults to ``env.unwrapped.gamma`` (module docstring; 0.5 here), and a gamma
    passed wins, the edges 0 and 1 included. TD(0) with alpha = 1 and the policy "action 0":
    episode 1 sets V(1) = R(1, 0) = 1; episode 2 sets V(0) = R(0, 0) + gamma V(1) = gamma."""
    res = ref.td0_prediction(
        _two_step_env(),
        np.array([0, 0, 0]),
        2,
        np.random.default_rng(0),
        alpha=1.0,
        gamma=gamma,
    )
    assert res.V[0] == expected and res.V[1] == 1.0


# ---------------------------------------------------------------- td.py: input checks
R3, D3, V3 = np.array([1.0, 2.0, 3.0]), np.array([0.5, 0.5, 0.5]), np.zeros(3)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (
            lambda: ref.discounted_returns(R3, np.array([0.5, 2.0, 0.5])),
            r"^discount_t\[1\] = 2\.0 is not in \[0, 1\]$",
        ),
        (
            lambda: ref.discounted_returns(R3, np.array([0.5, -0.5, 0.5])),
            r"^discount_t\[1\] = -0\.5 is not in \[0, 1\]$",
        ),
        (
            lambda: ref.discounted_returns(R3, np.array([0.5, np.nan, 0.5])),
            r"^discount_t\[1\] = nan is not in \[0, 1\]$",
        ),
        (
            lambda: ref.n_step_return(R3, D3, np.zeros(4), 2),
            r"^v_t must have the shape of r_t \(3,\), got \(4,\)$",
        ),
        (
            lambda: ref.lambda_returns(R3, D3, np.zeros(2), 0.5),
            r"^v_t must have the shape of r_t \(3,\), got \(2,\)$",
        ),
        (
            lambda: ref.lambda_returns(R3, D3, V3, np.full(4, 0.5)),
            r"^lambda_ must be a scalar or have shape \(3,\), got \(4,\)$",
        ),
        (
            lambda: ref.lambda_returns(R3, D3, V3, np.full(2, 0.5)),
            r"^lambda_ must be a scalar or have shape \(3,\), got \(2,\)$",
        ),
        (
            lambda: ref.lambda_returns(R3, D3, V3, 1.5),
            r"^lambda_ must be in \[0, 1\], got 1\.5$",
        ),
        (
            lambda: ref.lambda_returns(R3, D3, V3, np.array([0.5, -0.5, 0.5])),
            r"^lambda_ must be in \[0, 1\], got array",
        ),
        (
            lambda: ref.sarsa_td_error(
                np.zeros((2, 3)),
                np.array([0, 1, 2]),
                np.zeros(2),
                np.ones(2),
                np.zeros((2, 3)),
                np.array([0, 1]),
            ),  # fmt: skip
            r"^a_tm1 must have shape \(2,\) \(one action per row of q\), got \(3,\)$",
        ),
        (
            lambda: ref.max_estimate(np.zeros((2, 0))),
            r"^q_hat needs a last axis of actions, got shape \(2, 0\)$",
        ),
        (
            lambda: ref.max_estimate(3.0),
            r"^q_hat needs a last axis of actions, got shape \(\)$",
        ),
        (
            lambda: ref.expected_sarsa_target(0.0, 1.0, np.zeros(2), np.full(3, 1 / 3)),
            r"^probs_t must have the shape of q_t \(2,\), got \(3,\)$",
        ),
        (
            lambda: ref.expected_sarsa_target(0.0, 1.0, np.zeros(3), np.full(2, 0.5)),
            r"^probs_t must have the shape of q_t \(3,\), got \(2,\)$",
        ),
    ],
)
def test_td_input_checks_name_what_is_wrong(call: Any, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        call()


def test_td_edges_are_accepted() -> None:
    """discount 0 and 1, lambda 0 and 1 (scalar or one per step) are valid."""
    np.testing.assert_array_equal(
        ref.discounted_returns(R3, np.array([1.0, 0.0, 1.0])), [3.0, 2.0, 3.0]
    )
    np.testing.assert_array_equal(
        ref.lambda_returns(R3, D3, V3, np.array([0.0, 1.0, 0.0])),
        ref.lambda_returns(R3, D3, V3, np.array([0.0, 1.0, 0.0]).tolist()),
    )
    np.testing.assert_array_equal(ref.lambda_returns(R3, D3, V3, 1), [2.75, 3.5, 3.0])


# ---------------------------------------------------------------- learning.py: results
@pytest.mark.parametrize("name", sorted(LOOPS))
def test_results_are_frozen_and_read_only(name: str) -> None:
    """The results are frozen dataclasses of read-only arrays (learning.py, ``_frozen``)."""
    res = LOOPS[name](_self_loop_env(), 2)
    for field in dataclasses.fields(res):
        value = getattr(res, field.name)
        assert isinstance(value, np.ndarray) and not value.flags.writeable, field.name
        with pytest.raises(ValueError, match="read-only"):
            value[...] = 0
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(res, field.name, value)


def test_results_built_by_hand_copy_their_inputs() -> None:
    """A result copies what it is given (lists too) and leaves the caller's arrays writeable."""
    Q = np.array([[1.0, 3.0, 2.0], [5.0, 4.0, 0.0]])
    res = ref.ControlResult(Q, [1.0, 2.0], [1, 2], [0, 1])
    assert Q.flags.writeable and res.Q is not Q
    Q[0, 0] = 9.0
    assert res.Q[0, 0] == 1.0
    assert res.episode_returns.tolist() == [1.0, 2.0]
    V = np.zeros(2)
    pred = ref.PredictionResult(V, [V, V], [0.0], [1])
    assert V.flags.writeable and pred.history.shape == (2, 2)


def test_control_result_policy_and_values_are_per_state() -> None:
    """policy = argmax_a Q(s, a) (ties to the lowest action), V = max_a Q(s, a): one entry per
    state, here 2 states and 3 actions."""
    Q = np.array([[1.0, 3.0, 3.0], [5.0, 4.0, 0.0]])
    res = ref.ControlResult(Q, [0.0], [1], [0])
    assert res.policy.tolist() == [1, 0] and res.policy.dtype == np.int64
    assert res.V.tolist() == [3.0, 5.0]


def test_tabular_dqn_result_has_an_empty_history_by_default() -> None:
    res = ref.TabularDQNResult(np.zeros((2, 3)), [0.0], [1], [0])
    assert res.Q_history.shape == (0, 0, 0) and not res.Q_history.flags.writeable


def test_greedy_rollout_stops_after_1000_steps_by_default() -> None:
    """The signature's default, max_steps = 1_000: on a state that never terminates the path
    has the start and 1000 more states, and the return is 1000 rewards of 1."""
    path, total = ref.greedy_rollout(_self_loop_env(), np.zeros((1, 1)), 0)
    assert len(path) == 1001 and total == 1000.0


def test_greedy_rollout_stops_at_termination() -> None:
    path, total = ref.greedy_rollout(_two_step_env(), np.zeros((3, 2)), 0)
    assert path == [0, 1, 2] and total == 1.0  # rewards 0 + 1 of action 0


def test_monte_carlo_bootstraps_a_truncated_episode() -> None:
    """Every episode is one step truncated by max_steps, so the return bootstraps from V(S_1)
    (learning.py, "a truncated episode's returns bootstrap from V(S_T)"): with alpha = 1/2,
    V <- V + (1 + V/2 - V)/2, whose fixed point is 2 (1 if the end were a termination)."""
    res = ref.mc_prediction(
        _self_loop_env(), _POLICY, 200, np.random.default_rng(0), alpha=0.5, max_steps=1
    )
    assert res.V[0] == pytest.approx(2.0, abs=1e-9)


def test_initial_values_are_not_modified_and_may_be_lists() -> None:
    """V0 / Q0 are copied (DESIGN.md: inputs are never modified), and lists are accepted."""
    env, rng = _self_loop_env(), np.random.default_rng(0)
    V0, Q0 = np.full(1, 0.25), np.full((1, 1), 0.25)
    for fn in (ref.mc_prediction, ref.td0_prediction):
        fn(env, _POLICY, 2, rng, V0=V0, max_steps=2)
        fn(env, _POLICY, 2, rng, V0=[0.25], max_steps=2)
    ref.n_step_td_prediction(env, _POLICY, 2, 2, rng, V0=V0, max_steps=2)
    ref.td_lambda_prediction(env, _POLICY, 0.5, 2, rng, V0=V0, max_steps=2)
    ref.lambda_return_prediction(env, _POLICY, 0.5, 2, rng, V0=V0, max_steps=2)
    for control in (
        ref.sarsa,
        ref.expected_sarsa,
        ref.q_learning,
        ref.double_q_learning,
    ):
        control(env, 2, rng, Q0=Q0, max_steps=2)
        control(env, 2, rng, Q0=[[0.25]], max_steps=2)
    ref.n_step_sarsa(env, 2, 2, rng, Q0=Q0, max_steps=2)
    ref.tabular_dqn(env, 2, rng, Q0=Q0, max_steps=2, batch_size=1)
    assert V0.tolist() == [0.25] and Q0.tolist() == [[0.25]]
    assert V0.flags.writeable and Q0.flags.writeable


def test_scalars_and_lists_are_numbers_but_booleans_are_not() -> None:
    """Python numbers and lists convert to floats; a bool is refused (``_real``), and so is a
    bool action (``_select``)."""
    assert ref.td_target(1, 0.5, 2) == 2.0
    np.testing.assert_array_equal(ref.td_target([1.0, 2.0], [1, 1], [1.0, 1.0]), [2, 3])
    with pytest.raises(ValueError, match=r"^r_t must be real numbers, got dtype bool$"):
        ref.td_target(True, 0.5, 2.0)
    with pytest.raises(ValueError, match=r"^v_t must be real numbers, got dtype bool$"):
        ref.td_error(0.0, 1.0, 0.5, np.True_)
    q = np.array([1.0, 2.0, 3.0])
    with pytest.raises(
        ValueError, match=r"^a_tm1 must be integer actions, got dtype bool$"
    ):
        ref.q_learning_td_error(q, True, 0.0, 1.0, q)
    assert ref.q_learning_td_error(q, np.int64(1), 0.0, 1.0, q) == 1.0


E3 = np.zeros(3)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (
            lambda: ref.td_target(np.array(["a"]), 1.0, 1.0),
            r"^r_t must be real numbers, got dtype <U1$",
        ),
        (
            lambda: ref.discounted_returns(np.zeros((2, 2)), np.zeros((2, 2))),
            r"^r_t must be a non-empty 1-D array \(one reward per transition\), got shape \(2, 2\)$",
        ),
        (
            lambda: ref.discounted_returns(np.zeros(0), np.zeros(0)),
            r"got shape \(0,\)$",
        ),
        (lambda: ref.discounted_returns(1.0, 0.5), r"got shape \(\)$"),
        (
            lambda: ref.discounted_returns(R3, np.full(4, 0.5)),
            r"^discount_t must have the shape of r_t \(3,\), got \(4,\)$",
        ),
        (
            lambda: ref.discounted_returns(R3, np.full(2, 0.5)),
            r"^discount_t must have the shape of r_t \(3,\), got \(2,\)$",
        ),
        (
            lambda: ref.discounted_returns(R3, np.array([0.5, np.inf, 0.5])),
            r"^discount_t\[1\] = inf is not in \[0, 1\]$",
        ),
        (
            lambda: ref.n_step_return(R3, D3, V3, 0),
            r"^n must be a positive integer, got 0$",
        ),
        (
            lambda: ref.n_step_return(R3, D3, V3, 2.5),
            r"^n must be a positive integer, got 2\.5$",
        ),
        (
            lambda: ref.n_step_return(R3, D3, V3, True),
            r"^n must be a positive integer, got True$",
        ),
        (
            lambda: ref.expected_sarsa_target(
                0.0, 1.0, np.zeros(2), np.array([0.5, 0.6])
            ),
            r"^probs_t must be probability distributions over the last axis$",
        ),
        (
            lambda: ref.expected_sarsa_target(
                0.0, 1.0, np.zeros(2), np.array([1.5, -0.5])
            ),
            r"^probs_t must be probability distributions over the last axis$",
        ),
        (
            lambda: ref.accumulating_trace(0.0, 0, 0.5, 0.5),
            r"^e_tm1 must be an array of traces \(one per state or state-action pair\)$",
        ),
        (
            lambda: ref.accumulating_trace(E3, (0, 1), 0.5, 0.5),
            r"^index \(0, 1\) is not an entry of traces of shape \(3,\)$",
        ),
        (
            lambda: ref.replacing_trace(np.zeros((2, 2)), 1, 0.5, 0.5),
            r"^index 1 is not an entry of traces of shape \(2, 2\)$",
        ),
        (
            lambda: ref.accumulating_trace(E3, 5, 0.5, 0.5),
            r"^index 5 is not an entry of traces of shape \(3,\)$",
        ),
        (
            lambda: ref.accumulating_trace(E3, 3, 0.5, 0.5),
            r"^index 3 is not an entry of traces of shape \(3,\)$",
        ),
        (
            lambda: ref.accumulating_trace(E3, -1, 0.5, 0.5),
            r"^index -1 is not an entry of traces of shape \(3,\)$",
        ),
        (
            lambda: ref.accumulating_trace(E3, 1, 0.5, 1.5),
            r"^discount_t and lambda_ must be in \[0, 1\], got 0\.5 and 1\.5$",
        ),
        (
            lambda: ref.replacing_trace(E3, 1, 2.0, 0.5),
            r"^discount_t and lambda_ must be in \[0, 1\], got 2\.0 and 0\.5$",
        ),
        (
            lambda: ref.double_max_estimate(np.zeros((2, 3)), np.zeros((2, 4))),
            r"^q_selector and q_value must have one shape, got \(2, 3\) and \(2, 4\)$",
        ),
        (
            lambda: ref.double_max_estimate(np.zeros((2, 4)), np.zeros((2, 3))),
            r"^q_selector and q_value must have one shape, got \(2, 4\) and \(2, 3\)$",
        ),
    ],
)
def test_more_td_input_checks(call: Any, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        call()


def test_more_td_edges_are_accepted() -> None:
    """Action 0 and A - 1, traces with lambda = 1 and discount 1, an (S, A) trace entry."""
    q = np.array([1.0, 2.0, 3.0])
    assert ref.sarsa_td_error(q, 0, 0.0, 1.0, q, 2) == 2.0
    np.testing.assert_array_equal(
        ref.accumulating_trace(E3 + 1, 2, 1.0, 1.0), [1, 1, 2]
    )
    np.testing.assert_array_equal(ref.replacing_trace(E3 + 1, 0, 1.0, 1.0), [1, 1, 1])
    np.testing.assert_array_equal(
        ref.accumulating_trace(np.zeros((2, 2)), (1, 0), 0.0, 1.0), [[0, 0], [1, 0]]
    )


def test_documented_defaults() -> None:
    """The signatures' defaults (the API students copy): constant step sizes 0.1 for the
    prediction loops and 0.5 for the control loops, epsilon 0.1, max_steps MAX_STEPS, and
    tabular_dqn's batch 32, buffer 10_000, target copy every 100 steps, alpha 0.1."""

    def defaults(fn: Any) -> dict[str, Any]:
        return {
            k: p.default
            for k, p in inspect.signature(fn).parameters.items()
            if p.default is not inspect.Parameter.empty
        }

    for name in ("td0_prediction", "n_step_td_prediction", "td_lambda_prediction"):
        assert defaults(getattr(ref, name))["alpha"] == 0.1
    assert defaults(ref.lambda_return_prediction)["alpha"] == 0.1
    assert defaults(ref.mc_prediction)["alpha"] is None
    for name in (
        "sarsa",
        "expected_sarsa",
        "q_learning",
        "double_q_learning",
        "n_step_sarsa",
    ):
        d = defaults(getattr(ref, name))
        assert (d["alpha"], d["epsilon"], d["gamma"], d["Q0"]) == (0.5, 0.1, None, None)
        assert d["max_steps"] == ref.learning.MAX_STEPS == 10_000
    d = defaults(ref.tabular_dqn)
    assert (d["alpha"], d["epsilon"], d["batch_size"], d["buffer_size"]) == (
        0.1,
        0.1,
        32,
        10_000,
    )
    assert (d["target_every"], d["double"]) == (100, False)


def test_n_step_sarsa_with_n_1_counts_visits_as_sarsa_does() -> None:
    """With n = 1 and step size 1/N(s, a), n-step SARSA is SARSA (same random numbers): the
    visit counts N(s, a) grow by one per update in both."""
    env = _stay_or_leave_env()
    kw = {"alpha": ref.inverse_schedule(), "epsilon": 0.5, "Q0": _STAY.copy()}
    a = ref.sarsa(env, 30, np.random.default_rng(1), **kw)
    b = ref.n_step_sarsa(env, 1, 30, np.random.default_rng(1), **kw)
    np.testing.assert_array_equal(a.episode_lengths, b.episode_lengths)
    np.testing.assert_allclose(a.Q, b.Q, rtol=0, atol=1e-12)


def test_actions_far_outside_the_rows_are_refused() -> None:
    """An action beyond A (not only A itself), in one row or in a batch, and the shape of the
    actions a batch of (2, 3, 4) rows needs."""
    q = np.array([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match=r"^a_t = 5 is not an action in 0\.\.2$"):
        ref.sarsa_td_error(q, 1, 0.0, 1.0, q, 5)
    rows = np.zeros((2, 3))
    with pytest.raises(
        ValueError, match=r"^a_t = \[0, 7\] has actions outside 0\.\.2$"
    ):
        ref.sarsa_td_error(rows, np.array([0, 1]), 0.0, 1.0, rows, np.array([0, 7]))
    q3 = np.zeros((2, 3, 4))
    with pytest.raises(
        ValueError, match=r"^a_tm1 must have shape \(2, 3\) \(one action"
    ):
        ref.q_learning_td_error(q3, np.zeros(3, dtype=int), 0.0, 1.0, q3)


@pytest.mark.parametrize("loop", ["td_lambda_prediction", "lambda_return_prediction"])
@pytest.mark.parametrize("lam", [-0.5, -1e-12, 1.5])
def test_a_lambda_outside_0_1_is_refused_by_the_lambda_loops(
    loop: str, lam: float
) -> None:
    """lambda_ in [0, 1] (S&B section 12.1): a negative lambda is refused as well as one above
    1, before any episode is run (so also with n_episodes = 0, where td.lambda_returns, which
    checks lambda_ too, is never called). Kills ``-1.0 <= float(lambda_)`` in
    lambda_return_prediction."""
    for n_episodes in (0, 1):
        with pytest.raises(
            ValueError, match=rf"^lambda_ must be in \[0, 1\], got {lam!r}$"
        ):
            getattr(ref, loop)(
                _self_loop_env(), _POLICY, lam, n_episodes, np.random.default_rng(0)
            )


#: The loops whose alpha may be a schedule (tabular_dqn's is one float), each run with
#: ``alpha`` for 2 episodes of at most 3 steps on the self-loop.
SCHEDULED: dict[str, Callable[[Any], Any]] = {
    "mc_prediction": lambda a: ref.mc_prediction(
        _self_loop_env(), _POLICY, 2, np.random.default_rng(0), alpha=a, max_steps=3
    ),
    "td0_prediction": lambda a: ref.td0_prediction(
        _self_loop_env(), _POLICY, 2, np.random.default_rng(0), alpha=a, max_steps=3
    ),
    "n_step_td_prediction": lambda a: ref.n_step_td_prediction(
        _self_loop_env(), _POLICY, 2, 2, np.random.default_rng(0), alpha=a, max_steps=3
    ),
    **{
        name: (
            lambda a, name=name: getattr(ref, name)(
                _self_loop_env(),
                _POLICY,
                0.5,
                2,
                np.random.default_rng(0),
                alpha=a,
                max_steps=3,
            )
        )
        for name in ("td_lambda_prediction", "lambda_return_prediction")
    },
    **{
        name: (
            lambda a, name=name: getattr(ref, name)(
                _self_loop_env(), 2, np.random.default_rng(0), alpha=a, max_steps=3
            )
        )
        for name in ("sarsa", "expected_sarsa", "q_learning", "double_q_learning")
    },
    "n_step_sarsa": lambda a: ref.n_step_sarsa(
        _self_loop_env(), 2, 2, np.random.default_rng(0), alpha=a, max_steps=3
    ),
}


@pytest.mark.parametrize("bad", [-0.1, -1e-300, 0.0, 1.5])
@pytest.mark.parametrize("name", sorted(SCHEDULED))
def test_a_schedule_that_leaves_0_1_is_refused_when_it_is_used(
    name: str, bad: float
) -> None:
    """Every loop takes its step size from the schedule through ``_step_size``, which refuses
    a value outside (0, 1]: a negative step, a zero one and one above 1 alike. Kills
    ``0.0 != a <= 1.0``, which lets a negative step size through."""
    with pytest.raises(
        ValueError, match=rf"^the step size alpha\(0\) = {bad!r} is not in \(0, 1\]$"
    ):
        SCHEDULED[name](lambda t: bad)
    SCHEDULED[name](lambda t: 1.0)  # the upper edge is a step size


@pytest.mark.parametrize("start", [(1, 0), (-1, 0), (0, 1), (0, -1)])
def test_discrete_spaces_that_do_not_start_at_0_are_refused(
    start: tuple[int, int],
) -> None:
    """States and actions are table indices 0..n-1, so a Discrete space starting elsewhere
    (above or below 0) is refused. Kills ``int(obs.start) > 0`` and ``< 0`` in ``_sizes``."""
    from gymnasium import spaces

    env = _self_loop_env()
    env.observation_space = spaces.Discrete(1, start=start[0])
    env.action_space = spaces.Discrete(1, start=start[1])
    with pytest.raises(ValueError, match=r"^the Discrete spaces must start at 0$"):
        ref.q_learning(env, 1, np.random.default_rng(0))


@pytest.mark.parametrize("n", [2.5, 1.0, "2", 0, -1])
def test_the_n_step_loops_refuse_an_n_that_is_not_a_positive_integer(n: Any) -> None:
    """n counts steps, at least one: 2.5, the float 1.0, a string, 0 and -1 are refused, by
    n-step SARSA and n-step TD alike. Kills ``isinstance(n, bool) and not isinstance(n,
    numbers.Integral)`` in both, and n-step SARSA's ``n < 0``."""
    with pytest.raises(ValueError, match=r"^n must be a positive integer, got "):
        ref.n_step_sarsa(_self_loop_env(), n, 1, np.random.default_rng(0))
    with pytest.raises(ValueError, match=r"^n must be a positive integer, got "):
        ref.n_step_td_prediction(
            _self_loop_env(), _POLICY, n, 1, np.random.default_rng(0)
        )


def _schedule_arguments(run: Callable[[Any], Any]) -> list[int]:
    """The counts with which ``run(alpha)`` calls its schedule alpha (a constant 0.5)."""
    seen: list[int] = []

    def alpha(t: int) -> float:
        seen.append(int(t))
        return 0.5

    run(alpha)
    return seen


def test_double_q_learning_counts_each_tables_updates_one_by_one() -> None:
    """The step size of an update of table i at (s, a) is alpha(N_i(s, a)), N_i the number of
    earlier updates of table i at (s, a) (van Hasselt 2010, Algorithm 1, with a count per
    table). On one state and one action every update is at (0, 0), so the schedule sees 0, 1,
    2, ... of each table: each count k > 0 is passed at most as often as k - 1, and 0 is
    passed once or twice. Kills ``counts[i][s, a] += 2`` (0, 2, 4, ...)."""
    seen = _schedule_arguments(
        lambda alpha: ref.double_q_learning(
            _self_loop_env(), 20, np.random.default_rng(0), alpha=alpha, max_steps=1
        )
    )
    tally = np.bincount(seen)
    assert len(seen) == 20 and 1 <= tally[0] <= 2, seen
    assert np.all(tally[1:] <= tally[:-1]) and np.all(tally > 0), seen


def test_a_batch_with_action_minus_1_is_refused() -> None:
    """-1 is not an action (numpy would read it as the last one): refused in a batch as in a
    single row. Kills ``idx < -1`` in ``td._select``."""
    rows = np.zeros((2, 3))
    with pytest.raises(
        ValueError, match=r"^a_t = \[0, -1\] has actions outside 0\.\.2$"
    ):
        ref.sarsa_td_error(rows, np.array([0, 1]), 0.0, 1.0, rows, np.array([0, -1]))
    with pytest.raises(ValueError, match=r"^a_t = -1 is not an action in 0\.\.2$"):
        ref.sarsa_td_error(rows[0], 1, 0.0, 1.0, rows[0], -1)


@pytest.mark.parametrize(
    ("discounts", "message"),
    [
        ([0.0, 0.5, 2.0], r"^discount_t\[2\] = 2\.0 is not in \[0, 1\]$"),
        ([1.0, 0.5, -0.5], r"^discount_t\[2\] = -0\.5 is not in \[0, 1\]$"),
        ([0.0, 1.0, np.nan], r"^discount_t\[2\] = nan is not in \[0, 1\]$"),
        # two bad entries: the first is named, not the last
        ([0.5, 2.0, 0.5, 3.0], r"^discount_t\[1\] = 2\.0 is not in \[0, 1\]$"),
    ],
)
def test_a_bad_discount_is_named_after_edges_0_and_1(
    discounts: list[float], message: str
) -> None:
    """Discounts of exactly 0 and 1 are valid, so the message names the later bad entry, not
    an edge before it, and of two bad entries the first. Kills ``d > 0``, ``d < 1`` and
    ``[-1]`` in the index that ``_sequence`` reports."""
    with pytest.raises(ValueError, match=message):
        ref.discounted_returns(np.zeros(len(discounts)), np.array(discounts))


@pytest.mark.parametrize("n_episodes", [2.5, 1.0, True])
def test_a_number_of_episodes_that_is_not_an_integer_is_refused(
    n_episodes: Any,
) -> None:
    """n_episodes counts episodes: 2.5, the float 1.0 and True are refused like -1. Kills
    ``isinstance(n, bool) and not isinstance(n, numbers.Integral)`` in ``_count``."""
    with pytest.raises(
        ValueError, match=r"^n_episodes must be a nonnegative integer, got "
    ):
        ref.q_learning(_self_loop_env(), n_episodes, np.random.default_rng(0))


@pytest.mark.parametrize("trace", ["accumulating_trace", "replacing_trace"])
@pytest.mark.parametrize(("d", "lam"), [(-0.5, 0.5), (0.5, -0.5), (-1e-300, 1.0)])
def test_a_negative_discount_or_lambda_is_refused_by_the_traces(
    trace: str, d: float, lam: float
) -> None:
    """discount_t and lambda_ in [0, 1] (S&B equation (12.5)): negative ones are refused as
    well as ones above 1. Kills ``-1.0 <= d`` and ``-1.0 <= lam`` in ``_trace_args``."""
    with pytest.raises(
        ValueError, match=r"^discount_t and lambda_ must be in \[0, 1\], got "
    ):
        getattr(ref, trace)(E3, 1, d, lam)


@pytest.mark.parametrize(
    ("loop", "name", "table", "shape"),
    [
        ("td0_prediction", "V0", np.zeros(2), r"\(1,\)"),
        ("td0_prediction", "V0", np.zeros((1, 1)), r"\(1,\)"),
        ("q_learning", "Q0", np.zeros((1, 2)), r"\(1, 1\)"),
        ("q_learning", "Q0", np.zeros((2, 1)), r"\(1, 1\)"),
        ("q_learning", "Q0", np.zeros(1), r"\(1, 1\)"),
    ],
)
def test_initial_tables_of_a_larger_or_other_shape_are_refused(
    loop: str, name: str, table: np.ndarray, shape: str
) -> None:
    """V0 has shape (S,) and Q0 (S, A): a larger table, or one with another number of axes,
    is refused (not only a smaller one). Kills ``arr.shape < shape`` in ``_table``."""
    env = _self_loop_env()
    args = (env, _POLICY, 1) if loop == "td0_prediction" else (env, 1)
    with pytest.raises(
        ValueError,
        match=rf"^{name} must be a finite array of shape {shape}, got shape ",
    ):
        getattr(ref, loop)(*args, np.random.default_rng(0), **{name: table})


@pytest.mark.parametrize("option", ["alpha", "epsilon"])
@pytest.mark.parametrize("value", [True, "0.5", np.inf])
def test_options_that_are_neither_numbers_nor_schedules_are_refused(
    option: str, value: Any
) -> None:
    """alpha and epsilon are a real number or a schedule t -> value: a bool (which Python
    counts as an integer), a string or an infinite number is refused, not read as 1.0.
    Kills ``isinstance(x, bool) and not isinstance(x, numbers.Real)`` in ``_schedule``."""
    with pytest.raises(
        ValueError, match=rf"^{option} must be a number or a schedule t -> value, got "
    ):
        ref.q_learning(_self_loop_env(), 1, np.random.default_rng(0), **{option: value})


@pytest.mark.parametrize("gamma", [True, "0.5", -0.5, -1e-300, 1.5, np.nan])
def test_a_gamma_that_is_not_a_number_in_0_1_is_refused(gamma: Any) -> None:
    """gamma is a real number in [0, 1]: a bool, a string that float() would read, or a
    number outside [0, 1] (below 0 as above 1) is refused. Kills ``and not isinstance(gamma,
    numbers.Real)`` and ``-1.0 <= float(gamma)`` in ``_gamma``."""
    with pytest.raises(ValueError, match=r"^gamma must be a number in \[0, 1\], got "):
        ref.q_learning(_self_loop_env(), 1, np.random.default_rng(0), gamma=gamma)


@pytest.mark.parametrize("alpha", [True, 0.0, -0.5, np.inf])
def test_tabular_dqn_refuses_an_alpha_that_is_not_a_positive_number(alpha: Any) -> None:
    """tabular_dqn's alpha is one positive finite number (its optimizer's step): True, which
    Python counts as 1, is refused too, and up front: also with n_episodes = 0, where the
    update (``dqn.linear_dqn_step``, which checks alpha as well) never runs. Kills ``and not
    isinstance(alpha, numbers.Real)``."""
    for n_episodes in (0, 1):
        with pytest.raises(
            ValueError, match=r"^alpha must be a positive finite number, got "
        ):
            ref.tabular_dqn(
                _self_loop_env(), n_episodes, np.random.default_rng(0), alpha=alpha
            )


@pytest.mark.parametrize("loop", ["n_step_sarsa", "n_step_td_prediction"])
def test_the_n_step_loops_pass_the_visit_count_to_the_schedule(loop: str) -> None:
    """The n-step loops' step size at S_tau (and A_tau) is alpha(N), N the number of earlier
    updates there. On one state and one action every update is at the same place, so the
    schedule sees 0, 1, 2, ... in order: 4 episodes of 3 steps, 12 updates. Kills
    ``N[st, at] += 2`` in n_step_sarsa, ``N[s_tau] += 2`` and ``+= 0`` in
    n_step_td_prediction."""
    data = () if loop == "n_step_sarsa" else (_POLICY,)
    seen = _schedule_arguments(
        lambda alpha: getattr(ref, loop)(
            _self_loop_env(),
            *data,
            2,
            4,
            np.random.default_rng(0),
            alpha=alpha,
            max_steps=3,
        )
    )
    assert seen == list(range(len(seen))) and len(seen) == 12, seen
