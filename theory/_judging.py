"""Shared pieces of the checks: validating what an implementation returned, tolerances."""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import Any

import numpy as np

from reference import TabularMDP

from . import oracles
from .registry import ImplementationRaised, TheoremViolation

__all__ = [
    "vector",
    "matrix",
    "int_policy",
    "value_scale",
    "tolerance",
    "call",
    "refuses",
    "accepts",
    "names",
    "fmt",
    "sup",
]


def fmt(x: Any) -> str:
    return np.array2string(np.asarray(x), precision=6, separator=", ", threshold=50)


def sup(x: Any) -> float:
    """max |x| over the entries of x (0 for an empty array): the sup norm of the checks."""
    return float(np.max(np.abs(np.asarray(x)), initial=0.0))


def call(impl: Any, name: str, *args: Any, **kwargs: Any) -> Any:
    """``impl.name(*args, **kwargs)``; a missing function is a violation, not a crash."""
    fn = getattr(impl, name, None)
    if not callable(fn):
        raise TheoremViolation(
            f"the implementation under test has no function {name!r}"
        )
    return fn(*args, **kwargs)


#: The place the grader's worker appends to a message: `` (File '...', line N, in f)``.
_WHERE = re.compile(r" \(File '[^']*', line \d+, in [^)]*\)(?=»?$)")


def names(message: str, token: str) -> bool:
    """Whether ``message`` names ``token`` (``"V[3]"``, ``"gamma"``): the token occurs with
    no letter, digit or underscore on either side, so ``"V[1]"`` is not named by ``"V[10]"``
    or ``"QV[1]"``, nor ``"gamma"`` by ``"gammas"``."""
    pattern = r"(?<![A-Za-z0-9_])" + re.escape(token) + r"(?![A-Za-z0-9_])"
    return re.search(pattern, message) is not None


def _value_error(
    impl: Any, name: str, args: tuple[Any, ...], kwargs: dict[str, Any]
) -> tuple[Any, str | None]:
    """``impl.name(*args, **kwargs)``: what it returned and None, or None and the message of
    the ``ValueError`` it raised, in process or in the grader's sandbox (where only the
    type's name comes back, and the worker's `` (File ..., line N, in f)`` is cut off). Any
    other exception propagates."""
    try:
        return call(impl, name, *args, **kwargs), None
    except ImplementationRaised as raised:
        if raised.error_type != "ValueError":
            raise
        return None, _WHERE.sub("", raised.error_message)
    except ValueError as exc:
        return None, str(exc)


def refuses(
    impl: Any,
    name: str,
    *args: Any,
    what: str,
    naming: Sequence[str | tuple[str, ...]] = (),
    **kwargs: Any,
) -> None:
    """``impl.name(*args, **kwargs)`` refuses ``what`` (an invalid input, in words): it raises
    ``ValueError`` whose message names every token of ``naming`` (see :func:`names`), the
    DESIGN contract "raises ValueError naming what is wrong and where"; else a violation.
    A tuple in ``naming`` is one thing spelled several ways (an argument's name and its
    symbol, ``("n_parent", "N(s)")``): naming any of them is naming it.

    Any other exception (a ``TypeError``, a ``NotImplementedError``, a violation from the
    grader's sandbox other than a ``ValueError``) propagates: it is not a refusal. In the
    grader's sandbox only the type's name comes back, so there a subclass of ``ValueError``
    does not count as one; in process it does.
    """
    _, message = _value_error(impl, name, args, kwargs)
    if message is None:
        raise TheoremViolation(f"{name} accepted {what}; it must raise ValueError")
    spellings = [(token,) if isinstance(token, str) else token for token in naming]
    missing = [s for s in spellings if not any(names(message, t) for t in s)]
    if missing:
        raise TheoremViolation(
            f"{name} refused {what}, but its message does not name "
            f"{', '.join(' or '.join(s) for s in missing)}: {message!r}"
        )


def accepts(impl: Any, name: str, *args: Any, what: str, **kwargs: Any) -> Any:
    """``impl.name(*args, **kwargs)`` on ``what``, a valid input at the edge of the valid
    range (a bound that is allowed, the smallest count): what it returns, or a violation if it
    refuses with a ``ValueError``."""
    returned, message = _value_error(impl, name, args, kwargs)
    if message is not None:
        raise TheoremViolation(f"{name} refused {what}, which is valid: {message!r}")
    return returned


def vector(out: Any, n: int, what: str) -> np.ndarray:
    return array(out, (n,), what)


def matrix(out: Any, shape: tuple[int, int], what: str) -> np.ndarray:
    return array(out, shape, what)


def array(out: Any, shape: tuple[int, ...], what: str) -> np.ndarray:
    """``out`` as a finite float array of exactly ``shape``, or a violation saying what it is."""
    try:
        arr = np.asarray(out, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TheoremViolation(f"{what} is not an array of numbers: {out!r}") from exc
    if arr.shape != shape:
        raise TheoremViolation(f"{what} has shape {arr.shape}, expected {shape}")
    if not np.all(np.isfinite(arr)):
        raise TheoremViolation(f"{what} has non-finite entries: {fmt(arr)}")
    return arr


def int_policy(out: Any, mdp: TabularMDP, what: str) -> np.ndarray:
    arr = np.asarray(out)
    if arr.shape != (mdp.n_states,) or not np.issubdtype(arr.dtype, np.integer):
        raise TheoremViolation(
            f"{what} must be an integer array of shape ({mdp.n_states},), got "
            f"dtype {arr.dtype} and shape {arr.shape}"
        )
    if np.any((arr < 0) | (arr >= mdp.n_actions)):
        raise TheoremViolation(
            f"{what} has actions outside 0..{mdp.n_actions - 1}: {fmt(arr)}"
        )
    return arr.astype(np.int64)


def value_scale(mdp: TabularMDP) -> float:
    """The scale of the values: R_max / (1 - gamma), a bound on |V^pi| for every policy;
    under gamma = 1, |V*| + R_max, with V* from the brute-force oracle of
    :func:`theory.oracles.optimal` (not from the reference's planners, which the checks
    that use this tolerance may be judging)."""
    r_max = float(np.max(np.abs(mdp.R), initial=0.0))
    if mdp.gamma < 1.0:
        return r_max / (1.0 - mdp.gamma)
    V, _ = oracles.optimal(mdp)
    return float(np.max(np.abs(V), initial=0.0)) + r_max


def tolerance(mdp: TabularMDP, rel: float = 1e-7) -> float:
    """Absolute tolerance for values: ``rel`` times the scale of the values, plus ``rel``."""
    return rel * (1.0 + value_scale(mdp))


def optimal_actions_violations(
    mdp: TabularMDP, policy: np.ndarray, Q_star: np.ndarray, tol: float
) -> np.ndarray:
    """States where ``policy`` picks an action more than ``tol`` below max_a Q*(s, a)."""
    chosen = Q_star[np.arange(mdp.n_states), policy]
    return np.flatnonzero(chosen < Q_star.max(axis=1) - tol)


def stops_at_first_below(residuals: np.ndarray, threshold: float) -> bool:
    """Whether a run of sweeps ended at the first one whose residual is below ``threshold``
    (or exactly 0): value iteration's stopping rule (Puterman 1994, Theorem 6.3.1)."""
    below = np.flatnonzero((residuals < threshold) | (residuals == 0.0))
    return bool(below.size) and int(below[0]) == residuals.size - 1
