"""DQN on the jax.numpy CartPole, the whole training run one jitted ``lax.scan``.

Mnih et al. (2015), Algorithm 1, with the networks of :mod:`reference.nets`, the targets
and losses of :mod:`reference.dqn_jax` (pinned to the numpy math the theorems judge), a
uniform replay ring buffer and the CartPole of :mod:`reference.envs.jax_envs`. Parameters,
optimizer state, buffer and key are explicit values threaded through the scan; the same key
gives the same run.

Deviations from the paper (CleanRL's list for its ``dqn_jax.py`` is similar): Adam instead of
RMSProp; an MLP on the 4-dimensional state instead of a convolutional network on frames; a
linear epsilon schedule over a fraction of the run; the Huber loss (error clipping) is an
option, the squared loss the default; ``double=True`` uses the Double DQN target (van Hasselt
et al. 2016). Importing this module needs the ``deep`` extra.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any, NamedTuple, cast

import jax
import jax.numpy as jnp
import numpy as np
import optax

from . import dqn_jax
from .envs.jax_envs import CartPoleState, cartpole_reset, cartpole_step
from .nets import Params, greedy_returns_gymnasium, init_mlp, mlp

__all__ = ["DQNConfig", "TrainResult", "train_dqn", "greedy_returns_gymnasium"]


@dataclass(frozen=True)
class DQNConfig:
    """Hyperparameters; the defaults are rl-baselines3-zoo's tuned DQN for CartPole-v1
    (``hyperparams/dqn.yml``: lr 2.3e-3, batch 64, buffer 100k, learning starts 1000, target
    update every 10 steps, train_freq 256 with 128 gradient steps, i.e. one update per 2
    steps, which here is ``train_every=2``; exploration over 16% of the run down to 0.04;
    two hidden layers of 256), with the buffer cut to the run's length."""

    total_steps: int = 50_000
    buffer_size: int = 50_000
    batch_size: int = 64
    gamma: float = 0.99
    learning_rate: float = 2.3e-3
    learning_starts: int = 1_000
    train_every: int = 2
    target_every: int = 10  # C: hard copy of the online parameters every C steps
    epsilon_start: float = 1.0
    epsilon_end: float = 0.04
    epsilon_fraction: float = 0.16  # fraction of total_steps over which epsilon decays linearly
    hidden: tuple[int, ...] = (256, 256)
    double: bool = False
    huber: bool = False


class TrainResult(NamedTuple):
    params: Params
    episode_returns: np.ndarray  # the return of each finished episode, in order
    episode_ends: np.ndarray  # the environment step (1-based) at which each ended


class _Carry(NamedTuple):
    params: Params
    target: Params
    opt_state: Any
    env: CartPoleState
    obs: jax.Array
    ret: jax.Array
    buf_obs: jax.Array
    buf_act: jax.Array
    buf_rew: jax.Array
    buf_next: jax.Array
    buf_term: jax.Array
    key: jax.Array


def _loss(params: Params, target: Params, batch: tuple[jax.Array, ...], cfg: DQNConfig) -> jax.Array:
    obs, act, rew, nxt, term = batch
    q_next_target = mlp(target, nxt)
    discount = cfg.gamma * (1.0 - term)
    if cfg.double:
        y = dqn_jax.double_dqn_targets(rew, discount, q_next_target, mlp(params, nxt))
    else:
        y = dqn_jax.dqn_targets(rew, discount, q_next_target)
    q = jnp.take_along_axis(mlp(params, obs), act[:, None], axis=1)[:, 0]
    delta = jax.lax.stop_gradient(y) - q
    return jnp.mean(dqn_jax.huber_loss(delta) if cfg.huber else 0.5 * delta**2)


