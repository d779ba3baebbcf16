"""Off-policy actor-critic agents on the jax.numpy Pendulum: DDPG / TD3 and SAC, each whole
training run one jitted ``lax.scan`` over environment steps.

Every step acts in the Pendulum of :mod:`reference.envs.jax_envs`, stores the transition
(s, a, r, s', terminated) in a uniform replay ring buffer held in the scan's carry, and, once
``learning_starts`` steps of uniformly random actions have filled the buffer, takes one
gradient step per environment step on a minibatch drawn uniformly from it, with Polyak
averaged target networks (:func:`reference.dqn_jax.polyak_update`). The targets are
:func:`reference.dqn_jax.dqn_targets` with a single "action" column (the value of the next
state), and SAC's log-density is :func:`tanh_gaussian_log_prob`, the ``jax.numpy`` twin of
:func:`reference.continuous_control.tanh_gaussian_log_prob` (a test pins the two in float64).

Actions live in the normalized box [-1, 1] (the actors end in tanh); the environment receives
2 a, Pendulum's torque range [-2, 2]. The critics take (s, a) with a normalized. Pendulum never
terminates; its 200-step truncation resets the environment but is not a terminal transition,
so targets bootstrap through it. Networks are the MLPs of :mod:`reference.nets`; parameters,
optimizer states, buffer, environment and key are explicit values in the carry, so the same
seed gives the same run. The run is compiled once per configuration (``functools.lru_cache``).

The scan runs in chunks of ``eval_every`` steps (one jitted ``lax.scan`` each, called from a
Python loop, as :func:`reference.pg_agents.train_ppo`'s chunks are; the last chunk may be
shorter); after each chunk the deterministic policy plays ``eval_episodes`` episodes of the
jax.numpy Pendulum (:func:`greedy_returns_jax_pendulum`, one jitted, vmapped scan) from start
states drawn once per seed from a key of their own (``EVAL_STREAM``), the same at every
evaluation. The evaluation reads the actor and touches nothing else, and each chunk
continues the last one's carry, so a run is one scan over all the steps cut at the
evaluations: its trained parameters and training-episode returns do not depend on
``eval_every`` or ``eval_episodes``, bit for bit, and its first t steps do not depend on
``total_steps`` (for the same ``buffer_size``; a test pins both). The environment steps and
training seconds (compilation included, evaluations excluded) of the first evaluation whose
mean return is at least -200 (``PENDULUM_THRESHOLD``) are the "steps to threshold" and
"seconds to threshold". Trained actors are evaluated in Gymnasium's own Pendulum-v1 by
:func:`greedy_returns_gymnasium_pendulum`.

Sources: Lillicrap et al. (2016), "Continuous control with deep reinforcement learning"
(DDPG, Algorithm 1); Fujimoto, van Hoof and Meger (2018), "Addressing function approximation
error in actor-critic methods" (TD3, Algorithm 1); Haarnoja et al. (2018a), "Soft
actor-critic: off-policy maximum entropy deep reinforcement learning with a stochastic actor"
and (2018b) "Soft actor-critic algorithms and applications" (twin critics, automatic
temperature, Algorithm 1 and section 5); the hyperparameters follow rl-baselines3-zoo's
``td3.yml`` and ``sac.yml`` for Pendulum-v1 where stated. Importing this module needs the
``deep`` extra.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple, cast

import jax
import jax.numpy as jnp
import numpy as np
import optax

from . import dqn_jax
from .envs.jax_envs import (
    PENDULUM_MAX_STEPS,
    PENDULUM_MAX_TORQUE,
    PendulumState,
    pendulum_reset,
    pendulum_step,
)
from .nets import Params, gymnasium_returns, init_mlp, mlp, numpy_mlp

__all__ = [
    "DDPGConfig",
    "SACConfig",
    "OffPolicyResult",
    "train_ddpg",
    "train_sac",
    "gaussian_log_prob",
    "tanh_log_det_jacobian",
    "tanh_gaussian_log_prob",
    "deterministic_action",
    "greedy_returns_jax_pendulum",
    "greedy_returns_gymnasium_pendulum",
    "PENDULUM_THRESHOLD",
    "EVAL_STREAM",
]

OBS, ACT = 3, 1  # Pendulum's observation (cos theta, sin theta, theta_dot) and torque
LOG_2PI = math.log(2.0 * math.pi)
LOG_STD_MIN, LOG_STD_MAX = (
    -20.0,
    2.0,
)  # SAC's clamp of log sigma (Stable-Baselines3, Spinning Up)
#: The "solved" level of the learning curves: a mean greedy return of at least -200 per
#: 200-step episode (module docstring; the book explains the choice).
PENDULUM_THRESHOLD = -200.0
#: The evaluation's start states come from jax.random.fold_in(jax.random.key(seed), this):
#: a stream of its own, so that evaluating draws nothing from the training's keys.
EVAL_STREAM = 0x5EED


# --------------------------------------------------------------------------- configurations


@dataclass(frozen=True)
class DDPGConfig:
    """DDPG, or TD3 with ``td3=True`` (the default). The defaults follow rl-baselines3-zoo's
    ``td3.yml`` for Pendulum-v1 (20,000 steps, gamma 0.98, learning rate 1e-3, Gaussian
    exploration noise of standard deviation 0.1 in the normalized action box, as many
    gradient steps as environment steps) and Fujimoto et al. (2018) for TD3's three changes
    (target noise 0.2 clipped at 0.5, actor and targets updated every second step), with
    smaller networks (two hidden layers of 64 instead of 400 and 300), 1,000 instead of
    10,000 random steps at the start, one gradient step after every environment step
    (the zoo takes 200 after each episode), the batch of 256 of Stable-Baselines3's TD3, and
    a buffer as long as the run. ``eval_every`` and ``eval_episodes`` set the learning
    curve's evaluations (module docstring); they do not change the training."""

    total_steps: int = 20_000
    buffer_size: int = 20_000
    batch_size: int = 256
    gamma: float = 0.98
    tau: float = 0.005
    lr_actor: float = 1e-3
    lr_critic: float = 1e-3
    learning_starts: int = 1_000
    exploration_noise: float = 0.1  # sigma of the Gaussian added to mu(s) when acting
    td3: bool = True
    policy_noise: float = 0.2  # TD3's target policy smoothing: sigma~ ...
    noise_clip: float = 0.5  # ... and its clip c
    # TD3's d: actor and target updates every d-th step (1 for DDPG)
    policy_delay: int = 2
    hidden: tuple[int, ...] = (64, 64)
    # environment steps between evaluations of the deterministic policy, and the
    # jax.numpy Pendulum episodes of each
    eval_every: int = 500
    eval_episodes: int = 100


