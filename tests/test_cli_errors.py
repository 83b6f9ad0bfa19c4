"""Bad input on the real command line: one line on stderr naming the problem, exit code 2, no traceback,
and nothing written (the working folder, where the default ``runs/`` would go, stays as it was)."""

from __future__ import annotations

import os
import subprocess

import pytest
from _cli_process import files_under, run_cli

pytestmark = pytest.mark.slow   # each case runs the real CLI in a subprocess (~2 s of imports)


@pytest.fixture
def workdir(tmp_path):
    """A working folder holding a plain file (to put outputs "under") and a run folder name."""
    (tmp_path / "a_file").write_text("not a folder\n")
    return tmp_path


@pytest.fixture
def readonly_dir(tmp_path):
    """A folder nobody may write in: a read-only tmpfs when we are root (permissions do not stop root), else
    a folder without write permission."""
    folder = tmp_path / "readonly"
    folder.mkdir()
    if os.geteuid() == 0:
        done = subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=64k", "tmpfs", str(folder)],
                              capture_output=True, check=False)
        if done.returncode != 0:
            pytest.skip(f"root, and cannot mount a read-only tmpfs: {done.stderr.decode().strip()}")
        yield folder
        subprocess.run(["umount", str(folder)], check=True)
    else:
        folder.chmod(0o555)
        yield folder
        folder.chmod(0o755)


def _refused(workdir, *args, needle: str):
    before = files_under(workdir)
    done = run_cli(*args, cwd=workdir)
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2, (args, done.returncode, done.stderr)
    assert len(lines) == 1, (args, done.stderr)
    assert "Traceback" not in done.stderr and needle in lines[0], (args, lines)
    assert done.stdout == ""
    assert files_under(workdir) == before, args            # nothing written
    return lines[0]


@pytest.mark.parametrize(("args", "needle"), [
    (("run", "--duration", "nan"), "--duration"),
    (("run", "--duration", "inf"), "--duration"),
    (("run", "--duration", "-1"), "--duration"),
    (("run", "fixed-contact", "--duration", "0"), "> 0"),
    (("compare", "--duration", "1e999"), "--duration"),
    (("info", "--duration", "nan"), "--duration"),
    (("info", "--duration", "inf"), "--duration"),
    (("info", "--duration", "0"), "> 0"),
    (("run", "--seed", "-1"), "--seed"),
    (("run", "--seed", "1.5"), "--seed"),
    (("run", "transition", "--set", "seed=1.5", "--duration", "0.1"), "expected an integer, got 1.5"),
    (("run", "transition", "--set", "plant.force_filtr_hz=1"), "did you mean 'force_filter_hz'"),
    (("replay", "RUN_DIR", "--fps", "100000", "--no-serve"), "--fps"),
    (("replay", "RUN_DIR", "--fps", "0", "--no-serve"), "--fps"),
])
def test_bad_values_are_one_line_and_exit_2(workdir, args, needle):
    _refused(workdir, *args, needle=needle)


@pytest.mark.parametrize("command", [
    ("run", "transition", "--duration", "0.1", "--out"),
    ("compare", "transition", "--duration", "0.1", "--out"),
    ("plot", "RUN_DIR", "--out"),
    ("replay", "RUN_DIR", "--no-serve", "--html"),
])
def test_outputs_under_a_file_or_proc_are_refused_before_anything_runs(workdir, command):
    line = _refused(workdir, *command, "a_file/sub", needle="a_file")
    assert "is a file, not a folder" in line
    line = _refused(workdir, *command, "/proc/uvms-wbc-test/sub", needle="/proc")
    assert "cannot write in /proc" in line


@pytest.mark.parametrize("command", [
    ("run", "transition", "--duration", "0.1", "--out"),
    ("compare", "transition", "--duration", "0.1", "--out"),
    ("plot", "RUN_DIR", "--out"),
    ("replay", "RUN_DIR", "--no-serve", "--html"),
])
def test_an_output_in_a_folder_that_is_not_writable_is_refused(workdir, readonly_dir, command):
    target = readonly_dir / ("replay.html" if "--html" in command else "out")
    line = _refused(workdir, *command, str(target), needle=str(readonly_dir))
    assert "cannot write in" in line
    assert list(readonly_dir.iterdir()) == []


def test_a_run_without_a_scenario_honours_controller(tmp_path):
    done = run_cli("run", "--controller", "owbc", "--duration", "0.05", "--quiet", "--no-plots", "--no-replay",
                   cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "transition/owbc: complete" in done.stdout
    assert (tmp_path / "runs" / "transition-owbc" / "run.h5").is_file()
    assert not (tmp_path / "runs" / "transition").exists()          # not the CWBC/HWBC comparison


def test_help_lists_every_shipped_scenario_and_shows_examples(tmp_path):
    from uvms_wbc.sim.scenario import builtin_scenarios

    for command in ("run", "compare"):
        text = run_cli(command, "--help", cwd=tmp_path).stdout
        for name in builtin_scenarios():
            assert f"\n  {name} " in text, (command, name)
        assert "examples:" in text and f"uvms-wbc {command} " in text.split("examples:")[1]
    main = run_cli("--help", cwd=tmp_path).stdout
    assert "examples:" in main and "uvms-wbc replay" in main
    assert run_cli("--version", cwd=tmp_path).stdout.startswith("uvms_wbc ")    # python -m uvms_wbc works