def train_dqn(cfg: DQNConfig, seed: int) -> TrainResult:
    """Train DQN for ``cfg.total_steps`` environment steps; returns the online parameters and
    the learning curve (returns of the finished training episodes, epsilon-greedy). The run
    is compiled once per config (:func:`_compiled_run`), so further seeds cost no compilation."""
    params, done, ret = _compiled_run(cfg)(jax.random.key(seed))
    done, ret = np.asarray(done), np.asarray(ret)
    ends = np.flatnonzero(done)
    return TrainResult(params, ret[ends], ends + 1)


@functools.lru_cache(maxsize=8)
def _compiled_run(cfg: DQNConfig) -> Any:
    """The whole run as one jitted function of the key: initialization, then a ``lax.scan`` of
    ``cfg.total_steps`` steps, each one act / store / learn / update target."""
    optimizer = optax.adam(cfg.learning_rate)
    N = cfg.buffer_size
    decay_steps = max(1.0, cfg.epsilon_fraction * cfg.total_steps)

    def step(c: _Carry, t: jax.Array) -> tuple[_Carry, tuple[jax.Array, jax.Array]]:
        key, k_eps, k_act, k_batch, k_reset = jax.random.split(c.key, 5)
        frac = jnp.minimum(t / decay_steps, 1.0)
        epsilon = cfg.epsilon_start + frac * (cfg.epsilon_end - cfg.epsilon_start)
        greedy = jnp.argmax(mlp(c.params, c.obs))
        action = jnp.where(jax.random.uniform(k_eps) < epsilon, jax.random.randint(k_act, (), 0, 2), greedy)
        env, nxt, reward, terminated, truncated = cartpole_step(c.env, action)
        i = t % N
        buf = (
            c.buf_obs.at[i].set(c.obs), c.buf_act.at[i].set(action), c.buf_rew.at[i].set(reward),
            c.buf_next.at[i].set(nxt), c.buf_term.at[i].set(terminated.astype(jnp.float32)),
        )  # fmt: skip
        ret = c.ret + reward
        done = terminated | truncated
        reset_env, reset_obs = cartpole_reset(k_reset)
        env = jax.tree.map(lambda a, b: jnp.where(done, a, b), reset_env, env)
        obs = jnp.where(done, reset_obs, nxt)

        def update(args: tuple[Params, Any]) -> tuple[Params, Any]:
            params, opt_state = args
            idx = jax.random.randint(k_batch, (cfg.batch_size,), 0, jnp.minimum(t + 1, N))
            batch = tuple(b[idx] for b in buf)
            grads = jax.grad(_loss)(params, c.target, batch, cfg)
            updates, opt_state = optimizer.update(grads, opt_state, params)
            return optax.apply_updates(params, updates), opt_state

        learn = (t >= cfg.learning_starts) & (t % cfg.train_every == 0)
        params, opt_state = jax.lax.cond(learn, update, lambda a: a, (c.params, c.opt_state))
        target = jax.tree.map(lambda o, g: jnp.where(t % cfg.target_every == 0, o, g), params, c.target)
        new = _Carry(params, target, opt_state, env, obs, jnp.where(done, 0.0, ret), *buf, key)
        return new, (done, ret)

    @jax.jit
    def run(key: jax.Array) -> tuple[Params, jax.Array, jax.Array]:
        k_net, k_env, key = jax.random.split(key, 3)
        params = init_mlp(k_net, [4, *cfg.hidden, 2])
        env, obs = cartpole_reset(k_env)
        carry = _Carry(
            params, params, optimizer.init(params), env, obs, jnp.zeros(()),
            jnp.zeros((N, 4)), jnp.zeros(N, jnp.int32), jnp.zeros(N), jnp.zeros((N, 4)), jnp.zeros(N), key,
        )  # fmt: skip
        # (cast: jax's stubs for scan cannot match a tuple of outputs against the step's signature)
        scanned: tuple[_Carry, tuple[jax.Array, jax.Array]] = jax.lax.scan(
            cast(Any, step), carry, jnp.arange(cfg.total_steps)
        )
        carry, (done, ret) = scanned
        return carry.params, done, ret

    return run
