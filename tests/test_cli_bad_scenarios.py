"""Bad scenario files on the real command line (``python -m uvms_wbc run FILE``): one line on stderr naming the
file and the key, exit code 2, no traceback, nothing written (no ``runs/`` folder)."""

from __future__ import annotations

import pytest
from _cli_process import files_under, run_cli

pytestmark = pytest.mark.slow   # each case runs the real CLI in a subprocess (~2 s of imports)

BAD_FILES = {
    "path-name": ('extends = "transition"\nname = "../../etc/x"\n', "bad.toml.name: a name must not hold '/'"),
    "plant-rate": ('extends = "transition"\n[rates]\nplant = 1e308\n',
                   "bad.toml.rates.plant: must be in [1, 100000] Hz, got 1e+308"),
    "binary": (b'name = "x"\n\x00\xff\xfe\x89PNG', "bad.toml: not UTF-8 text: the byte at offset 12 (0xff)"),
    "deep": ("x = " + "[" * 5000 + "]" * 5000 + "\n", "bad.toml: malformed TOML: arrays or inline tables nested"),
    "duration": ('extends = "transition"\nduration = 1e15\n', "bad.toml.duration: 1e+15 s: the record would need"),
    "seed": ('extends = "transition"\nseed = 1180591620717411303424\n', "bad.toml.seed: must be in [0, 4294967294]"),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_a_bad_file_is_one_line_and_exit_2(tmp_path, case):
    text, needle = BAD_FILES[case]
    path = tmp_path / "bad.toml"
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    before = files_under(tmp_path)
    done = run_cli("run", str(path), "--duration", "0.1", "--quiet", "--no-plots", "--no-replay", cwd=tmp_path)
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2, (case, done.returncode, done.stderr)
    assert len(lines) == 1 and "Traceback" not in done.stderr, (case, done.stderr)
    assert lines[0].startswith("uvms-wbc: error: ") and needle in lines[0], (case, lines[0])
    assert done.stdout == "" and files_under(tmp_path) == before, case


@pytest.mark.parametrize("value", ["1e15", "1e300", "1e308"])
def test_a_duration_no_record_holds_is_one_line_and_exit_2(tmp_path, value):
    done = run_cli("run", "transition", "--duration", value, "--quiet", cwd=tmp_path)
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1, done.stderr
    assert f"argument --duration: {value}: the record would need at least" in lines[0]
    assert files_under(tmp_path) == set()
