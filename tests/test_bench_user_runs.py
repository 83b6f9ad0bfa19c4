"""The user-facing bench (whole commands as processes): what it reads off a run's output line, the slope and
fixed cost it derives from two runs, its goals and its Markdown; the timing itself is not asserted."""

from __future__ import annotations

import pytest

from uvms_wbc.bench import user_runs


def test_the_outputs_line_is_read_as_the_run_prints_it():
    out = (
        "moving-contact/cwbc: complete; ...\n"
        "outputs: 9 figures (1.20 s), replay.html 2.1 MB (0.50 s) in 1.25 s\n"
        "outputs: 3 figures (0.40 s), replay.html 640 kB (0.20 s) in 0.45 s\nrun folder: x\n"
    )
    got = user_runs._outputs_line(out)
    assert got["outputs_s"] == [1.25, 0.45] and got["replay_mb"] == pytest.approx([2.1, 0.64])


def test_the_slope_and_the_fixed_cost_of_two_runs(monkeypatch):
    walls = {"5": 3.0, "30": 4.25}  # 25 s more simulated for 1.25 s more wall: 20x; fixed 3 - 5/20

    def fake(args, cwd):
        d = args[args.index("--duration") + 1]
        user_runs.CPU["last"] = 2.0 * walls[d]  # CPU time twice the wall: two busy cores
        return walls[d], f"outputs: 9 figures (0.3 s), replay.html 1.0 MB (0.2 s) in 0.{d} s\n"

    monkeypatch.setattr(user_runs, "_timed", fake)
    got = user_runs.measure_runs(".", (5.0, 30.0))
    assert got["slope_rtf"] == pytest.approx(20.0) and got["fixed_s"] == pytest.approx(2.75)
    assert got["cpu_slope_rtf"] == pytest.approx(10.0)  # 25 s / (8.5 s - 6 s)
    assert [r["outputs_s"] for r in got["runs"]] == [[0.5], [0.3]]
    result = {
        "startup": {
            "import_process_s": 0.5,
            "help_process_s": 0.6,
            "import_s": 0.4,
            "sim_imports_s": 0.2,
            "setup_s": 0.1,
        },
        "slope": got,
        "default_run": {"wall_s": 12.0, "speed": 5.0, "outputs_s": [1.0, 1.1], "command": "uvms-wbc run"},
        "cores": 2,
        "load_average_start": 1.0,
        "load_average_end": 1.5,
    }
    goals = user_runs.goals(result)
    assert [g["met"] for g in goals] == [True, False]  # 20x meets >= 20x; 5x misses >= 6x
    text = user_runs.format_section(result)
    assert "| 5 | 3.00 | 6.00 | 1.7 | 0.50 | 1.0 |" in text and "**20.0x**" in text and "**12.00 s**" in text


def test_a_longer_run_that_was_not_slower_gives_no_slope(monkeypatch):
    """The timings' spread larger than the difference of two runs: no slope, the goal not measured (a negative
    real-time factor was once reported as missed)."""
    walls = {"45": 4.3, "60": 4.2}

    def fake(args, cwd):
        d = args[args.index("--duration") + 1]
        user_runs.CPU["last"] = walls[d]
        return walls[d], "outputs: 9 figures (0.3 s), replay.html 1.0 MB (0.2 s) in 0.5 s\n"

    monkeypatch.setattr(user_runs, "_timed", fake)
    got = user_runs.measure_runs(".", (45.0, 60.0))
    assert got["slope_rtf"] is None and got["fixed_s"] is None and got["cpu_slope_rtf"] is None
    (goal,) = user_runs.goals({"slope": got})
    assert goal["met"] is None and goal["measured"] is None and "not slower" in goal["detail"]
    text = user_runs.format_section({"startup": {"import_process_s": 0.5, "help_process_s": 0.6, "import_s": 0.4,
                                                 "sim_imports_s": 0.2, "setup_s": 0.1}, "slope": got,
                                     "default_run": None, "cores": 2, "load_average_start": 0.5,
                                     "load_average_end": 0.7})
    assert "**-**" in text and "none: the longer run was not slower" in text
