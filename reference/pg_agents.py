"""On-policy policy-gradient agents on the jax.numpy CartPole: REINFORCE with a learned
baseline, A2C, PPO and TRPO, each training iteration jitted and iterations run as ``lax.scan``.

All four share the same pieces: a softmax policy pi(a|s) = softmax(mlp(theta, s)) and a value
network V(s; phi), two separate MLPs of :mod:`reference.nets`; ``num_envs`` copies of the
CartPole of :mod:`reference.envs.jax_envs` stepped together by ``jax.vmap`` (each resets when
its episode ends); and the returns, advantages, clipped objective and KL of
:mod:`reference.pg_jax` (pinned to the numpy math of :mod:`reference.policy_gradient` that the
theorems judge). Parameters, optimizer states, environment states and the key are explicit
values; the same seed gives the same run.

Training runs in chunks of ``eval_every`` iterations (one jitted ``lax.scan`` each); after
each chunk the greedy policy argmax_a pi(a|s) plays 100 episodes of the jax.numpy CartPole
(one jitted, vmapped scan). With ``stop_at`` set, the run stops at the first chunk whose
greedy mean return reaches it *and* whose greedy policy also reaches it over 100 episodes of
Gymnasium's own CartPole-v1, seeds 0-99 (``confirm=False`` skips this second test). That
checkpoint's environment steps and training seconds (compilation included, evaluation
excluded) are the "steps to threshold" and "time to threshold". Tests then evaluate the
returned policy on other Gymnasium seeds.
Initialization runs eagerly (it is cheap, and eager operations are compiled once for all
agents); the chunk of iterations is jitted once per configuration (``functools.lru_cache``).

Importing this module needs the ``deep`` extra.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax
from jax.flatten_util import ravel_pytree

from . import pg_jax
from .envs.jax_envs import (
    CARTPOLE_MAX_STEPS,
    CartPoleState,
    cartpole_reset,
    cartpole_step,
)
from .nets import Params, greedy_returns_gymnasium, init_mlp, mlp

__all__ = [
    "ReinforceConfig",
    "A2CConfig",
    "PPOConfig",
    "TRPOConfig",
    "PGResult",
    "TRPOStep",
    "trpo_step",
    "train_reinforce",
    "train_a2c",
    "train_ppo",
    "train_trpo",
    "greedy_returns_jax",
    "greedy_returns_gymnasium",
]

OBS, ACTIONS = 4, 2


# --------------------------------------------------------------------------- configurations


@dataclass(frozen=True)
class ReinforceConfig:
    """REINFORCE with a learned value baseline. Each iteration plays ``num_envs`` whole
    episodes (up to CartPole's 500 steps)."""

    iterations: int = 300
    num_envs: int = 8
    gamma: float = 0.99
    lr_policy: float = 3e-3
    lr_value: float = 3e-3
    value_steps: int = 5  # Adam steps on the baseline's squared error per iteration
    hidden: tuple[int, ...] = (64, 64)
    eval_every: int = 10


@dataclass(frozen=True)
class A2CConfig:
    """A2C; the defaults follow rl-baselines3-zoo's ``a2c.yml`` for CartPole-v1 (8 envs,
    5-step rollouts, gamma 0.99, value coefficient 0.5, gradient norm 0.5) and Mnih et al.
    (2016)'s RMSProp, with lambda = 1 (the n-step returns of the paper)."""

    iterations: int = 25_000
    num_envs: int = 8
    num_steps: int = 5
    gamma: float = 0.99
    lam: float = 1.0
    lr: float = 7e-4
    value_coef: float = 0.5
    entropy_coef: float = 0.0
    max_grad_norm: float = 0.5
    hidden: tuple[int, ...] = (64, 64)
    eval_every: int = 250


@dataclass(frozen=True)
class PPOConfig:
    """PPO; the defaults follow rl-baselines3-zoo's ``ppo.yml`` for CartPole-v1 (8 envs,
    32-step rollouts, gamma 0.98, lambda 0.8, 20 epochs, lr 1e-3, clip 0.2, no entropy bonus),
    with 4 minibatches per epoch and both annealed linearly to 0 over ``iterations``."""

    iterations: int = 250
    num_envs: int = 8
    num_steps: int = 32
    gamma: float = 0.98
    lam: float = 0.8
    lr: float = 1e-3
    epochs: int = 20
    minibatches: int = 4
    clip: float = 0.2
    value_coef: float = 0.5
    entropy_coef: float = 0.0
    max_grad_norm: float = 0.5
    anneal: bool = True
    hidden: tuple[int, ...] = (64, 64)
    eval_every: int = 5


@dataclass(frozen=True)
class TRPOConfig:
    """TRPO with the step of Schulman et al. (2015), Appendix C: 10 conjugate-gradient
    iterations, Fisher damping 0.1, max KL delta = 0.01, up to 10 halvings of the step; GAE
    with gamma 0.99 and lambda 0.98, and the value network fit by Adam, as in
    rl-baselines3-zoo's ``trpo.yml`` for CartPole-v1 (which uses 2 envs x 512 steps; here
    8 x 128, the same 1024 steps per iteration)."""

    iterations: int = 150
    num_envs: int = 8
    num_steps: int = 128
    gamma: float = 0.99
    lam: float = 0.98
    max_kl: float = 0.01
    cg_iterations: int = 10
    damping: float = 0.1
    backtracks: int = 10
    lr_value: float = 1e-3
    value_epochs: int = 10
    value_minibatches: int = 4
    hidden: tuple[int, ...] = (64, 64)
    eval_every: int = 5


class PGResult(NamedTuple):
    params: Params  # the policy network of the returned checkpoint (logits = mlp(params, s))
    steps: np.ndarray  # environment steps taken at each evaluation
    # training seconds (compilation included, evaluation excluded) at each
    seconds: np.ndarray
    # mean greedy return over 100 jax.numpy CartPole episodes
    greedy_returns: np.ndarray
    # steps at the first checkpoint confirmed in Gymnasium
    steps_to_threshold: int | None
    seconds_to_threshold: float | None
    steps_per_second: float  # environment steps per training second over the whole run


# --------------------------------------------------------------------------- shared pieces


def _check(cfg: Any, seed: int) -> None:
    if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool) or seed < 0:
        raise ValueError(f"seed must be a non-negative int, got {seed!r}")
    for name, value in vars(cfg).items():
        if isinstance(value, bool):
            continue
        if isinstance(value, int) and value < 1 and name not in ("entropy_coef",):
            raise ValueError(f"{type(cfg).__name__}.{name} must be >= 1, got {value}")
        if isinstance(value, float) and not np.isfinite(value):
            raise ValueError(f"{type(cfg).__name__}.{name} must be finite, got {value}")
    for name in ("gamma", "lam"):
        if hasattr(cfg, name) and not 0.0 <= getattr(cfg, name) <= 1.0:
            raise ValueError(
                f"{type(cfg).__name__}.{name} must be in [0, 1], got {getattr(cfg, name)}"
            )
    for name in ("lr", "lr_policy", "lr_value", "max_kl", "clip", "max_grad_norm"):
        if hasattr(cfg, name) and not getattr(cfg, name) > 0.0:
            raise ValueError(
                f"{type(cfg).__name__}.{name} must be > 0, got {getattr(cfg, name)}"
            )
    for name in ("minibatches", "value_minibatches"):
        if hasattr(cfg, name) and (cfg.num_envs * cfg.num_steps) % getattr(cfg, name):
            raise ValueError(
                f"num_envs * num_steps = {cfg.num_envs * cfg.num_steps} must be divisible by "
                f"{name} = {getattr(cfg, name)}"
            )


