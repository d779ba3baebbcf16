"""The mutation driver (``make mutate``) runs, for a mutant of a module, what judges that module.

If the mapping from a module of ``reference/`` to its theorems and test files were wrong, a
mutant would be run against checks that never call the mutated code, and survive for that
reason alone, or a module would be left unjudged without anyone noticing. These tests are
fast: they read the registry and the test files, and run nothing under cosmic-ray (one runs
the theorem command once, on the unmutated reference).
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import re
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

import reference
import theory
from theory.grader.grading import GRADED

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tools.mutate import __main__ as driver  # noqa: E402
from tools.mutate import targets  # noqa: E402

MODULES = targets.reference_modules()


def test_every_module_of_reference_is_a_target() -> None:
    on_disk = {
        p.relative_to(ROOT).as_posix()
        for p in (ROOT / "reference").rglob("*.py")
        if p.name != "__init__.py"
    }
    assert set(MODULES) == on_disk


def test_a_function_maps_to_the_module_that_defines_it() -> None:
    assert targets.module_of("bellman_optimality_backup") == "reference/bellman.py"
    assert targets.module_of("value_iteration") == "reference/planning.py"
    assert targets.module_of("TabularMDP") == "reference/mdp.py"
    assert targets.module_name("reference/envs/tabular.py") == "reference.envs.tabular"


def test_every_module_with_judged_or_graded_functions_maps_to_its_theorems() -> None:
    judged = {name for thm in theory.all_theorems() for name in thm.uses} | set(GRADED)
    modules = {targets.module_of(name) for name in judged if hasattr(reference, name)}
    assert "reference/bellman.py" in modules and "reference/exploration.py" in modules
    for module in modules:
        ids = targets.theorems_for(module)
        assert ids, f"no theorem judges a function of {module}"
        defined = set(targets.defined_names(module))
        for theorem_id in ids:
            assert set(theory.get(theorem_id).uses) & defined, (
                f"{theorem_id} names no function of {module}"
            )


def test_every_theorem_is_run_for_the_modules_of_the_functions_it_names() -> None:
    for thm in theory.all_theorems():
        for name in thm.uses:
            assert thm.id in targets.theorems_for(targets.module_of(name)), (
                thm.id,
                name,
            )


@pytest.mark.parametrize("module", MODULES)
def test_every_module_has_test_files_that_exist_and_judge(module: str) -> None:
    chosen = targets.pytest_targets(module)
    assert chosen, f"no test judges {module}"
    for target in chosen:
        file = target.split("::")[0]
        assert (ROOT / file).is_file(), target
        assert Path(file).name not in targets.NOT_JUDGING, target
        assert not file.endswith(targets.PLANTS_BUGS), target


def test_the_own_test_file_and_the_theorems_come_first() -> None:
    chosen = targets.pytest_targets("reference/exploration.py")
    assert chosen[0] == "tests/test_exploration.py"
    nodes = [t for t in chosen if "::" in t]
    assert chosen[1 : 1 + len(nodes)] == nodes
    assert {n.split("[")[1].rstrip("]") for n in nodes} == set(
        targets.theorems_for("reference/exploration.py")
    )
    # the signatures' test reads every module, calling none: it is always run, last
    assert chosen[-1] == targets.API_TEST and chosen.count(targets.API_TEST) == 1


def test_the_theorem_node_ids_match_the_parametrization_of_test_theorems() -> None:
    source = (ROOT / "tests" / "test_theorems.py").read_text()
    assert re.search(
        r"ids=\[t\.id for t in THEOREMS\]\)\s*\ndef test_theorem_holds_for_the_reference\(",
        source,
    )


def test_the_configs_parse_and_every_equivalent_mutant_has_a_reason() -> None:
    config = driver.tomllib.loads(
        (ROOT / "tools" / "mutate" / "cosmic-ray.toml").read_text()
    )["cosmic-ray"]
    assert config["distributor"]["name"] == "local"
    for pattern in config["filters"]["operators-filter"]["exclude-operators"]:
        re.compile(pattern)
    for entry in driver.load_equivalents():
        assert entry["module"] in MODULES and entry["reason"].strip()
        source = (ROOT / entry["module"]).read_text()
        assert entry["original"] in source, (
            f"stale entry, the line is gone: {entry['original']!r}"
        )


def test_the_sample_is_seeded_and_the_same_for_both_suites() -> None:
    pending = [(("core/NumberReplacer", i), f"job{i}") for i in range(100)]
    a = driver.choose(pending, 10, "0:reference/bellman.py")
    assert len(a) == 10 and a == driver.choose(
        list(reversed(pending)), 10, "0:reference/bellman.py"
    )
    assert len(driver.choose(pending, 0.25, "0:x")) == 25
    assert len(driver.choose(pending, None, "0:x")) == 100


def test_a_diff_gives_the_changed_lines_and_a_verdict_its_killer() -> None:
    diff = (
        "--- mutation diff ---\n--- areference/bellman.py\n+++ breference/bellman.py\n"
        "@@ -1 +1 @@\n-    x = a + b\n+    x = a - b\n"
    )
    assert driver.changed_lines(diff) == ("x = a + b", "x = a - b")
    output = "....\nFAILED tests/test_mdp.py::test_x - AssertionError\n1 failed"
    assert driver.verdict(output).startswith("FAILED tests/test_mdp.py::test_x")
    assert driver.verdict("timeout") == "cosmic-ray's timeout"


def test_the_theorem_command_passes_on_the_reference_and_records_what_it_calls(
    tmp_path: Path,
) -> None:
    # In a subprocess, as cosmic-ray runs it (it also skips importing the whole project).
    reached = tmp_path / "reached.json"
    command = [
        sys.executable,
        "-m",
        "tools.mutate.run_theorems",
        "reference/games.py",
        "--examples",
        "3",
    ]
    done = subprocess.run(
        [*command, f"--reached={reached}"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    from tools.mutate.targets import theorems_for

    assert done.stdout.startswith(
        f"SURVIVED {len(theorems_for('reference/games.py'))} theorems"
    )
    first_lines = json.loads(reached.read_text())
    source = (ROOT / "reference" / "games.py").read_text().splitlines()
    assert any(source[n - 1].startswith("def nim_sum(") for n in first_lines)
    # only what the theorems called: not the module's body, which its import ran before
    assert 1 not in first_lines and all(1 <= n <= len(source) for n in first_lines)


def test_input_check_lines_are_the_refusals_only() -> None:
    """Mutants in these lines are reported apart: the raises and the ifs that end in one
    (test and body, at any depth), and the docstrings; never the algorithm around them."""
    source = '''def f(x, n):
    """Doc."""
    if n < 1:
        raise ValueError("n")
    if x.ndim == 1:
        if x.size == 0:
            bad = 0
            raise ValueError(f"x[{bad}]")
        y = x * n
    else:
        y = x.sum()
    return y
'''
    from tools.mutate.__main__ import input_check_lines

    assert input_check_lines(source) == {2, 3, 4, 6, 7, 8}


def _mutant(outcome: str, occurrence: int) -> driver.Mutant:
    """Mutant ``occurrence`` of one operator in a module x, with that outcome."""
    return driver.Mutant("reference/x.py", "Op", occurrence, 1, None, outcome)


def test_check_plus_tests_counts_what_each_suite_killed() -> None:
    """--after-theorems: the tests ran only the theorems' survivors, and the report adds the
    two suites' kills over the non-equivalent mutants of the modules both judge."""

    theorems = driver.SessionResult(
        "theorems",
        "reference/x.py",
        [
            _mutant("killed", 0),
            _mutant("killed", 1),
            _mutant("survived", 2),
            _mutant("survived", 3),
        ],
    )
    tests = driver.SessionResult(
        "tests",
        "reference/x.py",
        [
            _mutant(driver.KILLED_BY_THEOREMS, 0),
            _mutant(driver.KILLED_BY_THEOREMS, 1),
            _mutant("killed", 2),
            _mutant("survived", 3),
        ],
    )
    (line,) = driver.check_plus_tests([theorems, tests])
    assert "the theorems killed 2, the tests 1 more, and 1 survive both" in line
    assert "kill 3/4 = 75.0%" in line
    # a resumed session: the tests killed 1 (and 0 survived) before new theorems killed
    # them too; each counts once, as the theorems'
    before = dataclasses.replace(
        tests,
        mutants=[_mutant("killed", 0), _mutant("survived", 1), *tests.mutants[2:]],
    )
    (line,) = driver.check_plus_tests([theorems, before])
    assert "the theorems killed 2, the tests 1 more, and 1 survive both" in line
    # a module whose tests session did not run (a failing baseline) is left out entirely
    other = dataclasses.replace(theorems, module="reference/y.py")
    failed = driver.SessionResult("tests", "reference/y.py", note="the baseline fails")
    (line,) = driver.check_plus_tests([theorems, tests, other, failed])
    assert "kill 3/4 = 75.0%" in line


