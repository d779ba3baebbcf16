"""Benchmark: the jitted DQN and PPO of reference/ against sbx-rl (Stable Baselines Jax) on CartPole-v1.

Not collected by pytest (the suite collects test_*.py); it needs the deep and bench extras
(sbx-rl 0.28.0, torch 2.13.0 on the CPU), and `make bench` runs it as

    .venv/bin/python -m pip install -e ".[bench,deep]"
    .venv/bin/python tests/bench_deep.py

In one process, on seeds 0, 1 and 2, it trains our DQN (``reference.dqn_agent.train_dqn``,
``DQNConfig()``) and sbx's DQN, then our PPO (``reference.pg_agents.train_ppo``,
``PPOConfig()``) and sbx's PPO, and prints per seed and in total the environment steps per
second and the steps and wall time to 475, then each ratio (ours / sbx's) against its goal
with "goal met" or "goal not met": DQN >= 10x sbx's steps/s and <= 1/3 of its time to 475;
PPO >= 20x sbx's steps/s. A few minutes in all on 2 cores.

What is measured:

- "Reached 475": the greedy policy's mean return over 100 episodes of Gymnasium's own
  CartPole-v1, seeds 0-99 (``reference.nets.greedy_returns_gymnasium``, the network applied
  in numpy) is >= 475. sbx's networks are plain relu MLPs here, so their parameters are
  read into our layer format and judged by the same function. For PPO the checkpoint must
  first also reach 475 over 100 episodes of the jax.numpy CartPole
  (``reference.pg_agents.greedy_returns_jax``, with the evaluation keys ``train_ppo`` uses),
  so both PPOs face the test of ``train_ppo(stop_at=475)``.
- Checkpoints: PPO every 5 iterations (5 x 8 envs x 32 steps = 1,280 steps: ``PPOConfig``'s
  ``eval_every``) for both. ``train_dqn`` runs its whole length in one ``lax.scan`` and has
  no checkpoints: ours is run for 5k, 10k, 15k, ... steps, each a run of its own whose
  epsilon decays over the same 8,000 steps as the 50k run's (so each is a prefix of the 50k
  run), until one reaches 475; sbx's DQN is judged every 5,000 steps of one run (at the first
  rollout start at or past each, that is after the training of the steps before it).
- Caps, the same for both: DQN 50,000 steps (``DQNConfig().total_steps``, the zoo's
  ``n_timesteps``, over whose first 16% epsilon decays), PPO 64,000 steps
  (``PPOConfig().iterations`` x 256, over which both anneal). A run that never reaches 475
  prints "did not reach 475 in N steps". (sbx's DQN is the slow one, about 1,000 steps/s:
  a 100,000-step cap, epsilon still decaying over the first 8,000 steps, took 2.5 minutes a
  seed on the loaded 2 cores and seed 0 still did not reach 475, so the cap stays at 50k.)
- Time to 475: wall time from building the agent to the first checkpoint that reaches 475,
  evaluations excluded, compilation included (ours: the jit caches are cleared before each
  run, and for DQN it is the time of the one run of that length).
- Steps/s: environment steps per training second, compilation and evaluations excluded. Ours:
  DQN the whole 50k-step ``DQNConfig()`` run, compiled (its first 1,000 steps only act); PPO
  the whole 64k-step run of ``train_ppo(PPOConfig(), seed)``, compiled, between its first and
  last checkpoints. sbx: its run above, between its first and last checkpoints (sbx compiles
  each update step once, in the first seconds of a run). Totals are over all seeds; the time
  ratio compares the medians over seeds (a run that did not reach 475 counts as infinite).

Hyperparameters: rl-baselines3-zoo's for CartPole-v1 for both, as ``DQNConfig`` and
``PPOConfig`` give them, with these differences (the ones the two libraries leave):

- DQN, updates: ours takes one gradient step every 2 environment steps; sbx is run with
  ``train_freq=2, gradient_steps=1``, the same schedule, and the goals are judged against it.
  The zoo's own setting, ``train_freq=256, gradient_steps=128``, has the same ratio in bursts
  and is faster in sbx; it is printed as a second sbx row, "sbx, zoo schedule", on seed 0
  only (to keep the run short), with its steps/s ratio, not judged.
- DQN, loss: ours the squared TD error (the default and the tested configuration; with
  ``huber=True`` and these hyperparameters ours stayed at a greedy return of 9.3 on seed 0
  after 10k, 20k, 30k, 40k and 50k steps), sbx's the Huber loss (its only one).
- DQN, buffer: 50,000 for both (the zoo's 100k is cut to our run's length).
- Both, initialization: ours weights and biases uniform on +-1/sqrt(n_in)
  (``reference.nets.init_mlp``, PyTorch's default), sbx's flax defaults (LeCun normal weights,
  zero biases); PPO's last policy layer is scaled by 0.01 (biases 0) in ours and orthogonal
  with gain 0.01 in sbx (``ortho_init=True``).
- PPO, networks: relu in both (sbx's default tanh is replaced with ``nn.relu`` to match ours).
- PPO, optimizer: ours one Adam over the policy and value networks, the gradient clipped to
  global norm 0.5 over both, loss actor + 0.5 * (0.5 * mean squared error); sbx one Adam per
  network, each clipped to norm 0.5, value loss 0.5 * mean squared error. Adam eps 1e-5 in
  both (DQN: Adam's default 1e-8 in both, no gradient clipping in either).
- PPO, annealing: ours anneals the learning rate and the clip range linearly to 0 per
  gradient step over the 250 iterations, sbx per rollout over the same 64,000 steps.
- Environments: ours the jax.numpy CartPole (``reference.envs.jax_envs``, equal to
  Gymnasium's step for step, tested), sbx Gymnasium's CartPole-v1 (1 env for DQN, 8 in a
  DummyVecEnv for PPO). Seeds: the same integers; the random streams are of course not.

Measured (2 cores, nothing else running, one full run of 4 minutes): DQN 9,300 steps/s
against sbx's 1,490, 6.2x (goal not met); time to 475 2.4 s (median), while sbx's DQN reached
475 on none of the 3 seeds in 50,000 steps (goal met in that sense only); PPO 69,500 steps/s
against 6,800, 10.2x (goal not met), time to 475 1.7 s against 4.9 s. Under load (load
average 1-5) the DQN ratio fell to 3.1-3.9x. Both rates are bound by their updates: the
"update ceiling" lines time the agents' own updates alone (one jitted ``lax.scan`` of Adam
steps of the same loss, network and batch, no acting, environment or buffer) and print the
steps/s that allows: 10,200 for DQN (ours ran at 91% of it) and 74,800 for PPO (93%), while
the goals need 14,900 (1.5x the ceiling) and 136,000 (1.8x). With the zoo's burst schedule
sbx's DQN runs at 4,700 steps/s (ours 2.0x): what ours saves over sbx's ``train_freq=2`` is
mostly Python's per-step overhead, not compute.

Threads: OMP_NUM_THREADS, OPENBLAS_NUM_THREADS and MKL_NUM_THREADS are set to 2 (unless
already set) before numpy, jax or torch load, torch.set_num_threads(2), and jax runs on its
CPU client with its default thread pool over the machine's cores (2 here); both libraries run
in this one process on the same jax runtime, so XLA's settings are the same for both. The
1-minute load average is printed at the start and the end: the machine may be shared, and
other work on its 2 cores slows both libraries (not always equally).
"""

