"""The theorems that run whole learning loops accept any correct implementation.

A correct loop that draws its random numbers in another order than the reference (here
tests/independent_learning.py, written from Sutton & Barto's boxes) sees other episodes, so
the checks must not compare random streams with the reference: they read the episodes back
from the result and judge the estimate on them. These tests run every such theorem on the
independent loops, in this process and through the grader's sandbox (which receives a plain
TabularEnv, an rng's state and a schedule, and sends back only the result's fields), and show
that a wrong loop in the sandbox still fails.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import independent_learning as student
import pytest
from mutant_harness import overlay

import reference as ref
import theory
from theory.grader.sandbox import Sandbox

#: The theorems that run a loop of reference/learning.py.
LOOP_THEOREMS = [
    "td0-converges",
    "mc-sample-average",
    "mc-converges",
    "offline-td-lambda-loop",
    "online-td-lambda-loop",
    "lambda-return-loop",
    "td-one-is-monte-carlo",
    "q-learning-converges",
    "sarsa-converges",
    "double-q-two-estimators",
    "double-q-learning-converges",
    "tabular-dqn-is-lagged-q-learning",
    "n-step-td-loop",
    "n-step-sarsa-loop",
    "expected-sarsa-loop",
]


def test_the_list_is_every_loop_theorem() -> None:
    """Every theorem that runs a loop, but its input contract: the independent loops
    validate nothing, and the contracts are judged by tests/test_registry_uses.py."""
    loops = set(ref.learning.__all__)
    assert {
        t.id
        for t in theory.all_theorems()
        if set(t.uses) & loops and not theory.registry.is_contract(t)
    } == set(LOOP_THEOREMS)


@pytest.mark.parametrize("theorem_id", LOOP_THEOREMS)
def test_an_independent_implementation_passes(theorem_id: str) -> None:
    uses = theory.get(theorem_id).uses
    impl = overlay(**{name: getattr(student, name) for name in uses})
    for seed in range(3):
        result = theory.run_theorem(theorem_id, impl, max_examples=20, seed_value=seed)
        assert result.passed, str(result)


class _Remote:
    """The reference, except for ``name``, which runs in the sandbox (as the grader does it)."""

    def __init__(self, sandbox: Sandbox, name: str) -> None:
        self._sandbox, self._name = sandbox, name

    def __getattr__(self, attr: str) -> Any:
        if attr != self._name:
            return getattr(ref, attr)

        def remote(*args: Any, **kwargs: Any) -> Any:
            outcome = self._sandbox.call(attr, args, kwargs)
            assert outcome.ok, outcome.error
            return outcome.value

        return remote


def test_the_loops_are_judged_through_the_sandbox() -> None:
    source = Path(student.__file__).read_text()
    one_table = source.replace("Qo[s2, _argmax(Qi[s2], rng)]", "Qi[s2].max()")
    assert one_table != source
    with Sandbox(source) as sandbox:
        sandbox.load()
        assert sandbox.load_error is None, sandbox.load_error
        for theorem_id in LOOP_THEOREMS:
            for name in theory.get(theorem_id).uses:
                result = theory.run_theorem(
                    theorem_id, _Remote(sandbox, name), max_examples=4, seed_value=0
                )
                assert result.passed, str(result)
    with Sandbox(one_table) as sandbox:
        sandbox.load()
        result = theory.run_theorem(
            "double-q-two-estimators", _Remote(sandbox, "double_q_learning")
        )
        assert not result.passed
        assert "no sequence of coins" in str(result.error)
