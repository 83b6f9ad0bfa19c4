"""Every code block of the README and of the guide (docs/**/*.md) runs.

The rules (also on the guide's "Code blocks" page):
- the ```python blocks of one file run in order in one fresh interpreter (so a page's blocks can build on each
  other), from the repository's root;
- a ```shell block runs (bash, from the repository's root, ``$TMPDIR`` a fresh folder) when the line before it
  is ``<!-- run -->``; other shell and plain blocks are commands to read (installs, full-length runs);
- a ```python block preceded by ``<!-- not-run: REASON -->`` is left out, and the test says so with the reason.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow   # each page's code runs in a fresh interpreter

ROOT = Path(__file__).resolve().parents[1]
FENCE = re.compile(r"(?:^(<!--[^\n]*-->)\n)?^```(\w*)[^\n]*\n(.*?)^```", re.M | re.S)
NOT_RUN = re.compile(r"<!-- not-run: (.+\S) -->")


def _pages() -> list[Path]:
    docs = sorted(p for p in (ROOT / "docs").rglob("*.md") if "_build" not in p.parts)
    return [ROOT / "README.md", *docs]


def _blocks(page: Path) -> list[tuple[str, str, str]]:
    """(marker or "", language, code) of each fenced block of ``page``."""
    return [(m.group(1) or "", m.group(2), m.group(3)) for m in FENCE.finditer(page.read_text())]


def _env(tmp_path: Path) -> dict[str, str]:
    return dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=str(ROOT), TMPDIR=str(tmp_path))


PAGES = [p for p in _pages() if any(lang in ("python", "shell") for _, lang, _ in _blocks(p))]


def test_the_rules_find_blocks_and_every_marker_is_understood():
    assert len(PAGES) >= 8
    for page in _pages():
        for marker, lang, _ in _blocks(page):
            if marker.startswith("<!-- run"):
                assert marker == "<!-- run -->" and lang == "shell", (page.name, marker, lang)
            if marker.startswith("<!-- not-run"):
                assert NOT_RUN.fullmatch(marker) and lang == "python", (page.name, marker)


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_the_pages_code_blocks_run(page, tmp_path):
    blocks = _blocks(page)
    code, left_out = [], []
    for marker, lang, text in blocks:
        if lang == "python":
            m = NOT_RUN.fullmatch(marker)
            (left_out if m else code).append(m.group(1) if m else text)
    if code:
        proc = subprocess.run([sys.executable, "-c", "\n".join(code)], cwd=ROOT, env=_env(tmp_path),
                              capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, f"{page.name}: python blocks failed:\n{proc.stderr[-3000:]}"
    for marker, lang, text in blocks:
        if lang == "shell" and marker == "<!-- run -->":
            proc = subprocess.run(["bash", "-euo", "pipefail", "-c", text], cwd=ROOT, env=_env(tmp_path),
                                  capture_output=True, text=True, timeout=600)
            assert proc.returncode == 0, f"{page.name}: shell block failed:\n{text}\n{proc.stderr[-3000:]}"
    for reason in left_out:
        warnings.warn(f"{page.name}: a python block is not run: {reason}", stacklevel=1)
