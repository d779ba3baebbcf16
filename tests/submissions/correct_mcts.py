"""Correct MCTS functions written differently from the reference: numpy scalars for the
scores, the backup as (N Q + G) / (N + 1) over a copy, and best_action drawing among the
tied best children with rng.integers instead of the reference's uniform float (ties must be
broken uniformly at random: best-action-breaks-ties-at-random)."""

import math

import numpy as np

SQRT2 = math.sqrt(2.0)


def hoeffding_bound(n, epsilon, low=0.0, high=1.0):
    z = np.asarray(epsilon, dtype=float) / (high - low)
    return np.exp(-2.0 * np.asarray(n, dtype=float) * z * z)


def ucb1_score(q, n_parent, n_child, c=SQRT2):
    if n_child == 0:
        return float("inf")
    return float(q + c * np.sqrt(np.log(float(n_parent)) / float(n_child)))


def puct_score(q, prior, n_parent, n_child, c=1.25):
    bonus = c * prior * np.sqrt(float(n_parent))
    return float(q + bonus / (n_child + 1.0))


def mcts_backup(q, n, movers, g):
    values, counts = [], []
    for value, count, mover in zip(q, n, movers, strict=True):
        ret = -g if mover == 1 else g
        values.append((count * value + ret) / (count + 1))
        counts.append(count + 1)
    return values, counts


def best_action(root, rng, rule="visits"):
    if rule == "visits":
        scores = {a: child.N for a, child in root.children.items()}
    else:
        scores = {a: child.Q for a, child in root.children.items() if child.N > 0}
    top = max(scores.values())
    tied = sorted(a for a, v in scores.items() if v == top)
    return tied[int(rng.integers(len(tied)))]