@dataclass(frozen=True)
class SACConfig:
    """SAC with twin critics and automatic temperature. The defaults follow rl-baselines3-zoo's
    ``sac.yml`` for Pendulum-v1 (20,000 steps, learning rate 1e-3 for actor, critics and
    temperature) and Stable-Baselines3's SAC defaults (gamma 0.99, tau 0.005, batch 256, one
    gradient step per environment step, initial temperature 1, target entropy
    -dim(A) = -1), with two hidden layers of 64 instead of 256 and 1,000 instead of 100
    random steps at the start. ``target_entropy=None`` means -dim(A). ``eval_every`` and
    ``eval_episodes`` set the learning curve's evaluations (module docstring); they do not
    change the training."""

    total_steps: int = 20_000
    buffer_size: int = 20_000
    batch_size: int = 256
    gamma: float = 0.99
    tau: float = 0.005
    lr_actor: float = 1e-3
    lr_critic: float = 1e-3
    lr_alpha: float = 1e-3
    learning_starts: int = 1_000
    init_alpha: float = 1.0
    target_entropy: float | None = None
    hidden: tuple[int, ...] = (64, 64)
    # environment steps between evaluations of the deterministic policy, and the
    # jax.numpy Pendulum episodes of each
    eval_every: int = 500
    eval_episodes: int = 100


class OffPolicyResult(NamedTuple):
    actor: Params  # the actor's parameters at the end of the run (deterministic_action acts)
    # the return of each finished training episode, in order
    episode_returns: np.ndarray
    episode_ends: np.ndarray  # the environment step (1-based) at which each ended
    # wall-clock training seconds of the run (compilation included for a new config,
    # evaluations excluded): train_seconds[-1]
    seconds: float
    # environment steps taken at each evaluation: eval_every, 2 eval_every, ..., total_steps
    steps: np.ndarray
    # the mean return of the deterministic policy there, over eval_episodes jax.numpy
    # Pendulum episodes (greedy_returns_jax_pendulum)
    greedy_returns: np.ndarray
    # training seconds up to each evaluation (compilation included, evaluations excluded)
    train_seconds: np.ndarray
    # steps[i] and train_seconds[i] at the first i with greedy_returns[i] >= -200, or None
    steps_to_threshold: int | None
    seconds_to_threshold: float | None