def test_the_report_says_when_the_tests_did_not_check_the_listing() -> None:
    """--skip-equivalents: the listed mutants the tests did not run count as equivalent in
    the table, and the report says the tests did not check the listing."""
    import argparse

    theorems = driver.SessionResult(
        "theorems", "reference/x.py", [_mutant("killed", 0), _mutant("survived", 1)]
    )
    tests = driver.SessionResult(
        "tests",
        "reference/x.py",
        [_mutant(driver.KILLED_BY_THEOREMS, 0), _mutant(driver.EQUIVALENT_NOT_RUN, 1)],
    )
    args = argparse.Namespace(
        examples=20, time_limit=10.0, sample=None, seed=0, suites=["theorems", "tests"]
    )
    args.after_theorems = True
    text = driver.report([theorems, tests], [], args)
    assert "| reference/x.py | 2 | 0 | 0 | 0 | 0 | 0 | 1 | - | - |" in text, text
    assert (
        "1 mutants the listing of equivalents names were not run by the tests" in text
    )
    tests.mutants[1] = _mutant("killed", 1)
    assert "not run by the tests" not in driver.report([theorems, tests], [], args)


def test_a_mutant_runs_only_the_theorems_that_call_its_function() -> None:
    """Each mutant runs the theorems whose unmutated run called the function it is in, or
    one defined inside it; a change outside every function, or in one the import calls,
    runs them all; a function no theorem calls runs none."""
    from tools.mutate.run_theorems import (
        IMPORT,
        changed_lines,
        function_spans,
        theorems_to_run,
    )

    before = """X = 1


@decorate
def f(x):
    return [y + X for y in x]


def g(x):
    def inner(y):
        return y * 2
    return inner(x) - 1


def h():
    return 0
"""
    assert function_spans(before) == [(4, 6), (9, 12), (15, 16), (10, 11)]
    after_f = before.replace("y + X", "y - X")
    after_inner = before.replace("y * 2", "y * 3")
    after_g = before.replace("inner(x) - 1", "inner(x) + 1")
    after_x = before.replace("X = 1", "X = 2")
    after_h = before.replace("return 0", "return 1")
    assert changed_lines(before, after_f) == {6}
    assert changed_lines(before, before.replace("    return 0\n", "")) == {16}
    ids = ("a", "b", "c")
    # "a" called f (line 4, where its decorator is), "b" called g and its inner function
    # (their code objects start at 9 and 10), "c" only inner: a theorem that calls a
    # nested function is in its outer one too.
    calls = {"a": {4}, "b": {9, 10}, "c": {10}, IMPORT: {1}}
    assert theorems_to_run(ids, calls, before, after_f) == ("a",)
    assert theorems_to_run(ids, calls, before, after_inner) == ("b", "c")
    assert theorems_to_run(ids, calls, before, after_g) == ("b", "c")
    assert theorems_to_run(ids, calls, before, after_x) == ids
    assert theorems_to_run(ids, calls, before, after_h) == ()
    at_import = {
        **calls,
        IMPORT: {1, 15},
    }  # the import calls h: every theorem may see it
    assert theorems_to_run(ids, at_import, before, after_h) == ids


