"""Bug: PUCT's bonus divides by N(s, a) instead of 1 + N(s, a), guarding the unvisited child
with max(., 1)."""

import math


def puct_score(q, prior, n_parent, n_child, c=1.25):
    return q + c * prior * math.sqrt(n_parent) / max(n_child, 1)
