"""Mutation testing of ``reference/`` (``make mutate``): are the bugs one can plant caught?

cosmic-ray 8.7 plants one small change (a *mutant*) at a time in a module of ``reference/``
and runs a test command: the mutant is *killed* if the command fails and *survives* if it
passes. This driver runs two suites against the same mutants, separately:

- ``theorems``: the registry's theorems that judge the mutated module, run as ``rlref check``
  runs them, with few examples and a time limit each (:mod:`tools.mutate.run_theorems`);
- ``tests``: pytest on the test files that name the module's functions, and on the
  Hypothesis runs of its theorems (:func:`tools.mutate.targets.pytest_targets`), stopping
  at the first failure;

and prints, per module and suite, how many mutants were killed, the survivors (as diffs),
the equivalent mutants (``tools/mutate/equivalent/<module>.toml``, each with its reason) and the kill
rate of the non-equivalent ones; ``build/mutate/report.md`` and ``report.json`` keep them.
For the theorems, survivors in functions that no theorem of the module ever calls (found by
profiling the unmutated run) are listed apart, with the kill rate in the code they do call:
a function no theorem runs is another gap than a bug the theorems run past.

How it stays affordable on two shared cores:

- a session per module and suite, since cosmic-ray does not tell the test command which
  module it mutated; each mutant runs only what judges its module;
- the theorems run with 20 examples, a fixed seed, no shrinking and a 10 s limit each (a
  mutant that loops fails at the limit); pytest runs with ``-x`` and a fixed Hypothesis seed;
- each mutant runs only the theorems, and the tests, whose unmutated run called the function
  the mutant is in (:func:`tools.mutate.run_theorems.theorems_to_run`,
  :mod:`tools.mutate.pytest_calls`): the others would run exactly as without it;
- each mutant's command is run by a fork server that has imported numpy, scipy, Hypothesis
  and the rest once (:mod:`tools.mutate.forkserver`): a mutant costs its theorems and the
  import of the project, not 1.3 s of libraries; ``--jobs 2`` runs two modules at once;
- operators whose mutants are only type errors are filtered out (``cosmic-ray.toml``);
- ``--sample`` runs a random subset of each module's mutants (the same for both suites),
  ``--modules`` some modules, ``--suites`` one suite.

cosmic-ray mutates files in place, so everything runs in a copy of the project
(``build/mutate/tree``): the working tree, which others edit, is never touched.

Options (``make mutate`` passes the ``MUTATE_*`` variables of the same names)::

  --modules PATH ...   MUTATE_MODULES     modules to mutate (default: every module of reference/)
  --suites NAME ...    MUTATE_SUITES      theorems and/or tests (default: both)
  --sample N           MUTATE_SAMPLE      mutants per module: a count, or a fraction below 1 (default: all)
  --seed N             MUTATE_SEED        seed of the sample (default 0)
  --examples N         MUTATE_EXAMPLES    examples per theorem (default 20)
  --time-limit S       MUTATE_TIME_LIMIT  seconds per theorem (default 10)
  --jobs N             MUTATE_JOBS        modules run at once, each in a copy of its own (default 1)
  --no-forkserver                         start a fresh Python for each mutant (slower; to compare)
  --no-selection                          each mutant runs all its module's theorems or tests, not
                                          only those that call the mutated function (to compare)
  --out DIR                               sessions, configs and reports (default build/mutate)
  --resume                                go on with the sessions of an interrupted run (of
                                          the same source: mutants are positions in it); the
                                          tests suite reuses its recorded baseline, and runs the
                                          tests added since for every mutant
  --recheck-survivors                     with --resume: run again only what survived (or
                                          failed to run), after new theorems or tests
  --report-only                           run nothing: the report of what the sessions in --out
                                          recorded (an interrupted module's pending mutants apart)
  --after-theorems     MUTATE_AFTER_THEOREMS  the tests run only the mutants the theorems did
                                          not kill, and the report adds what both kill together
  --skip-equivalents   MUTATE_SKIP_EQUIVALENTS  with --after-theorems: nor those the listing of
                                          equivalents names (each would run every test that sees
                                          it, to survive); then the tests do not check the listing,
                                          which they otherwise do: a listed mutant a test kills is
                                          reported, to be taken off the list
"""

from __future__ import annotations

import argparse
import ast
import contextlib
import json
import os
import queue
import random
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from collections.abc import Set as AbstractSet
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from .forkserver import third_party_modules
from .pytest_calls import durations_path
from .targets import ROOT, pytest_targets, reference_modules, theorems_for

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10: cosmic-ray depends on toml
    import toml as tomllib  # type: ignore[no-redef]

HERE = Path(__file__).resolve().parent


