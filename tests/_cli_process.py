"""Run the real command line in a subprocess (``python -m uvms_wbc``), as a user would."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def cli_env() -> dict[str, str]:
    """The environment of a CLI subprocess: this checkout's ``uvms_wbc`` first, no GUI backend."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env["MPLBACKEND"] = "Agg"
    return env


def cli_command(*args: str) -> list[str]:
    return [sys.executable, "-m", "uvms_wbc", *args]


def run_cli(*args: str, cwd: Path, timeout: float = 300.0) -> subprocess.CompletedProcess:
    """``uvms-wbc ARGS`` in ``cwd``; stdout and stderr as text."""
    return subprocess.run(cli_command(*args), cwd=cwd, env=cli_env(), capture_output=True, text=True,
                          timeout=timeout, check=False)


def start_cli(*args: str, cwd: Path, new_session: bool = False) -> subprocess.Popen:
    """``uvms-wbc ARGS`` started in ``cwd`` and left running (``new_session``: in a process group of its own,
    which a signal can then reach whole, as a terminal's Ctrl-C does)."""
    return subprocess.Popen(cli_command(*args), cwd=cwd, env=cli_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=new_session)


def files_under(folder: Path) -> set[str]:
    """Every path under ``folder``, relative to it (folders included)."""
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}
