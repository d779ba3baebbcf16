"""Bug: UCB1's bonus takes the log of the child's count, ln N(s, a), instead of the parent's, ln N(s)."""

import math

SQRT2 = math.sqrt(2.0)


def ucb1_score(q, n_parent, n_child, c=SQRT2):
    if n_child == 0:
        return math.inf
    return q + c * math.sqrt(math.log(n_child) / n_child)
