"""Bug: UCB1 divides by N(s, a) without handling an unvisited child (N(s, a) = 0 should score +inf)."""

import math

SQRT2 = math.sqrt(2.0)


def ucb1_score(q, n_parent, n_child, c=SQRT2):
    return q + c * math.sqrt(math.log(n_parent) / n_child)
