"""Sphinx glue between the book and the theorem registry.

- ``{theorem-box} ID`` renders the registry's statement of theorem ID in a sphinx-proof
  theorem box, labelled ID, so the book never restates a theorem by hand: the text a reader
  sees is the text ``rlref check`` and the grader judge by. The functions it judges link to
  their listings (on the same page if they are shown there, else where they are shown), and
  the theorem, its title and its functions go into the general index.
- ``literalinclude`` of a function of ``reference/`` (``:pyobject:``) gets an anchor,
  ``listing-<name>``, and a line under the listing that links back to every theorem judging
  that function.
- ``{theorem-index}`` renders the table of every registered theorem: number and link, title,
  chapter, the functions it judges and the command that checks it.
- ``{starter} NAME [NAME ...]`` is a coding exercise's assignment: links to a student
  template of the graded functions NAME, as ``.py`` and ``.ipynb`` (written at the end of the
  build by ``rlref starter``'s own code, so they cannot drift from what is graded), and the
  ``rlref grade`` command that checks the answer by the theorems that judge those functions.
- Every executed page ends with a link to its executed notebook (``.ipynb``, outputs
  included), copied from myst-nb's execution folder into ``_downloads/notebooks``.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path
from typing import Any

from docutils import nodes
from docutils.statemachine import StringList
from input_checks import hidden_lines as _hidden_lines
from sphinx.application import Sphinx
from sphinx.directives.code import LiteralInclude
from sphinx.environment import BuildEnvironment
from sphinx.util.docutils import SphinxDirective

_MARKDOWN_SPECIALS = re.compile(r"([\\`*_\[\]|<>#{}$])")


def _escape(text: str) -> str:
    return _MARKDOWN_SPECIALS.sub(r"\\\1", text)


class function_ref(nodes.literal):
    """A function name in a theorem box; made a link to its listing once all pages are read."""


def _parse(directive: SphinxDirective, text: str) -> list[nodes.Node]:
    container = nodes.container()
    directive.state.nested_parse(
        StringList(text.splitlines()), directive.content_offset, container
    )
    return list(container.children)


class TheoremBox(SphinxDirective):
    required_arguments = 1
    has_content = False

    def run(self) -> list[nodes.Node]:
        import theory

        thm = theory.get(self.arguments[0])
        entries = [
            f"single: {thm.title.replace(';', ',')}",
            f"single: theorem; {thm.id}",
            *[f"pair: {name}; {thm.id}" for name in thm.uses],
        ]
        text = "\n".join(
            [
                *[
                    line
                    for entry in entries
                    for line in (f"```{{index}} {entry}", "```")
                ],
                f"````{{prf:theorem}} {_escape(thm.title)}",
                f":label: {thm.id}",
                "",
                thm.statement,
                "",
                f"*Source:* {_escape(thm.source)}.",
                f"*Checked as* `{thm.id}` (judges FUNCTIONS): `rlref check --only {thm.id}`.",
                "````",
            ]
        )
        out = _parse(self, text)
        for paragraph in [n for node in out for n in node.findall(nodes.paragraph)]:
            for child in list(paragraph.findall(nodes.Text)):
                if "FUNCTIONS" in child.astext():
                    before, after = child.astext().split("FUNCTIONS", 1)
                    parts: list[nodes.Node] = [nodes.Text(before)]
                    for i, name in enumerate(thm.uses):
                        if i:
                            parts.append(nodes.Text(", "))
                        parts.append(function_ref(name, name, function=name))
                    parts.append(nodes.Text(after))
                    child.parent.replace(child, parts)
        return out


def _find(tree: ast.AST, dotted: str) -> ast.AST | None:
    scope: list[ast.stmt] = tree.body if isinstance(tree, ast.Module) else []
    found: ast.AST | None = None
    for part in dotted.split("."):
        named = (
            n
            for n in scope
            if isinstance(n, (ast.FunctionDef, ast.ClassDef)) and n.name == part
        )
        found = next(named, None)
        if found is None:
            return None
        scope = found.body
    return found


def _show_the_algorithm(
    block: nodes.literal_block, source: str, dotted: str, path: str
) -> None:
    """Leave the docstring and the input checks out of the listing ``block`` of ``dotted``
    (they stay in the source file, which one comment line names)."""
    node = _find(ast.parse(source), dotted)
    spans = _hidden_lines(node) if node is not None else []
    shown = block.astext().splitlines()
    if not spans or node is None:
        return
    start = min([d.lineno for d in getattr(node, "decorator_list", [])] + [node.lineno])  # type: ignore[attr-defined]
    file_lines = source.splitlines()
    # not the whole object: leave it
    if file_lines[start - 1 : start - 1 + len(shown)] != shown:
        return
    hidden = {i for a, b in spans for i in range(a, b + 1)}
    first = min(hidden)
    indent = file_lines[first - 1][
        : len(file_lines[first - 1]) - len(file_lines[first - 1].lstrip())
    ]
    out = []
    for i, line in enumerate(shown, start):
        if i == first:
            out.append(f"{indent}# (docstring and input checks: {path})")
        if i not in hidden:
            out.append(line)
    code = "\n".join(out) + "\n"
    block.rawsource = code
    block.children = [nodes.Text(code)]


class ReferenceListing(LiteralInclude):
    """``literalinclude`` that anchors a function of ``reference/`` and links to its theorems,
    and shows its algorithm: the docstring and the input checks are left out."""

    def run(self) -> list[nodes.Node]:
        out = super().run()
        name = self.options.get("pyobject")
        if not name or "reference" not in self.arguments[0] or not out:
            return out
        _, filename = self.env.relfn2path(self.arguments[0])
        path = "reference/" + self.arguments[0].split("reference/", 1)[1]
        for block in out[0].findall(nodes.literal_block):
            _show_the_algorithm(
                block, Path(filename).read_text(encoding="utf-8"), name, path
            )
        import reference
        import theory

        # Only the listing of the function the theorems judge (reference.<name>, in the module
        # that defines it) is anchored and linked: a namesake elsewhere, such as a jax.numpy
        # twin in another module, is pinned to it by a test, not judged by the theorems.
        judged = getattr(reference, name, None)
        module = getattr(judged, "__module__", "") or ""
        if module.rsplit(".", 1)[-1] != self.arguments[0].rsplit("/", 1)[
            -1
        ].removesuffix(".py"):
            return out

        env = self.env
        anchor = f"listing-{name.replace('.', '-').replace('_', '-')}"
        taken = env.temp_data.setdefault("rlref_anchors", [])
        if anchor in taken:
            anchor = f"{anchor}-{len(taken)}"
        taken.append(anchor)
        out[0]["ids"].append(anchor)
        listings = getattr(env, "rlref_listings", {})
        env.rlref_listings = listings  # type: ignore[attr-defined]
        listings.setdefault(name, []).append((env.docname, anchor))
        judged_by = [thm.id for thm in theory.all_theorems() if name in thm.uses]
        if judged_by:
            refs = ", ".join(f"{{prf:ref}}`{i}`" for i in judged_by)
            note = _parse(self, f"`{name}` is judged by {refs}.")
            for node in note:
                node["classes"].append("rlref-judged-by")
            out += note
        return out


class TheoremIndex(SphinxDirective):
    has_content = False

    def run(self) -> list[nodes.Node]:
        import theory

        rows = ["```{list-table}", ":header-rows: 1", ":widths: 14 40 46", ""]
        rows += ["* - Theorem", "  - Statement", "  - Judges, and how to check it"]
        for thm in theory.all_theorems():
            uses = ", ".join(f"`{name}`" for name in thm.uses)
            rows += [
                f"* - {{prf:ref}}`{thm.id}`",
                f"  - {_escape(thm.title)}",
                f"  - {uses}: `rlref check --only {thm.id}`",
            ]
        rows.append("```")
        out = _parse(self, "\n".join(rows))
        names = {name for thm in theory.all_theorems() for name in thm.uses}
        for node in [n for top in out for n in top.findall(nodes.literal)]:
            if node.astext() in names:
                node.replace_self(
                    function_ref(node.astext(), node.astext(), function=node.astext())
                )
        return out


def _link_functions(app: Sphinx, doctree: nodes.document, docname: str) -> None:
    listings: dict[str, list[tuple[str, str]]] = getattr(app.env, "rlref_listings", {})
    for node in list(doctree.findall(function_ref)):
        name = node["function"]
        places = listings.get(name, [])
        literal = nodes.literal(name, name)
        if not places:
            node.replace_self(literal)
            continue
        here = [p for p in places if p[0] == docname]
        target_doc, anchor = (here or places)[0]
        uri = (
            ""
            if target_doc == docname
            else app.builder.get_relative_uri(docname, target_doc)
        )
        ref = nodes.reference("", "", literal, internal=True, refuri=f"{uri}#{anchor}")
        ref["reftitle"] = f"the listing of {name}"
        node.replace_self(ref)


def _purge(app: Sphinx, env: BuildEnvironment, docname: str) -> None:
    """Forget what a re-read page recorded: its listings and its starters."""
    listings = getattr(env, "rlref_listings", {})
    for name in list(listings):
        listings[name] = [p for p in listings[name] if p[0] != docname]
    getattr(env, "rlref_starters", {}).pop(docname, None)


def _merge(
    app: Sphinx, env: BuildEnvironment, docnames: set[str], other: BuildEnvironment
) -> None:
    listings = getattr(env, "rlref_listings", {})
    env.rlref_listings = listings  # type: ignore[attr-defined]
    for name, places in getattr(other, "rlref_listings", {}).items():
        listings.setdefault(name, []).extend(p for p in places if p[0] in docnames)
    starters = env.__dict__.setdefault("rlref_starters", {})
    for docname, made in getattr(other, "rlref_starters", {}).items():
        if docname in docnames:
            starters[docname] = made


class Starter(SphinxDirective):
    required_arguments = 1
    optional_arguments = 20
    has_content = False

    def run(self) -> list[nodes.Node]:
        from theory.grader.grading import GRADED

        names = list(self.arguments)
        unknown = [n for n in names if n not in GRADED]
        if unknown:
            raise self.error(
                f"starter: {', '.join(unknown)} not graded (theory.grader GRADED)"
            )
        starters = self.env.__dict__.setdefault("rlref_starters", {})
        mine = starters.setdefault(self.env.docname, [])
        stem = f"{self.env.docname.replace('/', '-')}-exercise-{len(mine) + 1}"
        mine.append((stem, names))
        up = "../" * self.env.docname.count("/")
        para = nodes.paragraph("", "", nodes.strong("", "Starter"), nodes.Text(" ("))
        for i, n in enumerate(names):
            para += [nodes.Text(", ")] if i else []
            para += nodes.literal(n, n)
        para += nodes.Text("): ")
        for i, ext in enumerate((".py", ".ipynb")):
            para += [nodes.Text(" or ")] if i else []
            para += nodes.reference(
                "", stem + ext, refuri=f"{up}_downloads/starters/{stem}{ext}"
            )
        para += nodes.Text(". Grade your answer with ")
        para += nodes.literal("", f"rlref grade {stem}.py")
        para += nodes.Text(
            ": each function is judged by the theorems that use it and by agreement with the reference."
        )
        return [nodes.container("", para, classes=["rlref-starter"])]


def _is_notebook(env: BuildEnvironment, docname: str) -> bool:
    return "kernelspec" in env.metadata.get(docname, {})


def _notebook_link(app: Sphinx, doctree: nodes.document, docname: str) -> None:
    if not _is_notebook(app.env, docname):
        return
    up = "../" * docname.count("/")
    name = f"{docname.split('/')[-1]}.ipynb"
    link = nodes.reference(
        "", name, internal=False, refuri=f"{up}_downloads/notebooks/{name}"
    )
    para = nodes.paragraph(
        "",
        "",
        nodes.Text("This page as an executed Jupyter notebook, outputs included: "),
        link,
        nodes.Text(" (it needs rlref installed: pip install -e . in a clone)."),
        classes=["rlref-notebook-download"],
    )
    doctree.append(para)


def _write_downloads(app: Sphinx, exception: Exception | None) -> None:
    if exception is not None or app.builder.format != "html":
        return
    import shutil

    from theory.grader.starter import starter_notebook, starter_source

    out = Path(app.outdir) / "_downloads"
    (out / "starters").mkdir(parents=True, exist_ok=True)
    for starters in getattr(app.env, "rlref_starters", {}).values():
        for stem, names in starters:
            (out / "starters" / f"{stem}.py").write_text(
                starter_source(names), encoding="utf-8"
            )
            (out / "starters" / f"{stem}.ipynb").write_text(
                starter_notebook(names), encoding="utf-8"
            )
    executed = Path(app.outdir).parent / "jupyter_execute"
    (out / "notebooks").mkdir(parents=True, exist_ok=True)
    for docname in app.env.found_docs:
        if _is_notebook(app.env, docname):
            source = executed / f"{docname}.ipynb"
            if not source.is_file():
                raise RuntimeError(f"no executed notebook for {docname} at {source}")
            shutil.copyfile(
                source, out / "notebooks" / f"{docname.split('/')[-1]}.ipynb"
            )


def setup(app: Sphinx) -> dict[str, Any]:
    app.add_node(function_ref)
    app.add_directive("starter", Starter)
    app.connect("doctree-resolved", _notebook_link)
    app.connect("build-finished", _write_downloads)
    app.add_directive("theorem-box", TheoremBox)
    app.add_directive("theorem-index", TheoremIndex)
    app.add_directive("literalinclude", ReferenceListing, override=True)
    app.connect("doctree-resolved", _link_functions)
    app.connect("env-purge-doc", _purge)
    app.connect("env-merge-info", _merge)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