def _check(cfg: Any, seed: int) -> None:
    """ValueError naming the field for a configuration value out of its range."""
    name_of = type(cfg).__name__
    if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool) or seed < 0:
        raise ValueError(f"seed must be a non-negative int, got {seed!r}")

    def bad(field: str, rule: str) -> ValueError:
        return ValueError(
            f"{name_of}.{field} must be {rule}, got {getattr(cfg, field)!r}"
        )

    for field, value in vars(cfg).items():
        if field == "hidden":
            if not (
                isinstance(value, tuple)
                and value
                and all(
                    isinstance(n, int) and not isinstance(n, bool) and n >= 1
                    for n in value
                )
            ):
                raise bad(field, "a non-empty tuple of positive ints")
        elif field == "td3":
            if not isinstance(value, bool):
                raise bad(field, "a bool")
        elif field == "target_entropy":
            if value is not None and not (
                isinstance(value, (int, float)) and math.isfinite(value)
            ):
                raise bad(field, "None or a finite number")
        elif field == "learning_starts":
            if (
                not isinstance(value, int)
                or isinstance(value, bool)
                or not 0 <= value < cfg.total_steps
            ):
                raise bad(field, f"an int in [0, total_steps = {cfg.total_steps})")
        elif isinstance(value, bool) or not isinstance(value, (int, float)):
            raise bad(field, "a number")
        elif field in (
            "total_steps", "buffer_size", "batch_size", "policy_delay", "eval_every",
            "eval_episodes",
        ):  # fmt: skip
            if not isinstance(value, int) or value < 1:
                raise bad(field, "an int >= 1")
        elif not math.isfinite(value):
            raise bad(field, "finite")
        elif field == "gamma" and not 0.0 <= value <= 1.0:
            raise bad(field, "in [0, 1]")
        elif field == "tau" and not 0.0 < value <= 1.0:
            raise bad(field, "in (0, 1]")
        elif (
            field in ("lr_actor", "lr_critic", "lr_alpha", "init_alpha")
            and not value > 0.0
        ):
            raise bad(field, "> 0")
        elif (
            field in ("exploration_noise", "policy_noise", "noise_clip")
            and not value >= 0.0
        ):
            raise bad(field, ">= 0")


# --------------------------------------------------------------------------- the math in jax.numpy


def gaussian_log_prob(x: jax.Array, mean: jax.Array, log_std: jax.Array) -> jax.Array:
    """sum_i [-(x_i - mu_i)^2 / (2 sigma_i^2) - log sigma_i - log(2 pi) / 2], sigma = exp(log_std)
    (:func:`reference.continuous_control.gaussian_log_prob`, without validation)."""
    z = (x - mean) * jnp.exp(-log_std)
    return jnp.sum(-0.5 * z**2 - log_std - 0.5 * LOG_2PI, axis=-1)


def tanh_log_det_jacobian(u: jax.Array) -> jax.Array:
    """sum_i log(1 - tanh(u_i)^2) = sum_i 2 (log 2 - u_i - softplus(-2 u_i)), the stable form
    (:func:`reference.continuous_control.tanh_log_det_jacobian`)."""
    return jnp.sum(2.0 * (math.log(2.0) - u - jax.nn.softplus(-2.0 * u)), axis=-1)


def tanh_gaussian_log_prob(
    u: jax.Array, mean: jax.Array, log_std: jax.Array
) -> jax.Array:
    """log pi(tanh(u)) = log N(u; mu, sigma^2) - sum_i log(1 - tanh(u_i)^2), of the pre-squash
    sample u (Haarnoja et al. 2018a, Appendix C, eq. (21);
    :func:`reference.continuous_control.tanh_gaussian_log_prob`)."""
    return gaussian_log_prob(u, mean, log_std) - tanh_log_det_jacobian(u)


def deterministic_action(actor: Params, obs: jax.Array) -> jax.Array:
    """The deterministic action in the normalized box: tanh of the actor's first dim(A)
    outputs, mu(s) = tanh(mlp(phi, s)) for DDPG / TD3 and tanh(mean(s)) for SAC (whose actor
    outputs (mean, log sigma)). The torque is ``PENDULUM_MAX_TORQUE`` times it."""
    return jnp.tanh(mlp(actor, obs)[..., :ACT])


