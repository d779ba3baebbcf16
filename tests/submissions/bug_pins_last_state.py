"""Bug: under gamma = 1 the last state is pinned to V = 0, as if it were the terminal state.

The real terminal states are left free (least squares): wrong values when no terminal is last.
"""

import numpy as np


def policy_evaluation(mdp, policy):
    policy = np.asarray(policy)
    S, A = mdp.n_states, mdp.n_actions
    pi = np.eye(A)[policy] if policy.ndim == 1 else policy
    P_pi = np.einsum("sa,sat->st", pi, mdp.dense_P())
    R_pi = (pi * mdp.R).sum(axis=1)
    M = np.eye(S) - mdp.gamma * P_pi
    if mdp.gamma == 1:
        M[S - 1] = 0.0  # BUG: "the terminal state is the last one", V(S-1) = 0
        M[S - 1, S - 1] = 1.0
        R_pi[S - 1] = 0.0
    return np.linalg.lstsq(M, R_pi, rcond=None)[0]
