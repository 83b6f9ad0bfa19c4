"""``uvms-wbc examples``: where the example scripts are (shipped in the wheel as ``uvms_wbc/_examples``, or the
repository's ``examples/``), and what each one shows.

    uvms-wbc examples            # the folder and one line per script
    uvms-wbc examples --path     # the folder only (for scripts: cd "$(uvms-wbc examples --path)")
"""

from __future__ import annotations

import argparse
import ast
from pathlib import Path

from uvms_wbc.exceptions import UvmsWbcError


def examples_dir() -> Path:
    """The folder of the example scripts: inside the installed package, or the repository's ``examples/``."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "_examples", here.parent / "examples"):
        if candidate.is_dir() and any(candidate.glob("*.py")):
            return candidate
    raise UvmsWbcError(f"the example scripts were not found next to {here}")


def example_summaries() -> dict[str, str]:
    """Each example script's name and the first paragraph of its module docstring, on one line."""
    out = {}
    for path in sorted(examples_dir().glob("*.py")):
        doc = ast.get_docstring(ast.parse(path.read_text())) or ""
        out[path.name] = " ".join(doc.strip().split("\n\n")[0].split())
    return out


def _cmd_examples(args: argparse.Namespace) -> int:
    folder = examples_dir()
    if args.path:
        print(folder)
        return 0
    print(f"example scripts in {folder} (run one with: python {folder / 'free_decay.py'}):")
    for name, summary in example_summaries().items():
        print(f"  {name:28s} {summary}")
    return 0


def add_examples_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``examples`` to the sub-commands ``sub`` of :mod:`uvms_wbc.cli`."""
    p = sub.add_parser("examples", help="where the example scripts are, and what each one shows")
    p.add_argument("--path", action="store_true", help="print the folder only")
    p.set_defaults(func=_cmd_examples)