def test_the_fork_server_runs_a_module_as_python_minus_m_would(tmp_path: Path) -> None:
    """Its client returns the module's exit status and output; a client that goes (as
    cosmic-ray's timeout kills it) takes the hanging child with it, and the server answers
    the next one."""
    import os
    import time

    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    sock = tmp_path / "s.sock"
    preload = tmp_path / "preload.txt"
    preload.write_text("json\n")
    server = subprocess.Popen(
        [sys.executable, "-m", "tools.mutate.forkserver", "--serve", f"--socket={sock}"]
        + [f"--preload={preload}"],
        cwd=ROOT,
        env=env,
    )
    try:
        deadline = time.monotonic() + 60
        while not sock.exists():
            assert server.poll() is None and time.monotonic() < deadline
            time.sleep(0.05)
        client = [
            sys.executable,
            "-m",
            "tools.mutate.forkserver",
            f"--socket={sock}",
            "--",
        ]
        data = tmp_path / "x.json"
        data.write_text('{"a": [1, 2]}')

        def run(*argv: str) -> subprocess.CompletedProcess[str]:
            return subprocess.run(
                [*client, *argv], cwd=tmp_path, env=env, capture_output=True, text=True,
                timeout=60, check=False,
            )  # fmt: skip

        done = run("json.tool", "--compact", "x.json")
        assert (done.returncode, done.stdout) == (0, '{"a":[1,2]}\n')
        done = run("json.tool", "missing.json")
        assert done.returncode != 0 and "missing.json" in done.stdout
        marker = tmp_path / "child-pid"
        hang = (
            f"import os, time; open({str(marker)!r}, 'w').write(str(os.getpid())); "
            "time.sleep(120)"
        )
        hanging = subprocess.Popen(
            [*client, "timeit", "-n", "1", "-r", "1", hang], cwd=tmp_path, env=env
        )
        while not marker.exists() or not marker.read_text():
            time.sleep(0.05)
        child = int(marker.read_text())
        hanging.kill()
        hanging.wait()
        start = time.monotonic()
        done = run("json.tool", "--compact", "x.json")
        assert done.returncode == 0 and time.monotonic() - start < 30
        with pytest.raises(ProcessLookupError):
            os.kill(child, 0)
    finally:
        server.terminate()
        server.wait(timeout=30)