@functools.partial(jax.jit, static_argnames=("episodes",))
def greedy_returns_jax_pendulum(
    actor: Params, key: jax.Array, episodes: int = 100
) -> jax.Array:
    """The returns sum_{t<200} r_t of the deterministic policy, torque
    2 :func:`deterministic_action` (mu(s) for DDPG / TD3, tanh(mean(s)) for SAC), over
    ``episodes`` whole 200-step episodes of the jax.numpy Pendulum, episode i starting from
    ``pendulum_reset(jax.random.split(key, episodes)[i])``, all played at once (vmapped).
    The jax.numpy twin of :func:`greedy_returns_gymnasium_pendulum`; the learning curves of
    :func:`train_ddpg` and :func:`train_sac` are its mean."""
    env, obs = jax.vmap(pendulum_reset)(jax.random.split(key, episodes))

    def step(
        carry: tuple[PendulumState, jax.Array, jax.Array], _: None
    ) -> tuple[tuple[PendulumState, jax.Array, jax.Array], None]:
        env, obs, ret = carry
        torque = PENDULUM_MAX_TORQUE * deterministic_action(actor, obs)
        env, nxt, r, _term, _trunc = jax.vmap(pendulum_step)(env, torque)
        return (env, nxt, ret + r), None

    init = (env, obs, jnp.zeros(episodes))
    (_, _, ret), _ = jax.lax.scan(step, init, None, length=PENDULUM_MAX_STEPS)
    return ret


def _sac_sample(
    actor: Params, obs: jax.Array, key: jax.Array
) -> tuple[jax.Array, jax.Array]:
    """a = tanh(u), u = mu(s) + sigma(s) xi, xi ~ N(0, I) (reparameterized), and log pi(a|s)."""
    out = mlp(actor, obs)
    mean, log_std = out[..., :ACT], jnp.clip(out[..., ACT:], LOG_STD_MIN, LOG_STD_MAX)
    u = mean + jnp.exp(log_std) * jax.random.normal(key, mean.shape, mean.dtype)
    return jnp.tanh(u), tanh_gaussian_log_prob(u, mean, log_std)


def _q(critics: Params, obs: jax.Array, act: jax.Array) -> jax.Array:
    """Q_i(s, a) of every critic of a stacked pytree (leading axis: the critics), shape (n, B)."""
    x = jnp.concatenate([obs, act], axis=-1)
    return jax.vmap(lambda p: mlp(p, x)[..., 0])(critics)


def _init_critics(key: jax.Array, n: int, hidden: tuple[int, ...]) -> Params:
    nets = [init_mlp(k, [OBS + ACT, *hidden, 1]) for k in jax.random.split(key, n)]
    return cast(Params, jax.tree.map(lambda *leaves: jnp.stack(leaves), *nets))


def _first(critics: Params) -> Params:
    return cast(Params, jax.tree.map(lambda x: x[0], critics))


# --------------------------------------------------------------------------- the shared run


class _Buffer(NamedTuple):
    obs: jax.Array  # (N, 3)
    act: jax.Array  # (N, 1), normalized
    rew: jax.Array  # (N,)
    nxt: jax.Array  # (N, 3)
    term: jax.Array  # (N,), 1.0 for a terminal transition (never, on Pendulum)


class _Carry(NamedTuple):
    learner: Any  # the agent's networks, targets, optimizer states (and temperature)
    env: PendulumState
    obs: jax.Array
    ret: jax.Array
    buf: _Buffer
    key: jax.Array


Act = Callable[[Any, jax.Array, jax.Array], jax.Array]
Learn = Callable[[Any, _Buffer, jax.Array, jax.Array], Any]


class _Run(NamedTuple):
    # jitted: the carry before step 0, from the key
    start: Callable[[jax.Array], _Carry]
    # jitted, static length: steps t0, ..., t0 + length - 1 -> (carry, (done, ret) per step)
    chunk: Callable[..., tuple[_Carry, tuple[jax.Array, jax.Array]]]


