"""Pieces the contract theorems share: where to plant bad entries."""

from __future__ import annotations

from typing import Any

from hypothesis import strategies as st


@st.composite
def two_places(draw: Any, n: int) -> tuple[int, int]:
    """Two indices 0 <= i < j < n, the first of them drawn anywhere but the end (n >= 2)."""
    i = draw(st.integers(0, n - 2))
    j = draw(st.integers(i + 1, n - 1))
    return i, j
