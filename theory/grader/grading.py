"""Grade a student's implementation of the reference by the theorems, with the code sandboxed.

The graded set is one table, :data:`~theory.grader.table.GRADED`: a row per function, with
what the function must return (the output validator), a check of agreement with the
reference (tie-aware), and hints. The theorems that judge a function are read from the
registry: every theorem whose ``uses`` names it. Adding a graded function is adding a row.

For each graded function and each of its checks, the grader runs the check with
:func:`theory.run_theorem` on an implementation in which that one function is the
student's and everything else is the reference's, so a bug is charged to the function that
has it. The student's function is a proxy: each call sends copies of the arguments to a
:class:`~theory.grader.sandbox.Sandbox` worker process, and the proxy returns the validated
output, or raises :class:`~theory.registry.TheoremViolation` saying what went wrong
("timed out after 2 s on this input: ...", "modified its input V", "returned an array of
shape (3, 1), expected (3,)"). Every check, and every score, is computed in the grading
process; the submission is never imported there.
"""

from __future__ import annotations

import contextlib
import dataclasses
import inspect
import io
import json
import textwrap
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import reference as ref
from reference import TabularMDP
from reference.envs import TabularEnv

from ..registry import ImplementationRaised, Theorem, TheoremViolation
from ..runner import example_source, run_theorem
from .sandbox import (
    DEADLINE,
    LOAD_LIMIT,
    Isolation,
    Sandbox,
    SandboxFailure,
    Submission,
    encode,
    isolation,
)
from .table import GRADED, HINTS, SANDBOX_HINTS, GradedFunction, selected

__all__ = [
    "GradedFunction",
    "GRADED",
    "CheckOutcome",
    "GradeReport",
    "grade",
    "grade_file",
    "read_submission",
    "Submission",
    "failed_report",
    "DEADLINE",
    "render_text",
    "render_gradescope",
]

#: Sandbox failures (timeouts, crashes) allowed per check before it stops and fails; the
#: first one after a function has already failed this way ends its next checks at once.
FAILURE_BUDGET = 2


class SandboxAbort(BaseException):
    """Stop a check: the student's function keeps hanging or crashing, or is not written.

    A BaseException, so that Hypothesis does not try to shrink it further.
    """

    def __init__(self, message: str, show_example: bool = True) -> None:
        super().__init__(message)
        self.message = message
        self.show_example = show_example


# ---------------------------------------------------------------------------- the proxy
def _same(value: Any, ex_value: Any) -> bool:
    if value is ex_value:
        return True
    if isinstance(value, np.ndarray) and isinstance(ex_value, np.ndarray):
        return (
            value.dtype == ex_value.dtype
            and value.shape == ex_value.shape
            and np.array_equal(value, ex_value)
        )
    return (
        isinstance(value, float) and isinstance(ex_value, float) and value == ex_value
    )


def _render_value(value: Any, example: dict[str, Any], name: str | None = None) -> str:
    """``value`` as the example's name for it (the parameter's own name first), or as Python."""
    if name is not None and name in example and _same(value, example[name]):
        return name
    for key, ex_value in example.items():
        if _same(value, ex_value):
            return key
    if isinstance(value, TabularEnv) and {
        "P",
        "R_sas",
        "initial",
        "terminal",
        "gamma",
    } <= set(example):
        return "TabularEnv(P, R_sas, initial, terminal, gamma)"
    if isinstance(value, np.random.Generator):
        return "np.random.default_rng(seed)" if "seed" in example else "rng"
    if isinstance(value, np.ndarray):
        text = f"np.array({value.tolist()!r}, dtype=np.{value.dtype})"
    elif type(value).__repr__ is object.__repr__:
        text = f"<a {type(value).__name__}>"  # no memory address: reports stay byte-identical
    else:
        text = repr(value)
    if len(text) > 2000:
        if isinstance(value, TabularMDP):
            size = f"{value.n_states} states, {value.n_actions} actions"
            return f"<an MDP with {size}, gamma = {value.gamma!r}>"
        return f"<{type(value).__name__}, {len(text)} characters long>"
    return text


def render_call(
    name: str, args: Sequence[Any], kwargs: dict[str, Any], example: dict[str, Any]
) -> str:
    params = (
        [p for p in inspect.signature(getattr(ref, name)).parameters]
        if hasattr(ref, name)
        else []
    )
    parts = [
        _render_value(a, example, params[i] if i < len(params) else None)
        for i, a in enumerate(args)
    ]
    parts += [f"{k}={_render_value(v, example, k)}" for k, v in kwargs.items()]
    return f"{name}({', '.join(parts)})"


