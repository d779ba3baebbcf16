"""Bug: the baseline is added to the return instead of subtracted."""

import numpy as np


def reinforce_loss(log_probs, returns, baseline=None):
    lp = np.asarray(log_probs, dtype=float)
    G = np.asarray(returns, dtype=float)
    b = np.zeros_like(G) if baseline is None else np.asarray(baseline, dtype=float)
    return float(-np.mean(lp * (G + b)))  # BUG: G + b