def _compile(
    cfg: Any, init: Callable[[jax.Array], Any], act: Act, learn: Learn
) -> _Run:
    """The run as jitted functions of the key: ``start(key)`` initializes the learner
    (``init``), the environment and the buffer; ``chunk(carry, t0, length)`` is a
    ``lax.scan`` of steps t0, ..., t0 + length - 1, each act (uniformly at random before
    ``learning_starts``, then ``act(learner, s, key)``), store, reset at an episode's end,
    and (from step ``learning_starts`` on) ``learn(learner, minibatch, key, t)``. Chunks of
    lengths summing to ``cfg.total_steps``, each fed the last one's carry, are the one scan
    over all the steps (``_train``)."""
    N, B = cfg.buffer_size, cfg.batch_size

    def step(c: _Carry, t: jax.Array) -> tuple[_Carry, tuple[jax.Array, jax.Array]]:
        key, k_act, k_rand, k_batch, k_learn, k_reset = jax.random.split(c.key, 6)
        random_action = jax.random.uniform(k_rand, (ACT,), minval=-1.0, maxval=1.0)
        action = jnp.where(
            t < cfg.learning_starts, random_action, act(c.learner, c.obs, k_act)
        )
        env, nxt, reward, terminated, truncated = pendulum_step(
            c.env, PENDULUM_MAX_TORQUE * action
        )
        i = t % N
        new = (c.obs, action, reward, nxt, terminated.astype(reward.dtype))
        buf = _Buffer(*(b.at[i].set(x) for b, x in zip(c.buf, new, strict=True)))
        ret = c.ret + reward
        done = terminated | truncated
        reset_env, reset_obs = pendulum_reset(k_reset)
        env = jax.tree.map(lambda a, b: jnp.where(done, a, b), reset_env, env)
        obs = jnp.where(done, reset_obs, nxt)

        def update(learner: Any) -> Any:
            idx = jax.random.randint(k_batch, (B,), 0, jnp.minimum(t + 1, N))
            return learn(learner, _Buffer(*(b[idx] for b in buf)), k_learn, t)

        learner = jax.lax.cond(
            t >= cfg.learning_starts, update, lambda ag: ag, c.learner
        )
        return _Carry(learner, env, obs, jnp.where(done, 0.0, ret), buf, key), (
            done,
            ret,
        )

    @jax.jit
    def start(key: jax.Array) -> _Carry:
        k_init, k_env, key = jax.random.split(key, 3)
        env, obs = pendulum_reset(k_env)
        buf = _Buffer(
            jnp.zeros((N, OBS)),
            jnp.zeros((N, ACT)),
            jnp.zeros(N),
            jnp.zeros((N, OBS)),
            jnp.zeros(N),
        )
        return _Carry(init(k_init), env, obs, jnp.zeros(()), buf, key)

    @functools.partial(jax.jit, static_argnames=("length",))
    def chunk(
        carry: _Carry, t0: jax.Array, length: int
    ) -> tuple[_Carry, tuple[jax.Array, jax.Array]]:
        # (cast: jax's stubs for scan cannot match a tuple of outputs against the step's signature)
        scanned: tuple[_Carry, tuple[jax.Array, jax.Array]] = jax.lax.scan(
            cast(Any, step), carry, t0 + jnp.arange(length)
        )
        return scanned

    return _Run(start, chunk)


def _train(
    run: _Run, cfg: Any, seed: int
) -> tuple[Any, np.ndarray, np.ndarray, float, tuple[Any, ...]]:
    """Run the chunks, timing them, and evaluate the actor after each (module docstring).
    Returns the learner, the training episodes' returns and ends, the training seconds, and
    (steps, greedy returns, seconds at each evaluation, steps and seconds to threshold)."""
    k_eval = jax.random.fold_in(jax.random.key(seed), EVAL_STREAM)
    t_start = time.perf_counter()
    carry = jax.block_until_ready(run.start(jax.random.key(seed)))
    seconds = time.perf_counter() - t_start
    dones, rets, steps, greedy, secs = [], [], [], [], []
    for t0 in range(0, cfg.total_steps, cfg.eval_every):
        length = min(cfg.eval_every, cfg.total_steps - t0)
        t_start = time.perf_counter()
        carry, (done, ret) = jax.block_until_ready(
            run.chunk(carry, jnp.asarray(t0, jnp.int32), length)
        )
        seconds += time.perf_counter() - t_start
        dones.append(np.asarray(done))
        rets.append(np.asarray(ret))
        episodes = greedy_returns_jax_pendulum(
            carry.learner.actor, k_eval, cfg.eval_episodes
        )
        steps.append(t0 + length)
        greedy.append(float(jnp.mean(episodes)))
        secs.append(seconds)
    done_all, ret_all = np.concatenate(dones), np.concatenate(rets)
    ends = np.flatnonzero(done_all)
    hit = [i for i, g in enumerate(greedy) if g >= PENDULUM_THRESHOLD]
    curve = (
        np.array(steps), np.array(greedy), np.array(secs),
        steps[hit[0]] if hit else None, secs[hit[0]] if hit else None,
    )  # fmt: skip
    return carry.learner, ret_all[ends], ends + 1, seconds, curve


