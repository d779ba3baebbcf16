"""The book builds with no network and no cell error, and shows what it promises.

The book is built once per test session by the ``built`` fixture of ``tests/conftest.py``
(offline, every warning an error); ``tests/test_browser.py`` reads the same build in a real
browser.
"""

from __future__ import annotations

import html
import json
import re
from pathlib import Path

import pytest
import yaml

import theory

ROOT = Path(__file__).resolve().parents[1]
BOOK = ROOT / "book"


#: Pages that are not chapters: no figure is expected of them.
NO_FIGURES = {"intro", "notation", "theorems", "contracts", "published"}


def _chapters() -> list[str]:
    toc = yaml.safe_load((BOOK / "_toc.yml").read_text())
    chapters = toc.get("chapters", []) + [
        c for part in toc.get("parts", []) for c in part["chapters"]
    ]
    return [toc["root"], *[c["file"] for c in chapters]]


@pytest.mark.book
def test_every_chapter_is_rendered(built: Path) -> None:
    for chapter in _chapters():
        assert (built / f"{chapter}.html").is_file(), chapter


@pytest.mark.book
def test_pages_load_nothing_from_the_network(built: Path) -> None:
    remote = re.compile(r"<(script|link|img)\b[^>]*\b(src|href)=\"(https?:)?//", re.I)
    for page in built.glob("*.html"):
        html = page.read_text()
        assert not remote.search(html), f"{page.name} loads a remote resource"
    assert (built / "_static" / "tex-svg-full.js").is_file()
    assert 'src="_static/tex-svg-full.js' in (built / "mdps.html").read_text()


@pytest.mark.book
def test_every_theorem_is_boxed_and_checked_live(built: Path) -> None:
    html = "\n".join(p.read_text() for p in built.glob("*.html"))
    for thm in theory.all_theorems():
        assert f'id="{thm.id}"' in html, f"no theorem box for {thm.id}"
        assert f"{thm.id}: passed on" in html, f"no live check output for {thm.id}"
    assert ": failed on" not in html


@pytest.mark.book
def test_chapters_have_figures_and_typeset_math(built: Path) -> None:
    for chapter in [c for c in _chapters() if c not in NO_FIGURES]:
        html = (built / f"{chapter}.html").read_text()
        assert re.search(r"<img[^>]+src=\"_images/", html), f"{chapter} has no figure"
        assert "\\(" in html or "\\[" in html or "math notranslate" in html


#: The algorithm boxes (``prf:algorithm``) of the notes' algorithms, by page.
ALGORITHMS = {
    "value_iteration": ["alg-value-iteration"],
    "policy_iteration": ["alg-policy-iteration"],
    "td_prediction": ["alg-td0"],
    "td_control": ["alg-q-learning-sarsa"],
    "double_q": ["alg-double-q-learning"],
    "bandits": ["alg-ucb1"],
    "fitted_value_iteration": ["alg-fitted-value-iteration"],
    "policy_gradients": ["alg-reinforce-baseline"],
    "trust_regions": ["alg-trpo", "alg-ppo"],
    "pg_agents": ["alg-reinforce-agent", "alg-a2c", "alg-ppo-agent", "alg-trpo-agent"],
    "continuous_control": ["alg-ddpg-td3", "alg-sac"],
    "mcts": ["uct-algorithm", "alg-alphazero-self-play"],
}


@pytest.mark.book
def test_the_algorithms_are_numbered_pseudocode_boxes(built: Path) -> None:
    for page, labels in ALGORITHMS.items():
        page_html = (built / f"{page}.html").read_text()
        found = re.findall(
            r'<div class="proof algorithm admonition" id="([^"]+)">', page_html
        )
        assert found == labels, f"{page}: algorithm boxes {found}, expected {labels}"