class _Session:
    """The sandbox of one submission and what is known about it."""

    def __init__(self, sandbox: Sandbox) -> None:
        self.sandbox = sandbox
        # functions that hung or crashed in an earlier check
        self.aborted: set[str] = set()


class _Proxy:
    """The reference, except for one function, which runs in the sandbox."""

    def __init__(self, session: _Session, graded: GradedFunction) -> None:
        self._session = session
        self._graded = graded
        self._params = list(inspect.signature(graded.reference).parameters)
        self.example: dict[str, Any] = {}
        self.last_call: str | None = None
        self.calls = 0  # calls of the graded function during this check
        self.failures = 0
        self.failure_kind = ""

    def __getattr__(self, name: str) -> Any:
        if name == self._graded.name:
            return self._call
        return getattr(ref, name)

    def _fail(self, kind: str, message: str) -> None:
        self.failure_kind = kind
        raise TheoremViolation(message)

    def _sandbox_failure(self, kind: str, what: str, call: str) -> None:
        """A timeout, crash or exhausted memory: a violation, until the budget runs out."""
        name = self._graded.name
        self.failures += 1
        self.failure_kind = kind
        if kind == "deadline":
            raise SandboxAbort(
                f"{what}: {name} was not judged further (the last call: {call})"
            )
        message = f"{name} {what} on this input: {call}"
        if self.failures >= FAILURE_BUDGET or name in self._session.aborted:
            self._session.aborted.add(name)
            raise SandboxAbort(message)
        raise TheoremViolation(message)

    def _call(self, *args: Any, **kwargs: Any) -> Any:
        name = self._graded.name
        call = render_call(name, args, kwargs, self.example)
        self.last_call = call
        self.failure_kind = ""
        self.calls += 1
        try:
            outcome = self._session.sandbox.call(name, args, kwargs)
        except SandboxFailure as failure:
            self._sandbox_failure(failure.kind, failure.message, call)
        if not outcome.ok:
            if outcome.error_type in ("MemoryError", "_ArrayMemoryError"):
                limit = self._session.sandbox.memory_mb
                self._sandbox_failure(
                    "memory", f"ran out of memory (limit {limit} MB)", call
                )
            if outcome.error_type == "SystemExit":
                self._fail("crash", f"{name} {outcome.error} on this input: {call}")
            if outcome.error_type == "NotImplementedError":
                raise SandboxAbort(
                    f"{name} is not implemented yet: it raised NotImplementedError",
                    False,
                )
            raise ImplementationRaised(
                f"{name} raised {outcome.error} on this input: {call}",
                outcome.error_type,
                outcome.error,
            )
        names = self._params[: len(args)] + list(kwargs)
        originals = list(args) + list(kwargs.values())
        afters = list(outcome.args_after) + [
            outcome.kwargs_after.get(k) for k in kwargs
        ]
        for arg_name, original, after in zip(names, originals, afters, strict=True):
            before = encode(original)
            if before == after or before[0] == "rng":  # drawing from an rng is its use
                continue
            if (
                before[0] == "mdp"
                and isinstance(after, tuple)
                and after[:1] == ("mdp",)
            ):
                changed = [
                    p
                    for p, b, a in zip(
                        ("P", "R", "gamma"), before[1:], after[1:], strict=True
                    )
                    if b != a
                ]
                arg_name = f"{arg_name}.{changed[0]}" if changed else arg_name
            self._fail(
                "mutation",
                f"{name} modified its input {arg_name} (on this input: {call})",
            )
        mdp = args[0] if args and isinstance(args[0], TabularMDP) else kwargs.get("mdp")
        if isinstance(mdp, TabularMDP):
            return self._graded.validate(
                outcome.value, mdp, f"the value {name} returned"
            )
        # A function of arrays (a TD target, a bandit update): validated against its arguments.
        return self._graded.validate(
            outcome.value,
            dict(zip(names, originals, strict=True)),
            f"the value {name} returned",
        )


# ---------------------------------------------------------------------------- grading
@dataclass(frozen=True)
class CheckOutcome:
    """The result of one check of one graded function: one test of the report."""

    function: str
    check_id: str
    title: str
    statement: str
    passed: bool
    examples: int
    message: str = ""
    counterexample: str = ""
    last_call: str = ""
    hint: str = ""
    points: int = 1

    @property
    def score(self) -> int:
        return self.points if self.passed else 0