# --------------------------------------------------------------------------- DDPG and TD3


class _DDPG(NamedTuple):
    actor: Params
    critics: Params  # stacked: one critic (DDPG) or two (TD3)
    target_actor: Params
    target_critics: Params
    opt_actor: Any
    opt_critic: Any


@functools.lru_cache(maxsize=8)
def _ddpg_run(cfg: DDPGConfig) -> _Run:
    opt_a, opt_c = optax.adam(cfg.lr_actor), optax.adam(cfg.lr_critic)
    n_critics = 2 if cfg.td3 else 1
    delay = cfg.policy_delay if cfg.td3 else 1

    def init(key: jax.Array) -> _DDPG:
        k_a, k_c = jax.random.split(key)
        actor = init_mlp(k_a, [OBS, *cfg.hidden, ACT])
        critics = _init_critics(k_c, n_critics, cfg.hidden)
        return _DDPG(
            actor, critics, actor, critics, opt_a.init(actor), opt_c.init(critics)
        )

    def act(ag: _DDPG, obs: jax.Array, key: jax.Array) -> jax.Array:
        noise = cfg.exploration_noise * jax.random.normal(key, (ACT,))
        return jnp.clip(deterministic_action(ag.actor, obs) + noise, -1.0, 1.0)

    def critic_loss(
        critics: Params, ag: _DDPG, b: _Buffer, key: jax.Array
    ) -> jax.Array:
        a_next = deterministic_action(ag.target_actor, b.nxt)
        if cfg.td3:  # target policy smoothing
            eps = cfg.policy_noise * jax.random.normal(key, a_next.shape)
            a_next = jnp.clip(
                a_next + jnp.clip(eps, -cfg.noise_clip, cfg.noise_clip), -1.0, 1.0
            )
        # TD3: clipped double Q
        q_next = _q(ag.target_critics, b.nxt, a_next).min(axis=0)
        y = dqn_jax.dqn_targets(b.rew, cfg.gamma * (1.0 - b.term), q_next[:, None])
        return jnp.sum(
            jnp.mean(
                (jax.lax.stop_gradient(y) - _q(critics, b.obs, b.act)) ** 2, axis=1
            )
        )

    def actor_loss(actor: Params, critics: Params, obs: jax.Array) -> jax.Array:
        x = jnp.concatenate([obs, deterministic_action(actor, obs)], axis=-1)
        return -jnp.mean(mlp(_first(critics), x)[..., 0])  # Q_theta_1 only

    def learn(ag: _DDPG, b: _Buffer, key: jax.Array, t: jax.Array) -> _DDPG:
        grads = jax.grad(critic_loss)(ag.critics, ag, b, key)
        upd, s_c = opt_c.update(grads, ag.opt_critic, ag.critics)
        ag = ag._replace(critics=optax.apply_updates(ag.critics, upd), opt_critic=s_c)

        def actor_and_targets(ag: _DDPG) -> _DDPG:
            grads = jax.grad(actor_loss)(ag.actor, ag.critics, b.obs)
            upd, s_a = opt_a.update(grads, ag.opt_actor, ag.actor)
            actor = optax.apply_updates(ag.actor, upd)
            return ag._replace(
                actor=actor, opt_actor=s_a,
                target_actor=dqn_jax.polyak_update(ag.target_actor, actor, cfg.tau),
                target_critics=dqn_jax.polyak_update(ag.target_critics, ag.critics, cfg.tau),
            )  # fmt: skip

        return cast(
            _DDPG, jax.lax.cond(t % delay == 0, actor_and_targets, lambda ag: ag, ag)
        )

    return _compile(cfg, init, act, learn)


