"""Pieces the contract theorems share: generated arrays and generators, where to plant bad
entries."""

from __future__ import annotations

from typing import Any

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp


def float_arrays(
    shape: int | tuple[int, ...], scale: float = 10.0, elements: Any = None
) -> st.SearchStrategy[np.ndarray]:
    """Float arrays of ``shape``, with ``elements`` (default: 32-bit floats in [-scale,
    scale])."""
    if elements is None:
        elements = st.floats(-scale, scale, width=32)
    return hnp.arrays(np.float64, shape, elements=elements)


def seeded_rng(draw: Any) -> np.random.Generator:
    """A generator whose seed Hypothesis draws, so that a failing example replays."""
    return np.random.default_rng(draw(st.integers(0, 2**32 - 1)))


def planted(x: Any, where: tuple[int, int], value: Any) -> np.ndarray:
    """A float copy of the 1-d ``x`` with ``value`` at both places of ``where``."""
    out = np.array(x, dtype=float)
    out[list(where)] = value
    return out


@st.composite
def two_places(draw: Any, n: int) -> tuple[int, int]:
    """Two indices 0 <= i < j < n, the first of them drawn anywhere but the end (n >= 2)."""
    i = draw(st.integers(0, n - 2))
    j = draw(st.integers(i + 1, n - 1))
    return i, j
