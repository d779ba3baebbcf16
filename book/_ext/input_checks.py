"""Which lines of a function are its docstring and input checks, found with ``ast``.

The book's listings leave those lines out to show the algorithm (``rlref_book.py``), and
``make mutate`` reports the mutants that survive in them apart, since the tests, not the
theorems, judge input checks (``tools/mutate``). No Sphinx here, so both can import it.
"""

from __future__ import annotations

import ast

_VALIDATORS = ("_check", "check_", "_validate", "validate_")


def _is_check(stmt: ast.stmt) -> bool:
    """An input check: ``if ...: raise`` (elif chains of them too), a loop of such checks, or a
    call of a function named ``_check...`` / ``_validate...`` whose result is not used."""
    if isinstance(stmt, ast.If):
        raises = bool(stmt.body) and all(isinstance(s, ast.Raise) for s in stmt.body)
        return raises and (
            not stmt.orelse or (len(stmt.orelse) == 1 and _is_check(stmt.orelse[0]))
        )
    if isinstance(stmt, ast.For):
        return not stmt.orelse and all(_is_check(s) for s in stmt.body)
    if isinstance(stmt, ast.Expr) and isinstance(stmt.value, ast.Call):
        f = stmt.value.func
        name = (
            f.id
            if isinstance(f, ast.Name)
            else f.attr
            if isinstance(f, ast.Attribute)
            else ""
        )
        return name.startswith(_VALIDATORS)
    return False


def hidden_lines(node: ast.AST) -> list[tuple[int, int]]:
    """The (first, last) file lines of the docstrings and input checks of a function or class
    (and of a class's methods): what a listing leaves out to show the algorithm."""
    spans: list[tuple[int, int]] = []
    if not isinstance(node, (ast.FunctionDef, ast.ClassDef)):
        return spans
    body = node.body
    first = body[0] if body else None
    if isinstance(first, ast.Expr) and isinstance(
        getattr(first.value, "value", None), str
    ):
        spans.append((first.lineno, first.end_lineno or first.lineno))
        body = body[1:]
    for stmt in body:
        if isinstance(node, ast.FunctionDef) and _is_check(stmt):
            spans.append((stmt.lineno, stmt.end_lineno or stmt.lineno))
        elif isinstance(node, ast.ClassDef) and isinstance(stmt, ast.FunctionDef):
            spans += hidden_lines(stmt)
    return spans


def input_check_lines(source: str) -> set[int]:
    """The file lines of every docstring, every ``raise`` and every ``if`` (its test and its
    body) whose body ends in a ``raise``, at any depth: the code that only refuses bad input.

    Wider than :func:`hidden_lines` (what a listing leaves out), which takes only whole
    statements of a function's body, so that what a listing shows still runs as written."""
    lines: set[int] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Raise):
            lines.update(range(node.lineno, (node.end_lineno or node.lineno) + 1))
        elif isinstance(node, ast.If) and isinstance(node.body[-1], ast.Raise):
            # the test and the body, not an elif or else branch
            end = node.body[-1].end_lineno or node.body[-1].lineno
            lines.update(range(node.lineno, end + 1))
        elif (
            isinstance(node, (ast.FunctionDef, ast.ClassDef, ast.Module)) and node.body
        ):
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(
                getattr(first.value, "value", None), str
            ):
                lines.update(
                    range(first.lineno, (first.end_lineno or first.lineno) + 1)
                )
    return lines