# ---------------------------------------------------------------- the theorem boxes
# sphinx-proof renders ``{prf:theorem}`` (which ``{theorem-box} ID`` of book/_ext/rlref_book.py
# expands to) as <div class="proof theorem admonition" id="ID">, a title paragraph
# "Theorem n (title)", and <section class="theorem-content"> holding the statement, its source
# and the command that checks it; MyST renders each $...$ as a MathJax span \(...\).
_BOX = re.compile(
    r'<div class="proof theorem admonition" id="([^"]+)">(.*?)</section>', re.S
)
_MATH_SPAN = re.compile(
    r'<span class="math notranslate nohighlight">\\\((.*?)\\\)</span>', re.S
)
_DOLLAR_MATH = re.compile(r"\$(.+?)\$", re.S)
# Sphinx's smartquotes turn quotes and dashes into typographic ones.
_SMART = str.maketrans({"\u2018": "'", "\u2019": "'", "\u201c": '"', "\u201d": '"'})


def _words(text: str) -> str:
    text = (
        text.translate(_SMART)
        .replace("\u2014", "---")
        .replace("\u2013", "--")
        .replace("\u2026", "...")
    )
    return " ".join(text.split())


def theorem_boxes(page_html: str) -> dict[str, str]:
    """The theorem boxes of a built page: id -> the box's HTML (title and statement)."""
    return {m.group(1): m.group(2) for m in _BOX.finditer(page_html)}


def rendered_statement(box: str) -> tuple[list[str], str]:
    """(the LaTeX of each math span, in order; the text with each one as [math])."""
    maths = [_words(html.unescape(m)) for m in _MATH_SPAN.findall(box)]
    text = html.unescape(re.sub(r"<[^>]+>", "", _MATH_SPAN.sub(" [math] ", box)))
    return maths, _words(text)


_EMPHASIS = re.compile(r"(?<![\\\w*])\*([^*\s][^*]*?)\*(?![\w*])")


def expected_statement(thm: theory.Theorem) -> tuple[list[str], str]:
    """The same pair for the registry's statement (MyST: $...$ math, `code`, *emphasis*)."""
    maths = [_words(m) for m in _DOLLAR_MATH.findall(thm.statement)]
    prose = _EMPHASIS.sub(r"\1", _DOLLAR_MATH.sub(" [math] ", thm.statement))
    return maths, _words(prose.replace("`", ""))


def box_problems(thm: theory.Theorem, boxes: dict[str, str]) -> list[str]:
    """What is wrong with the box of ``thm`` among a page's ``boxes`` (nothing: [])."""
    if thm.id not in boxes:
        return [
            f"no theorem box with id {thm.id!r} (boxes on the page: {sorted(boxes)})"
        ]
    maths, text = rendered_statement(boxes[thm.id])
    want_maths, want_text = expected_statement(thm)
    problems = []
    if f"({_words(thm.title)})" not in text:
        problems.append(f"the title {thm.title!r} is not rendered")
    if maths[: len(want_maths)] != want_maths:
        i = next(
            i for i, w in enumerate(want_maths) if i >= len(maths) or maths[i] != w
        )
        got = maths[i] if i < len(maths) else "nothing"
        problems.append(
            f"formula {i} of the statement, {want_maths[i]!r}, is rendered as {got!r}"
        )
    if want_text not in text:
        problems.append(
            f"the statement's text {want_text!r} is not in the box's {text!r}"
        )
    if f"rlref check --only {thm.id}" not in text:
        problems.append("the box does not say how to check it")
    return problems


def _page(chapter: str) -> str:
    return f"{chapter.replace('-', '_')}.html"


@pytest.mark.book
def test_each_chapter_shows_the_boxes_of_its_theorems(built: Path) -> None:
    """Each registered theorem is boxed on the page of its chapter, with the registry's title,
    statement (every formula, as MathJax typesets it) and check command, and its live check
    passes there; a page shows the boxes of its own theorems and no others."""
    by_page: dict[str, list[theory.Theorem]] = {}
    for thm in theory.all_theorems():
        assert thm.chapter, f"{thm.id} names no chapter"
        by_page.setdefault(_page(thm.chapter), []).append(thm)
    problems = []
    for page in sorted(p.name for p in built.glob("*.html")):
        page_html = (built / page).read_text()
        boxes = theorem_boxes(page_html)
        theorems = by_page.pop(page, [])
        extra = set(boxes) - {thm.id for thm in theorems}
        if extra:
            problems.append(
                f"{page}: boxes of theorems of other chapters: {sorted(extra)}"
            )
        for thm in theorems:
            problems += [f"{page}, {thm.id}: {p}" for p in box_problems(thm, boxes)]
            if f"{thm.id}: passed on" not in page_html:
                problems.append(f"{page}, {thm.id}: no live check output on the page")
    problems += [
        f"{page}: no such page, for {[t.id for t in thms]}"
        for page, thms in by_page.items()
    ]
    assert not problems, "\n".join(problems)


