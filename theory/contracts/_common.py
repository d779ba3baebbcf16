"""Pieces the contract theorems share: where to plant bad entries."""

from __future__ import annotations

from typing import Any

from hypothesis import strategies as st

from .._judging import refuses


@st.composite
def two_places(draw: Any, n: int) -> tuple[int, int]:
    """Two indices 0 <= i < j < n, the first of them drawn anywhere but the end (n >= 2)."""
    i = draw(st.integers(0, n - 2))
    j = draw(st.integers(i + 1, n - 1))
    return i, j


def refuses_either(
    impl: Any,
    name: str,
    *args: Any,
    what: str,
    naming: tuple[str, str],
    **kwargs: Any,
) -> None:
    """:func:`~theory._judging.refuses`, content with a message that names either token of
    ``naming`` (two spellings of one thing: an argument's name and its symbol)."""
    refuses(impl, name, *args, what=what, naming=(naming,), **kwargs)
