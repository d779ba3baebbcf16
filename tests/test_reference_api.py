"""The public signatures of ``reference/`` are its published contract, defaults included.

DESIGN.md's core data model is "a contract: other code and graders rely on these names", and
the book's numbers rely on the defaults (q_learning's alpha = 0.5, the ten-armed testbed's
k = 10 and sigma = 1 of Sutton & Barto section 2.3, the sweep caps of value and policy
iteration). A default that changes changes every result computed with it, silently, and a
parameter that stops being keyword-only accepts a misplaced positional argument. So the
signature of every public function, class and public method of the public modules of
``reference/`` (those ``make mutate`` mutates among them) is listed in
``tests/reference_api.txt``, and this test fails on any difference, printing it. After a
deliberate change of the API, regenerate the file with

    python tests/test_reference_api.py > tests/reference_api.txt

and review its diff like any other change of the contract.
"""

from __future__ import annotations

import difflib
import importlib
import inspect
import pkgutil
import re
import sys
from pathlib import Path

LISTING = Path(__file__).with_name("reference_api.txt")


def _modules() -> list[str]:
    """Every public module of the reference package (``make mutate`` mutates them)."""
    import reference

    return sorted(
        info.name.removeprefix("reference.")
        for info in pkgutil.walk_packages(reference.__path__, "reference.")
        if not info.ispkg and not info.name.rsplit(".", 1)[-1].startswith("_")
    )


def _signature(obj: object) -> str:
    # a function as a default prints with its address: keep its name alone
    return re.sub(r" at 0x[0-9a-f]+>", ">", str(inspect.signature(obj)))  # type: ignore[arg-type]


def listing() -> list[str]:
    """One line per public callable of each module (in its ``__all__`` and defined there)."""
    lines = []
    for name in _modules():
        module = importlib.import_module(f"reference.{name}")
        for n in sorted(getattr(module, "__all__", ())):
            obj = getattr(module, n)
            if getattr(obj, "__module__", None) != module.__name__ or not callable(obj):
                continue
            lines.append(f"{name}.{n}{_signature(obj)}")
            if inspect.isclass(obj):
                for m in sorted(vars(obj)):
                    f = getattr(obj, m)
                    if not m.startswith("_") and (
                        inspect.isfunction(f) or inspect.ismethod(f)
                    ):
                        lines.append(f"{name}.{n}.{m}{_signature(f)}")
    return lines


def test_the_public_signatures_are_the_listed_ones() -> None:
    want = LISTING.read_text(encoding="utf-8").splitlines()
    got = listing()
    diff = "\n".join(
        difflib.unified_diff(want, got, "reference_api.txt", "reference/", lineterm="")
    )
    assert got == want, (
        "the public API of reference/ differs from tests/reference_api.txt (regenerate it "
        f"if the change is deliberate, see this file's docstring):\n{diff}"
    )


def test_the_listing_sees_defaults_and_keyword_only_markers() -> None:
    """The listing can fail: a default and the `*` marker are in it."""
    lines = listing()
    assert any(
        line.startswith("learning.q_learning(") and "*, " in line and "alpha" in line
        for line in lines
    )
    assert not any(" at 0x" in line for line in lines)


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    print("\n".join(listing()))
