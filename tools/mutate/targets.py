"""What judges a module of ``reference/``: its theorems and its test files.

Mutation testing plants one small change in one module and runs what should catch it. Running
everything for every mutant would take days on two cores, so each mutant of a module runs
only what names that module's functions:

- **theorems**: the registered theorems whose ``uses`` name a function or class the module
  defines (``getattr(reference, name).__module__``). A theorem that only calls the module
  through another one (value iteration calls the Bellman backup) is not run: the question
  is whether the theorems that claim to judge a function do.
- **tests**: the test files whose source names one of the module's public functions or
  classes (or imports the module by name), plus, from ``tests/test_theorems.py``, the
  Hypothesis run of each of the module's theorems. Test files that do not judge the
  reference (:data:`NOT_JUDGING`) are left out. A private module that no test names (there
  is none today) gets every judging test file.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re
from functools import cache
from pathlib import Path
from types import ModuleType

#: The project this file belongs to. The mapping itself follows whichever ``reference``
#: package is imported (:func:`root`): the mutation driver imports the copy it mutates.
ROOT = Path(__file__).resolve().parents[2]

#: Test files that are no judges of the reference, with the reason they are left out.
NOT_JUDGING = {
    "test_book.py": "builds the whole book (a minute); the book runs the same theorems",
    "test_lint.py": "ruff and mypy: a style and type check, not a behaviour check",
    "test_grading.py": "judges the grader, which uses the reference as its oracle",
    "test_grading_sandbox.py": "judges the grader's sandbox",
    "test_grading_isolation.py": "judges the grader's isolation",
    "test_cli.py": "judges the command line",
    "test_time_limit.py": "judges the runner's time limit",
    "test_mutation_targets.py": "judges this module",
}


def module_name(path: str | Path) -> str:
    """``reference/envs/tabular.py`` -> ``reference.envs.tabular``."""
    parts = Path(path).with_suffix("").parts
    if parts and parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def root() -> Path:
    """The folder that holds the imported ``reference`` package (and its ``tests/``)."""
    import reference

    assert reference.__file__ is not None
    return Path(reference.__file__).resolve().parents[1]


def module_path(name: str) -> str:
    """``reference.envs.tabular`` -> ``reference/envs/tabular.py``, relative to :func:`root`."""
    module = importlib.import_module(name)
    assert module.__file__ is not None
    return Path(module.__file__).resolve().relative_to(root()).as_posix()


def reference_modules() -> list[str]:
    """Every module of the ``reference`` package, as paths (the package ``__init__`` files aside)."""
    import reference

    names = [
        info.name
        for info in pkgutil.walk_packages(reference.__path__, "reference.")
        if not info.ispkg
    ]
    return sorted(module_path(name) for name in names)


def defined_names(path: str | Path) -> list[str]:
    """The public functions and classes the module at ``path`` defines (not those it imports)."""
    name = module_name(path)
    module: ModuleType = importlib.import_module(name)
    return sorted(
        attr
        for attr, obj in vars(module).items()
        if not attr.startswith("_")
        and (inspect.isfunction(obj) or inspect.isclass(obj))
        and obj.__module__ == name
    )


def module_of(function: str) -> str:
    """The path of the module that defines ``reference.<function>``."""
    import reference

    return module_path(getattr(reference, function).__module__)


@cache
def _judged_modules() -> dict[str, tuple[str, ...]]:
    import theory

    judged: dict[str, list[str]] = {}
    for thm in theory.all_theorems():
        for module in dict.fromkeys(module_of(name) for name in thm.uses):
            judged.setdefault(module, []).append(thm.id)
    return {module: tuple(ids) for module, ids in judged.items()}


def theorems_for(path: str | Path) -> tuple[str, ...]:
    """Ids of the theorems whose ``uses`` name a function the module at ``path`` defines."""
    return _judged_modules().get(Path(path).as_posix(), ())


#: The ``tests/test_*checks_can_fail.py`` files judge the theorems, not the reference: each
#: plants its own bug by rewriting a line of the reference's source, and asserts that the
#: theorem fails. A mutant of that line breaks their collection ("ValueError: the line is
#: not in the source"), which pytest reports as an error: a false kill.
PLANTS_BUGS = "checks_can_fail.py"


def judging_test_files() -> list[Path]:
    """The test files that judge the reference: all of ``tests/test_*.py`` but
    :data:`NOT_JUDGING` and the files that plant bugs of their own (:data:`PLANTS_BUGS`)."""
    return sorted(
        p
        for p in (root() / "tests").glob("test_*.py")
        if p.name not in NOT_JUDGING and not p.name.endswith(PLANTS_BUGS)
    )


def test_files_for(path: str | Path) -> list[str]:
    """Test files (relative to :func:`root`) that name a public function or class of the module.

    The module's own test file (``test_<module>.py``) comes first, then the others by how
    often they name the module's functions: with ``pytest -x`` a mutant is killed sooner
    by the tests that are about it.
    """
    names = defined_names(path)
    dotted = re.escape(module_name(path))
    pattern = re.compile(
        "|".join([rf"\b{re.escape(n)}\b" for n in names] + [rf"\b{dotted}\b"])
    )
    own = f"test_{Path(path).stem}.py"
    mentions = {
        p: len(pattern.findall(p.read_text(encoding="utf-8")))
        for p in judging_test_files()
    }
    files = sorted(
        (p for p, n in mentions.items() if n),
        key=lambda p: (p.name != own, -mentions[p], p.name),
    )
    if not files:
        files = judging_test_files()
    return [p.relative_to(root()).as_posix() for p in files]


#: The test of the public signatures (defaults, keyword-only markers): it reads every
#: module's signatures without calling them, so it runs for every mutant, whatever the
#: selection by calls keeps (:mod:`tools.mutate.pytest_calls`).
API_TEST = "tests/test_reference_api.py"


def pytest_targets(path: str | Path) -> list[str]:
    """What pytest runs for a mutant of the module: its test files, and its theorems' Hypothesis runs.

    ``tests/test_theorems.py`` runs every theorem; of it, only the module's theorems are
    selected (by node id), after the module's own test file, so that a mutant costs what
    judges it and not the whole registry. The signatures' test (``API_TEST``) comes last.
    """
    files = [f for f in test_files_for(path) if f != "tests/test_theorems.py"]
    nodes = [
        f"tests/test_theorems.py::test_theorem_holds_for_the_reference[{t}]"
        for t in theorems_for(path)
    ]
    own = (
        files[:1] if files and files[0].endswith(f"/test_{Path(path).stem}.py") else []
    )
    rest = [f for f in files[len(own) :] if f != API_TEST]
    return own + nodes + rest + [API_TEST]
