"""Bug: reward-to-go ignores the episode ends: the return of one episode runs on into the next."""

import numpy as np


def reward_to_go(rewards, gamma, episode_end):
    r = np.asarray(rewards, dtype=float)
    G = np.zeros_like(r)
    acc = 0.0
    for t in reversed(range(len(r))):
        acc = r[t] + gamma * acc  # BUG: acc is never reset at episode_end[t]
        G[t] = acc
    return G
