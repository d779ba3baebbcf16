"""The deep agents' losses: ``jax.grad`` equals central differences, in float64.

The registry's ``gradients-match-finite-differences`` judges the numpy DQN step; this file is
its jax side (the registry never imports jax). Each loss the jitted agents differentiate is
checked as a function of its parameters, at fixed inputs, along random directions u:

    | grad f(x) . u - (f(x + h u) - f(x - h u)) / (2h) | <= tol

Tolerance: for f three times differentiable near x the central difference errs by
h^2 |f'''| / 6 plus a rounding of about eps |f| / h; with h = 1e-6, |f| <= 1e3 and the
small networks here (|f'''| well below 1e3) that is below 1e-9 + 2e-7, so tol = 1e-6 (1 + |grad . u|).
A ReLU or a Huber kink within h of the evaluation point would break the smoothness; the
points are fixed (seeded), so the test is deterministic, and a kink inside the window would
show as a failure on every run, not as a flake. ``test_a_stop_gradient_on_the_wrong_side_is_caught``
shows the comparison failing for a plausible bug that ``jax.grad`` alone cannot see: a
``stop_gradient`` on the prediction instead of the target.

The losses built inside the agents' closures (SAC's and TD3's actor and critic losses) are
sums of the pieces checked here (the log-densities, ``mlp``) and of the agents' networks.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from jax.flatten_util import ravel_pytree

from reference import (
    alphazero,
    dqn_agent,
    dqn_jax,
    nets,
    offpolicy_agents,
    pg_agents,
    pg_jax,
)

H = 1e-6
DIRECTIONS = 4
B = 6


def _mismatch(f: Callable[[Any], jax.Array], x: Any, seed: int = 0) -> float:
    """max over random unit directions u of |grad f . u - central difference| / (1 + |grad f . u|)."""
    flat, unravel = ravel_pytree(x)
    g = np.asarray(jax.jit(jax.grad(lambda v: f(unravel(v))))(flat))
    fv = jax.jit(lambda v: f(unravel(v)))
    rng = np.random.default_rng(seed)
    worst = 0.0
    for _ in range(DIRECTIONS):
        u = rng.standard_normal(flat.shape[0])
        u /= np.linalg.norm(u)
        fd = (float(fv(flat + H * u)) - float(fv(flat - H * u))) / (2 * H)
        worst = max(worst, abs(float(g @ u) - fd) / (1.0 + abs(float(g @ u))))
    return worst


def _x64(run: Callable[[], float]) -> float:
    with jax.enable_x64(True):
        worst = run()
    print(f"largest relative mismatch: {worst:.3g}")
    return worst


def _dqn_batch(key: jax.Array, obs_dim: int, n_actions: int) -> tuple[jax.Array, ...]:
    k = jax.random.split(key, 4)
    obs = jax.random.normal(k[0], (B, obs_dim))
    act = jax.random.randint(k[1], (B,), 0, n_actions)
    rew = jax.random.normal(k[2], (B,)) * 3.0
    nxt = jax.random.normal(k[3], (B, obs_dim))
    term = jnp.array([0.0, 1.0, 0.0, 0.0, 1.0, 0.0])
    return obs, act, rew, nxt, term


@pytest.mark.parametrize(
    "switches",
    [{}, {"double": True}, {"huber": True}, {"double": True, "huber": True}],
    ids=["dqn", "double", "huber", "double-huber"],
)
def test_dqn_loss(switches: dict[str, bool]) -> None:
    cfg = dqn_agent.DQNConfig(hidden=(8,), **switches)

    def run() -> float:
        key = jax.random.key(1)
        params = dqn_agent._init_net(jax.random.key(2), cfg)
        target = dqn_agent._init_net(jax.random.key(3), cfg)
        batch = _dqn_batch(key, 4, 2)
        return _mismatch(lambda p: dqn_agent._loss(p, target, batch, cfg), params)

    assert _x64(run) < 1e-6


@pytest.mark.parametrize(
    "overrides",
    [{}, {"distributional": False}],
    ids=["rainbow", "rainbow-without-c51"],
)
def test_rainbow_loss(overrides: dict[str, Any]) -> None:
    cfg = dqn_agent.rainbow_config(hidden=(8,), n_atoms=11, **overrides)

    def run() -> float:
        params = dqn_agent._init_net(jax.random.key(2), cfg)
        target = dqn_agent._init_net(jax.random.key(3), cfg)
        obs, act, rew, nxt, term = _dqn_batch(jax.random.key(1), 4, 2)
        batch = (obs, act, rew * 10.0, nxt, 0.97 * (1.0 - term))
        weights = jnp.linspace(0.3, 1.0, B)
        noise = jax.random.key(4)  # the same noise on both sides of each difference
        return _mismatch(
            lambda p: dqn_agent._rainbow_loss(p, target, batch, weights, noise, cfg)[0],
            params,
        )

    assert _x64(run) < 1e-6


def test_alphazero_loss() -> None:
    def run() -> float:
        params = nets.init_mlp(jax.random.key(0), [18, 16, 10], dtype=jnp.float64)
        k = jax.random.split(jax.random.key(1), 3)
        x = jax.random.normal(k[0], (B, 18))
        mask = jax.random.uniform(k[1], (B, 9)) < 0.6
        mask = mask.at[:, 0].set(True)  # every position has a legal move
        pi = jnp.where(mask, jax.random.uniform(k[2], (B, 9)), 0.0)
        pi = pi / pi.sum(axis=1, keepdims=True)
        z = jnp.array([1.0, -1.0, 0.0, 1.0, 0.0, -1.0])
        return _mismatch(
            lambda p: alphazero.alphazero_loss(p, x, pi, z, mask, 1e-3)[0], params
        )

    assert _x64(run) < 1e-6


def test_actor_critic_losses() -> None:
    def run() -> float:
        pi, v = pg_agents._init_nets(jax.random.key(0), (8,))
        pi, v = jax.tree.map(lambda a: a.astype(jnp.float64), (pi, v))
        k = jax.random.split(jax.random.key(1), 4)
        obs = jax.random.normal(k[0], (B, 4))
        actions = jax.random.randint(k[1], (B,), 0, 2)
        adv = jax.random.normal(k[2], (B,))
        targets = jax.random.normal(k[3], (B,)) * 5.0

        def total(nets_: tuple[Any, Any]) -> jax.Array:
            actor, critic, entropy = pg_agents._actor_critic_losses(
                *nets_, obs, actions, adv, targets
            )
            return actor + 0.5 * critic - 0.01 * entropy

        return _mismatch(total, (pi, v))

    assert _x64(run) < 1e-6


def test_ppo_loss() -> None:
    def run() -> float:
        cfg = pg_agents.PPOConfig(entropy_coef=0.01)
        nets = pg_agents._init_nets(jax.random.key(0), (8,))
        k = jax.random.split(jax.random.key(1), 4)
        mbatch = (
            jax.random.normal(k[0], (B, 4)),
            jax.random.randint(k[1], (B,), 0, 2),
            # old log-probs: the ratios are near 1, between the clip's kinks
            jnp.full((B,), -0.7),
            jax.random.normal(k[2], (B,)),
            jax.random.normal(k[3], (B,)) * 5.0,
        )
        return _mismatch(lambda n: pg_agents._ppo_loss(n, mbatch, 0.2, cfg), nets)

    assert _x64(run) < 1e-6


def test_policy_pieces() -> None:
    def run() -> float:
        k = jax.random.split(jax.random.key(5), 4)
        p, q = jax.random.normal(k[0], (B, 3)), jax.random.normal(k[1], (B, 3))
        actions = jax.random.randint(k[2], (B,), 0, 3)
        # ratios away from the clip's kinks at 1 -+ 0.2 (by more than H)
        ratio = jnp.array([0.5, 0.9, 1.0, 1.1, 1.5, 2.0])
        adv = jnp.array([1.0, -2.0, 0.5, -0.5, 3.0, -1.0])
        u = jax.random.normal(k[3], (B, 1))
        return max(
            _mismatch(lambda x: pg_jax.categorical_kl(x[0], x[1]).sum(), (p, q)),
            _mismatch(lambda x: pg_jax.categorical_log_prob(x, actions).sum(), p),
            _mismatch(lambda x: pg_jax.categorical_entropy(x).sum(), p),
            _mismatch(lambda r: pg_jax.ppo_clip_objective(r, adv).sum(), ratio),
            _mismatch(
                lambda x: offpolicy_agents.tanh_gaussian_log_prob(
                    jnp.tanh(u), x[0], x[1]
                ).sum(),
                (jnp.zeros((B, 1)) + 0.3, jnp.full((B, 1), -0.5)),
            ),
            _mismatch(lambda d: dqn_jax.huber_loss(d).sum(), adv * 2.0),
        )

    assert _x64(run) < 1e-6


def test_a_stop_gradient_on_the_wrong_side_is_caught() -> None:
    """A DQN loss that stops the gradient of the prediction and lets it flow through the
    target: ``jax.grad`` happily differentiates it, but its gradient is not the function's."""
    cfg = dqn_agent.DQNConfig(hidden=(8,))

    def wrong(params: Any, target: Any, batch: tuple[jax.Array, ...]) -> jax.Array:
        obs, act, rew, nxt, term = batch
        y = dqn_jax.dqn_targets(rew, cfg.gamma * (1.0 - term), nets.mlp(params, nxt))
        q = jnp.take_along_axis(nets.mlp(params, obs), act[:, None], axis=1)[:, 0]
        return jnp.mean(0.5 * (y - jax.lax.stop_gradient(q)) ** 2)

    def run() -> float:
        params = dqn_agent._init_net(jax.random.key(2), cfg)
        target = dqn_agent._init_net(jax.random.key(3), cfg)
        batch = _dqn_batch(jax.random.key(1), 4, 2)
        return _mismatch(lambda p: wrong(p, target, batch), params)

    assert _x64(run) > 1e-2


