"""The record of the Rainbow ablation (``book/data/rainbow_ablation.json``) that the DQN
chapter plots is the output of ``tools/rainbow_ablation.py`` on the current code.

The default run checks that the record holds every variant and seed the script runs, with
the configurations the current code builds (a change to ``rainbow_config`` or to a switch's
default makes the record stale, and this test says so: rerun ``make ablation``). The
``slow_deep`` test reruns one of the recorded runs and compares it with the record.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
from pathlib import Path

import pytest

pytest.importorskip("jax")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tools import rainbow_ablation as ablation  # noqa: E402


def _record() -> dict:
    return json.loads(ablation.RECORD.read_text(encoding="utf-8"))


def test_the_record_was_made_by_the_current_code() -> None:
    record = _record()
    assert record["steps"] == ablation.STEPS and record["bin"] == ablation.BIN
    assert list(record["variants"]) == list(ablation.VARIANTS)
    for name, cfg in ablation.configs().items():
        entry = record["variants"][name]
        # JSON has lists where the config has tuples
        now = json.loads(json.dumps(dataclasses.asdict(cfg)))
        assert entry["config"] == now, (
            f"{name}: the record is stale, rerun `make ablation`"
        )
        assert [r["seed"] for r in entry["runs"]] == list(ablation.SEEDS)
        for run in entry["runs"]:
            assert len(run["binned_returns"]) == ablation.STEPS // ablation.BIN
            assert 0.0 <= run["greedy_mean_return"] <= 500.0


def test_the_binning_of_episode_returns() -> None:
    ends = [10, 999, 1000, 1001, 2500]
    returns = [10.0, 20.0, 30.0, 40.0, 50.0]
    got = ablation.binned_returns(ends, returns)
    assert got[:3] == [20.0, 40.0, 50.0]
    assert all(x is None for x in got[3:])


@pytest.mark.slow_deep
def test_a_recorded_run_is_reproduced() -> None:
    name, seed = "Rainbow", 1
    cfg = ablation.configs()[name]
    again = ablation.run_one(cfg, seed)
    recorded = next(r for r in _record()["variants"][name]["runs"] if r["seed"] == seed)
    for a, b in zip(again["binned_returns"], recorded["binned_returns"], strict=True):
        assert (a is None and b is None) or math.isclose(a, b, rel_tol=1e-9), (a, b)
    assert again["greedy_mean_return"] == recorded["greedy_mean_return"]