def _load_input_checks() -> Any:
    """``book/_ext/input_checks.py``, the book listings' finder of input checks, by path."""
    import importlib.util

    path = ROOT / "book" / "_ext" / "input_checks.py"
    spec = importlib.util.spec_from_file_location("input_checks", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def input_check_lines(source: str) -> set[int]:
    """The lines of ``source`` in input checks and docstrings (:func:`_load_input_checks`)."""
    lines: set[int] = _load_input_checks().input_check_lines(source)
    return lines


BIN = Path(sys.executable).parent
COPIED = ("reference", "theory", "tests", "tools", "pyproject.toml")
SUITES = ("theorems", "tests")
NOT_SAMPLED = "not sampled"
#: The tests' outcome of a mutant the theorems killed, under ``--after-theorems``.
KILLED_BY_THEOREMS = "killed by the theorems"
#: The tests' outcome, under ``--after-theorems``, of a mutant the theorems left alive that
#: ``tools/mutate/equivalent/`` lists: no test can kill it, so it is not run.
EQUIVALENT_NOT_RUN = "listed as equivalent, not run"


@dataclass
class Mutant:
    """One mutant of a session and what became of it."""

    module: str
    operator: str
    occurrence: int
    line: int
    function: str | None  # the innermost function, as cosmic-ray names it
    # killed, survived, equivalent, filtered, not sampled, killed by the theorems,
    # listed as equivalent (not run), error, pending
    outcome: str
    original: str = ""
    mutated: str = ""
    # the test command's verdict line (which theorem or test killed it)
    output: str = ""
    reason: str = ""  # why it is equivalent
    scope: str = ""  # the top-level function or class of the module the mutant is in
    in_check: bool = False  # in an input check (``if ...: raise``) or a docstring
    operator_name: str = ""  # cosmic-ray's own name of the operator, with its prefix


@dataclass
class SessionResult:
    suite: str
    module: str
    mutants: list[Mutant] = field(default_factory=list)
    seconds: float = 0.0  # the time cosmic-ray exec took
    baseline_seconds: float = 0.0
    note: str = ""  # why the session did not run, if it did not
    # top-level scopes the theorems never call
    unreached: list[str] = field(default_factory=list)

    def count(self, *outcomes: str) -> int:
        return sum(m.outcome in outcomes for m in self.mutants)

    @property
    def ran(self) -> int:
        return self.count("killed", "survived", "equivalent", "error")

    @property
    def kill_rate(self) -> float | None:
        judged = self.count("killed", "survived")
        return self.count("killed") / judged if judged else None


# ------------------------------------------------------------------------------ set-up
def copy_project(out: Path, name: str = "tree") -> Path:
    """A fresh copy of the project in ``out/<name>``, without caches, for cosmic-ray to mutate."""
    tree = out / name
    if tree.exists():
        shutil.rmtree(tree)
    tree.mkdir(parents=True)
    ignore = shutil.ignore_patterns(
        "__pycache__", "*.pyc", ".hypothesis", ".pytest_cache"
    )
    for name in COPIED:
        source = ROOT / name
        if source.is_dir():
            shutil.copytree(source, tree / name, ignore=ignore)
        else:
            shutil.copy2(source, tree / name)
    return tree


def environment(tree: Path) -> dict[str, str]:
    """The test commands import the copy (``PYTHONPATH`` comes before the editable install)."""
    env = dict(os.environ)
    env.update(
        PYTHONPATH=str(tree),
        PYTHONDONTWRITEBYTECODE="1",  # a mutant and its original can share an mtime
        HYPOTHESIS_PROFILE="ci",
        OMP_NUM_THREADS="1",
        OPENBLAS_NUM_THREADS="1",
        MKL_NUM_THREADS="1",
    )
    return env


def test_command(
    suite: str, module: str, args: argparse.Namespace, server: Path | None = None
) -> list[str] | None:
    """The command that judges a mutant of ``module`` in ``suite``; None if nothing judges it.

    With ``server`` (a fork server's socket, :mod:`tools.mutate.forkserver`), the command is
    the server's client, which has the server fork and run the same module and arguments."""
    python = (
        [sys.executable, "-m"]
        if server is None
        else [
            sys.executable,
            "-m",
            "tools.mutate.forkserver",
            f"--socket={server}",
            "--",
        ]
    )
    if suite == "theorems":
        if not theorems_for(module):
            return None
        return [
            *python,
            "tools.mutate.run_theorems",
            module,
            f"--examples={args.examples}",
            f"--time-limit={args.time_limit:g}",
        ]
    targets = pytest_targets(module)
    if not targets:
        return None
    pytest = [
        *python,
        "pytest",
        "-x",
        "-q",
        "-p",
        "no:cacheprovider",
        "-p",
        "no:xdist",
    ]
    return [*pytest, "-m", "not book", "--hypothesis-seed=0", *targets]


def session_timeout(
    suite: str, module: str, baseline: float, args: argparse.Namespace
) -> float:
    """cosmic-ray's limit per mutant: a backstop, above what a slow but finite mutant takes."""
    if suite == "theorems":
        return 30.0 + len(theorems_for(module)) * (args.time_limit + 2.0)
    return 60.0 + 3.0 * baseline


def cosmic_ray(tool: str, *arguments: str, tree: Path, env: dict[str, str]) -> None:
    subprocess.run([str(BIN / tool), *arguments], cwd=tree, env=env, check=True)


# ------------------------------------------------------------------------------ one session
def run_session(
    suite: str,
    module: str,
    tree: Path,
    env: dict[str, str],
    args: argparse.Namespace,
    only: set[tuple[str, int]] | None = None,
    server: Path | None = None,
    equivalent: AbstractSet[tuple[str, int]] = frozenset(),
) -> SessionResult:
    """Init, filter, sample and execute the cosmic-ray session of one module and suite.

    ``only``: run no mutant outside it (operator, occurrence), recording the others as
    killed by the theorems (``--after-theorems``), or, those in ``equivalent``, as listed
    equivalent; on ``--resume`` this applies to the pending mutants, so a session begun
    before new theorems runs only what they left alive. ``server``: the fork server of
    ``tree`` that runs each mutant's command (the unmutated baseline runs as a process of
    its own).

    On ``--resume`` the tests suite reuses the record of its first baseline (which tests
    call which functions, the lines they ran, their durations) when the module is the one
    recorded: the traced baseline is the costliest run of a session (over an hour for
    games.py). Only the tests the record does not know (added since) run as the baseline,
    unmutated; they then run for every mutant (``tools.mutate.pytest_calls``)."""
    from cosmic_ray.config import load_config, serialize_config
    from cosmic_ray.work_db import WorkDB, use_db
    from cosmic_ray.work_item import WorkerOutcome, WorkResult

    result = SessionResult(suite, module)
    command = test_command(suite, module, args)
    per_mutant = test_command(suite, module, args, server)
    if command is None or per_mutant is None:
        result.note = "nothing judges this module"
        return result
    stem = module.removesuffix(".py").replace("/", ".")
    config_file = args.out / suite / f"{stem}.toml"
    session = args.out / suite / f"{stem}.sqlite"
    config_file.parent.mkdir(parents=True, exist_ok=True)

    resume = args.resume and session.exists()
    reached = args.out / suite / f"{stem}.reached.json"
    if args.report_only:  # what earlier runs recorded, nothing run
        if not session.exists():
            result.note = "not run yet"
            return result
        if suite == "theorems" and reached.exists():
            result.unreached = unreached_scopes(tree / module, reached)
        clock = session.with_suffix(".seconds")
        result.seconds = float(clock.read_text()) if clock.exists() else 0.0
        result.mutants = collect(session, tree)
        if any(m.outcome == "pending" for m in result.mutants):
            result.note = "the run of this module was interrupted: its pending mutants are not counted"
        return result
    calls = args.out / suite / f"{stem}.calls.json"
    pristine = args.out / suite / f"{stem}.pristine.py"
    baseline = [*command, f"--reached={reached}"] if suite == "theorems" else command
    plugin: list[str] = []
    if (
        args.select
    ):  # each mutant runs only the theorems, or tests, that call its function
        if suite == "theorems":
            baseline = [*baseline, f"--calls={calls}"]
            per_mutant = [*per_mutant, f"--calls={calls}", f"--pristine={pristine}"]
        else:  # tools.mutate.pytest_calls
            plugin = ["-p", "tools.mutate.pytest_calls", f"--mutate-module={module}"]
            plugin.append(f"--mutate-calls={calls}")
            baseline = [*baseline, *plugin, "--mutate-record"]
            per_mutant = [*per_mutant, *plugin, f"--mutate-pristine={pristine}"]
    reuse = (
        resume
        and suite == "tests"
        and args.select
        and calls.is_file()
        and durations_path(calls).is_file()  # older records lack it
        and pristine.is_file()
        and pristine.read_bytes() == (tree / module).read_bytes()
    )
    if (
        reuse
    ):  # the record stands; the baseline is the tests it does not know, unmutated
        baseline = [
            *command,
            *plugin,
            f"--mutate-pristine={pristine}",
            "--mutate-unknown",
        ]
    elif args.select:
        shutil.copy2(tree / module, pristine)
    start = time.perf_counter()
    done = subprocess.run(
        baseline, cwd=tree, env=env, capture_output=True, text=True, check=False
    )
    result.baseline_seconds = time.perf_counter() - start
    if reuse:  # the first baseline's time, for the limit per mutant
        result.baseline_seconds += sum(
            json.loads(durations_path(calls).read_text()).values()
        )
    if done.returncode != 0:
        result.note = f"the unmutated baseline fails, so its mutants say nothing:\n{done.stdout[-2000:]}"
        return result
    if suite == "theorems":
        result.unreached = unreached_scopes(tree / module, reached)

    config = load_config(str(HERE / "cosmic-ray.toml"))
    config["module-path"] = module
    config["test-command"] = shlex.join(per_mutant)
    config["timeout"] = session_timeout(suite, module, result.baseline_seconds, args)
    config_file.write_text(serialize_config(config))
    if not resume:
        cosmic_ray(
            "cosmic-ray",
            "init",
            str(config_file),
            str(session),
            "--force",
            tree=tree,
            env=env,
        )
        cosmic_ray(
            "cr-filter-operators", str(session), str(config_file), tree=tree, env=env
        )
        with use_db(str(session), WorkDB.Mode.open) as db:
            pending = sorted(
                ((m.operator_name, m.occurrence), item.job_id)
                for item in db.pending_work_items
                for m in item.mutations
            )
            chosen = choose(pending, args.sample, f"{args.seed}:{module}")
            skipped = [job for key, job in pending if key not in chosen]
            if skipped:
                db.set_multiple_results(
                    skipped,
                    WorkResult(
                        output=NOT_SAMPLED, worker_outcome=WorkerOutcome.SKIPPED
                    ),
                )
    if resume and args.recheck_survivors:
        recheck(session)
    if only is not None:  # the pending mutants the theorems killed, or that are listed
        with use_db(str(session), WorkDB.Mode.open) as db:
            pending = [
                ((m.operator_name, m.occurrence), item.job_id)
                for item in db.pending_work_items
                for m in item.mutations
            ]
            for label, jobs in (
                (
                    KILLED_BY_THEOREMS,
                    [j for k, j in pending if k not in only and k not in equivalent],
                ),
                (EQUIVALENT_NOT_RUN, [j for k, j in pending if k in equivalent]),
            ):
                if jobs:
                    db.set_multiple_results(
                        jobs,
                        WorkResult(output=label, worker_outcome=WorkerOutcome.SKIPPED),
                    )
    with use_db(str(session), WorkDB.Mode.open) as db:
        todo = len(db.pending_work_items)
    took = (
        f"the baseline took {result.baseline_seconds:.1f} s"
        if not reuse
        else "the baseline's record is reused (it took "
        f"{result.baseline_seconds:.1f} s, the tests added since included)"
    )
    print(
        f"[{suite}] {module}: {todo} mutants to run, {took} (about "
        f"{todo * (result.baseline_seconds + 1) / 60:.0f} min if each took as long)",
        flush=True,
    )
    start = time.perf_counter()
    cosmic_ray("cosmic-ray", "exec", str(config_file), str(session), tree=tree, env=env)
    # The time of every exec of this session, an interrupted one's included (for s/mutant).
    clock = session.with_suffix(".seconds")
    before = float(clock.read_text()) if resume and clock.exists() else 0.0
    result.seconds = before + time.perf_counter() - start
    clock.write_text(f"{result.seconds}\n")
    result.mutants = collect(session, tree)
    return result


def recheck(session: Path) -> int:
    """Make the survivors (and errors) of a session pending again; how many there were.

    For ``--resume --recheck-survivors``: after new theorems or tests, only what survived
    runs again, since a mutant that was killed stays killed while nothing that judged it is
    taken away. The module must be the one the session mutated (mutants are positions)."""
    import sqlite3

    with contextlib.closing(sqlite3.connect(session)) as db, db:
        done = db.execute(
            "DELETE FROM work_results WHERE worker_outcome != 'SKIPPED' AND "
            "(worker_outcome != 'NORMAL' OR test_outcome != 'KILLED')"
        )
        return done.rowcount


def unreached_scopes(path: Path, reached: Path) -> list[str]:
    """The top-level functions and classes of ``path`` that none of the calls recorded in
    ``reached`` (first lines of the functions the theorems called) is in."""
    first_lines = json.loads(reached.read_text())
    scopes = top_level_scopes(path.read_text(encoding="utf-8"))
    return [n for a, b, n in scopes if not any(a <= line <= b for line in first_lines)]


def choose(
    pending: list[tuple[tuple[str, int], str]], sample: float | None, seed: str
) -> set[tuple[str, int]]:
    """The mutants (operator, occurrence) to run: all, or a seeded random sample.

    The sample depends only on the seed, the module and the mutants, so both suites run the
    same mutants of a module, and a rerun the same ones.
    """
    keys = sorted({key for key, _ in pending})
    if sample is None:
        return set(keys)
    k = round(sample * len(keys)) if sample < 1 else int(sample)
    return set(random.Random(seed).sample(keys, min(k, len(keys))))


def top_level_scopes(source: str) -> list[tuple[int, int, str]]:
    """(first line, last line, name) of each top-level function and class of a module."""
    nodes = ast.parse(source).body
    defs = (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)
    return [
        (n.lineno - len(n.decorator_list), n.end_lineno or n.lineno, n.name)
        for n in nodes
        if isinstance(n, defs)
    ]


def collect(session: Path, tree: Path) -> list[Mutant]:
    """Every mutant of a session, with its outcome, location, scope and changed lines."""
    from cosmic_ray.work_db import WorkDB, use_db
    from cosmic_ray.work_item import TestOutcome, WorkerOutcome

    mutants = []
    scopes: dict[str, list[tuple[int, int, str]]] = {}
    checks: dict[str, set[int]] = {}
    with use_db(str(session), WorkDB.Mode.open) as db:
        results = dict(db.results)
        for item in db.work_items:
            (spec,) = item.mutations
            res = results.get(item.job_id)
            module = spec.module_path.as_posix()
            if module not in scopes:
                scopes[module] = top_level_scopes(
                    (tree / module).read_text(encoding="utf-8")
                )
            line = spec.start_pos[0]
            scope = next(
                (name for first, last, name in scopes[module] if first <= line <= last),
                "",
            )
            if module not in checks:
                checks[module] = input_check_lines(
                    (tree / module).read_text(encoding="utf-8")
                )
            mutant = Mutant(
                spec.module_path.as_posix(),
                spec.operator_name.removeprefix("core/"),
                spec.occurrence,
                spec.start_pos[0],
                spec.definition_name,
                "pending",
                scope=scope,
                in_check=line in checks[module],
                operator_name=spec.operator_name,
            )
            if res is None:
                pass
            elif res.worker_outcome == WorkerOutcome.SKIPPED:
                mutant.outcome = (
                    res.output
                    if res.output
                    in (NOT_SAMPLED, KILLED_BY_THEOREMS, EQUIVALENT_NOT_RUN)
                    else "filtered"
                )
            elif (
                res.worker_outcome == WorkerOutcome.NORMAL
                and res.test_outcome != TestOutcome.INCOMPETENT
            ):
                mutant.outcome = (
                    "killed" if res.test_outcome == TestOutcome.KILLED else "survived"
                )
                mutant.original, mutant.mutated = changed_lines(res.diff or "")
                mutant.output = verdict(res.output or "")
            elif res.worker_outcome == WorkerOutcome.NO_TEST:
                mutant.outcome = "filtered"
            else:
                mutant.outcome = "error"
                mutant.output = (res.output or "")[-500:]
            mutants.append(mutant)
    return sorted(mutants, key=lambda m: (m.line, m.operator, m.occurrence))


def changed_lines(diff: str) -> tuple[str, str]:
    """The code lines a unified diff removes and adds, stripped (blank and comment lines aside)."""
    lines = diff.splitlines()

    def code(prefix: str, header: str) -> str:
        changed = (
            s[1:].strip()
            for s in lines
            if s.startswith(prefix) and not s.startswith(header)
        )
        return "\n".join(c for c in changed if c and not c.startswith("#"))

    return code("-", "---"), code("+", "+++")


def verdict(output: str) -> str:
    """The line of a test command's output that says what killed the mutant."""
    if output == "timeout":
        return "cosmic-ray's timeout"
    for line in output.splitlines():
        if line.startswith(("KILLED by", "FAILED ", "ERROR ", "SURVIVED: ")):
            return line[:300]
    return ""


# ------------------------------------------------------------------------------ equivalents
def load_equivalents(folder: Path = HERE / "equivalent") -> list[dict[str, str]]:
    """The entries of ``tools/mutate/equivalent/*.toml`` (one file per module)."""
    entries = []
    for path in sorted(folder.glob("*.toml")):
        for entry in tomllib.loads(path.read_text(encoding="utf-8")).get(
            "equivalent", []
        ):
            missing = {"module", "original", "mutated", "reason"} - set(entry)
            if missing:
                raise SystemExit(f"{path}: an entry lacks {sorted(missing)}: {entry}")
            entries.append(entry)
    return entries


def mark_equivalents(
    results: list[SessionResult], entries: list[dict[str, str]]
) -> list[Mutant]:
    """Survivors listed as equivalent become "equivalent"; listed mutants that were killed are returned."""
    # an entry with a "scope" (the top-level function or class) matches only there: the
    # same line can be equivalent in one definition and not in another
    index = {
        (e["module"], e.get("scope"), e["original"].strip(), e["mutated"].strip()): e[
            "reason"
        ]
        for e in entries
    }
    wrongly_listed = []
    for result in results:
        for m in result.mutants:
            reason = index.get((m.module, m.scope, m.original, m.mutated))
            if reason is None:
                reason = index.get((m.module, None, m.original, m.mutated))
            if reason is None:
                continue
            m.reason = reason
            if m.outcome == "survived":
                m.outcome = "equivalent"
            elif m.outcome == "killed":
                wrongly_listed.append(m)
    return wrongly_listed


# ------------------------------------------------------------------------------ report
def report(
    results: list[SessionResult], wrongly_listed: list[Mutant], args: argparse.Namespace
) -> str:
    lines = ["# Mutation testing of reference/", ""]
    lines.append(
        f"Options: examples per theorem {args.examples}, time limit {args.time_limit:g} s per theorem, "
        f"sample {'all' if args.sample is None else f'{args.sample:g}'} (seed {args.seed})."
    )
    for suite in args.suites:
        rows = [r for r in results if r.suite == suite]
        if not rows:
            continue
        title = (
            "the theorems (rlref check)"
            if suite == "theorems"
            else "the tests (pytest)"
        )
        lines += ["", f"## Against {title}", ""]
        columns = (
            "module mutants filtered not-sampled run killed survived equivalent kill-rate "
            "s/mutant"
        ).split()
        lines += [
            "| " + " | ".join(c.replace("-", " ") for c in columns) + " |",
            "|" + " --- |" * len(columns),
        ]
        for r in rows:
            rate = f"{100 * r.kill_rate:.0f}%" if r.kill_rate is not None else "-"
            per = f"{r.seconds / r.ran:.1f}" if r.ran else "-"
            listed = r.count("equivalent", EQUIVALENT_NOT_RUN)
            lines.append(
                f"| {r.module} | {len(r.mutants)} | {r.count('filtered')} | {r.count(NOT_SAMPLED)} | {r.ran} "
                f"| {r.count('killed')} | {r.count('survived')} | {listed} | {rate} | {per} |"
            )
        killed = sum(r.count("killed") for r in rows)
        judged = killed + sum(r.count("survived") for r in rows)
        total = f"{100 * killed / judged:.1f}%" if judged else "-"
        lines += [
            "",
            f"Kill rate of the non-equivalent mutants run: {killed}/{judged} = {total}.",
        ]
        if suite == "tests" and args.after_theorems:
            lines += ["", *check_plus_tests(results)]
            unchecked = sum(r.count(EQUIVALENT_NOT_RUN) for r in rows)
            if unchecked:
                lines += [
                    "",
                    f"{unchecked} mutants the listing of equivalents names were not run by the "
                    "tests (`--skip-equivalents`): the tests did not check that listing.",
                ]
        if suite == "theorems":
            # the algorithm: outside input checks, in code the theorems call
            core = [
                m
                for r in rows
                for m in r.mutants
                if m.outcome in ("killed", "survived")
                and not m.in_check
                and m.scope not in r.unreached
            ]
            core_killed = sum(m.outcome == "killed" for m in core)
            core_rate = f"{100 * core_killed / len(core):.1f}%" if core else "-"
            lines.append(
                f"Outside the input checks and the code no theorem calls: {core_killed}/{len(core)}"
                f" = {core_rate}."
            )
        for r in rows:
            if r.note:
                lines += ["", f"{r.module}: {r.note}"]
            errors = [m for m in r.mutants if m.outcome == "error"]
            survivors = [m for m in r.mutants if m.outcome == "survived"]
            outside = [m for m in survivors if m.scope in r.unreached]
            in_checks = [m for m in survivors if m.in_check and m not in outside]
            if survivors:
                lines += ["", f"### Survivors in {r.module} ({suite})", ""]
                lines += [
                    describe(m)
                    for m in survivors
                    if m not in outside and m not in in_checks
                ]
            if in_checks and suite == "theorems":
                lines += [
                    "",
                    f"{len(in_checks)} more survive in the input checks of {r.module} "
                    "(`if ...: raise`, validators), which the tests judge, not the theorems:",
                    "",
                ]
                lines += [describe(m) for m in in_checks]
            elif in_checks:
                lines += [describe(m) for m in in_checks]
            if outside:
                killed_run = sum(
                    m.outcome == "killed" and m.scope not in r.unreached
                    for m in r.mutants
                )
                judged_run = killed_run + len(survivors) - len(outside)
                lines += [
                    "",
                    f"{len(outside)} more survive in code of {r.module} that its theorems never call "
                    f"({', '.join(sorted({m.scope for m in outside}))}); in the code they call the kill "
                    f"rate is {killed_run}/{judged_run}"
                    + (
                        f" = {100 * killed_run / judged_run:.0f}%:"
                        if judged_run
                        else ":"
                    ),
                    "",
                ]
                lines += [describe(m) for m in outside]
            if errors:
                lines += [
                    "",
                    f"### Errors in {r.module} ({suite}): cosmic-ray could not run these",
                    "",
                ]
                lines += [describe(m) + f"\n      {m.output}" for m in errors]
    equivalent = {
        (m.module, m.line, m.original, m.mutated): m
        for r in results
        for m in r.mutants
        if m.reason
    }
    if equivalent:
        lines += ["", "## Equivalent mutants (tools/mutate/equivalent/)", ""]
        lines += [
            describe(m) + f"\n      because {m.reason}" for m in equivalent.values()
        ]
    if wrongly_listed:
        lines += [
            "",
            "## Listed as equivalent, but killed: fix tools/mutate/equivalent/",
            "",
        ]
        lines += [describe(m) + f"\n      killed: {m.output}" for m in wrongly_listed]
    return "\n".join(lines) + "\n"


def check_plus_tests(results: list[SessionResult]) -> list[str]:
    """With ``--after-theorems``: how many non-equivalent mutants the theorems and the tests
    kill together, the tests having run only what the theorems left alive."""
    theorems = {r.module: r for r in results if r.suite == "theorems" and not r.note}
    by_theorems = by_tests = alive = 0
    for r in results:
        if r.suite != "tests" or r.note or r.module not in theorems:
            continue  # not a tests session, or one that did not run
        # a mutant the tests killed before a resumed run's new theorems killed it too is
        # the theorems' (counted once)
        killed = {
            (m.operator_name, m.occurrence)
            for m in theorems[r.module].mutants
            if m.outcome == "killed"
        }
        by_theorems += len(killed)
        by_tests += sum(
            m.outcome == "killed" and (m.operator_name, m.occurrence) not in killed
            for m in r.mutants
        )
        alive += sum(
            m.outcome == "survived" and (m.operator_name, m.occurrence) not in killed
            for m in r.mutants
        )
    judged = by_theorems + by_tests + alive
    rate = f" = {100 * (by_theorems + by_tests) / judged:.1f}%" if judged else ""
    return [
        f"The tests ran only the mutants the theorems left alive (`--after-theorems`). Of the "
        f"{judged} non-equivalent mutants of the modules both judge, the theorems killed "
        f"{by_theorems}, the tests {by_tests} more, and {alive} survive both: the check plus "
        f"the tests kill {by_theorems + by_tests}/{judged}{rate}.",
    ]


def describe(m: Mutant) -> str:
    name = m.scope + (f".{m.function}" if m.function and m.function != m.scope else "")
    where = f"{m.module}:{m.line}" + (f" in {name}" if name else "")
    mutated = m.mutated or "(removed)"
    return f"- {where} ({m.operator} #{m.occurrence})\n      - {m.original}\n      + {mutated}"


def run_module(
    module: str, tree: Path, server: Path | None, args: argparse.Namespace
) -> list[SessionResult]:
    """The sessions of one module, a suite after the other, in ``tree``."""
    env = environment(tree)
    results = []
    survivors: set[tuple[str, int]] | None = None
    listed: set[tuple[str, int]] = set()
    for suite in args.suites:
        only = survivors if suite == "tests" and args.after_theorems else None
        result = run_session(suite, module, tree, env, args, only, server, listed)
        results.append(result)
        if suite == "theorems" and not result.note:
            survivors = {
                (m.operator_name, m.occurrence)
                for m in result.mutants
                if m.outcome in ("survived", "error")
            }
            if args.skip_equivalents:  # the listed ones are not the tests' to kill
                # (main marks every session again: marking twice changes nothing)
                mark_equivalents([result], load_equivalents())
                listed = {
                    (m.operator_name, m.occurrence)
                    for m in result.mutants
                    if m.outcome == "equivalent"
                }
                survivors -= listed
    return results


@contextlib.contextmanager
def fork_server(tree: Path, env: dict[str, str], preload: Path) -> Iterator[Path]:
    """A fork server (:mod:`tools.mutate.forkserver`) for ``tree``; yields its socket."""
    folder = Path(
        tempfile.mkdtemp(prefix="rlref-mutate-")
    )  # a short path: sockets need one
    socket_path = folder / "server.sock"
    log = (tree.parent / f"forkserver-{tree.name}.log").open("w")
    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "tools.mutate.forkserver",
            "--serve",
            f"--socket={socket_path}",
            f"--preload={preload}",
        ],
        cwd=tree,
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
    )
    try:
        deadline = time.monotonic() + 120
        while not socket_path.exists():
            if process.poll() is not None or time.monotonic() > deadline:
                raise SystemExit(
                    f"the fork server of {tree} did not start; see {log.name}"
                )
            time.sleep(0.1)
        yield socket_path
    finally:
        process.terminate()
        process.wait(timeout=30)
        log.close()
        shutil.rmtree(folder, ignore_errors=True)