from __future__ import annotations

import os

THREADS = "2"
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, THREADS)
os.environ.setdefault("JAX_PLATFORMS", "cpu")

import functools  # noqa: E402
import math  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from collections.abc import Callable  # noqa: E402
from dataclasses import dataclass, replace  # noqa: E402
from importlib.metadata import version  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

SEEDS = (0, 1, 2)
ZOO_SEEDS = (0,)
THRESHOLD = 475.0
DQN_STEP = 5_000  # DQN's checkpoints: every 5,000 steps
GOAL_DQN_RATE, GOAL_DQN_TIME, GOAL_PPO_RATE = 10.0, 1 / 3, 20.0


@dataclass
class Run:
    seed: int
    steps: int  # environment steps at the checkpoint that reached 475, or at the cap
    seconds: float  # training seconds to that checkpoint (evaluations excluded)
    reached: bool
    rate_steps: int  # steps and seconds of the run the rate is measured on
    rate_seconds: float

    @property
    def to_475(self) -> float:
        return self.seconds if self.reached else math.inf


# ------------------------------------------------------------------------------ evaluation


def _flax_to_layers(params: Any) -> list[dict[str, np.ndarray]]:
    """A flax MLP's {"params": {"Dense_0": {"kernel", "bias"}, ...}} as reference.nets layers."""
    dense = params["params"]
    names = sorted(dense, key=lambda k: int(k.split("_")[1]))
    return [
        {"w": np.asarray(dense[k]["kernel"]), "b": np.asarray(dense[k]["bias"])}
        for k in names
    ]


