"""The jitted off-policy agents on the jax.numpy Pendulum: the tanh-Gaussian log-density in
jax.numpy equals the numpy one, bad configurations are refused, a run is deterministic for a
seed, a short run improves on the initial policy, the learning curve records the mean return
of the deterministic policy at each checkpoint (an independent evaluation agrees, and
evaluating or chunking the run does not change the training), steps to threshold is the
first checkpoint at or above -200, and the Gymnasium evaluation applies the deterministic
action of the training code (fast); TD3 and SAC solve Pendulum-v1 (slow).

The slow tests are marked ``slow_deep`` (skipped by the default run; ``pytest -m slow_deep``):
TD3 (``DDPGConfig()``, ``td3=True``) and SAC (``SACConfig()``), 20,000 environment steps
each (1,000 of them uniformly random), seeds 0, 1, 2; the mean return of the deterministic
policy over 100 episodes of Gymnasium's own Pendulum-v1 (seeds 0-99) must be >= -200 (about
-150 is the published level for SAC; a policy that does not swing up scores -1,000 to
-1,500). Measured on 2 shared cores (load average 2-4), seeds 0 / 1 / 2, training seconds
the first seed's including the compilation (3-5 s):
- TD3: -144.6 / -141.1 / -140.4; 8.6 / 4.1 / 3.8 s (with 15,000 steps seed 0 reached only
  -194.3, hence 20,000).
- SAC: -140.9 / -140.8 / -139.1; 9.1 / 6.2 / 6.3 s (with 15,000 steps: -142.0 / -141.4 / -139.1).
The evaluation of 100 episodes takes 0.3 s; all 6 slow tests: 46 s. DDPG (``td3=False``)
reached -141.1 / -148.1 on seeds 0 / 1 with 15,000 steps.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from reference import continuous_control as cc
from reference import offpolicy_agents as opa
from reference.envs.jax_envs import (
    PENDULUM_MAX_STEPS,
    PENDULUM_MAX_TORQUE,
    PendulumState,
    pendulum_reset,
    pendulum_step,
)
from reference.nets import init_mlp, mlp
from reference.offpolicy_agents import (
    DDPGConfig,
    OffPolicyResult,
    SACConfig,
    deterministic_action,
    greedy_returns_gymnasium_pendulum,
    train_ddpg,
    train_sac,
)

# --------------------------------------------------------------------------- the jax/numpy pin

B, A = 3, 2
JIT = {
    name: jax.jit(getattr(opa, name))
    for name in ("gaussian_log_prob", "tanh_log_det_jacobian")
}
JIT["tanh_gaussian_log_prob"] = jax.jit(opa.tanh_gaussian_log_prob)


@given(
    hnp.arrays(np.float64, (B, A), elements=st.floats(-30.0, 30.0)),
    hnp.arrays(np.float64, (B, A), elements=st.floats(-5.0, 5.0)),
    hnp.arrays(np.float64, (B, A), elements=st.floats(-5.0, 2.0)),
)
def test_tanh_gaussian_log_prob_matches_numpy(
    u: np.ndarray, mean: np.ndarray, log_std: np.ndarray
) -> None:
    """In float64 the jax functions equal their numpy namesakes of reference.continuous_control
    to 1e-12 relative to the result's scale (the same float64 operations, softplus computed as
    log1p(exp(-|x|)) + max(x, 0) by jax and as logaddexp by numpy: a few roundings of 1e-16).
    |u| up to 30 reaches the region where the naive log(1 - tanh(u)^2) is -inf."""
    inputs = (u.copy(), mean.copy(), log_std.copy())
    with jax.enable_x64(True):
        pairs = [
            (
                JIT["gaussian_log_prob"](u, mean, log_std),
                cc.gaussian_log_prob(u, mean, log_std),
            ),
            (JIT["tanh_log_det_jacobian"](u), cc.tanh_log_det_jacobian(u)),
            (
                JIT["tanh_gaussian_log_prob"](u, mean, log_std),
                cc.tanh_gaussian_log_prob(u, mean, log_std),
            ),
        ]
        for got, want in pairs:
            assert np.asarray(got).dtype == np.float64 and np.all(np.isfinite(want))
            scale = 1.0 + float(np.max(np.abs(want)))
            np.testing.assert_allclose(
                np.asarray(got), want, rtol=0, atol=1e-12 * scale
            )
    for x, x0 in zip((u, mean, log_std), inputs, strict=True):
        np.testing.assert_array_equal(x, x0)


# --------------------------------------------------------------------------- validation


@pytest.mark.parametrize(
    ("cls", "field", "value"),
    [
        (DDPGConfig, "total_steps", 0),
        (DDPGConfig, "batch_size", 0),
        (DDPGConfig, "buffer_size", -1),
        (DDPGConfig, "gamma", 1.5),
        (DDPGConfig, "tau", 0.0),
        (DDPGConfig, "lr_actor", 0.0),
        (DDPGConfig, "lr_critic", float("nan")),
        (DDPGConfig, "learning_starts", 20_000),
        (DDPGConfig, "learning_starts", -1),
        (DDPGConfig, "exploration_noise", -0.1),
        (DDPGConfig, "policy_noise", float("inf")),
        (DDPGConfig, "noise_clip", -1.0),
        (DDPGConfig, "policy_delay", 0),
        (DDPGConfig, "td3", 1),
        (DDPGConfig, "hidden", ()),
        (DDPGConfig, "hidden", (64, 0)),
        (DDPGConfig, "eval_every", 0),
        (DDPGConfig, "eval_episodes", 2.0),
        (SACConfig, "eval_every", True),
        (SACConfig, "eval_episodes", 0),
        (SACConfig, "gamma", -0.1),
        (SACConfig, "tau", 1.5),
        (SACConfig, "lr_alpha", -1e-3),
        (SACConfig, "init_alpha", 0.0),
        (SACConfig, "target_entropy", float("nan")),
        (SACConfig, "total_steps", 2.5),
        (SACConfig, "hidden", [64, 64]),
    ],
)
def test_bad_configs_are_refused_naming_the_field(
    cls: Any, field: str, value: Any
) -> None:
    """Each bad value raises before any compilation, and the message names the field."""
    train = train_ddpg if cls is DDPGConfig else train_sac
    with pytest.raises(ValueError, match=rf"{cls.__name__}\.{field} must be"):
        train(dataclasses.replace(cls(), **{field: value}), 0)


@pytest.mark.parametrize("seed", [-1, 1.0, True])
def test_bad_seeds_are_refused(seed: Any) -> None:
    with pytest.raises(ValueError, match="seed must be"):
        train_sac(SACConfig(), seed)


def test_the_evaluation_refuses_bad_arguments() -> None:
    actor = init_mlp(jax.random.key(0), [3, 8, 1])
    with pytest.raises(ValueError, match="episodes must be"):
        greedy_returns_gymnasium_pendulum(actor, episodes=0)
    with pytest.raises(ValueError, match="seed must be"):
        greedy_returns_gymnasium_pendulum(actor, seed=-1)
    with pytest.raises(ValueError, match="actor must map 3 inputs"):
        greedy_returns_gymnasium_pendulum(init_mlp(jax.random.key(0), [4, 8, 1]))
    with pytest.raises(ValueError, match="actor must map 3 inputs"):
        greedy_returns_gymnasium_pendulum(init_mlp(jax.random.key(0), [3, 8, 3]))


# --------------------------------------------------------------------------- short runs

#: Short runs (one compilation each, 3-5 s; then about 0.5 s per run): 6,000 steps, 500 random,
#: small networks and batches. Measured Gymnasium means over 20 episodes for seeds 0 / 1 / 2:
#: SAC -155 / -154 / -165, TD3 -517 / -269 / -1395, DDPG -144 / -147 / -354; a fresh actor
#: scores -1,300 to -1,450.
SHORT: dict[str, Any] = {
    "sac": SACConfig(
        total_steps=6000,
        buffer_size=6000,
        learning_starts=500,
        batch_size=64,
        hidden=(32, 32),
    ),
    "td3": DDPGConfig(
        total_steps=6000,
        buffer_size=6000,
        learning_starts=500,
        batch_size=64,
        hidden=(32, 32),
    ),
    "ddpg": DDPGConfig(
        total_steps=6000,
        buffer_size=6000,
        learning_starts=500,
        batch_size=64,
        hidden=(32, 32),
        td3=False,
    ),
}


@functools.cache
def _short(agent: str, seed: int) -> OffPolicyResult:
    return (train_sac if agent == "sac" else train_ddpg)(SHORT[agent], seed)


def _leaves_equal(a: Any, b: Any) -> bool:
    return all(
        np.array_equal(x, y)
        for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b), strict=True)
    )


@pytest.mark.parametrize("agent", ["sac", "td3", "ddpg"])
def test_a_run_is_deterministic_for_a_seed(agent: str) -> None:
    """Same seed, same actor and learning curve (a second, uncached run); another seed, another
    run. The curve has one episode per 200 steps (Pendulum never terminates), ending at steps
    200, 400, ..., each return in [-16.3 * 200, 0] (Gymnasium's bounds on the reward)."""
    a = _short(agent, 0)
    b = (train_sac if agent == "sac" else train_ddpg)(SHORT[agent], 0)
    c = _short(agent, 1)
    assert _leaves_equal(a.actor, b.actor) and not _leaves_equal(a.actor, c.actor)
    np.testing.assert_array_equal(a.episode_returns, b.episode_returns)
    assert not np.array_equal(a.episode_returns, c.episode_returns)
    n = SHORT[agent].total_steps // PENDULUM_MAX_STEPS
    np.testing.assert_array_equal(
        a.episode_ends, PENDULUM_MAX_STEPS * np.arange(1, n + 1)
    )
    assert np.all(
        (a.episode_returns <= 0)
        & (a.episode_returns >= -16.2736044 * PENDULUM_MAX_STEPS)
    )
    assert a.seconds > 0


@pytest.mark.parametrize("agent", ["sac", "td3"])
def test_a_short_run_improves_on_the_initial_policy(agent: str) -> None:
    """After 6,000 steps (seed 0) the deterministic policy's Gymnasium mean return over 20
    episodes beats a freshly initialized actor's (the same architecture, seed 0) by at least
    500 (measured: SAC -155 against -1439, TD3 -517 against -1311), and the training
    episodes after the random ones are better on average than the random ones."""
    result = _short(agent, 0)
    out = 2 if agent == "sac" else 1
    fresh = init_mlp(jax.random.key(0), [3, *SHORT[agent].hidden, out])
    trained = greedy_returns_gymnasium_pendulum(
        result.actor, episodes=20, seed=0
    ).mean()
    initial = greedy_returns_gymnasium_pendulum(fresh, episodes=20, seed=0).mean()
    assert trained >= initial + 500, (trained, initial)
    random_episodes = SHORT[agent].learning_starts // PENDULUM_MAX_STEPS
    r = result.episode_returns
    assert r[-5:].mean() > r[:random_episodes].mean() + 300, r


def test_the_gymnasium_evaluation_plays_the_training_code_s_action() -> None:
    """One episode of greedy_returns_gymnasium_pendulum (numpy network, Gymnasium's env) has
    the return of the same episode played by deterministic_action in the jax.numpy Pendulum
    from Gymnasium's reset state, in float64 with the observation rounded to float32 as
    Gymnasium's is, to 1e-8 relative (one deterministic function of the state, the same
    float64 arithmetic up to the order of a few sums), for an actor of each shape (DDPG's one
    output, SAC's two)."""
    import gymnasium as gym

    env = gym.make("Pendulum-v1")
    env.reset(seed=5)
    start = np.array(env.unwrapped.state, np.float64)  # type: ignore[attr-defined]
    env.close()
    for out in (1, 2):
        actor = init_mlp(jax.random.key(out), [3, 16, out])
        want = greedy_returns_gymnasium_pendulum(actor, episodes=1, seed=5)[0]
        with jax.enable_x64(True):
            params = jax.tree.map(lambda x: jnp.asarray(x, jnp.float64), actor)

            def body(
                s: PendulumState, _: None, params: Any = params
            ) -> tuple[PendulumState, jax.Array]:
                obs = jnp.stack(
                    [jnp.cos(s.physics[0]), jnp.sin(s.physics[0]), s.physics[1]]
                )
                # Gymnasium's float32 observation
                obs = obs.astype(jnp.float32).astype(jnp.float64)
                s, _obs, r, _term, _trunc = pendulum_step(
                    s, PENDULUM_MAX_TORQUE * deterministic_action(params, obs)
                )
                return s, r

            state = PendulumState(jnp.asarray(start), jnp.asarray(0, jnp.int32))
            _, rewards = jax.lax.scan(body, state, None, length=PENDULUM_MAX_STEPS)
            got = float(rewards.sum())
        assert abs(got - want) <= 1e-8 * abs(want), (out, got, want)


# --------------------------------------------------------------------------- the learning curve


@jax.jit
def _one_episode(actor: Any, key: jax.Array) -> jax.Array:
    """An independent evaluation: one 200-step episode of the deterministic policy
    2 tanh(mlp(actor, s)[0]) from pendulum_reset(key), unbatched (no vmap), written here
    from the equations rather than with the module's evaluation or deterministic_action."""
    state, obs = pendulum_reset(key)

    def body(
        c: tuple[PendulumState, jax.Array], _: None
    ) -> tuple[tuple[PendulumState, jax.Array], jax.Array]:
        state, obs = c
        torque = PENDULUM_MAX_TORQUE * jnp.tanh(mlp(actor, obs)[:1])
        state, obs, r, _term, _trunc = pendulum_step(state, torque)
        return (state, obs), r

    _, rewards = jax.lax.scan(body, (state, obs), None, length=PENDULUM_MAX_STEPS)
    return rewards.sum()


def _independent_mean_return(actor: Any, seed: int, episodes: int) -> float:
    """The mean over the evaluation's start states, which the module docstring fixes:
    pendulum_reset of split(fold_in(key(seed), EVAL_STREAM), episodes)."""
    k_eval = jax.random.fold_in(jax.random.key(seed), opa.EVAL_STREAM)
    keys = jax.random.split(k_eval, episodes)
    return float(np.mean([float(_one_episode(actor, k)) for k in keys]))


@pytest.mark.parametrize("agent", ["sac", "td3", "ddpg"])
def test_the_last_recorded_greedy_return_is_the_final_actor_s(agent: str) -> None:
    """The checkpoints are eval_every, 2 eval_every, ..., total_steps, and the last recorded
    mean return is an independent evaluation of the returned actor over the same 100 start
    states, to 1e-4 relative (float32: the batched and unbatched products round apart by
    about 1e-6 relative per episode, measured 2e-6 on -513). The seconds grow with the
    steps and end at the run's ``seconds``."""
    cfg, result = SHORT[agent], _short(agent, 0)
    np.testing.assert_array_equal(
        result.steps, np.arange(1, 13) * cfg.eval_every
    )  # 6,000 steps, every 500
    assert result.greedy_returns.shape == result.train_seconds.shape == (12,)
    want = _independent_mean_return(result.actor, 0, cfg.eval_episodes)
    got = result.greedy_returns[-1]
    assert abs(got - want) <= 1e-4 * abs(want), (got, want)
    assert np.all(np.diff(result.train_seconds) > 0)
    assert result.train_seconds[0] > 0 and result.train_seconds[-1] == result.seconds


def test_evaluating_and_chunking_do_not_change_the_training() -> None:
    """TD3's short configuration stopped at 2,500 steps and evaluated every 1,000 (chunks of
    1,000, 1,000 and 500 steps) is the first 2,500 steps of the 6,000-step run evaluated
    every 500, bit for bit: its training-episode returns are that run's first ones, and its
    recorded mean returns at steps 1,000, 2,000 and 2,500 equal that run's at the same
    steps exactly (the same parameters evaluated on the same start states). A run's first
    t steps do not depend on total_steps or eval_every (the buffer size is fixed), and the
    evaluation draws no key from the training. The last one is also an independent
    evaluation of the returned actor: the recorded return at a step is that of the
    parameters at that step."""
    full = _short("td3", 0)
    cfg = dataclasses.replace(SHORT["td3"], total_steps=2500, eval_every=1000)
    part = train_ddpg(cfg, 0)
    np.testing.assert_array_equal(part.steps, [1000, 2000, 2500])
    at = np.searchsorted(full.steps, part.steps)
    np.testing.assert_array_equal(part.greedy_returns, full.greedy_returns[at])
    n = len(part.episode_returns)
    assert n == 2500 // PENDULUM_MAX_STEPS
    np.testing.assert_array_equal(part.episode_returns, full.episode_returns[:n])
    want = _independent_mean_return(part.actor, 0, cfg.eval_episodes)
    assert abs(part.greedy_returns[-1] - want) <= 1e-4 * abs(want)
    # the training moved the actor between 2,500 and 6,000 steps (the test is not vacuous)
    assert not _leaves_equal(part.actor, full.actor)


def test_steps_to_threshold_is_the_first_checkpoint_at_or_above_minus_200() -> None:
    """For each short run (seeds 0 and 1), steps_to_threshold is the first recorded step
    whose mean return is >= -200 and seconds_to_threshold the training seconds there, or
    both None if no checkpoint reaches it. Both cases occur among these runs (measured:
    SAC seed 0 reaches -200 at 5,500 steps, TD3 seed 0 never within 6,000)."""
    outcomes = set()
    for agent in ("sac", "td3", "ddpg"):
        for seed in (0, 1):
            r = _short(agent, seed)
            hits = np.flatnonzero(r.greedy_returns >= opa.PENDULUM_THRESHOLD)
            if hits.size:
                assert r.steps_to_threshold == r.steps[hits[0]]
                assert r.seconds_to_threshold == r.train_seconds[hits[0]]
                assert np.all(r.greedy_returns[: hits[0]] < -200.0)
            else:
                assert r.steps_to_threshold is None and r.seconds_to_threshold is None
            outcomes.add(bool(hits.size))
    assert outcomes == {True, False}


# --------------------------------------------------------------------------- slow: solving Pendulum-v1


@pytest.mark.slow_deep
@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("agent", ["td3", "sac"])
def test_solves_pendulum(agent: str, seed: int) -> None:
    result = (
        train_sac(SACConfig(), seed)
        if agent == "sac"
        else train_ddpg(DDPGConfig(), seed)
    )
    returns = greedy_returns_gymnasium_pendulum(result.actor, episodes=100, seed=0)
    assert returns.mean() >= -200.0, (agent, seed, returns.mean(), result.seconds)
