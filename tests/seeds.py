"""The seeds of the statistical tests: fixed, and offset by ``RLREF_SEED``.

A test marked ``statistical`` draws its random numbers from ``rng(n)`` with its own constant
n. By default the offset is 0, so the suite is deterministic. ``make seeds`` reruns the
statistical tests with ``RLREF_SEED`` set to fresh random offsets, to check that their stated
false-failure bounds hold on any seed, not only on the ones the suite was written with.
"""

from __future__ import annotations

import os

import numpy as np

OFFSET = int(os.environ.get("RLREF_SEED", "0"))


def seed(n: int) -> int:
    """The seed n of a test, offset by RLREF_SEED."""
    return OFFSET + int(n)


def rng(n: int) -> np.random.Generator:
    """``numpy.random.default_rng(seed(n))``."""
    return np.random.default_rng(seed(n))