def test_recheck_makes_only_the_survivors_and_errors_pending_again(
    tmp_path: Path,
) -> None:
    """On a session database with cosmic-ray's results table (and its outcome names)."""
    import sqlite3

    session = tmp_path / "s.sqlite"
    rows = [
        ("killed", "NORMAL", "KILLED"),
        ("survived", "NORMAL", "SURVIVED"),
        ("incompetent", "NORMAL", "INCOMPETENT"),
        ("skipped", "SKIPPED", None),
        ("exception", "EXCEPTION", "INCOMPETENT"),
    ]
    with contextlib.closing(sqlite3.connect(session)) as raw, raw:
        raw.execute(
            "CREATE TABLE work_results (worker_outcome VARCHAR(9), output TEXT, "
            "test_outcome VARCHAR(11), diff TEXT, job_id VARCHAR NOT NULL, PRIMARY KEY (job_id))"
        )
        raw.executemany(
            "INSERT INTO work_results VALUES (?, '', ?, '', ?)",
            [(worker, test, job) for job, worker, test in rows],
        )
    assert driver.recheck(session) == 3
    with contextlib.closing(sqlite3.connect(session)) as raw:
        kept = sorted(r[0] for r in raw.execute("SELECT job_id FROM work_results"))
    assert kept == ["killed", "skipped"]