# ------------------------------------------------------------------------------ main
def parse_out(argv: list[str] | None) -> Path:
    """Only ``--out``, which is needed before anything is imported."""
    parser = argparse.ArgumentParser(add_help=False)
    parser.add_argument("--out", type=Path, default=ROOT / "build" / "mutate")
    known, _ = parser.parse_known_args(argv)
    return Path(known.out).resolve()


def parse(argv: list[str] | None) -> argparse.Namespace:
    """The options, each defaulting to its ``MUTATE_*`` variable (argparse converts string defaults)."""
    env = os.environ.get
    parser = argparse.ArgumentParser(
        prog="python -m tools.mutate", description=__doc__.splitlines()[0]
    )
    parser.add_argument(
        "--modules", nargs="+", default=(env("MUTATE_MODULES") or "").split() or None
    )
    parser.add_argument(
        "--suites",
        nargs="+",
        choices=SUITES,
        default=(env("MUTATE_SUITES") or "").split(),
    )
    parser.add_argument("--sample", type=float, default=env("MUTATE_SAMPLE") or None)
    parser.add_argument("--seed", type=int, default=env("MUTATE_SEED") or "0")
    parser.add_argument("--examples", type=int, default=env("MUTATE_EXAMPLES") or "20")
    parser.add_argument(
        "--time-limit", type=float, default=env("MUTATE_TIME_LIMIT") or "10"
    )
    parser.add_argument("--out", type=Path, default=ROOT / "build" / "mutate")
    parser.add_argument("--resume", action="store_true")
    parser.add_argument("--recheck-survivors", action="store_true")
    parser.add_argument("--report-only", action="store_true")
    parser.add_argument("--jobs", type=int, default=env("MUTATE_JOBS") or "1")
    parser.add_argument(
        "--no-forkserver", dest="forkserver", action="store_false", default=True
    )
    parser.add_argument(
        "--no-selection", dest="select", action="store_false", default=True
    )
    parser.add_argument(
        "--after-theorems",
        action="store_true",
        default=bool(env("MUTATE_AFTER_THEOREMS")),
    )
    parser.add_argument(
        "--skip-equivalents",
        action="store_true",
        default=bool(env("MUTATE_SKIP_EQUIVALENTS")),
    )
    args = parser.parse_args(argv)
    known = reference_modules()
    args.modules = args.modules or known
    args.suites = args.suites or list(SUITES)
    if not set(args.suites) <= set(SUITES):
        parser.error(f"suites are {' and '.join(SUITES)}, not {args.suites}")
    unknown = [m for m in args.modules if m not in known]
    if unknown:
        parser.error(f"not modules of reference/: {unknown}; they are {known}")
    if args.recheck_survivors and not args.resume:
        parser.error("--recheck-survivors goes with --resume")
    if args.jobs < 1:
        parser.error("--jobs must be at least 1")
    if args.sample is not None and not args.sample > 0:
        parser.error("--sample must be positive")
    args.out = args.out.resolve()
    return args


