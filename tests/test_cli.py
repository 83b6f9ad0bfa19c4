"""The command line's entry points."""

import re

import numpy as np

from uvms_wbc.cli import main


def test_info_prints_the_model_and_a_dissipating_free_decay(capsys):
    assert main(["info", "--duration", "0.3"]) == 0
    out = capsys.readouterr().out
    assert "nq = 13, velocity nv = 12" in out
    assert "thrust map rank 6" in out
    totals = [float(m.group(1)) for m in re.finditer(r"^\s+\d+\.\d\d\s+\S+\s+\S+\s+(-?\d+\.\d+)$", out, re.M)]
    assert len(totals) == 4                     # t = 0, 0.1, 0.2, 0.3
    assert np.all(np.diff(totals) < 0.0)        # damping only removes energy


def test_info_reports_a_bad_model_file_cleanly(capsys, tmp_path):
    assert main(["info", "--urdf", str(tmp_path / "missing.urdf")]) == 2
    assert "URDF not found" in capsys.readouterr().err
