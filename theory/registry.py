"""The theorem registry: the one table that tests, book, ``rlref check`` and the grader read.

Each entry has a stable id, a one-line title, the statement in MyST markdown with LaTeX
math, its source (the notes' section and the textbook or paper), the names of the
functions it judges, the check, and the Hypothesis strategy that generates the check's
inputs. A check takes ``(example, impl)``: ``example`` is a dict drawn from the strategy,
``impl`` is the implementation under test (any object with the named functions as
attributes, by default the ``reference`` package). It returns nothing and raises
:class:`TheoremViolation` when the statement is false for ``impl`` on ``example``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

from hypothesis.strategies import SearchStrategy

__all__ = [
    "Theorem",
    "TheoremViolation",
    "ImplementationRaised",
    "register",
    "theorem",
    "get",
    "all_theorems",
    "ids",
    "is_contract",
]


class TheoremViolation(AssertionError):
    """The statement of a theorem is false for the implementation under test."""


class ImplementationRaised(TheoremViolation):
    """A violation: the function under test raised where it runs out of process (the
    grader's sandbox), so only the type's name and the message came back.

    A violation like any other, except to a check that asks for a refusal
    (:func:`theory._judging.refuses`), which reads ``error_type`` and ``error_message``.
    """

    def __init__(self, message: str, error_type: str, error_message: str) -> None:
        super().__init__(message)
        self.error_type = error_type
        self.error_message = error_message


Check = Callable[[dict[str, Any], Any], None]


@dataclass(frozen=True)
class Theorem:
    id: str
    title: str
    statement: str
    source: str
    uses: tuple[str, ...]
    check: Check
    strategy: SearchStrategy[dict[str, Any]]
    chapter: str = ""

    def __post_init__(self) -> None:
        if not self.id or self.id != self.id.strip().lower() or " " in self.id:
            raise ValueError(
                f"a theorem id is lower-case with no spaces, got {self.id!r}"
            )


_REGISTRY: dict[str, Theorem] = {}


def register(thm: Theorem) -> Theorem:
    if thm.id in _REGISTRY:
        raise ValueError(f"theorem id {thm.id!r} is registered twice")
    _REGISTRY[thm.id] = thm
    return thm


def theorem(
    *,
    id: str,
    title: str,
    statement: str,
    source: str,
    uses: tuple[str, ...],
    strategy: SearchStrategy[dict[str, Any]],
    chapter: str = "",
) -> Callable[[Check], Check]:
    """Decorator: register the decorated check under ``id``."""

    def decorate(check: Check) -> Check:
        register(
            Theorem(
                id, title, statement.strip(), source, uses, check, strategy, chapter
            )
        )
        return check

    return decorate


def get(theorem_id: str) -> Theorem:
    try:
        return _REGISTRY[theorem_id]
    except KeyError:
        known = ", ".join(sorted(_REGISTRY))
        raise ValueError(
            f"no theorem with id {theorem_id!r}; registered ids: {known}"
        ) from None


def all_theorems() -> Iterator[Theorem]:
    return iter(list(_REGISTRY.values()))


def ids() -> list[str]:
    return list(_REGISTRY)


def is_contract(thm: Theorem) -> bool:
    """Whether ``thm`` is an input contract (:mod:`theory.contracts`): invalid input refused
    with a ``ValueError`` naming what is wrong and where. ``rlref grade`` leaves these out
    unless asked (``--contracts``); ``rlref check`` and the book run them all."""
    return thm.check.__module__.startswith("theory.contracts.")