def test_box_matching_is_exact() -> None:
    """The matching above fails when the rendered box differs from the registry."""
    thm = theory.get("value-iteration-epsilon-optimal")
    maths, _ = expected_statement(thm)
    prose = _DOLLAR_MATH.sub("\x00", thm.statement).replace("`", "").split("\x00")
    spans = [
        f'<span class="math notranslate nohighlight">\\({html.escape(m)}\\)</span>'
        for m in maths
    ]
    body = "".join(p + s for p, s in zip(prose, [*spans, ""], strict=True))
    good = (
        f'<div class="proof theorem admonition" id="{thm.id}"><p class="admonition-title">Theorem 1 '
        f"({thm.title})</p><section><p>{body}</p><p>rlref check --only {thm.id}</p></section>"
    )
    assert box_problems(thm, theorem_boxes(good)) == []
    half = html.escape(r"\|V - V^*\|_\infty < \varepsilon / 2")
    looser = good.replace(half, r"\|V - V^*\|_\infty \le \varepsilon")
    assert looser != good and box_problems(thm, theorem_boxes(looser))
    assert box_problems(thm, theorem_boxes(good.replace("whose greedy", "whose")))
    assert box_problems(
        thm, theorem_boxes(good.replace(f'id="{thm.id}"', 'id="other"'))
    )


def test_no_page_is_a_placeholder() -> None:
    for page in BOOK.glob("*.md"):
        assert "PLACEHOLDER" not in page.read_text(), f"{page.name} is a placeholder"


_JUDGED_BY = re.compile(
    r'<p class="rlref-judged-by"><code[^>]*><span class="pre">(\w+)</span></code> is judged by (.*?)</p>',
    re.S,
)


@pytest.mark.book
def test_each_listing_of_a_judged_function_links_the_theorems_that_judge_it(
    built: Path,
) -> None:
    """Under a listing of ``reference.<name>`` from the module that defines it, a line links
    every theorem that judges it, in registry order; a namesake listed from another module
    (the jax.numpy twins of the agents' chapter) gets no such line."""
    lines = 0
    for page in sorted(built.glob("*.html")):
        for name, refs in _JUDGED_BY.findall(page.read_text()):
            want = [t.id for t in theory.all_theorems() if name in t.uses]
            got = re.findall(r'href="[^"#]*#([a-z0-9-]+)"', refs)
            assert want and got == want, (
                f"{page.name}: {name} is judged by {want}, the line links {got}"
            )
            lines += 1
    assert lines >= 40, lines
    agents = (built / "pg_agents.html").read_text()
    assert (
        '<span class="nf">reward_to_go</span>' in agents
    )  # the jax twin is listed there
    assert not [
        name
        for name, _ in _JUDGED_BY.findall(agents)
        if name in {"reward_to_go", "gae"}
    ]


@pytest.mark.book
def test_the_tree_search_chapter_shows_players_that_never_lose(built: Path) -> None:
    # The chapter judges UCT (1,000 simulations, seed 0) and the AlphaZero-style player (seed
    # 0, defaults) against every tic-tac-toe opponent and every perfect one, and prints one
    # line per side and opponent; the text says they never lose, so every line must say +0.
    text = html.unescape(re.sub(r"<[^>]+>", "", (built / "mcts.html").read_text()))
    judged = r"(UCT|AlphaZero) as ([XO]) against (every (?:perfect )?opponent): worst payoff ([+-]\d)"
    lines = re.findall(judged, text)
    assert len(lines) == 8, lines
    assert {(who, side, opp) for who, side, opp, _ in lines} == {
        (who, side, opp)
        for who in ("UCT", "AlphaZero")
        for side in "XO"
        for opp in ("every opponent", "every perfect opponent")
    }
    assert all(worst == "+0" for *_, worst in lines), lines
    agreement = re.search(
        r"after the last iteration: value ([\d.]+), policy ([\d.]+)", text
    )
    assert agreement is not None, "the chapter prints no oracle agreement"
    value, policy = map(float, agreement.groups())
    assert value >= 0.74 and policy >= 0.92, (
        value,
        policy,
    )  # test_alphazero.py states the measurements