def train_ddpg(cfg: DDPGConfig, seed: int) -> OffPolicyResult:
    """DDPG (Lillicrap et al. 2016, Algorithm 1), or TD3 (Fujimoto et al. 2018, Algorithm 1)
    with ``cfg.td3``, for ``cfg.total_steps`` steps of the jax.numpy Pendulum. With the actor
    mu_phi(s) = tanh(mlp(phi, s)) in the normalized box, each step acts
    a = clip(mu_phi(s) + eps, -1, 1), eps ~ N(0, sigma^2), and takes one Adam step on

        L(theta) = sum_i (1/B) sum_b (y - Q_theta_i(s, a))^2,
        y = r + gamma (1 - terminated) min_i Q_theta_i^-(s', a'),  a' = mu_phi^-(s')

    (DDPG: one critic, so the min is that critic). TD3 also smooths the target action,
    a' = clip(mu_phi^-(s') + clip(eps', -c, c), -1, 1), eps' ~ N(0, sigma~^2), and, every
    d-th step only, takes an Adam step on the actor's -(1/B) sum_b Q_theta_1(s, mu_phi(s))
    (whose gradient is the sampled deterministic policy gradient
    grad_phi mu_phi(s) grad_a Q_theta_1(s, a)) and moves the targets,
    theta^- <- (1 - tau) theta^- + tau theta, phi^- <- (1 - tau) phi^- + tau phi. DDPG does
    both every step. Returns the actor, the returns of the finished exploratory training
    episodes, and the learning curve of the deterministic policy mu_phi: the mean return
    of :func:`greedy_returns_jax_pendulum` every ``cfg.eval_every`` steps, with the steps
    and seconds to the first mean >= -200 (module docstring)."""
    _check(cfg, seed)
    ag, returns, ends, seconds, curve = _train(_ddpg_run(cfg), cfg, seed)
    return OffPolicyResult(ag.actor, returns, ends, seconds, *curve)


# --------------------------------------------------------------------------- SAC


class _SAC(NamedTuple):
    actor: Params
    critics: Params  # stacked: two critics
    target_critics: Params
    log_alpha: jax.Array
    opt_actor: Any
    opt_critic: Any
    opt_alpha: Any


@functools.lru_cache(maxsize=8)
def _sac_run(cfg: SACConfig) -> _Run:
    opt_a, opt_c, opt_t = (
        optax.adam(cfg.lr_actor),
        optax.adam(cfg.lr_critic),
        optax.adam(cfg.lr_alpha),
    )
    target_entropy = (
        -float(ACT) if cfg.target_entropy is None else float(cfg.target_entropy)
    )

    def init(key: jax.Array) -> _SAC:
        k_a, k_c = jax.random.split(key)
        actor = init_mlp(k_a, [OBS, *cfg.hidden, 2 * ACT])  # mean and log sigma
        critics = _init_critics(k_c, 2, cfg.hidden)
        log_alpha = jnp.asarray(math.log(cfg.init_alpha))
        return _SAC(
            actor,
            critics,
            critics,
            log_alpha,
            opt_a.init(actor),
            opt_c.init(critics),
            opt_t.init(log_alpha),
        )

    def act(ag: _SAC, obs: jax.Array, key: jax.Array) -> jax.Array:
        return _sac_sample(ag.actor, obs, key)[0]

    def critic_loss(critics: Params, ag: _SAC, b: _Buffer, key: jax.Array) -> jax.Array:
        a_next, logp_next = _sac_sample(ag.actor, b.nxt, key)
        v_next = (
            _q(ag.target_critics, b.nxt, a_next).min(axis=0)
            - jnp.exp(ag.log_alpha) * logp_next
        )
        y = dqn_jax.dqn_targets(b.rew, cfg.gamma * (1.0 - b.term), v_next[:, None])
        return jnp.sum(
            jnp.mean(
                (jax.lax.stop_gradient(y) - _q(critics, b.obs, b.act)) ** 2, axis=1
            )
        )

    def actor_loss(
        actor: Params, ag: _SAC, obs: jax.Array, key: jax.Array
    ) -> tuple[jax.Array, jax.Array]:
        a, logp = _sac_sample(actor, obs, key)
        q = _q(ag.critics, obs, a).min(axis=0)
        return jnp.mean(jnp.exp(ag.log_alpha) * logp - q), logp

    def learn(ag: _SAC, b: _Buffer, key: jax.Array, t: jax.Array) -> _SAC:
        k_critic, k_actor = jax.random.split(key)
        grads = jax.grad(critic_loss)(ag.critics, ag, b, k_critic)
        upd, s_c = opt_c.update(grads, ag.opt_critic, ag.critics)
        critics = optax.apply_updates(ag.critics, upd)
        ag = ag._replace(critics=critics, opt_critic=s_c)
        grads, logp = jax.grad(actor_loss, has_aux=True)(ag.actor, ag, b.obs, k_actor)
        upd, s_a = opt_a.update(grads, ag.opt_actor, ag.actor)
        actor = optax.apply_updates(ag.actor, upd)
        logp = jax.lax.stop_gradient(logp)
        g_alpha = jax.grad(lambda la: -jnp.mean(la * (logp + target_entropy)))(
            ag.log_alpha
        )
        upd, s_t = opt_t.update(g_alpha, ag.opt_alpha, ag.log_alpha)
        return ag._replace(
            actor=actor, opt_actor=s_a, log_alpha=optax.apply_updates(ag.log_alpha, upd), opt_alpha=s_t,
            target_critics=dqn_jax.polyak_update(ag.target_critics, critics, cfg.tau),
        )  # fmt: skip

    return _compile(cfg, init, act, learn)