def _init_nets(key: jax.Array, hidden: tuple[int, ...]) -> tuple[Params, Params]:
    """Policy and value MLPs; the policy's last layer is scaled by 0.01, so that the initial
    policy is nearly uniform (Andrychowicz et al. 2021, "What matters in on-policy RL")."""
    k_pi, k_v = jax.random.split(key)
    pi = init_mlp(k_pi, [OBS, *hidden, ACTIONS])
    pi[-1] = {"w": 0.01 * pi[-1]["w"], "b": 0.0 * pi[-1]["b"]}
    return pi, init_mlp(k_v, [OBS, *hidden, 1])


def _value(v_params: Params, obs: jax.Array) -> jax.Array:
    return mlp(v_params, obs)[..., 0]


class Batch(NamedTuple):
    obs: jax.Array  # (T, N, 4)
    actions: jax.Array  # (T, N)
    log_probs: jax.Array  # (T, N), under the policy that acted
    rewards: jax.Array  # (T, N)
    terminated: jax.Array  # (T, N)
    episode_end: jax.Array  # (T, N): terminated or truncated
    next_obs: jax.Array  # (T, N, 4): the observation after the step, before any reset


def _env_step(env: CartPoleState, action: jax.Array, key: jax.Array) -> tuple[Any, ...]:
    env, nxt, reward, terminated, truncated = cartpole_step(env, action)
    done = terminated | truncated
    reset_env, reset_obs = cartpole_reset(key)
    env = jax.tree.map(lambda a, b: jnp.where(done, a, b), reset_env, env)
    return env, jnp.where(done, reset_obs, nxt), nxt, reward, terminated, done


