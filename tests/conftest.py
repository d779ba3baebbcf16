"""Shared fixtures, and the Hypothesis profiles: ``ci`` (default, fast) and ``thorough``,
chosen by HYPOTHESIS_PROFILE.

``built`` builds the book once per test session; every test that reads it is marked
``book``, and those tests go to one worker under ``pytest -n 2 --dist loadgroup`` (as
``make test`` runs them), so the book is built once, not once per worker.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import settings

import theory  # noqa: F401  (registers the profiles)

settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

BOOK = Path(__file__).resolve().parents[1] / "book"


def pytest_collection_modifyitems(
    config: pytest.Config, items: list[pytest.Item]
) -> None:
    # the book's tests share one build, so one xdist worker runs them all; without xdist
    # (``-p no:xdist``, as make mutate runs pytest) the marker does not exist
    if not config.pluginmanager.hasplugin("xdist"):
        return
    for item in items:
        if item.get_closest_marker("book"):
            item.add_marker(pytest.mark.xdist_group("book"))


def _offline(cmd: list[str]) -> list[str]:
    """``cmd`` in a fresh network namespace whose only interface is the loopback (as root)."""
    if os.geteuid() == 0 and shutil.which("unshare") and shutil.which("ip"):
        return [
            "unshare",
            "-n",
            "sh",
            "-c",
            'ip link set lo up && exec "$@"',
            "sh",
            *cmd,
        ]
    return cmd


@pytest.fixture(scope="session")
def built(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The book's HTML, built with ``jupyter-book build -W -n --keep-going`` (every warning,
    including a cell that raises, is an error) into a temporary folder. As root the build
    runs with no network but the loopback the Jupyter kernel talks over, so any download at
    build or execution time fails it.

    ``RLREF_BOOK_HTML=<folder>`` reads an existing build instead (to iterate on these tests).
    """
    if os.environ.get("RLREF_BOOK_HTML"):
        return Path(os.environ["RLREF_BOOK_HTML"]).resolve()
    if not (BOOK / "_mathjax" / "tex-svg-full.js").is_file():
        pytest.fail(
            "MathJax is missing: run `make test` (it installs book/_mathjax from npm)"
        )
    out = tmp_path_factory.mktemp("book")
    jb = str(Path(sys.executable).with_name("jupyter-book"))
    cmd = _offline(
        [jb, "build", str(BOOK), "--path-output", str(out), "-W", "-n", "--keep-going"]
    )
    done = subprocess.run(
        cmd, capture_output=True, text=True, timeout=1200, check=False
    )
    log = done.stdout + done.stderr
    assert done.returncode == 0, log[-6000:]
    assert "build succeeded" in log or "Finished generating HTML" in log
    return out / "_build" / "html"
