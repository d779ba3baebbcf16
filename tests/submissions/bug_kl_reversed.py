"""Bug: KL(q || p) computed for KL(p || q): the arguments of the divergence swapped."""

import numpy as np
from scipy.special import log_softmax


def categorical_kl(p_logits, q_logits):
    log_p = log_softmax(np.asarray(p_logits, dtype=float), axis=-1)
    log_q = log_softmax(np.asarray(q_logits, dtype=float), axis=-1)
    return np.sum(np.exp(log_q) * (log_q - log_p), axis=-1)  # BUG: weighted by q, not p
