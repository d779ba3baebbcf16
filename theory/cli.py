"""The ``rlref`` command line.

``rlref check [--profile ci|thorough] [--only ID ...] [--json FILE] [--impl FILE.py]
[--time-limit S] [--shrink-limit S]`` runs the registered theorems against the reference (or
against the module in FILE.py), each within a time limit, prints a table and exits 1 if any
theorem fails. ``rlref list`` lists the registry.

``rlref starter [NAMES ...] -o FILE`` writes a student template (.py or .ipynb) of the
graded functions. ``rlref grade SUBMISSION [--only NAMES] [--json results.json] [--seed N]
[--examples N] [--time-limit S] [--load-limit S] [--deadline S] [--memory-limit MB]``
grades a submission (.py or .ipynb) with its code sandboxed in a worker process, writes
results.json after every process of the submission is gone, prints the report, and exits
0 whenever grading ran (whatever the score; an internal error of the grader still writes
a results.json that says grading failed), 2 when it could not start (unreadable file, bad
arguments).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
import textwrap
from pathlib import Path
from types import ModuleType
from typing import Any

from . import all_theorems, get, ids, run_theorem
from .grader.sandbox import DEADLINE, LOAD_LIMIT
from .runner import DEFAULT_SHRINK_LIMIT, PROFILES, CheckResult


def _load_module(path: str) -> ModuleType:
    file = Path(path)
    if not file.is_file():
        raise SystemExit(f"rlref: --impl {path}: no such file")
    spec = importlib.util.spec_from_file_location(f"rlref_impl_{file.stem}", file)
    if spec is None or spec.loader is None:
        raise SystemExit(f"rlref: --impl {path}: not a Python file")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


class _Overlay:
    """The functions a module defines, with the reference's for the ones it does not."""

    def __init__(self, module: ModuleType) -> None:
        self._module = module

    def __getattr__(self, name: str) -> Any:
        import reference

        if hasattr(self._module, name):
            return getattr(self._module, name)
        return getattr(reference, name)


def _table(results: list[CheckResult]) -> str:
    width = max(len(r.id) for r in results)
    lines = [
        f"{'theorem':<{width}}  {'result':<6}  {'examples':>8}  {'seconds':>7}  statement"
    ]
    for r in results:
        title = textwrap.shorten(r.title, 70, placeholder="...")
        lines.append(
            f"{r.id:<{width}}  {r.status:<6}  {r.examples:>8}  {r.seconds:>7.2f}  {title}"
        )
    failed = [r for r in results if not r.passed]
    lines.append("")
    lines.append(f"{len(results) - len(failed)} passed, {len(failed)} failed")
    for r in failed:
        lines.append("")
        lines.append(f"FAILED {r.id}: {r.error}")
        if r.counterexample:
            lines.append("smallest counterexample (paste into Python):")
            lines.append(textwrap.indent(r.counterexample, "    "))
    return "\n".join(lines)


def _check(args: argparse.Namespace) -> int:
    for option, value in (
        ("--time-limit", args.time_limit),
        ("--shrink-limit", args.shrink_limit),
    ):
        if value is not None and not value > 0:
            print(
                f"rlref: {option} must be positive (inf for no limit)", file=sys.stderr
            )
            return 2
    for theorem_id in args.only or []:
        try:
            get(theorem_id)
        except ValueError as exc:
            print(f"rlref: {exc}", file=sys.stderr)
            return 2
    impl = _Overlay(_load_module(args.impl)) if args.impl else None
    chosen = args.only or ids()
    results = []
    for theorem_id in chosen:
        result = run_theorem(
            theorem_id,
            impl,
            max_examples=args.examples,
            profile=args.profile,
            seed_value=args.seed,
            time_limit=args.time_limit,
            shrink_limit=args.shrink_limit,
        )
        results.append(result)
        if args.verbose:
            print(result, file=sys.stderr)
    print(_table(results))
    if args.json:
        Path(args.json).write_text(
            json.dumps([r.as_dict() for r in results], indent=2) + "\n"
        )
    return 0 if all(r.passed for r in results) else 1


def _list(args: argparse.Namespace) -> int:
    del args
    for thm in all_theorems():
        print(
            f"{thm.id}\n    {thm.title}\n    judges: {', '.join(thm.uses)}\n    source: {thm.source}"
        )
    return 0


def _starter(args: argparse.Namespace) -> int:
    from .grader.starter import starter_notebook, starter_source

    out = Path(args.output)
    if out.suffix not in (".py", ".ipynb"):
        print(
            f"rlref: starter -o {args.output}: the file must end in .py or .ipynb",
            file=sys.stderr,
        )
        return 2
    try:
        text = (
            starter_notebook(args.names)
            if out.suffix == ".ipynb"
            else starter_source(args.names)
        )
    except ValueError as exc:
        print(f"rlref: {exc}", file=sys.stderr)
        return 2
    try:
        out.write_text(text, encoding="utf-8")
    except OSError as exc:
        print(f"rlref: cannot write {args.output}: {exc}", file=sys.stderr)
        return 2
    return 0


def _write_results(path: str | None, results: dict[str, Any]) -> bool:
    if not path:
        return True
    try:
        Path(path).write_text(json.dumps(results, indent=2) + "\n")
    except OSError as exc:
        print(f"rlref: cannot write {path}: {exc}", file=sys.stderr)
        return False
    return True


