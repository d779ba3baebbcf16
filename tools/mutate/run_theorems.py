"""The test command of the theorem suite: run the theorems that judge one module, fail fast.

``python -m tools.mutate.run_theorems reference/bellman.py [--examples N] [--time-limit S]``
runs, on the reference as it is on disk (mutated or not), each theorem whose ``uses`` name
a function of that module (:func:`tools.mutate.targets.theorems_for`), with a fixed seed,
few examples, no shrinking (a mutant only has to be caught, not explained) and a time
limit per theorem, so that a mutant that hangs fails in bounded time. It stops at the first
theorem that fails and exits 1, printing which one and why (cosmic-ray keeps the output);
it exits 0 when every theorem holds, that is when the mutant survives.

With ``--reached FILE`` (the driver's unmutated baseline run) it also writes, as JSON, the
first lines of the module's functions that the theorems called: a surviving mutant in a
function no theorem ever runs is a gap of another kind than one the theorems run past. With
``--calls FILE`` it writes the same per theorem.

With ``--calls FILE --pristine FILE`` (each mutant's run) it reads them back, finds the lines
the mutant changed by comparing the module with its unmutated copy, and runs only the
theorems that called the function those lines are in (:func:`theorems_to_run`): a theorem
that never calls a function runs the same with or without the function's mutant, so running
it only costs time. A change outside every function (a constant, a class body, a default
evaluated at import) runs every theorem.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import traceback
from pathlib import Path
from types import FrameType
from typing import Any


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="run_theorems", description=__doc__.splitlines()[0]
    )
    parser.add_argument("module", help="the mutated module, e.g. reference/bellman.py")
    parser.add_argument(
        "--examples", type=int, default=20, help="examples per theorem (default 20)"
    )
    parser.add_argument(
        "--time-limit",
        type=float,
        default=10.0,
        help="seconds per theorem (default 10)",
    )
    parser.add_argument(
        "--seed", type=int, default=0, help="Hypothesis seed (default 0)"
    )
    parser.add_argument(
        "--reached",
        metavar="FILE",
        help="write the first lines of the functions called",
    )
    parser.add_argument(
        "--calls",
        metavar="FILE",
        help="with --reached: write them per theorem; else read them (with --pristine)",
    )
    parser.add_argument(
        "--pristine",
        metavar="FILE",
        help="the unmutated module, to find what the mutant changed",
    )
    args = parser.parse_args(argv)
    try:
        return _run(args)
    # a mutant that breaks an import, or the runner: killed all the same
    except Exception:
        print(f"KILLED by an error: {traceback.format_exc().strip().splitlines()[-1]}")
        return 1


def _run(args: argparse.Namespace) -> int:
    recording = bool(args.reached)
    at_import: set[int] = set()
    if (
        recording
    ):  # functions the import itself calls: a mutant there can change any theorem
        sys.setprofile(_recorder(Path(args.module).resolve(), at_import))
    import theory.runner
    from theory import run_theorem

    sys.setprofile(None)

    # run_theorem first imports every module of the project, so that a seeded run draws the
    # same examples whatever was imported before (Hypothesis mixes in constants from the
    # source of the imported modules). Here every mutant imports the same modules anyway;
    # skipping that saves a second per mutant.
    theory.runner._PROJECT_LOADED = True

    from .targets import theorems_for

    ids = theorems_for(args.module)
    if not ids:
        print(f"no theorem judges {args.module}")
        return 0
    if args.calls and not recording:
        if not args.pristine:
            raise SystemExit("--calls without --reached needs --pristine")
        recorded = json.loads(Path(args.calls).read_text())
        calls = {k: set(v) for k, v in recorded.items() if k != SECONDS}
        before = Path(args.pristine).read_text(encoding="utf-8")
        after = Path(args.module).read_text(encoding="utf-8")
        chosen = theorems_to_run(ids, calls, before, after)
        if not chosen:
            print(
                f"SURVIVED: none of the {len(ids)} theorems of {args.module} calls the mutated function"
            )
            return 0
        # the cheapest first: a mutant is killed by the first theorem that fails
        seconds = recorded.get(SECONDS, {})
        ids = tuple(sorted(chosen, key=lambda t: seconds.get(t, 0.0)))
    reached: set[int] = set()
    by_theorem: dict[str, Any] = {IMPORT: sorted(at_import), SECONDS: {}}
    start = time.perf_counter()
    for theorem_id in ids:
        if recording:
            # A function cached by an earlier theorem is one this theorem also depends on,
            # without calling it: empty the project's caches, so that each theorem calls
            # what it needs.
            _clear_project_caches()
            called: set[int] = set()
            sys.setprofile(_recorder(Path(args.module).resolve(), called))
            began = time.perf_counter()
        result = run_theorem(
            theorem_id,
            max_examples=args.examples,
            seed_value=args.seed,
            shrink=False,
            time_limit=args.time_limit,
        )
        if not result.passed:
            sys.setprofile(None)
            kind = "timed out" if result.timed_out else "failed"
            print(
                f"KILLED by {theorem_id} ({kind} after {result.examples} examples): {result.error}"
            )
            return 1
        if recording:
            sys.setprofile(None)
            reached |= called
            by_theorem[theorem_id] = sorted(called)
            by_theorem[SECONDS][theorem_id] = time.perf_counter() - began
    sys.setprofile(None)
    if args.reached:
        Path(args.reached).write_text(json.dumps(sorted(reached)) + "\n")
    if args.reached and args.calls:
        Path(args.calls).write_text(json.dumps(by_theorem, indent=1) + "\n")
    print(
        f"SURVIVED {len(ids)} theorems ({', '.join(ids)}) in {time.perf_counter() - start:.1f} s"
    )
    return 0


#: The key, in the ``--calls`` file, of the functions that importing the project calls.
IMPORT = "<import>"
#: The key, in the ``--calls`` file, of the seconds each theorem took (mutants run the cheapest first).
SECONDS = "<seconds>"


def _clear_project_caches() -> None:
    """``cache_clear()`` every ``functools`` cache of a function of the project."""
    import functools
    import gc

    for obj in gc.get_objects():
        if isinstance(obj, functools._lru_cache_wrapper) and str(
            getattr(obj, "__module__", "")
        ).startswith(("reference", "theory", "tests")):
            obj.cache_clear()


def changed_lines(before: str, after: str) -> set[int]:
    """The lines of ``before`` (from 1) that ``after`` replaces or deletes, or inserts text at."""
    import difflib

    changed: set[int] = set()
    matcher = difflib.SequenceMatcher(
        a=before.splitlines(), b=after.splitlines(), autojunk=False
    )
    for tag, i1, i2, _j1, _j2 in matcher.get_opcodes():
        if tag != "equal":
            changed.update(range(i1 + 1, max(i2, i1 + 1) + 1))
    return changed


def function_spans(source: str) -> list[tuple[int, int]]:
    """(first line, last line) of every function of ``source``, nested ones and lambdas too.

    The first line is that of the first decorator: it is the ``co_firstlineno`` of the
    function's code object, which the profile records."""
    import ast

    spans = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            decorators = getattr(node, "decorator_list", [])
            first = min([node.lineno, *(d.lineno for d in decorators)])
            spans.append((first, node.end_lineno or node.lineno))
    return spans