@pytest.mark.parametrize("switches", [{}, {"double": True}, {"huber": True}])
def test_the_agents_loss_steps_like_the_judged_numpy_step(
    switches: dict[str, bool],
) -> None:
    """With no hidden layer the agent's Q is linear, Q(s, a) = [s, 1]^T theta[:, a] with
    theta = [W; b]: one SGD step on ``dqn_agent._loss`` equals ``reference.linear_dqn_step``,
    the function ``dqn-is-q-learning``, ``dqn-converges-on-tabular`` and
    ``gradients-match-finite-differences`` judge (float64 rounding: 1e-12)."""
    import reference as ref

    cfg = dqn_agent.DQNConfig(hidden=(), **switches)
    alpha = 0.1
    with jax.enable_x64(True):
        params = dqn_agent._init_net(jax.random.key(2), cfg)
        target = dqn_agent._init_net(jax.random.key(3), cfg)
        batch = _dqn_batch(jax.random.key(1), 4, 2)
        grads = jax.grad(dqn_agent._loss)(params, target, batch, cfg)
    obs, act, rew, nxt, term = (np.asarray(x) for x in batch)

    def theta(p: Any) -> np.ndarray:
        return np.vstack([np.asarray(p[0]["w"]), np.asarray(p[0]["b"])[None]])

    def feats(x: np.ndarray) -> np.ndarray:
        return np.hstack([x, np.ones((x.shape[0], 1))])

    want = ref.linear_dqn_step(
        theta(params),
        theta(target),
        feats(obs),
        act.astype(np.int64),
        rew,
        cfg.gamma * (1.0 - term),
        feats(nxt),
        alpha,
        double=cfg.double,
        kappa=1.0 if cfg.huber else None,
    )
    np.testing.assert_allclose(theta(params) - alpha * theta(grads), want, atol=1e-12)