def _gym_mean(layers: Any) -> float:
    from reference.nets import greedy_returns_gymnasium

    return float(greedy_returns_gymnasium(layers, episodes=100, seed=0).mean())


def _ppo_passes(layers: Any, seed: int, i: int) -> bool:
    """train_ppo's test at its i-th checkpoint (reference.pg_agents._drive): the jax.numpy
    CartPole's 100 greedy episodes, then Gymnasium's 100 (seeds 0-99), both >= 475."""
    import jax
    import jax.numpy as jnp

    from reference.pg_agents import greedy_returns_jax

    _, k_eval = jax.random.split(jax.random.key(seed))
    pi = jax.tree.map(jnp.asarray, layers)
    mean = float(greedy_returns_jax(pi, jax.random.fold_in(k_eval, i)).mean())
    return mean >= THRESHOLD and _gym_mean(layers) >= THRESHOLD


def _make_checkpoints(
    start: float, every: tuple[int, ...], passes: Callable[[Any, int], bool]
) -> Any:
    """An SB3 callback judging the policy at the first rollout start at or past each step
    count in ``every`` (after the training of the steps before it) and stopping the run at
    the first that reaches 475; training seconds exclude the evaluations."""
    from stable_baselines3.common.callbacks import BaseCallback

    class Checkpoints(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.pending = list(every)
            self.eval_seconds = 0.0
            self.log: list[tuple[int, float]] = []  # (steps, training seconds)
            self.hit = False
            self.i = 0

        def judge(self) -> None:
            if not self.pending or self.hit or self.num_timesteps < self.pending[0]:
                return
            now = time.perf_counter()
            self.log.append((self.num_timesteps, now - start - self.eval_seconds))
            while self.pending and self.pending[0] <= self.num_timesteps:
                self.pending.pop(0)
            self.hit = passes(self.model, self.i)
            self.i += 1
            self.eval_seconds += time.perf_counter() - now

        def _on_rollout_start(self) -> None:
            self.judge()

        def _on_step(self) -> bool:
            return not self.hit

    return Checkpoints()


def _sbx_run(seed: int, build: Callable[[], Any], cap: int, every: tuple[int, ...],
             passes: Callable[[Any, int], bool]) -> Run:  # fmt: skip
    start = time.perf_counter()
    model = build()
    cb = _make_checkpoints(start, every, passes)
    model.learn(total_timesteps=cap, callback=cb)
    cb.judge()  # the last checkpoint, at the cap
    steps, seconds = cb.log[-1]
    # the rate between the first and the last checkpoint (the whole run if it has one)
    s0, t0 = cb.log[0] if len(cb.log) > 1 else (0, 0.0)
    return Run(seed, steps, seconds, cb.hit, steps - s0, seconds - t0)


# ------------------------------------------------------------------------------ DQN


@functools.cache
def _dqn_full_run() -> Callable[[Any], Any]:
    """train_dqn's jitted run of DQNConfig() (50,000 steps), compiled and run once: kept here,
    as ours_dqn clears train_dqn's cache to time the compilation of each run to 475."""
    import jax

    from reference import dqn_agent

    run = dqn_agent._compiled_run(dqn_agent.DQNConfig())
    jax.block_until_ready(run(jax.random.key(0)))
    return run


def ours_dqn(seed: int) -> Run:
    import jax

    from reference import dqn_agent

    base = dqn_agent.DQNConfig()
    decay = base.epsilon_fraction * base.total_steps
    for steps in range(DQN_STEP, base.total_steps + 1, DQN_STEP):
        cfg = replace(base, total_steps=steps, epsilon_fraction=decay / steps)
        dqn_agent._compiled_run.cache_clear()
        start = time.perf_counter()
        res = dqn_agent.train_dqn(cfg, seed)
        seconds = time.perf_counter() - start
        reached = _gym_mean(res.params) >= THRESHOLD
        if reached:
            break
    run = _dqn_full_run()
    start = time.perf_counter()
    jax.block_until_ready(run(jax.random.key(seed)))
    rate_seconds = time.perf_counter() - start
    return Run(seed, steps, seconds, reached, base.total_steps, rate_seconds)


def sbx_dqn(seed: int, zoo: bool = False) -> Run:
    from sbx import DQN

    from reference.dqn_agent import DQNConfig

    c = DQNConfig()

    def build() -> Any:
        return DQN(
            "MlpPolicy", "CartPole-v1", learning_rate=c.learning_rate,
            buffer_size=c.buffer_size, learning_starts=c.learning_starts,
            batch_size=c.batch_size, gamma=c.gamma, tau=1.0,
            target_update_interval=c.target_every,
            train_freq=256 if zoo else c.train_every, gradient_steps=128 if zoo else 1,
            exploration_initial_eps=c.epsilon_start, exploration_final_eps=c.epsilon_end,
            exploration_fraction=c.epsilon_fraction,
            policy_kwargs={"net_arch": list(c.hidden)}, seed=seed,
        )  # fmt: skip

    def passes(model: Any, i: int) -> bool:
        return _gym_mean(_flax_to_layers(model.policy.qf_state.params)) >= THRESHOLD

    every = tuple(range(DQN_STEP, c.total_steps + 1, DQN_STEP))
    return _sbx_run(seed, build, c.total_steps, every, passes)


# ------------------------------------------------------------------------------ PPO


def ours_ppo(seed: int) -> Run:
    from reference import pg_agents

    cfg = pg_agents.PPOConfig()
    pg_agents._ppo.cache_clear()
    res = pg_agents.train_ppo(cfg, seed, stop_at=THRESHOLD)
    reached = res.steps_to_threshold is not None
    steps = res.steps_to_threshold if reached else int(res.steps[-1])
    seconds = res.seconds_to_threshold if reached else float(res.seconds[-1])
    full = pg_agents.train_ppo(cfg, seed)  # the whole run (no stop), compiled
    # the rate between the first and the last checkpoint, as for sbx
    rate_steps = int(full.steps[-1] - full.steps[0])
    rate_seconds = float(full.seconds[-1] - full.seconds[0])
    return Run(seed, steps, float(seconds), reached, rate_steps, rate_seconds)


def sbx_ppo(seed: int) -> Run:
    import flax.linen as nn
    from sbx import PPO
    from stable_baselines3.common.env_util import make_vec_env

    from reference.pg_agents import PPOConfig

    c = PPOConfig()
    batch = c.num_envs * c.num_steps

    def build() -> Any:
        env = make_vec_env("CartPole-v1", n_envs=c.num_envs, seed=seed)
        return PPO(
            "MlpPolicy", env, learning_rate=lambda p: c.lr * p, n_steps=c.num_steps,
            batch_size=batch // c.minibatches, n_epochs=c.epochs, gamma=c.gamma,
            gae_lambda=c.lam, clip_range=lambda p: c.clip * p, ent_coef=c.entropy_coef,
            vf_coef=c.value_coef, max_grad_norm=c.max_grad_norm, seed=seed,
            policy_kwargs={"net_arch": list(c.hidden), "activation_fn": nn.relu, "ortho_init": True},
        )  # fmt: skip

    def passes(model: Any, i: int) -> bool:
        return _ppo_passes(_flax_to_layers(model.policy.actor_state.params), seed, i)

    every = tuple(
        range(c.eval_every * batch, c.iterations * batch + 1, c.eval_every * batch)
    )
    return _sbx_run(seed, build, c.iterations * batch, every, passes)


# ------------------------------------------------------------------------------ report


def _rows(label: str, run: Callable[[int], Run], seeds: tuple[int, ...]) -> list[Run]:
    """Run each seed, printing its row as soon as it is measured."""
    runs = []
    for seed in seeds:
        r = run(seed)
        to = (
            f"{r.steps:>7,} steps, {r.seconds:6.1f} s"
            if r.reached
            else f"did not reach 475 in {r.steps:,} steps"
        )
        rate = r.rate_steps / r.rate_seconds
        print(f"  {label:<18} seed {seed}  {to:<38} {rate:>9,.0f} steps/s", flush=True)
        runs.append(r)
    return runs


def _rate(runs: list[Run]) -> float:
    return sum(r.rate_steps for r in runs) / sum(r.rate_seconds for r in runs)


def _load() -> str:
    """The 1-minute load average: other work on the 2 cores slows both libraries."""
    return f"{os.getloadavg()[0]:.1f}"


def _verdict(ok: bool) -> str:
    return "goal met" if ok else "goal not met"


def _rate_line(name: str, ours: list[Run], base: list[Run], goal: float) -> None:
    ratio = _rate(ours) / _rate(base)
    print(
        f"{name} steps/s, all seeds: ours {_rate(ours):,.0f}, sbx {_rate(base):,.0f}: "
        f"{ratio:.1f}x (goal >= {goal:g}x: {_verdict(ratio >= goal)})"
    )


def _time_line(name: str, ours: list[Run], base: list[Run], goal: float | None) -> None:
    a = statistics.median(r.to_475 for r in ours)
    b = statistics.median(r.to_475 for r in base)
    if math.isfinite(b):
        ratio, shown = a / b, f"{a / b:.2f} of sbx's"
    else:
        ratio, shown = (
            (0.0, "sbx's median is infinite")
            if math.isfinite(a)
            else (math.nan, "both infinite")
        )
    judged = (
        "no goal" if goal is None else f"goal <= {goal:.2f}: {_verdict(ratio <= goal)}"
    )
    reached = f"{sum(r.reached for r in base)} of {len(base)}"
    print(
        f"{name} time to 475, median over seeds: ours {a:.1f} s, sbx {b:.1f} s: "
        f"{shown}; sbx reached 475 on {reached} seeds ({judged})"
    )


def _best_rate(run: Callable[[], Any], work: int, repeat: int = 3) -> float:
    """work / seconds of the fastest of ``repeat`` calls of ``run`` (compiled before)."""
    import jax

    jax.block_until_ready(run())
    best = math.inf
    for _ in range(repeat):
        start = time.perf_counter()
        jax.block_until_ready(run())
        best = min(best, time.perf_counter() - start)
    return work / best


def dqn_update_ceiling(updates: int = 2_000) -> float:
    """Environment steps/s our DQN would reach if its updates were all it did: the rate of
    ``updates`` jitted Adam steps on ``dqn_agent._loss`` (the agent's own loss, network and
    batch size), one ``lax.scan`` over fixed random minibatches, times ``train_every`` (one
    update per that many steps). No acting, no environment, no buffer: an upper bound."""
    import jax
    import optax

    from reference import dqn_agent

    cfg = dqn_agent.DQNConfig()
    params = dqn_agent._init_net(jax.random.key(0), cfg)
    target = dqn_agent._init_net(jax.random.key(1), cfg)
    opt = optax.adam(cfg.learning_rate)
    k = jax.random.split(jax.random.key(2), 3)
    B = cfg.batch_size
    batches = (
        jax.random.normal(k[0], (updates, B, 4)),
        jax.random.randint(k[1], (updates, B), 0, 2),
        jax.numpy.ones((updates, B)),
        jax.random.normal(k[2], (updates, B, 4)),
        jax.numpy.zeros((updates, B)),
    )

    @jax.jit
    def run(params: Any, state: Any) -> Any:
        def step(c: Any, b: Any) -> Any:
            p, s = c
            u, s = opt.update(jax.grad(dqn_agent._loss)(p, target, b, cfg), s, p)
            return (optax.apply_updates(p, u), s), None

        return jax.lax.scan(step, (params, state), batches)[0]

    state = opt.init(params)
    return _best_rate(lambda: run(params, state), updates) * cfg.train_every


def ppo_update_ceiling(updates: int = 2_000) -> float:
    """The same bound for PPO: ``updates`` Adam steps (gradient clipped to norm 0.5, as in
    ``PPOConfig``) on the agent's own loss (``pg_agents._ppo_loss``) and networks
    (``pg_agents._init_nets``, 4-64-64-2 and 4-64-64-1) at its minibatch size
    (8 x 32 / 4 = 64), times the environment steps per update (8 x 32 steps per 20 epochs x
    4 minibatches)."""
    import jax
    import jax.numpy as jnp
    import optax

    from reference import pg_agents

    cfg = pg_agents.PPOConfig()
    nets = pg_agents._init_nets(jax.random.key(0), cfg.hidden)
    opt = optax.chain(
        optax.clip_by_global_norm(cfg.max_grad_norm), optax.adam(cfg.lr, eps=1e-5)
    )
    batch = cfg.num_envs * cfg.num_steps
    mb = batch // cfg.minibatches
    k = jax.random.split(jax.random.key(1), 4)
    data = (
        jax.random.normal(k[0], (updates, mb, 4)),
        jax.random.randint(k[1], (updates, mb), 0, 2),
        jnp.full((updates, mb), -0.7),
        jax.random.normal(k[2], (updates, mb)),
        jax.random.normal(k[3], (updates, mb)),
    )

    @jax.jit
    def run(nets: Any, state: Any) -> Any:
        def step(c: Any, b: Any) -> Any:
            n, s = c
            grads = jax.grad(pg_agents._ppo_loss)(n, b, cfg.clip, cfg)
            u, s = opt.update(grads, s, n)
            return (optax.apply_updates(n, u), s), None

        return jax.lax.scan(step, (nets, state), data)[0]

    state = opt.init(nets)
    steps_per_update = batch / (cfg.epochs * cfg.minibatches)
    return _best_rate(lambda: run(nets, state), updates) * steps_per_update


def _ceiling_line(
    name: str, ours: list[Run], base: list[Run], goal: float, ceiling: float
) -> None:
    need = goal * _rate(base)
    print(
        f"{name} update ceiling: {ceiling:,.0f} steps/s if updates were all it did; ours runs at "
        f"{_rate(ours) / ceiling:.0%} of it, and {goal:g}x sbx would need {need:,.0f} steps/s, "
        f"{need / ceiling:.1f}x the ceiling"
    )


def main() -> None:
    import jax
    import torch

    torch.set_num_threads(int(THREADS))
    warnings.filterwarnings("ignore", module="stable_baselines3")
    print(
        f"Deep agents against sbx-rl {version('sbx-rl')} (stable-baselines3 "
        f"{version('stable_baselines3')}, flax {version('flax')}) on CartPole-v1; "
        f"jax {jax.__version__}, torch {torch.__version__}"
    )
    print(
        f"threads: OMP/OPENBLAS/MKL_NUM_THREADS={os.environ['OMP_NUM_THREADS']}/"
        f"{os.environ['OPENBLAS_NUM_THREADS']}/{os.environ['MKL_NUM_THREADS']}, "
        f"torch {torch.get_num_threads()}, XLA's CPU client on {os.cpu_count()} cores "
        f"(its default), one jax runtime for both; load average {_load()}"
    )
    print(
        "\nDQN: steps and training seconds to 475 (evaluations excluded), steps/s "
        f"(checkpoints every {DQN_STEP:,} steps; cap 50,000 for both)",
        flush=True,
    )
    ours_d = _rows("ours", ours_dqn, SEEDS)
    sbx_d = _rows("sbx", sbx_dqn, SEEDS)
    zoo_d = _rows("sbx, zoo schedule", lambda s: sbx_dqn(s, zoo=True), ZOO_SEEDS)
    print(
        "\nPPO: steps and training seconds to 475 (evaluations excluded), steps/s "
        "(checkpoints every 1,280 steps; cap 64,000 for both)",
        flush=True,
    )
    ours_p = _rows("ours", ours_ppo, SEEDS)
    sbx_p = _rows("sbx", sbx_ppo, SEEDS)
    print()
    _rate_line("DQN", ours_d, sbx_d, GOAL_DQN_RATE)
    _time_line("DQN", ours_d, sbx_d, GOAL_DQN_TIME)
    _rate_line("PPO", ours_p, sbx_p, GOAL_PPO_RATE)
    _time_line("PPO", ours_p, sbx_p, None)
    _ceiling_line("DQN", ours_d, sbx_d, GOAL_DQN_RATE, dqn_update_ceiling())
    _ceiling_line("PPO", ours_p, sbx_p, GOAL_PPO_RATE, ppo_update_ceiling())
    print(f"load average at the end: {_load()}")
    zoo = _rate(ours_d[: len(ZOO_SEEDS)]) / _rate(zoo_d)
    print(
        f"(not judged: DQN steps/s against sbx's zoo schedule, train_freq 256 with 128 "
        f"gradient steps, seed {', '.join(map(str, ZOO_SEEDS))}: {zoo:.1f}x)"
    )


if __name__ == "__main__":
    main()
