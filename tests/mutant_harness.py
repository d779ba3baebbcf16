"""Shared by the tests/test_*checks_can_fail.py files: plant a bug, check that it is caught.

A mutant is the reference with one function replaced by a realistic buggy version.
:func:`assert_caught` runs the theorem's check on it with a fixed seed (so the outcome is
deterministic), and asserts that the check fails, that its counterexample (the first failing
example, unshrunk) is Python which, pasted back, rebuilds an input on which the mutant fails
again, and that the reference passes on that same input.
"""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import pytest

import reference as ref
import theory

#: Names the counterexample source imports before it assigns the example's fields.
_IMPORTED = {"np", "scipy", "TabularMDP"}


def overlay(**overrides: Any) -> SimpleNamespace:
    """The reference with some functions replaced."""
    names = {name: getattr(ref, name) for name in ref.__all__}
    names.update(overrides)
    return SimpleNamespace(**names)


def assert_caught(
    theorem_id: str, bug: str, overrides: dict[str, Any], max_examples: int
) -> None:
    impl = overlay(**overrides)
    # No shrinking: the question is whether the theorem catches the bug, and the first failing
    # example replays as well as the smallest one. (Shrinking and its limits are tested in
    # tests/test_time_limit.py, small counterexamples in tests/test_grading.py.)
    result = theory.run_theorem(
        theorem_id, impl, max_examples=max_examples, seed_value=0, shrink=False
    )
    assert result.status == "failed", f"{theorem_id} did not catch: {bug}"
    assert result.counterexample is not None
    namespace: dict[str, Any] = {}
    exec(result.counterexample, namespace)
    example = {
        k: v
        for k, v in namespace.items()
        if not k.startswith("__") and k not in _IMPORTED
    }
    with pytest.raises(Exception):  # noqa: B017  (TheoremViolation or the bug's own error)
        theory.get(theorem_id).check(example, impl)
    theory.get(theorem_id).check(example, ref)


def theorems_of(module: str) -> set[str]:
    """Ids of the registered theorems whose checks live in ``module``."""
    return {t.id for t in theory.all_theorems() if t.check.__module__ == module}


def edited(function: Any, old: str, new: str) -> Any:
    """``function`` recompiled from its source with ``old`` replaced by ``new`` (once, and it
    must be there), in its own module's namespace: the literal one-line mutant that mutation
    testing plants, as a function of its own (the module is not changed)."""
    import inspect
    import textwrap

    source = textwrap.dedent(inspect.getsource(function))
    if source.count(old) != 1:
        raise ValueError(
            f"{old!r} occurs {source.count(old)} times in {function.__name__}"
        )
    namespace = dict(vars(inspect.getmodule(function)))
    exec(
        compile(source.replace(old, new), f"<mutant of {function.__name__}>", "exec"),
        namespace,
    )  # noqa: S102
    return namespace[function.__name__]