@dataclass(frozen=True)
class GradeReport:
    submission: str
    seed: int
    examples: int
    outcomes: tuple[CheckOutcome, ...]
    notes: tuple[str, ...] = ()
    #: What the sandbox could not guarantee on this platform (shown at the top of the report).
    limitations: tuple[str, ...] = ()
    #: How the submission was run: the isolation in effect, for results.json.
    sandbox: dict[str, Any] = field(default_factory=dict)
    #: Whether grading itself failed (an internal error); the score is then 0.
    failed: str = ""

    @property
    def score(self) -> int:
        return sum(o.score for o in self.outcomes)

    @property
    def max_score(self) -> int:
        return sum(o.points for o in self.outcomes)

    def functions(self) -> list[str]:
        seen: list[str] = []
        for o in self.outcomes:
            if o.function not in seen:
                seen.append(o.function)
        return seen

    def of(self, function: str) -> list[CheckOutcome]:
        return [o for o in self.outcomes if o.function == function]

    def passed(self, function: str) -> bool:
        return all(o.passed for o in self.of(function))


def _not_run(
    graded: GradedFunction, thm: Theorem, message: str, hint: str
) -> CheckOutcome:
    return CheckOutcome(
        graded.name, thm.id, thm.title, thm.statement, False, 0, message, hint=hint
    )


def _run_check(
    session: _Session,
    graded: GradedFunction,
    thm: Theorem,
    examples: int,
    seed: int,
    shrink: bool = True,
) -> CheckOutcome:
    proxy = _Proxy(session, graded)

    def check(ex: dict[str, Any], impl: Any) -> None:
        proxy.example = ex
        proxy.last_call = None
        thm.check(ex, impl)

    wrapped = dataclasses.replace(thm, check=check)
    hint = HINTS.get(f"{graded.name}:{thm.id}", HINTS.get(thm.id, ""))

    def outcome(
        passed: bool,
        examples: int,
        message: str = "",
        shown: bool = True,
        counterexample: str | None = None,
    ) -> CheckOutcome:
        """The check's outcome; a failure ``shown`` with its example, last call and hint."""
        if passed or not shown:
            return CheckOutcome(
                graded.name, thm.id, thm.title, thm.statement, passed, examples, message
            )
        return CheckOutcome(
            graded.name,
            thm.id,
            thm.title,
            thm.statement,
            passed,
            examples,
            message,
            example_source(proxy.example) if counterexample is None else counterexample,
            proxy.last_call or "",
            SANDBOX_HINTS.get(proxy.failure_kind, hint),
        )

    try:
        result = run_theorem(
            wrapped, proxy, max_examples=examples, seed_value=seed, shrink=shrink
        )
    except SandboxAbort as abort:
        if not abort.show_example:
            write = f"Write {graded.name}: replace the raise NotImplementedError of the starter by its body."
            return dataclasses.replace(
                outcome(False, 0, abort.message, shown=False), hint=write
            )
        return outcome(False, 0, abort.message)
    if result.passed and proxy.calls == 0:
        # A check that never called the function cannot judge it, so it awards nothing.
        message = (
            f"this check ran {result.examples} examples without calling {graded.name}, so it cannot "
            "award it points (a defect of the check, not of the submission)"
        )
        return outcome(False, result.examples, message, shown=False)
    if result.passed:
        return outcome(True, result.examples)
    return outcome(
        False,
        result.examples,
        result.error or "",
        counterexample=result.counterexample or "",
    )