#: Pages with no exercises: the front matter, the instructors' page and the appendix.
NO_EXERCISES = NO_FIGURES | {"grading", "performance"}


@pytest.mark.book
def test_every_chapter_ends_with_exercises_and_their_starters_download(
    built: Path,
) -> None:
    import ast

    from theory.grader.grading import GRADED

    for chapter in [c for c in _chapters() if c not in NO_EXERCISES]:
        page = (built / f"{chapter}.html").read_text()
        assert 'id="exercises"' in page, f"{chapter} has no Exercises section"
        boxes = re.findall(r'<div class="exercise admonition" id="(ex-[^"]+)"', page)
        assert len(boxes) >= 3, f"{chapter}: {len(boxes)} exercises"
        assert all(b.startswith(f"ex-{chapter}-") for b in boxes), boxes
        assert 'href="_downloads/starters/' in page, (
            f"{chapter} has no coding exercise with a starter"
        )
        for stem in sorted(
            set(re.findall(r'href="_downloads/starters/([^"]+)\.py"', page))
        ):
            source = (built / "_downloads" / "starters" / f"{stem}.py").read_text()
            tree = ast.parse(source)
            stubs = [f.name for f in tree.body if isinstance(f, ast.FunctionDef)]
            assert stubs and set(stubs) <= set(GRADED), (stem, stubs)
            assert all(
                "NotImplementedError" in ast.get_source_segment(source, f)
                for f in tree.body
                if isinstance(f, ast.FunctionDef)
            )
            nb = json.loads(
                (built / "_downloads" / "starters" / f"{stem}.ipynb").read_text()
            )
            assert (
                nb["nbformat"] == 4
                and f'href="_downloads/starters/{stem}.ipynb"' in page
            )


@pytest.mark.book
def test_every_executed_page_links_its_executed_notebook(built: Path) -> None:
    executed = [
        c for c in _chapters() if "kernelspec:" in (BOOK / f"{c}.md").read_text()
    ]
    assert len(executed) >= 15, executed  # 19 of the 22 pages run code
    for chapter in executed:
        page = (built / f"{chapter}.html").read_text()
        link = f'href="_downloads/notebooks/{chapter}.ipynb"'
        assert link in page, f"{chapter} has no notebook download"
        nb = json.loads(
            (built / "_downloads" / "notebooks" / f"{chapter}.ipynb").read_text()
        )
        code = [c for c in nb["cells"] if c["cell_type"] == "code"]
        assert code and all(c.get("execution_count") for c in code), (
            f"{chapter}: not executed"
        )
    # the outputs are there: the tree-search chapter's figures and printed judgements
    mcts = json.loads((built / "_downloads" / "notebooks" / "mcts.ipynb").read_text())
    outputs = [
        o
        for c in mcts["cells"]
        if c["cell_type"] == "code"
        for o in c.get("outputs", [])
    ]
    assert any("image/png" in o.get("data", {}) for o in outputs)
    assert any("worst payoff" in "".join(o.get("text", "")) for o in outputs)


@pytest.mark.book
def test_listings_show_the_algorithm_at_88_columns(built: Path) -> None:
    # A listing of reference/ (literalinclude :pyobject:, anchored listing-<name>) leaves out
    # the docstring and the input checks, naming the file they are in, and is at most 88
    # columns wide, so it reads without scrolling in the book's column.
    found = 0
    for page in built.glob("*.html"):
        for block in re.findall(
            r'<div[^>]+id="listing-[^"]+"[^>]*>(.*?)</pre>', page.read_text(), re.S
        ):
            code = html.unescape(re.sub(r"<[^>]+>", "", block))
            lines = code.splitlines()
            found += 1
            wide = [line for line in lines if len(line) > 88]
            assert not wide, (
                f"{page.name}: a listing line of {len(wide[0])} columns: {wide[0].strip()[:60]}"
            )
            assert '"""' not in code, (
                f"{page.name}: a listing shows a docstring: {lines[0][:60]}"
            )
    assert found >= 70, found  # 78 listings of judged functions
