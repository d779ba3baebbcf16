"""The Rainbow ablation in miniature (Hessel et al. 2018, Figure 3) on CartPole-v1.

Rainbow (``reference.dqn_agent.rainbow_config``) and Rainbow with each of its six extensions
switched off, each trained on ``SEEDS`` seeds for ``STEPS`` environment steps. For every run
it records the training-episode returns binned by environment step (the mean return of the
episodes that end in each bin of ``BIN`` steps; NaN for a bin where none ends) and the greedy
policy's mean return over 100 episodes of Gymnasium's own ``CartPole-v1`` (seeds 10000 to
10099). The record goes to ``book/data/rainbow_ablation.json``, which the DQN chapter plots;
``tests/test_rainbow_ablation.py`` checks that the record's configurations are the ones this
script builds from the current code and (marked ``slow_deep``) that rerunning one of its runs
reproduces it.

The 35 runs take about 10 minutes on 2 cores, too long for the book's build (each chapter
executes in under a minute), so the book plots this record and says when and where it was
made. Run it with

    make ablation        (or: .venv/bin/python -m tools.rainbow_ablation)
"""

from __future__ import annotations

import dataclasses
import datetime
import json
import platform
import subprocess
import time
from pathlib import Path
from typing import Any

import numpy as np

RECORD = (
    Path(__file__).resolve().parent.parent / "book" / "data" / "rainbow_ablation.json"
)
STEPS = 30_000
BIN = 1_000
SEEDS = (0, 1, 2, 3, 4)
EVAL_EPISODES, EVAL_SEED = 100, 10_000

#: Each variant: its label, and the DQNConfig fields that differ from Rainbow's.
VARIANTS: dict[str, dict[str, Any]] = {
    "Rainbow": {},
    "no double": {"double": False},
    "no dueling": {"dueling": False},
    "no prioritized": {"prioritized": False},
    "no multi-step": {"n_step": 1},
    "no distributional": {"distributional": False},
    "no noisy": {"noisy": False},
}


def configs() -> dict[str, Any]:
    """The DQNConfig of each variant, as the current code builds it."""
    from reference.dqn_agent import rainbow_config

    return {
        name: rainbow_config(total_steps=STEPS, buffer_size=STEPS, **changes)
        for name, changes in VARIANTS.items()
    }


def binned_returns(
    episode_ends: np.ndarray, episode_returns: np.ndarray
) -> list[float | None]:
    """Mean return of the episodes ending in each bin (1..BIN], (BIN..2 BIN], ...; None if none."""
    n_bins = STEPS // BIN
    which = (np.asarray(episode_ends) - 1) // BIN
    out: list[float | None] = []
    for b in range(n_bins):
        r = np.asarray(episode_returns)[which == b]
        out.append(float(r.mean()) if r.size else None)
    return out


def run_one(cfg: Any, seed: int) -> dict[str, Any]:
    """One training run: its binned curve, greedy evaluation and seconds."""
    from reference.dqn_agent import greedy_returns, train_dqn

    start = time.perf_counter()
    res = train_dqn(cfg, seed)
    seconds = time.perf_counter() - start
    g = greedy_returns(res.params, cfg, episodes=EVAL_EPISODES, seed=EVAL_SEED)
    return {
        "seed": seed,
        "binned_returns": binned_returns(res.episode_ends, res.episode_returns),
        "greedy_mean_return": float(g.mean()),
        "seconds": round(seconds, 2),
    }


def main() -> None:
    import jax

    start = time.perf_counter()
    record: dict[str, Any] = {
        "made_by": "python -m tools.rainbow_ablation",
        "date": datetime.datetime.now(datetime.timezone.utc).strftime(
            "%Y-%m-%d %H:%M UTC"
        ),
        "commit": subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            check=False,
        ).stdout.strip(),
        "machine": f"{platform.machine()}, {_cores()} cores, jax {jax.__version__}",
        "steps": STEPS,
        "bin": BIN,
        "eval": {"episodes": EVAL_EPISODES, "seed": EVAL_SEED},
        "variants": {},
    }
    for name, cfg in configs().items():
        runs = []
        for seed in SEEDS:
            runs.append(run_one(cfg, seed))
            print(
                f"{name:18s} seed {seed}: greedy {runs[-1]['greedy_mean_return']:6.1f} "
                f"({runs[-1]['seconds']:.1f} s)",
                flush=True,
            )
        record["variants"][name] = {"config": dataclasses.asdict(cfg), "runs": runs}
    record["total_seconds"] = round(time.perf_counter() - start, 1)
    RECORD.parent.mkdir(parents=True, exist_ok=True)
    RECORD.write_text(json.dumps(record, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {RECORD} in {record['total_seconds']:.0f} s")


def _cores() -> int:
    import os

    return len(os.sched_getaffinity(0))


if __name__ == "__main__":
    main()