def grade(
    source: str | Submission,
    *,
    filename: str = "submission.py",
    only: Iterable[str] | None = None,
    seed: int = 0,
    examples: int = 30,
    time_limit: float = 2.0,
    memory_mb: int = 1024,
    checks: Iterable[str] | None = None,
    deadline: float = DEADLINE,
    load_limit: float = LOAD_LIMIT,
    isolation_plan: Isolation | None = None,
    shrink: bool = True,
    contracts: bool = False,
) -> GradeReport:
    """Grade the submission ``source`` (Python source text, or a :class:`Submission`).

    The graded functions the submission defines itself (or those in ``only``; every graded
    function when it defines none, so that the report says what is missing) are each judged
    by every registered theorem that uses it and by its agreement check (or only by the
    check ids in ``checks``, when given), on ``examples`` Hypothesis examples per check with
    the Hypothesis seed ``seed``. Graded functions it imports from ``reference`` are named
    once in a note and not graded, unless ``only`` asks for them.

    The code runs in a sandbox worker (:mod:`theory.grader.sandbox`) with ``time_limit``
    seconds of wall-clock time per call, ``load_limit`` seconds to load (every restart
    after a timeout or a crash loads it again) and ``memory_mb`` MB of address space. The
    whole grading ends within about ``deadline`` seconds: the checks not reached by then
    fail, saying so. With ``shrink=False`` a failed check reports its first failing example
    unshrunk (faster, for callers that only need to know what fails). With ``contracts``
    the input contracts of :mod:`theory.contracts` that use a graded function judge it
    too: a ``ValueError`` the submission raises there is a refusal, not a failure.
    """
    if isinstance(source, str):
        source = Submission(filename, "py", [source])
    chosen = selected(only)
    wanted = None if checks is None else set(checks)
    notes: list[str] = []
    outcomes: list[CheckOutcome] = []
    end = time.monotonic() + deadline
    plan = isolation_plan if isolation_plan is not None else isolation()
    with Sandbox(
        source,
        time_limit=time_limit,
        memory_mb=memory_mb,
        load_limit=load_limit,
        deadline=end,
        isolation_plan=plan,
    ) as sandbox:
        sandbox.load()
        if not only:
            own = [g for g in chosen if sandbox.defined.get(g.name) == "function"]
            imported = [
                g.name
                for g in chosen
                if sandbox.defined.get(g.name) == "function from reference"
            ]
            if own and imported:
                notes.append(
                    "not graded, because the submission imports them from reference: "
                    + ", ".join(imported)
                )
            chosen = own or chosen
        session = _Session(sandbox)
        for graded in chosen:
            kind = sandbox.defined.get(graded.name)
            for thm in graded.checks(contracts):
                if wanted is not None and thm.id not in wanted:
                    continue
                if sandbox.setup_error is not None:
                    message = f"grading failed: {sandbox.setup_error}"
                    outcomes.append(
                        _not_run(
                            graded,
                            thm,
                            message,
                            "This is the grader's fault: tell the staff.",
                        )
                    )
                elif time.monotonic() >= end:
                    message = (
                        f"not graded: the grading deadline of {deadline:g} s was reached "
                        "before this check"
                    )
                    hint = (
                        "Make the functions faster (or hang less): grading has one deadline "
                        "for all of them."
                    )
                    outcomes.append(_not_run(graded, thm, message, hint))
                elif sandbox.load_error is not None:
                    message = (
                        f"the submission could not be loaded: {sandbox.load_error}"
                    )
                    hint = "Run the file with python first; it must define the functions without errors."
                    outcomes.append(_not_run(graded, thm, message, hint))
                elif kind is None or not kind.startswith("function"):
                    message = f"the submission defines no function {graded.name}"
                    hint = (
                        f"Define {graded.name} with the signature of the starter file."
                    )
                    outcomes.append(_not_run(graded, thm, message, hint))
                elif kind == "function from reference":
                    message = f"{graded.name} is the reference's own function, imported from reference"
                    outcomes.append(
                        _not_run(graded, thm, message, "Implement it yourself.")
                    )
                else:
                    with (
                        contextlib.redirect_stdout(io.StringIO()),
                        contextlib.redirect_stderr(io.StringIO()),
                    ):
                        outcomes.append(
                            _run_check(session, graded, thm, examples, seed, shrink)
                        )
    # Known once the last worker and its processes are gone.
    if sandbox.printed:
        notes.append(
            "the submission wrote to stdout or stderr; printed output is ignored"
        )
    limitations = list(plan.missing) + sandbox.problems
    if sandbox.survivors:
        limitations.append(
            f"{len(sandbox.survivors)} processes of the submission could not be killed"
        )
    return GradeReport(
        Path(source.filename).name,
        seed,
        examples,
        tuple(outcomes),
        tuple(notes),
        tuple(dict.fromkeys(limitations)),
        {"isolation": plan.summary, **plan.as_dict()},
    )