def innermost_spans(
    spans: list[tuple[int, int]], lines: set[int]
) -> list[tuple[int, int]] | None:
    """For each of ``lines``, the shortest of ``spans`` (first line, last line) that contains
    it; None when some line is in none of them."""
    needed = []
    for line in lines:
        around = [s for s in spans if s[0] <= line <= s[1]]
        if not around:
            return None
        needed.append(min(around, key=lambda s: s[1] - s[0]))
    return needed


def theorems_to_run(
    ids: tuple[str, ...], calls: dict[str, set[int]], before: str, after: str
) -> tuple[str, ...]:
    """The theorems of ``ids`` that can see the mutant ``after`` of ``before``.

    For each changed line, the innermost function around it; a theorem can see the change
    if, unmutated, it called that function or a function defined inside it (their code
    objects' first lines are in its span). A change outside every function: all of them."""
    needed = innermost_spans(function_spans(before), changed_lines(before, after))
    if needed is None:
        return ids
    if any(a <= first <= b for a, b in needed for first in calls.get(IMPORT, ())):
        return ids
    return tuple(
        t
        for t in ids
        if any(a <= first <= b for a, b in needed for first in calls.get(t, ()))
    )


def _recorder(path: Path, reached: set[int]) -> Any:
    """A profile function adding to ``reached`` the first line of each function of ``path`` called."""
    filename = str(path)

    def profile(frame: FrameType, event: str, arg: Any) -> None:
        del arg
        if event == "call" and frame.f_code.co_filename == filename:
            reached.add(frame.f_code.co_firstlineno)

    return profile


if __name__ == "__main__":
    sys.exit(main())
