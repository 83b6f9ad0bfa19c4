"""What a new user meets first: a source tree without its compiled core says so in one error, and every
Python subprocess the package starts imports the same ``uvms_wbc`` as its parent, never a folder called
``uvms_wbc`` in the current directory."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import uvms_wbc
from uvms_wbc.sim import cluster
from uvms_wbc.viz import meshcat_server

PACKAGE = Path(uvms_wbc.__file__).resolve().parent


def _source_tree_without_core(folder: Path) -> Path:
    """A copy of the package's Python files only (what a checkout holds after a non-editable install)."""
    shutil.copytree(PACKAGE, folder / "uvms_wbc", ignore=shutil.ignore_patterns("*.so", "__pycache__"))
    return folder


def test_a_source_tree_without_its_compiled_core_says_what_to_do(tmp_path):
    root = _source_tree_without_core(tmp_path)
    # -S: no site-packages (so no editable-install finder either): what Python finds is the folder in cwd
    proc = subprocess.run([sys.executable, "-S", "-c", "import uvms_wbc"], cwd=root, capture_output=True,
                          text=True, timeout=60, env={k: v for k, v in os.environ.items() if k != "PYTHONPATH"})
    assert proc.returncode != 0
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("ImportError: uvms_wbc was imported from")
    assert "uvms_wbc._core, uvms_wbc._sim" in last and "pip install -e ." in last
    assert "circular" not in proc.stderr


def _shadow(folder: Path) -> Path:
    """A folder holding a ``uvms_wbc`` package that must never be imported (it fails loudly if it is)."""
    (folder / "uvms_wbc").mkdir(parents=True)
    (folder / "uvms_wbc" / "__init__.py").write_text("raise SystemExit('imported the shadowing uvms_wbc')\n")
    (folder / "uvms_wbc" / "viz").mkdir()
    (folder / "uvms_wbc" / "viz" / "__init__.py").write_text("")
    return folder


@pytest.mark.slow
def test_the_meshcat_server_imports_the_parents_package_from_any_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(_shadow(tmp_path))
    vis = meshcat_server.start_visualizer()           # `python -m` alone would import ./uvms_wbc and exit
    try:
        assert vis.window.web_url.startswith(f"http://{meshcat_server.HOST}:")
        assert vis.window.server_proc.poll() is None
    finally:
        vis.window.server_proc.kill()
        vis.window.server_proc.wait()


def test_the_server_command_keeps_the_current_folder_off_the_path():
    command = meshcat_server.server_command()
    assert command[0] == sys.executable and "-P" in command[: command.index("-m")]


def test_the_meshcat_server_refuses_to_run_another_package_than_its_parents(tmp_path):
    env = dict(os.environ, **{meshcat_server.PACKAGE_ENV: str(tmp_path)})
    proc = subprocess.run(meshcat_server.server_command(), capture_output=True, text=True, timeout=60, env=env)
    assert proc.returncode == 3
    assert f"its parent from {tmp_path}" in proc.stderr and str(PACKAGE) in proc.stderr


class _Client:
    """A stand-in for a dask client whose workers report ``found`` (version, package folder) by name."""

    def __init__(self, found: dict[str, tuple[str, str]]):
        self.found = found

    def run(self, function):
        assert function is cluster.worker_version
        return self.found


def test_local_workers_must_import_the_clients_package_folder():
    version, here = cluster.worker_version()
    assert (version, here) == (uvms_wbc.__version__, str(PACKAGE))
    same = _Client({"w1": (version, here), "w2": (version, here)})
    assert cluster.check_workers(same, local=True) == 2
    other = _Client({"w1": (version, here), "w2": (version, "/elsewhere/uvms_wbc")})
    with pytest.raises(cluster.ClusterError, match="w2 from /elsewhere/uvms_wbc"):
        cluster.check_workers(other, local=True)
    assert cluster.check_workers(other, local=False) == 2         # a remote machine has its own folders
    with pytest.raises(cluster.ClusterError, match=r"w2 has 9\.9"):
        cluster.check_workers(_Client({"w1": (version, here), "w2": ("9.9", here)}))
