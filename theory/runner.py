"""Run a registered theorem under Hypothesis against an implementation, and report.

``run_theorem`` is what ``rlref check``, the book's live cells and the grader call; the
pytest suite calls the same checks through :func:`hypothesis_test`.
"""

from __future__ import annotations

import importlib
import os
import time
import traceback
from collections.abc import Iterable
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from hypothesis import HealthCheck, Phase, Verbosity, given, seed, settings
from hypothesis.errors import HypothesisException

import reference

from .registry import Theorem, TheoremViolation, all_theorems, get

__all__ = [
    "PROFILES",
    "CheckResult",
    "register_profiles",
    "hypothesis_test",
    "run_theorem",
    "run_all",
    "example_source",
]

#: Examples per theorem in each profile; ``ci`` is the default everywhere.
PROFILES = {"ci": 60, "thorough": 1000}

_COMMON = dict(
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


def register_profiles() -> None:
    """Register the Hypothesis profiles ``ci`` and ``thorough`` (idempotent)."""
    for name, n in PROFILES.items():
        settings.register_profile(name, max_examples=n, **_COMMON)  # type: ignore[arg-type]


def active_profile() -> str:
    return os.environ.get("HYPOTHESIS_PROFILE", "ci")


def example_source(example: dict[str, Any]) -> str:
    """Python source that rebuilds ``example``: paste it after the imports it names."""
    lines = ["import numpy as np", "import scipy.sparse", "from reference import TabularMDP"]
    for key, value in example.items():
        if isinstance(value, np.ndarray):
            text = f"np.array({value.tolist()!r}, dtype=np.{value.dtype})"
        else:
            text = repr(value)
        lines.append(f"{key} = {text}")
    return "\n".join(lines)


@dataclass(frozen=True)
class CheckResult:
    id: str
    title: str
    status: str  # "passed" or "failed"
    examples: int
    seconds: float
    counterexample: str | None = None
    error: str | None = None

    @property
    def passed(self) -> bool:
        return self.status == "passed"

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        if self.passed:
            d.pop("counterexample")
            d.pop("error")
        return d

    def __str__(self) -> str:
        head = f"{self.id}: {self.status} on {self.examples} examples in {self.seconds:.2f} s"
        if self.passed:
            return head
        return f"{head}\n{self.error}\nsmallest counterexample:\n{self.counterexample}"


def hypothesis_test(thm: Theorem, impl: Any = None) -> Any:
    """A Hypothesis test function running ``thm``'s check on ``impl`` (default: reference)."""
    target = reference if impl is None else impl

    @given(thm.strategy)
    def test(example: dict[str, Any]) -> None:
        thm.check(example, target)

    return test


def run_theorem(
    theorem: str | Theorem,
    impl: Any = None,
    *,
    max_examples: int | None = None,
    profile: str | None = None,
    seed_value: int | None = 0,
    shrink: bool = True,
) -> CheckResult:
    """Run one theorem's check on Hypothesis-generated examples and report the outcome.

    ``impl`` is the implementation under test (default: the reference). With a fixed
    ``seed_value`` (the default) the same theorem and implementation give the same report;
    a failure carries the smallest counterexample Hypothesis found, as Python source. With
    ``shrink=False`` the report comes as soon as one example fails, and carries that example
    unshrunk: for callers that only need to know whether the check can fail.
    """
    load_project_modules()
    thm = get(theorem) if isinstance(theorem, str) else theorem
    target = reference if impl is None else impl
    n = max_examples if max_examples is not None else PROFILES[profile or active_profile()]
    calls = 0
    failures: list[tuple[dict[str, Any], BaseException]] = []

    def body(example: dict[str, Any]) -> None:
        nonlocal calls
        calls += 1
        try:
            thm.check(example, target)
        except Exception as exc:
            failures.append((example, exc))
            raise

    test = given(thm.strategy)(body)
    test = settings(
        max_examples=n,
        verbosity=Verbosity.quiet,
        phases=[Phase.explicit, Phase.generate, *([Phase.shrink] if shrink else [])],
        print_blob=False,
        **_COMMON,  # type: ignore[arg-type]
    )(test)
    if seed_value is not None:
        test = seed(seed_value)(test)
    start = time.perf_counter()
    try:
        test()
    except (Exception, HypothesisException) as exc:
        seconds = time.perf_counter() - start
        if failures:
            example, err = failures[-1]
            message = _describe(err)
            source = example_source(example)
        else:
            message, source = _describe(exc), None
        return CheckResult(thm.id, thm.title, "failed", calls, seconds, source, message)
    return CheckResult(thm.id, thm.title, "passed", calls, time.perf_counter() - start)


_PROJECT_LOADED = False


def load_project_modules() -> None:
    """Import every module of ``reference`` and ``theory`` (once).

    Hypothesis mixes into its draws constants it collects from the source of every local
    module in ``sys.modules``, so the examples a fixed seed produces depend on which of the
    project's modules happen to be imported. Importing all of them first makes a seeded run
    give the same examples and the same report in the command line, the grader, the book
    and the test suite, whatever was imported before.
    """
    global _PROJECT_LOADED
    if _PROJECT_LOADED:
        return
    import pkgutil

    import theory

    for package in (reference, theory):
        for info in pkgutil.walk_packages(package.__path__, package.__name__ + "."):
            importlib.import_module(info.name)
    _PROJECT_LOADED = True


def _describe(err: BaseException) -> str:
    if isinstance(err, TheoremViolation):
        return f"violated: {err}"
    tb = traceback.format_exception_only(type(err), err)
    return "raised " + "".join(tb).strip()


def run_all(
    impl: Any = None,
    only: Iterable[str] | None = None,
    **kwargs: Any,
) -> list[CheckResult]:
    theorems = [get(i) for i in only] if only else list(all_theorems())
    return [run_theorem(t, impl, **kwargs) for t in theorems]