def _rollout(
    pi: Params, env: CartPoleState, obs: jax.Array, key: jax.Array, num_steps: int
) -> tuple[CartPoleState, jax.Array, Batch]:
    """``num_steps`` steps of all envs (vmapped) under pi; envs reset when their episode ends."""

    def step(
        carry: tuple[Any, jax.Array], k: jax.Array
    ) -> tuple[tuple[Any, jax.Array], Batch]:
        env, obs = carry
        k_act, k_reset = jax.random.split(k)
        logits = mlp(pi, obs)
        action = jax.random.categorical(k_act, logits)
        resets = jax.random.split(k_reset, obs.shape[0])
        env, new_obs, nxt, r, term, end = jax.vmap(_env_step)(env, action, resets)
        logp = pg_jax.categorical_log_prob(logits, action)
        return (env, new_obs), Batch(obs, action, logp, r, term, end, nxt)

    (env, obs), batch = jax.lax.scan(step, (env, obs), jax.random.split(key, num_steps))
    return env, obs, batch


def _advantages(
    v: Params, b: Batch, gamma: float, lam: float
) -> tuple[jax.Array, jax.Array]:
    """GAE advantages and their lambda-return targets A + V, per env (vmapped over axis 1)."""
    values, next_values = _value(v, b.obs), _value(v, b.next_obs)
    adv = jax.vmap(pg_jax.gae, in_axes=(1, 1, 1, 1, 1, None, None), out_axes=1)(
        b.rewards, values, next_values, b.terminated, b.episode_end, gamma, lam
    )
    return adv, adv + values


def _vec_reset(key: jax.Array, n: int) -> tuple[CartPoleState, jax.Array]:
    return jax.vmap(cartpole_reset)(jax.random.split(key, n))


@functools.partial(jax.jit, static_argnames=("episodes",))
def greedy_returns_jax(
    params: Params, key: jax.Array, episodes: int = 100
) -> jax.Array:
    """Returns of the greedy policy argmax_a mlp(params, s)_a over ``episodes`` episodes of the
    jax.numpy CartPole (500 steps at most), all played at once (vmapped)."""
    env, obs = _vec_reset(key, episodes)

    def step(
        carry: tuple[Any, jax.Array, jax.Array, jax.Array], _: None
    ) -> tuple[Any, None]:
        env, obs, alive, ret = carry
        env, nxt, r, term, trunc = jax.vmap(cartpole_step)(
            env, jnp.argmax(mlp(params, obs), axis=-1)
        )
        ret = ret + alive * r
        return (env, nxt, alive & ~(term | trunc), ret), None

    init = (env, obs, jnp.ones(episodes, bool), jnp.zeros(episodes))
    (_, _, _, ret), _ = jax.lax.scan(step, init, None, length=CARTPOLE_MAX_STEPS)
    return ret