# ---------------------------------------------------------------------------- submissions
def read_submission(path: str | Path) -> Submission:
    """The code of a ``.py`` file, or the code cells of a notebook in order.

    Raises ``ValueError`` when the file cannot be read as either.
    """
    file = Path(path)
    try:
        text = file.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"cannot read {path}: {exc}") from None
    if file.suffix != ".ipynb":
        return Submission(file.name, "py", [text])
    try:
        nb = json.loads(text)
        cells = []
        for cell in nb["cells"]:
            if cell.get("cell_type") == "code":
                src = cell.get("source", "")
                cells.append(src if isinstance(src, str) else "".join(src))
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise ValueError(f"{path} is not a Jupyter notebook: {exc}") from None
    return Submission(file.name, "ipynb", cells)


def grade_file(path: str | Path, **kwargs: Any) -> GradeReport:
    """:func:`grade` the submission in ``path`` (a ``.py`` file or a notebook)."""
    return grade(read_submission(path), **kwargs)


def failed_report(submission: str, reason: str) -> GradeReport:
    """The report of a grading that could not finish: no points, and why."""
    return GradeReport(submission, 0, 0, (), failed=reason)


# ---------------------------------------------------------------------------- rendering
def _detail(o: CheckOutcome) -> str:
    lines = [f"FAIL {o.function}: {o.check_id} ({o.title})"]
    lines.append("  statement:")
    lines.append(textwrap.indent(textwrap.fill(o.statement, 96), "    "))
    lines.append("  what broke:")
    lines.append(textwrap.indent(o.message.removeprefix("violated: "), "    "))
    if o.counterexample:
        lines.append("  smallest counterexample (paste into Python):")
        lines.append(textwrap.indent(o.counterexample, "    "))
    if o.last_call:
        lines.append("  the last call to your function:")
        lines.append(f"    {o.last_call}")
    if o.hint:
        lines.append("  hint:")
        lines.append(textwrap.indent(textwrap.fill(o.hint, 96), "    "))
    return "\n".join(lines)


def _summary_line(o: CheckOutcome) -> str:
    status = "PASS" if o.passed else "FAIL"
    tail = (
        f"{o.examples} examples"
        if o.passed
        else o.message.removeprefix("violated: ").splitlines()[0]
    )
    return (
        f"    {status}  {o.check_id}: {textwrap.shorten(tail, 100, placeholder='...')}"
    )


def _header(report: GradeReport) -> list[str]:
    lines = [
        f"rlref grade: {report.submission} (seed {report.seed}, {report.examples} examples per check)",
    ]
    if report.failed:
        lines.append(f"grading failed: {report.failed}")
    if report.sandbox.get("isolation"):
        lines.append(f"sandbox: {report.sandbox['isolation']}")
    lines += [f"sandbox: not guaranteed here: {m}" for m in report.limitations]
    lines += [f"note: {n}" for n in report.notes]
    lines.append(
        "text in «» was written by the submission; it is quoted, never the grader's word"
    )
    return lines


def render_text(report: GradeReport) -> str:
    """The report for people: a line per function, then the details of every failure."""
    lines = _header(report)
    lines.append("")
    for fn in report.functions():
        outs = report.of(fn)
        got, total = sum(o.score for o in outs), sum(o.points for o in outs)
        lines.append(f"{'PASS' if report.passed(fn) else 'FAIL'}  {fn}  {got}/{total}")
        lines += [_summary_line(o) for o in outs]
    lines.append("")
    lines.append(f"score: {report.score}/{report.max_score}")
    for o in report.outcomes:
        if not o.passed:
            lines.append("")
            lines.append(_detail(o))
    return "\n".join(lines) + "\n"


def render_gradescope(report: GradeReport) -> dict[str, Any]:
    """Gradescope's autograder ``results.json``: the overall score and one test per check.

    ``extra_data.sandbox`` records how the submission was run and what the platform could
    not guarantee; ``extra_data.grading_failed`` is set when grading itself failed.
    """
    tests = []
    for o in report.outcomes:
        output = f"passed on {o.examples} examples" if o.passed else _detail(o)
        tests.append(
            {
                "name": f"{o.function}: {o.check_id}",
                "score": o.score,
                "max_score": o.points,
                "output": output,
                "visibility": "visible",
            }
        )
    summary = "\n".join(
        _header(report)[1:] + [f"{report.score}/{report.max_score} checks passed"]
    )
    extra: dict[str, Any] = {
        "sandbox": dict(report.sandbox),
        "limitations": list(report.limitations),
    }
    if report.failed:
        extra["grading_failed"] = report.failed
    return {
        "score": report.score,
        "output": summary,
        "visibility": "visible",
        "tests": tests,
        "extra_data": extra,
    }
