"""A pytest plugin for ``make mutate``'s tests suite: each mutant runs the tests that can see it.

``pytest -p tools.mutate.pytest_calls --mutate-module=reference/td.py --mutate-calls=FILE``
records, in the driver's unmutated baseline run, which functions of the module each test
called (``--mutate-record``), as :mod:`tools.mutate.run_theorems` does for the theorems:

- while a test file is imported at collection, under the key of the file;
- while a test's fixtures are set up, apart from its own run: a module- or session-scoped
  fixture is set up for the first of its tests only, and the others use what it made;
- while a test runs, under the test's node id, the project's caches emptied first.

With ``--mutate-pristine=FILE`` (each mutant's run) it reads them back and deselects every
test that cannot see the mutant: one that did not call the function the changed lines are
in, unless its file's import or some fixture of its file did (then the whole file runs).
A change outside every function, or in one that the collection which imported the module
called, runs every test. The signatures' test (``targets.API_TEST``) always runs. A test the
record does not know (one added after the baseline that recorded it, when a session is
resumed) always runs; ``--mutate-unknown`` runs only those, the resumed session's baseline.
When no test is left, the run passes: the mutant survives, since nothing that judges the
module runs its code.

The record also keeps, per test, the lines of the module that the test ran (a trace
function on the module's frames only; ``<calls>.lines.json``). A test that called the
mutated function but never ran the statement around the changed line (the innermost
statement whose lines contain it, a whole ``if`` or loop with its body included) cannot
see the mutant either, and is deselected too: a mutant of undiscounted value iteration's
certificate then runs the few tests whose MDPs reach it, not every caller of value
iteration. Tests whose file's import or fixtures saw the function still run whole.

It keeps each test's duration too (``<calls>.durations.json``), and with pytest-timeout
installed (the ``mutate`` extra) each selected test of a mutant's run gets a limit of
``timeout_for(seconds)``, five times its recorded duration plus 10 s: a mutant that makes a
test loop forever fails at that limit instead of at cosmic-ray's limit for the whole run
(about 11 minutes on learning.py), which it reports as a kill the same way. The limit ends
the whole process (pytest-timeout's ``thread`` method): under the ``signal`` method a
looping planning mutant ran on for minutes past its limit (most likely because the
exception it raises inside a Hypothesis test is taken as a failing example, which
Hypothesis then replays with no limit left).
"""

from __future__ import annotations

import ast
import json
import sys
import time
from collections.abc import Generator
from pathlib import Path
from types import FrameType
from typing import Any

import pytest

from .run_theorems import (
    IMPORT,
    _clear_project_caches,
    _recorder,
    changed_lines,
    innermost_spans,
    theorems_to_run,
)
from .targets import API_TEST

SETUP = "<setup>"


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("mutate", "make mutate's test selection")
    group.addoption("--mutate-module", help="the module mutated, e.g. reference/td.py")
    group.addoption("--mutate-calls", help="the calls file (written or read)")
    group.addoption("--mutate-record", action="store_true", help="write the calls file")
    group.addoption("--mutate-pristine", help="the unmutated module: select the tests")
    group.addoption(
        "--mutate-unknown",
        action="store_true",
        help="run only the tests the calls file does not know",
    )


def lines_path(calls: Path) -> Path:
    """Where the record of the lines each test ran is kept, beside the calls file."""
    return calls.with_suffix(".lines.json")


def durations_path(calls: Path) -> Path:
    """Where the record of each test's duration is kept, beside the calls file."""
    return calls.with_suffix(".durations.json")


def timeout_for(seconds: float) -> float:
    """A mutant's limit for a test that took ``seconds`` unmutated (under the record's
    tracing, itself slower): generous, since two modules share the cores."""
    return 5.0 * seconds + 10.0


def _line_tracer(path: Path, ran: set[int]) -> Any:
    """A trace function adding to ``ran`` every line of ``path`` executed: it traces the
    frames of that file only (the others get no local trace function)."""
    filename = str(path)

    def local(frame: FrameType, event: str, arg: Any) -> Any:
        if event == "line":
            ran.add(frame.f_lineno)
        return local

    def start(frame: FrameType, event: str, arg: Any) -> Any:
        if frame.f_code.co_filename != filename:
            return None
        ran.add(frame.f_lineno)
        return local

    return start


def statement_spans(source: str, lines: set[int]) -> list[tuple[int, int]] | None:
    """(first line, last line) of the innermost statement around each of ``lines``, or None
    when some line is in no statement (a decorator, a blank between statements)."""
    statements = [
        (n.lineno, n.end_lineno or n.lineno)
        for n in ast.walk(ast.parse(source))
        if isinstance(n, ast.stmt)
    ]
    return innermost_spans(statements, lines)