def _drive(
    compiled: tuple[Callable[..., Any], Callable[..., Any]],
    seed: int,
    chunks: int,
    policy: Callable[[Any], Params],
    stop_at: float | None,
    confirm: bool,
) -> PGResult:
    """Run ``chunks`` jitted chunks, evaluating the greedy policy after each (module docstring)."""
    init, chunk = compiled
    key = jax.random.key(seed)
    k_init, k_eval = jax.random.split(key)
    start = time.perf_counter()
    state = jax.block_until_ready(init(k_init))
    trained = time.perf_counter() - start
    steps_log, secs_log, ret_log = [], [], []
    total = 0
    hit_steps: int | None = None
    hit_secs: float | None = None
    for i in range(chunks):
        t0 = time.perf_counter()
        state, steps = chunk(state)
        steps = int(jax.block_until_ready(steps))
        trained += time.perf_counter() - t0
        total += steps
        pi = policy(state)
        mean = float(greedy_returns_jax(pi, jax.random.fold_in(k_eval, i)).mean())
        steps_log.append(total)
        secs_log.append(trained)
        ret_log.append(mean)
        if stop_at is not None and mean >= stop_at:
            if (
                not confirm
                or greedy_returns_gymnasium(pi, episodes=100, seed=0).mean() >= stop_at
            ):
                hit_steps, hit_secs = total, trained
                break
    return PGResult(
        policy(state), np.array(steps_log), np.array(secs_log), np.array(ret_log),
        hit_steps, hit_secs, total / trained,
    )  # fmt: skip


# --------------------------------------------------------------------------- REINFORCE


@functools.lru_cache(maxsize=8)
def _reinforce(cfg: ReinforceConfig) -> tuple[Callable[..., Any], Callable[..., Any]]:
    opt_pi, opt_v = optax.adam(cfg.lr_policy), optax.adam(cfg.lr_value)
    T, N = CARTPOLE_MAX_STEPS, cfg.num_envs

    def iteration(state: tuple[Any, ...], _: None) -> tuple[tuple[Any, ...], jax.Array]:
        pi, v, s_pi, s_v, key = state
        key, k_reset, k_roll = jax.random.split(key, 3)
        env, obs = _vec_reset(k_reset, N)
        _env, _obs, b = _rollout(pi, env, obs, k_roll, T)
        # the first episode of each env: steps up to and including its first end
        mask = (jnp.cumsum(b.episode_end, axis=0) - b.episode_end) == 0
        G = jax.vmap(pg_jax.reward_to_go, in_axes=(1, None, 1), out_axes=1)(
            b.rewards, cfg.gamma, b.episode_end
        )
        n = mask.sum()

        def value_loss(v: Params) -> jax.Array:
            return jnp.sum(mask * (G - _value(v, b.obs)) ** 2) / n

        def policy_loss(pi: Params) -> jax.Array:
            logp = pg_jax.categorical_log_prob(mlp(pi, b.obs), b.actions)
            return -jnp.sum(mask * logp * (G - baseline)) / n

        baseline = jax.lax.stop_gradient(_value(v, b.obs))
        upd, s_pi = opt_pi.update(jax.grad(policy_loss)(pi), s_pi, pi)
        pi = optax.apply_updates(pi, upd)

        def fit(carry: tuple[Params, Any], _: None) -> tuple[tuple[Params, Any], None]:
            v, s_v = carry
            upd, s_v = opt_v.update(jax.grad(value_loss)(v), s_v, v)
            return (optax.apply_updates(v, upd), s_v), None

        (v, s_v), _ = jax.lax.scan(fit, (v, s_v), None, length=cfg.value_steps)
        return (pi, v, s_pi, s_v, key), n

    def init(key: jax.Array) -> tuple[Any, ...]:
        k_net, key = jax.random.split(key)
        pi, v = _init_nets(k_net, cfg.hidden)
        return (pi, v, opt_pi.init(pi), opt_v.init(v), key)

    @jax.jit
    def chunk(state: tuple[Any, ...]) -> tuple[tuple[Any, ...], jax.Array]:
        state, n = jax.lax.scan(iteration, state, None, length=cfg.eval_every)
        return state, n.sum()

    return init, chunk