def train_sac(cfg: SACConfig, seed: int) -> OffPolicyResult:
    """Soft actor-critic with twin critics and automatic temperature (Haarnoja et al. 2018b,
    Algorithm 1 and section 5) for ``cfg.total_steps`` steps of the jax.numpy Pendulum. The
    actor outputs (mu(s), log sigma(s)) (log sigma clipped to [-20, 2]) and acts a = tanh(u),
    u = mu(s) + sigma(s) xi, xi ~ N(0, I), with log pi(a|s) = :func:`tanh_gaussian_log_prob`
    of u (the density of a in the normalized box). Each step takes one Adam step on each of

        critics:     sum_i (1/B) sum_b (y - Q_theta_i(s, a))^2,
                     y = r + gamma (1 - terminated) (min_i Q_theta_i^-(s', a') - alpha log pi(a'|s')),
                     a' ~ pi(.|s');
        actor:       (1/B) sum_b (alpha log pi(a~|s) - min_i Q_theta_i(s, a~)),  a~ = tanh(mu + sigma xi)
                     (the reparameterization trick, with the critics just updated);
        temperature: -(1/B) sum_b log alpha (log pi(a~|s) + H_target),  H_target = -dim(A),

    in that order, and moves the target critics theta_i^- <- (1 - tau) theta_i^- + tau theta_i.
    Returns the actor, the returns of the finished stochastic training episodes, and the
    learning curve of the deterministic policy tanh(mu(s)): the mean return of
    :func:`greedy_returns_jax_pendulum` every ``cfg.eval_every`` steps, with the steps and
    seconds to the first mean >= -200 (module docstring)."""
    _check(cfg, seed)
    ag, returns, ends, seconds, curve = _train(_sac_run(cfg), cfg, seed)
    return OffPolicyResult(ag.actor, returns, ends, seconds, *curve)


# --------------------------------------------------------------------------- evaluation


def greedy_returns_gymnasium_pendulum(
    actor: Params, episodes: int = 100, seed: int = 0
) -> np.ndarray:
    """The returns of the deterministic policy, torque 2 tanh(mlp(actor, s)[:dim(A)])
    (:func:`deterministic_action`: DDPG's and TD3's mu(s), SAC's tanh(mean)), in Gymnasium's
    own Pendulum-v1 (200 steps), one episode per seed ``seed, seed + 1, ...``. The network is
    applied in numpy (float64), the same equation as :func:`reference.nets.mlp`."""
    if not isinstance(episodes, int) or isinstance(episodes, bool) or episodes < 1:
        raise ValueError(f"episodes must be an int >= 1, got {episodes!r}")
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise ValueError(f"seed must be a non-negative int, got {seed!r}")
    n_in, n_out = np.shape(actor[0]["w"])[0], np.shape(actor[-1]["w"])[1]
    if n_in != OBS or n_out not in (ACT, 2 * ACT):
        raise ValueError(
            f"actor must map {OBS} inputs to {ACT} (DDPG) or {2 * ACT} (SAC) outputs, got "
            f"{n_in} -> {n_out}"
        )
    net = numpy_mlp(actor)
    return gymnasium_returns(
        "Pendulum-v1",
        lambda x: PENDULUM_MAX_TORQUE * np.tanh(net(x)[:ACT]),
        episodes,
        seed,
    )