def test_a_fork_server_whose_driver_is_gone_stops(tmp_path: Path) -> None:
    """A driver killed mid-run leaves no server behind: the server notices its parent went."""
    import os
    import time

    sock = tmp_path / "s.sock"
    pid_file = tmp_path / "pid"
    # the shell is the server's parent, and exits once the server is listening
    script = (
        f"{sys.executable} -m tools.mutate.forkserver --serve --socket={sock} & "
        f"echo $! > {pid_file}; while [ ! -S {sock} ]; do sleep 0.05; done"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    subprocess.run(["sh", "-c", script], cwd=ROOT, env=env, timeout=60, check=True)
    pid = int(pid_file.read_text())
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return
        # the server is a child of whoever adopted it: reap it if that is this process
        with contextlib.suppress(ChildProcessError):
            os.waitpid(pid, os.WNOHANG)
        time.sleep(0.2)
    os.kill(pid, 9)
    raise AssertionError("the fork server outlived its driver by 30 s")


def test_unreached_scopes_are_the_top_level_definitions_no_call_is_in(
    tmp_path: Path,
) -> None:
    module = tmp_path / "m.py"
    module.write_text(
        "def f():\n    return 1\n\n\nclass C:\n    def g(self):\n        return 2\n"
    )
    reached = tmp_path / "reached.json"
    reached.write_text("[6]")  # C.g was called (its first line), f was not
    assert driver.unreached_scopes(module, reached) == ["f"]
    reached.write_text("[1, 6]")
    assert driver.unreached_scopes(module, reached) == []


def test_an_equivalent_entry_with_a_scope_matches_only_in_that_definition() -> None:
    def survivor(scope: str) -> driver.Mutant:
        m = driver.Mutant("reference/x.py", "Op", 0, 1, None, "survived", scope=scope)
        m.original, m.mutated = "@dataclass(frozen=True)", ""
        return m

    a, b = survivor("A"), survivor("B")
    entry = {"module": "reference/x.py", "original": "@dataclass(frozen=True)"}
    entry |= {"mutated": "", "reason": "A adds no field"}
    result = driver.SessionResult("theorems", "reference/x.py", [a, b])
    driver.mark_equivalents([result], [entry | {"scope": "A"}])
    assert (a.outcome, b.outcome) == ("equivalent", "survived")
    b.outcome = "survived"
    driver.mark_equivalents([result], [entry])  # no scope: everywhere
    assert b.outcome == "equivalent"


def _selection_project(
    tmp_path: Path, source: str, tests: dict[str, str]
) -> tuple[list[str], dict[str, str], Path]:
    """A project ``pkg/mod.py`` = ``source`` with the test files ``tests`` (name: text) and
    the signatures' test: (the pytest command with tools.mutate.pytest_calls, its
    environment, the pristine copy of the module)."""
    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg" / "__init__.py").write_text("")
    (tmp_path / "pkg" / "mod.py").write_text(source)
    (tmp_path / "tests").mkdir()
    for name, text in tests.items():
        (tmp_path / "tests" / name).write_text(text)
    (tmp_path / Path(targets.API_TEST)).write_text("def test_api():\n    pass\n")
    pristine = tmp_path / "pristine.py"
    pristine.write_text(source)
    env = {**os.environ, "PYTHONPATH": f"{tmp_path}{os.pathsep}{ROOT}"}
    base = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-p"]
    base += ["tools.mutate.pytest_calls", "--mutate-module=pkg/mod.py"]
    base += [f"--mutate-calls={tmp_path / 'calls.json'}", "tests"]
    return base, env, pristine


def _runner(tmp_path: Path, base: list[str], env: dict[str, str]) -> Callable[..., str]:
    def run(*extra: str) -> str:
        done = subprocess.run(
            [*base, *extra], cwd=tmp_path, env=env, capture_output=True, text=True
        )
        assert done.returncode == 0, done.stdout + done.stderr
        return done.stdout

    return run


def test_the_tests_selection_keeps_the_callers_and_the_signatures_test(
    tmp_path: Path,
) -> None:
    """tools.mutate.pytest_calls on a project of two functions: the unmutated run records
    which test calls which, and a mutant of g runs g's test and the signatures' test
    (which calls nothing), deselecting f's; a mutant of f runs f's."""
    # (not on line 1, which the record keeps for the import of the module)
    source = (
        '"""m."""\n\n\ndef f(x):\n    return x + 1\n\n\ndef g(x):\n    return x * 2\n'
    )
    tests = {
        "test_f.py": "from pkg.mod import f\n\n\ndef test_f():\n    assert f(1) == 2\n",
        "test_g.py": "from pkg.mod import g\n\n\ndef test_g():\n    assert g(2) == 4\n",
    }
    base, env, pristine = _selection_project(tmp_path, source, tests)
    run = _runner(tmp_path, base, env)
    assert "3 passed" in run("--mutate-record")
    (tmp_path / "pkg" / "mod.py").write_text(source.replace("x * 2", "x * 3 - 2"))
    out = run(f"--mutate-pristine={pristine}", "-rA")
    assert "PASSED tests/test_g.py::test_g" in out, out
    assert f"PASSED {targets.API_TEST}::test_api" in out, out
    assert "test_f.py" not in out and "1 deselected" in out, out
    (tmp_path / "pkg" / "mod.py").write_text(source.replace("x + 1", "x + 2 - 1"))
    out = run(f"--mutate-pristine={pristine}", "-rA")
    assert "PASSED tests/test_f.py::test_f" in out and "test_g.py" not in out, out


def test_a_test_added_after_the_record_runs_for_every__mutant(tmp_path: Path) -> None:
    """A resumed session reuses its record: a test it does not know (added since) runs for
    every mutant, and ``--mutate-unknown`` (the resumed baseline) runs only such tests."""
    source = (
        '"""m."""\n\n\ndef f(x):\n    return x + 1\n\n\ndef g(x):\n    return x * 2\n'
    )
    tests = {
        "test_f.py": "from pkg.mod import f\n\n\ndef test_f():\n    assert f(1) == 2\n"
    }
    base, env, pristine = _selection_project(tmp_path, source, tests)
    run = _runner(tmp_path, base, env)
    assert "2 passed" in run("--mutate-record")
    (tmp_path / "tests" / "test_new.py").write_text(
        "from pkg.mod import g\n\n\ndef test_new():\n    assert g(2) == 4\n"
    )
    out = run(f"--mutate-pristine={pristine}", "--mutate-unknown", "-rA")
    assert "PASSED tests/test_new.py::test_new" in out and "test_f.py" not in out, out
    # a mutant of f: f's test (a caller) and the unknown test, which calls g only
    (tmp_path / "pkg" / "mod.py").write_text(source.replace("x + 1", "x + 2 - 1"))
    out = run(f"--mutate-pristine={pristine}", "-rA")
    assert "PASSED tests/test_f.py::test_f" in out, out
    assert "PASSED tests/test_new.py::test_new" in out, out
    # with the new test deleted again, the resumed baseline has nothing to run, and passes
    (tmp_path / "tests" / "test_new.py").unlink()
    assert "SURVIVED" in run(f"--mutate-pristine={pristine}", "--mutate-unknown")


def test_the_tests_selection_drops_callers_that_never_ran_the_changed_statement(
    tmp_path: Path,
) -> None:
    """The record keeps the lines each test ran: a mutant in a branch of h runs only the
    test whose input reaches that branch, not the other caller of h; a mutant of the line
    both run runs both; a multi-line statement counts whole (its changed line is a
    continuation line, which may never get a line event of its own). With pytest-timeout
    (the test and mutate extras), a mutant that loops forever fails at the test's limit."""
    source = (
        '"""m."""\n\n\ndef h(x):\n    y = x + 0\n    if x > 0:\n'
        "        return (\n            y * 2\n        )\n    return y - 1\n"
    )
    tests = {
        "test_h.py": (
            "from pkg.mod import h\n\n\ndef test_positive():\n    assert h(2) == 4\n\n\n"
            "def test_negative():\n    assert h(-2) == -3\n"
        )
    }
    base, env, pristine = _selection_project(tmp_path, source, tests)
    run = _runner(tmp_path, base, env)
    assert "3 passed" in run("--mutate-record")
    lines = json.loads((tmp_path / "calls.lines.json").read_text())
    assert 8 in lines["tests/test_h.py::test_positive"]
    assert 10 not in lines["tests/test_h.py::test_positive"]
    assert 10 in lines["tests/test_h.py::test_negative"]
    mutants = {
        "y * 2": ("y * 3 - 2", {"test_positive"}),  # line 8, inside return ( ... )
        "y - 1": ("y - 1 + 0", {"test_negative"}),
        "x + 0": ("x - 0", {"test_positive", "test_negative"}),
    }
    for old, (new, want) in mutants.items():
        (tmp_path / "pkg" / "mod.py").write_text(source.replace(old, new))
        out = run(f"--mutate-pristine={pristine}", "-rA")
        for test in ("test_positive", "test_negative"):
            assert (f"PASSED tests/test_h.py::{test}" in out) == (test in want), (
                old,
                out,
            )
        assert f"PASSED {targets.API_TEST}::test_api" in out, out
    # A mutant that loops forever fails at the test's limit, 5 x its recorded duration + 10 s
    # (the record is rewritten here to a duration that makes the limit 0.5 s).
    durations = json.loads((tmp_path / "calls.durations.json").read_text())
    assert set(durations) >= {"tests/test_h.py::test_positive"}
    (tmp_path / "calls.durations.json").write_text(
        json.dumps({"tests/test_h.py::test_positive": -1.9})
    )
    (tmp_path / "pkg" / "mod.py").write_text(
        source.replace(
            "    if x > 0:\n", "    if x > 0:\n        while x > 0:\n            pass\n"
        )
    )
    done = subprocess.run(
        [*base, f"--mutate-pristine={pristine}", "-x"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    out = done.stdout + done.stderr
    assert done.returncode != 0 and "Timeout" in out, out