class _Recorder:
    def __init__(self, module: Path, out: Path) -> None:
        self.module = module
        self.out = out
        self.calls: dict[str, set[int]] = {}
        self.lines: dict[str, set[int]] = {}
        self.seconds: dict[str, float] = {}

    def _record(self, key: str) -> None:
        _clear_project_caches()
        sys.setprofile(_recorder(self.module, self.calls.setdefault(key, set())))

    @pytest.hookimpl(hookwrapper=True)
    def pytest_make_collect_report(
        self, collector: pytest.Collector
    ) -> Generator[None]:
        if isinstance(collector, pytest.Module):
            self._record(_file(collector.nodeid))
        yield
        sys.setprofile(None)

    @pytest.hookimpl(hookwrapper=True)
    def pytest_runtest_setup(self, item: pytest.Item) -> Generator[None]:
        self._record(_file(item.nodeid) + SETUP)
        yield
        sys.setprofile(None)

    @pytest.hookimpl(hookwrapper=True)
    def pytest_runtest_call(self, item: pytest.Item) -> Generator[None]:
        self._record(item.nodeid)
        sys.settrace(
            _line_tracer(self.module, self.lines.setdefault(item.nodeid, set()))
        )
        start = time.perf_counter()
        yield
        self.seconds[item.nodeid] = time.perf_counter() - start
        sys.settrace(None)
        sys.setprofile(None)

    def pytest_sessionfinish(self) -> None:
        self.out.write_text(
            json.dumps({k: sorted(v) for k, v in self.calls.items()}, indent=1) + "\n"
        )
        lines_path(self.out).write_text(
            json.dumps({k: sorted(v) for k, v in self.lines.items()}, indent=1) + "\n"
        )
        durations_path(self.out).write_text(json.dumps(self.seconds, indent=1) + "\n")


class _Selector:
    def __init__(
        self, module: Path, calls: Path, pristine: Path, unknown_only: bool = False
    ) -> None:
        self.module = module
        self.unknown_only = unknown_only
        self.calls = {k: set(v) for k, v in json.loads(calls.read_text()).items()}
        ran = lines_path(calls)
        self.lines: dict[str, set[int]] | None = (
            {k: set(v) for k, v in json.loads(ran.read_text()).items()}
            if ran.is_file()
            else None
        )
        timed = durations_path(calls)
        self.seconds: dict[str, float] = (
            json.loads(timed.read_text()) if timed.is_file() else {}
        )
        self.pristine = pristine
        self.emptied = False

    def pytest_collection_modifyitems(
        self, config: pytest.Config, items: list[pytest.Item]
    ) -> None:
        known = set(self.seconds) | {k for k in self.calls if "::" in k}
        unknown = {i.nodeid for i in items} - known
        if self.unknown_only:
            self._keep(config, items, [i for i in items if i.nodeid in unknown])
            return
        before = self.pristine.read_text(encoding="utf-8")
        after = self.module.read_text(encoding="utf-8")
        everything = "<every test>"
        # the same selection as the theorems', with a test's file counting as the test
        keys = (everything, *self.calls)
        # The collection that imported the module (its body, line 1, ran there) also ran
        # whatever the import calls, on which every test depends: like the theorems'
        # import, a function it called runs every test.
        at_import = set().union(
            *(v for k, v in self.calls.items() if "::" not in k and 1 in v)
        )
        probe = {**self.calls, everything: set(), IMPORT: at_import}
        seeing = set(theorems_to_run(keys, probe, before, after))
        if everything in seeing:  # a change outside every function: all of them
            self._limit(config, items)
            return
        whole_files = {
            k.removesuffix(SETUP) for k in seeing if k.endswith(SETUP) or "::" not in k
        }
        whole_files.add(API_TEST)  # it reads signatures, calling nothing
        ran = self.lines
        spans = (
            None
            if ran is None
            else statement_spans(before, changed_lines(before, after))
        )
        if ran is not None and spans is not None:
            # a test that called the function but never ran the changed statement
            seeing = {
                k
                for k in seeing
                if "::" not in k
                or any(a <= line <= b for line in ran.get(k, ()) for a, b in spans)
            }
        keep = [
            i
            for i in items
            if i.nodeid in seeing
            or _file(i.nodeid) in whole_files
            or i.nodeid in unknown
        ]
        self._limit(config, keep)
        self._keep(config, items, keep)

    def _keep(
        self, config: pytest.Config, items: list[pytest.Item], keep: list[pytest.Item]
    ) -> None:
        dropped = [i for i in items if i not in keep]
        if dropped:
            config.hook.pytest_deselected(items=dropped)
            items[:] = keep
        self.emptied = not keep

    def _limit(self, config: pytest.Config, items: list[pytest.Item]) -> None:
        """Each test whose duration the record has gets its limit (with pytest-timeout)."""
        if not config.pluginmanager.hasplugin("timeout"):
            return
        for item in items:
            if item.nodeid in self.seconds:
                limit = timeout_for(self.seconds[item.nodeid])
                item.add_marker(pytest.mark.timeout(limit, method="thread"))

    @pytest.hookimpl(trylast=True)
    def pytest_sessionfinish(self, session: pytest.Session, exitstatus: int) -> None:
        if self.emptied and exitstatus == pytest.ExitCode.NO_TESTS_COLLECTED:
            print("\nSURVIVED: no test of the module calls the mutated function")
            session.exitstatus = pytest.ExitCode.OK


def _file(nodeid: str) -> str:
    return nodeid.split("::", 1)[0]


def pytest_configure(config: pytest.Config) -> None:
    module = config.getoption("--mutate-module")
    calls = config.getoption("--mutate-calls")
    if not module or not calls:
        return
    path = Path(module).resolve()
    plugin: Any
    if config.getoption("--mutate-record"):
        plugin = _Recorder(path, Path(calls))
    elif config.getoption("--mutate-pristine"):
        plugin = _Selector(
            path,
            Path(calls),
            Path(config.getoption("--mutate-pristine")),
            config.getoption("--mutate-unknown"),
        )
    else:
        raise pytest.UsageError(
            "--mutate-calls needs --mutate-record or --mutate-pristine"
        )
    config.pluginmanager.register(plugin, "mutate-calls")
