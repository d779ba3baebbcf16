"""Bug: the backup adds the same return g to every edge, whichever player chose it (no sign flip
for player 1 in a zero-sum game)."""


def mcts_backup(q, n, movers, g):
    new_q, new_n = [], []
    for qi, ni in zip(q, n, strict=True):
        new_n.append(ni + 1)
        new_q.append(qi + (g - qi) / (ni + 1))
    return new_q, new_n