def main(argv: list[str] | None = None) -> int:
    out = parse_out(argv)
    tree = copy_project(out)
    # From here on this process, like the test commands, imports the copy: the mapping of
    # modules to theorems and tests is the copy's, whatever others edit meanwhile.
    sys.path.insert(0, str(tree))
    args = parse(argv)
    entries = load_equivalents()
    start = time.perf_counter()
    # One copy of the project per job: cosmic-ray mutates files in place, so two sessions
    # in one copy would see each other's mutants.
    jobs = 1 if args.report_only else args.jobs
    trees = [tree] + [copy_project(out, f"tree{k}") for k in range(1, jobs)]
    with contextlib.ExitStack() as stack:
        servers: list[Path | None] = [None] * len(trees)
        if args.forkserver and not args.report_only:
            preload = out / "preload.txt"
            preload.write_text(
                "\n".join(third_party_modules(tree, environment(tree))) + "\n"
            )
            servers = [
                stack.enter_context(fork_server(t, environment(t), preload))
                for t in trees
            ]
        free: queue.Queue[int] = queue.Queue()
        for k in range(len(trees)):
            free.put(k)

        def one_module(module: str) -> list[SessionResult]:
            k = free.get()
            try:
                return run_module(module, trees[k], servers[k], args)
            finally:
                free.put(k)

        with ThreadPoolExecutor(max_workers=len(trees)) as pool:
            results = [r for rs in pool.map(one_module, args.modules) for r in rs]
    wrongly_listed = mark_equivalents(results, entries)
    text = report(results, wrongly_listed, args)
    (args.out / "report.md").write_text(text, encoding="utf-8")
    data = [asdict(r) | {"kill_rate": r.kill_rate, "ran": r.ran} for r in results]
    (args.out / "report.json").write_text(
        json.dumps(data, indent=2) + "\n", encoding="utf-8"
    )
    print(text)
    print(
        f"({time.perf_counter() - start:.0f} s; the report is in {args.out / 'report.md'} and report.json)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
