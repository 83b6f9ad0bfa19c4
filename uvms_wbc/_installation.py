"""Checked first when ``uvms_wbc`` is imported: the compiled core is there.

A source checkout's ``uvms_wbc/`` holds no compiled core unless it was installed editable, and Python that
runs in the repository's root (``python -m ...``, an interactive session) finds that folder before the
installed package. This module says so at once, instead of the circular-import error that the first module
needing the core would give.
"""

from __future__ import annotations

from importlib.util import find_spec
from pathlib import Path

COMPILED = ("_core", "_sim")
"""The compiled modules the package cannot work without."""


def missing_compiled_modules() -> list[str]:
    """The compiled modules that cannot be found beside this package's Python files."""
    return [f"uvms_wbc.{m}" for m in COMPILED if find_spec(f"uvms_wbc.{m}") is None]


def check() -> None:
    """Raise ``ImportError`` saying what to do when the compiled core is missing."""
    missing = missing_compiled_modules()
    if missing:
        raise ImportError(
            f"uvms_wbc was imported from {Path(__file__).resolve().parent}, which has no compiled core "
            f"({', '.join(missing)} not built there). That is a source checkout found before the installed "
            "package, as happens when Python runs in the repository's root after `pip install .`: run from "
            "another folder (the `uvms-wbc` command does not look in the current one), or install the checkout "
            "editable with `pip install -e .`.", name="uvms_wbc")


check()