def train_reinforce(
    cfg: ReinforceConfig, seed: int, stop_at: float | None = None, confirm: bool = True
) -> PGResult:
    """REINFORCE with a learned state-value baseline (Williams 1992; Sutton & Barto 2018,
    section 13.4, "REINFORCE with Baseline"). Each iteration plays one whole episode in each
    of ``num_envs`` environments and steps

        theta += alpha_theta * grad_theta (1/n) sum_t (G_t - V(s_t; phi)) log pi(a_t | s_t; theta),
        G_t = sum_{k >= 0} gamma^k r_{t+k}  (reward-to-go, :func:`reference.pg_jax.reward_to_go`),

    (with Adam; n is the number of steps in the batch), then fits the baseline by
    ``value_steps`` Adam steps on (1/n) sum_t (G_t - V(s_t; phi))^2. The gamma^t factor of
    Sutton & Barto's pseudocode is dropped, as in common practice (Thomas 2014 discusses the
    resulting bias). Only the steps of the episodes count as environment steps. The learning
    curve's x-axis is environment steps; ``stop_at``: see the module docstring."""
    _check(cfg, seed)
    chunks = -(-cfg.iterations // cfg.eval_every)
    return _drive(_reinforce(cfg), seed, chunks, lambda s: s[0], stop_at, confirm)


# --------------------------------------------------------------------------- A2C


def _actor_critic_losses(
    pi: Params,
    v: Params,
    obs: jax.Array,
    actions: jax.Array,
    adv: jax.Array,
    targets: jax.Array,
) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Actor loss -mean(A log pi(a|s)), critic loss mean((R - V(s))^2) / 2, mean entropy."""
    logits = mlp(pi, obs)
    actor = -jnp.mean(adv * pg_jax.categorical_log_prob(logits, actions))
    critic = 0.5 * jnp.mean((targets - _value(v, obs)) ** 2)
    return actor, critic, jnp.mean(pg_jax.categorical_entropy(logits))


@functools.lru_cache(maxsize=8)
def _a2c(cfg: A2CConfig) -> tuple[Callable[..., Any], Callable[..., Any]]:
    opt = optax.chain(
        optax.clip_by_global_norm(cfg.max_grad_norm),
        optax.rmsprop(cfg.lr, decay=0.99, eps=1e-5),
    )

    def iteration(state: tuple[Any, ...], _: None) -> tuple[tuple[Any, ...], None]:
        (pi, v), s, env, obs, key = state
        key, k_roll = jax.random.split(key)
        env, obs, b = _rollout(pi, env, obs, k_roll, cfg.num_steps)
        adv, targets = jax.tree.map(
            jax.lax.stop_gradient, _advantages(v, b, cfg.gamma, cfg.lam)
        )

        def loss(nets: tuple[Params, Params]) -> jax.Array:
            actor, critic, entropy = _actor_critic_losses(
                *nets, b.obs, b.actions, adv, targets
            )
            return actor + cfg.value_coef * critic - cfg.entropy_coef * entropy

        upd, s = opt.update(jax.grad(loss)((pi, v)), s, (pi, v))
        return (optax.apply_updates((pi, v), upd), s, env, obs, key), None

    def init(key: jax.Array) -> tuple[Any, ...]:
        k_net, k_env, key = jax.random.split(key, 3)
        nets = _init_nets(k_net, cfg.hidden)
        env, obs = _vec_reset(k_env, cfg.num_envs)
        return (nets, opt.init(nets), env, obs, key)

    @jax.jit
    def chunk(state: tuple[Any, ...]) -> tuple[tuple[Any, ...], jax.Array]:
        state, _ = jax.lax.scan(iteration, state, None, length=cfg.eval_every)
        return state, jnp.asarray(cfg.eval_every * cfg.num_steps * cfg.num_envs)

    return init, chunk


def train_a2c(
    cfg: A2CConfig, seed: int, stop_at: float | None = None, confirm: bool = True
) -> PGResult:
    """Synchronous advantage actor-critic (Mnih et al. 2016, Algorithm S3, with the
    ``num_envs`` actor-learners stepped in lockstep by ``jax.vmap`` instead of asynchronous
    threads). Each iteration takes ``num_steps`` steps in every environment, computes the
    advantages by GAE (:func:`reference.pg_jax.gae`; lambda = 1 gives the paper's n-step
    advantage sum_{i<k} gamma^i r_{t+i} + gamma^k V(s_{t+k}) - V(s_t), bootstrapping at the
    end of the rollout and at a truncation but not at a termination) and the targets
    R_t = A_t + V(s_t), then one RMSProp step on

        L = -mean(A_t log pi(a_t | s_t)) + c_v mean((R_t - V(s_t))^2) / 2 - c_H mean(H(pi(. | s_t)))

    with A_t and R_t held fixed and the gradient clipped to global norm ``max_grad_norm``."""
    _check(cfg, seed)
    chunks = -(-cfg.iterations // cfg.eval_every)
    return _drive(_a2c(cfg), seed, chunks, lambda s: s[0][0], stop_at, confirm)


# --------------------------------------------------------------------------- PPO


def _ppo_loss(
    nets: tuple[Params, Params],
    mbatch: tuple[jax.Array, ...],
    clip: jax.Array | float,
    cfg: PPOConfig,
) -> jax.Array:
    """PPO's minibatch loss: -mean(min(r A, clip(r) A)) with the advantages normalized in the
    minibatch, + value_coef mean((R - V(s))^2) / 2 - entropy_coef mean entropy;
    ``mbatch`` = (obs, actions, old log-probs, advantages, value targets)."""
    pi, v = nets
    obs, actions, logp_old, adv, targets = mbatch
    logits = mlp(pi, obs)
    ratio = jnp.exp(pg_jax.categorical_log_prob(logits, actions) - logp_old)
    adv = (adv - adv.mean()) / (adv.std() + 1e-8)
    actor = -jnp.mean(pg_jax.ppo_clip_objective(ratio, adv, clip))
    critic = 0.5 * jnp.mean((targets - _value(v, obs)) ** 2)
    entropy = jnp.mean(pg_jax.categorical_entropy(logits))
    return actor + cfg.value_coef * critic - cfg.entropy_coef * entropy


@functools.lru_cache(maxsize=8)
def _ppo(cfg: PPOConfig) -> tuple[Callable[..., Any], Callable[..., Any]]:
    batch = cfg.num_envs * cfg.num_steps
    mb = batch // cfg.minibatches
    updates_per_iter = cfg.epochs * cfg.minibatches
    total_updates = cfg.iterations * updates_per_iter

    def frac(count: jax.Array) -> jax.Array:
        return 1.0 - count / total_updates if cfg.anneal else jnp.ones(())

    lr = optax.linear_schedule(cfg.lr, 0.0, total_updates) if cfg.anneal else cfg.lr
    opt = optax.chain(
        optax.clip_by_global_norm(cfg.max_grad_norm), optax.adam(lr, eps=1e-5)
    )

    def loss(
        nets: tuple[Params, Params], mbatch: tuple[jax.Array, ...], clip: jax.Array
    ) -> jax.Array:
        return _ppo_loss(nets, mbatch, clip, cfg)

    def iteration(state: tuple[Any, ...], _: None) -> tuple[tuple[Any, ...], None]:
        nets, s, env, obs, key, count = state
        key, k_roll, k_perm = jax.random.split(key, 3)
        env, obs, b = _rollout(nets[0], env, obs, k_roll, cfg.num_steps)
        adv, targets = _advantages(nets[1], b, cfg.gamma, cfg.lam)
        flat = tuple(
            x.reshape(batch, *x.shape[2:])
            for x in (b.obs, b.actions, b.log_probs, adv, targets)
        )

        def epoch(carry: tuple[Any, ...], k: jax.Array) -> tuple[tuple[Any, ...], None]:
            perm = jax.random.permutation(k, batch).reshape(cfg.minibatches, mb)

            def update(
                carry: tuple[Any, ...], idx: jax.Array
            ) -> tuple[tuple[Any, ...], None]:
                nets, s, count = carry
                grads = jax.grad(loss)(
                    nets, tuple(x[idx] for x in flat), cfg.clip * frac(count)
                )
                upd, s = opt.update(grads, s, nets)
                return (optax.apply_updates(nets, upd), s, count + 1), None

            carry, _ = jax.lax.scan(update, carry, perm)
            return carry, None

        (nets, s, count), _ = jax.lax.scan(
            epoch, (nets, s, count), jax.random.split(k_perm, cfg.epochs)
        )
        return (nets, s, env, obs, key, count), None

    def init(key: jax.Array) -> tuple[Any, ...]:
        k_net, k_env, key = jax.random.split(key, 3)
        nets = _init_nets(k_net, cfg.hidden)
        env, obs = _vec_reset(k_env, cfg.num_envs)
        return (nets, opt.init(nets), env, obs, key, jnp.zeros((), jnp.int32))

    @jax.jit
    def chunk(state: tuple[Any, ...]) -> tuple[tuple[Any, ...], jax.Array]:
        state, _ = jax.lax.scan(iteration, state, None, length=cfg.eval_every)
        return state, jnp.asarray(cfg.eval_every * batch)

    return init, chunk


def train_ppo(
    cfg: PPOConfig, seed: int, stop_at: float | None = None, confirm: bool = True
) -> PGResult:
    """Proximal policy optimization with the clipped objective (Schulman et al. 2017,
    Algorithm 1 and eqs. (7), (9)). Each iteration takes ``num_steps`` steps in each of
    ``num_envs`` environments under pi_old, computes GAE advantages A_t
    (:func:`reference.pg_jax.gae`, Schulman et al. 2016) and targets R_t = A_t + V_old(s_t),
    then for ``epochs`` epochs over ``minibatches`` random minibatches takes Adam steps on

        L = -mean(min(r_t A_t, clip(r_t, 1 - eps, 1 + eps) A_t)) + c_v mean((R_t - V(s_t))^2) / 2
            - c_H mean(H(pi(. | s_t))),    r_t = pi(a_t | s_t) / pi_old(a_t | s_t),

    with the advantages normalized per minibatch, the gradient clipped to global norm
    ``max_grad_norm``, and the learning rate and eps annealed linearly to 0 if ``anneal``."""
    _check(cfg, seed)
    chunks = -(-cfg.iterations // cfg.eval_every)
    return _drive(_ppo(cfg), seed, chunks, lambda s: s[0][0], stop_at, confirm)


# --------------------------------------------------------------------------- TRPO


class TRPOStep(NamedTuple):
    kl: jax.Array  # mean KL(pi_old || pi_new) of the accepted step (0 if none)
    # surrogate improvement L(theta_new) - L(theta_old) of the accepted step
    gain: jax.Array
    # the accepted j (step 2^-j beta s), or -1 if no step was accepted
    accepted: jax.Array
    # s, the conjugate-gradient solution of (F + damping I) s = g (flat)
    direction: jax.Array
    gradient: jax.Array  # g = grad L at theta_old (flat)


def trpo_step(
    pi: Params,
    obs: jax.Array,
    actions: jax.Array,
    adv: jax.Array,
    max_kl: float = 0.01,
    cg_iterations: int = 10,
    damping: float = 0.1,
    backtracks: int = 10,
) -> tuple[Params, TRPOStep]:
    """One TRPO policy update (Schulman et al. 2015, Appendix C), jittable.

    With theta flattened, L(theta') = mean(A pi_theta'(a|s) / pi_theta(a|s)),
    and F x = d/de grad KLbar(theta + e x) (``jax.jvp`` of ``jax.grad`` of the mean
    KL(pi_theta || pi_theta'), whose Hessian at theta' = theta is the Fisher matrix):
    s solves (F + damping I) s = g = grad L by ``cg_iterations`` steps of conjugate
    gradient, beta = sqrt(2 max_kl / s^T (F + damping I) s), and the new parameters are
    theta + 2^-j beta s for the first j < ``backtracks`` with mean KL <= max_kl and
    L(theta') > L(theta); theta itself if there is none.
    """
    theta, unravel = ravel_pytree(pi)
    logits_old = jax.lax.stop_gradient(mlp(pi, obs))
    logp_old = pg_jax.categorical_log_prob(logits_old, actions)

    def surrogate(th: jax.Array) -> jax.Array:
        logp = pg_jax.categorical_log_prob(mlp(unravel(th), obs), actions)
        return jnp.mean(jnp.exp(logp - logp_old) * adv)

    def mean_kl(th: jax.Array) -> jax.Array:
        return jnp.mean(pg_jax.categorical_kl(logits_old, mlp(unravel(th), obs)))

    def fvp(x: jax.Array) -> jax.Array:  # (F + damping I) x
        return jax.jvp(jax.grad(mean_kl), (theta,), (x,))[1] + damping * x

    g = jax.grad(surrogate)(theta)
    s, _ = jax.scipy.sparse.linalg.cg(fvp, g, maxiter=cg_iterations)
    full = jnp.sqrt(2.0 * max_kl / jnp.maximum(s @ fvp(s), 1e-30)) * s
    fractions = 0.5 ** jnp.arange(backtracks, dtype=theta.dtype)
    cands = theta[None, :] + fractions[:, None] * full[None, :]
    kls = jax.vmap(mean_kl)(cands)
    gains = jax.vmap(surrogate)(cands) - surrogate(theta)
    ok = (kls <= max_kl) & (gains > 0.0)
    j, some = jnp.argmax(ok), ok.any()
    kl, gain = jnp.where(some, kls[j], 0.0), jnp.where(some, gains[j], 0.0)
    info = TRPOStep(kl, gain, jnp.where(some, j, -1), s, g)
    return unravel(jnp.where(some, cands[j], theta)), info


@functools.lru_cache(maxsize=8)
def _trpo(cfg: TRPOConfig) -> tuple[Callable[..., Any], Callable[..., Any]]:
    batch = cfg.num_envs * cfg.num_steps
    mb = batch // cfg.value_minibatches
    opt_v = optax.adam(cfg.lr_value)

    def iteration(state: tuple[Any, ...], _: None) -> tuple[tuple[Any, ...], None]:
        pi, v, s_v, env, obs, key = state
        key, k_roll, k_perm = jax.random.split(key, 3)
        env, obs, b = _rollout(pi, env, obs, k_roll, cfg.num_steps)
        adv, targets = _advantages(v, b, cfg.gamma, cfg.lam)
        obs_f, act_f = b.obs.reshape(batch, OBS), b.actions.reshape(batch)
        adv_f, tgt_f = adv.reshape(batch), targets.reshape(batch)
        adv_n = (adv_f - adv_f.mean()) / (adv_f.std() + 1e-8)
        pi, _info = trpo_step(
            pi,
            obs_f,
            act_f,
            adv_n,
            cfg.max_kl,
            cfg.cg_iterations,
            cfg.damping,
            cfg.backtracks,
        )

        def fit(
            carry: tuple[Params, Any], idx: jax.Array
        ) -> tuple[tuple[Params, Any], None]:
            v, s_v = carry
            grads = jax.grad(
                lambda v: 0.5 * jnp.mean((tgt_f[idx] - _value(v, obs_f[idx])) ** 2)
            )(v)
            upd, s_v = opt_v.update(grads, s_v, v)
            return (optax.apply_updates(v, upd), s_v), None

        perms = jax.vmap(lambda k: jax.random.permutation(k, batch))(
            jax.random.split(k_perm, cfg.value_epochs)
        )
        (v, s_v), _ = jax.lax.scan(fit, (v, s_v), perms.reshape(-1, mb))
        return (pi, v, s_v, env, obs, key), None

    def init(key: jax.Array) -> tuple[Any, ...]:
        k_net, k_env, key = jax.random.split(key, 3)
        pi, v = _init_nets(k_net, cfg.hidden)
        env, obs = _vec_reset(k_env, cfg.num_envs)
        return (pi, v, opt_v.init(v), env, obs, key)

    @jax.jit
    def chunk(state: tuple[Any, ...]) -> tuple[tuple[Any, ...], jax.Array]:
        state, _ = jax.lax.scan(iteration, state, None, length=cfg.eval_every)
        return state, jnp.asarray(cfg.eval_every * batch)

    return init, chunk


def train_trpo(
    cfg: TRPOConfig, seed: int, stop_at: float | None = None, confirm: bool = True
) -> PGResult:
    """Trust region policy optimization (Schulman et al. 2015, eq. (14) and Appendix C), with
    GAE advantages (Schulman et al. 2016). Each iteration collects ``num_steps`` x ``num_envs``
    steps, and with g = grad_theta L(theta), L(theta') = mean(pi_theta'(a|s) / pi_old(a|s) A)
    (advantages normalized) and F the Fisher matrix, the Hessian of the mean
    KL(pi_old || pi_theta') at theta' = theta (Fisher-vector products F x by ``jax.jvp`` of
    ``jax.grad`` of the mean KL, plus damping x):

        s = F^{-1} g by ``cg_iterations`` steps of conjugate gradient (jax.scipy.sparse.linalg.cg),
        beta = sqrt(2 delta / s^T F s),  theta' = theta + 2^{-j} beta s

    for the first j = 0, 1, ... whose mean KL is <= delta and whose surrogate improves
    (no step if none does); then the value network is fit to the lambda-return targets by
    ``value_epochs`` epochs of minibatch Adam."""
    _check(cfg, seed)
    chunks = -(-cfg.iterations // cfg.eval_every)
    return _drive(_trpo(cfg), seed, chunks, lambda s: s[0], stop_at, confirm)
