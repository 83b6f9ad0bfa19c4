"""Start-up: importing the package and building the command line load none of the heavy libraries that only
some commands need (they are imported where they are used)."""

from __future__ import annotations

import json
import subprocess
import sys

from _cli_process import cli_env

HEAVY = ("matplotlib", "dask", "distributed", "h5py", "meshcat", "scipy.optimize")


def test_import_and_help_load_no_heavy_library():
    code = ("import json, sys; import uvms_wbc; from uvms_wbc.cli import build_parser; build_parser(); "
            f"print(json.dumps([m for m in {HEAVY!r} if m in sys.modules]))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=cli_env(), timeout=120,
                          check=True)
    assert json.loads(proc.stdout.strip().splitlines()[-1]) == []