def _grade(args: argparse.Namespace) -> int:
    from .grader.grading import (
        GRADED,
        failed_report,
        grade,
        read_submission,
        render_gradescope,
        render_text,
    )

    problems = []
    if args.time_limit <= 0:
        problems.append("--time-limit must be positive")
    if args.load_limit <= 0:
        problems.append("--load-limit must be positive")
    if args.deadline <= 0:
        problems.append("--deadline must be positive")
    if args.memory_limit < 64:
        problems.append("--memory-limit must be at least 64 (MB)")
    unknown = [n for n in args.only or [] if n not in GRADED]
    if unknown:
        problems.append(
            f"not graded: {', '.join(unknown)}; graded functions: {', '.join(GRADED)}"
        )
    try:
        submission = read_submission(args.submission)
    except ValueError as exc:
        problems.append(str(exc))
    if problems:
        for problem in problems:
            print(f"rlref: {problem}", file=sys.stderr)
        return 2
    try:
        report = grade(
            submission,
            only=args.only,
            seed=args.seed,
            examples=args.examples if args.examples is not None else 30,
            time_limit=args.time_limit,
            memory_mb=args.memory_limit,
            deadline=args.deadline,
            load_limit=args.load_limit,
            shrink=not args.no_shrink,
            contracts=args.contracts,
        )
    except Exception as exc:  # noqa: BLE001 - a grader bug still ends in a results file
        reason = f"internal error in the grader: {type(exc).__name__}: {exc}"
        report = failed_report(Path(args.submission).name, reason)
    # Written only now, after every process of the submission is gone, by the grader alone.
    if not _write_results(args.json, render_gradescope(report)):
        return 2
    sys.stdout.write(render_text(report))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rlref",
        description="rlref: a verified textbook reference for reinforcement learning.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    check = sub.add_parser("check", help="run the theorem checks and print a table")
    check.add_argument(
        "--profile",
        choices=sorted(PROFILES),
        default="ci",
        help=f"how many examples per theorem (ci: {PROFILES['ci']}, thorough: {PROFILES['thorough']})",
    )
    check.add_argument(
        "--only", nargs="+", metavar="ID", help="run only these theorem ids"
    )
    check.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    check.add_argument(
        "--examples",
        type=int,
        default=None,
        metavar="N",
        help="examples per theorem (overrides --profile)",
    )
    check.add_argument(
        "--seed", type=int, default=0, help="Hypothesis seed (default 0)"
    )
    check.add_argument(
        "--impl",
        metavar="FILE.py",
        help="check the functions this file defines instead of the reference's",
    )
    check.add_argument(
        "--time-limit",
        type=float,
        default=None,
        metavar="S",
        help="wall-clock seconds each theorem may run, shrinking included; a theorem that reaches it "
        "fails, showing the example that was running or the smallest failing one found by then "
        "(default: 1 s per example, at least 60 s: 60 s for ci, 1000 s for thorough; inf: no limit)",
    )
    check.add_argument(
        "--shrink-limit",
        type=float,
        default=None,
        metavar="S",
        help="seconds a failing theorem may spend shrinking its counterexample, within the time "
        f"limit (default {DEFAULT_SHRINK_LIMIT:g})",
    )
    check.add_argument(
        "-v", "--verbose", action="store_true", help="report each theorem as it ends"
    )
    check.set_defaults(func=_check)
    lst = sub.add_parser("list", help="list the registered theorems")
    lst.set_defaults(func=_list)

    starter = sub.add_parser(
        "starter", help="write a student template of the graded functions"
    )
    starter.add_argument(
        "names",
        nargs="*",
        metavar="NAME",
        help="graded functions to include (default: all)",
    )
    starter.add_argument(
        "-o", "--output", required=True, metavar="FILE", help="FILE.py or FILE.ipynb"
    )
    starter.set_defaults(func=_starter)

    grade = sub.add_parser("grade", help="grade a student submission, sandboxed")
    grade.add_argument(
        "submission", metavar="SUBMISSION", help="a .py file or a notebook (.ipynb)"
    )
    grade.add_argument(
        "--only", nargs="+", metavar="NAME", help="grade only these functions"
    )
    grade.add_argument(
        "--json", metavar="FILE", help="also write Gradescope's results.json here"
    )
    grade.add_argument(
        "--seed", type=int, default=0, help="Hypothesis seed (default 0)"
    )
    grade.add_argument(
        "--examples",
        type=int,
        default=None,
        metavar="N",
        help="examples per check (default 30)",
    )
    grade.add_argument(
        "--no-shrink",
        action="store_true",
        help="report each failed check's first failing example, unshrunk (faster; the counterexamples "
        "are larger)",
    )
    grade.add_argument(
        "--contracts",
        action="store_true",
        help="also grade the input contracts (invalid input refused with a ValueError naming "
        "the argument and its first bad entry)",
    )
    grade.add_argument(
        "--time-limit",
        type=float,
        default=2.0,
        metavar="S",
        help="wall-clock seconds per call (default 2)",
    )
    grade.add_argument(
        "--load-limit",
        type=float,
        default=LOAD_LIMIT,
        metavar="S",
        help=f"wall-clock seconds to load the submission, each time a worker starts (default {LOAD_LIMIT:g})",
    )
    grade.add_argument(
        "--deadline",
        type=float,
        default=DEADLINE,
        metavar="S",
        help=f"wall-clock seconds for all of grading; checks not reached then fail (default {DEADLINE:g})",
    )
    grade.add_argument(
        "--memory-limit",
        type=int,
        default=1024,
        metavar="MB",
        help="memory for the submission (default 1024)",
    )
    grade.set_defaults(func=_grade)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if getattr(args, "examples", None) is not None and args.examples < 1:
        print("rlref: --examples must be at least 1", file=sys.stderr)
        return 2
    return int(args.func(args))


if __name__ == "__main__":
    raise SystemExit(main())
