"""Where a run's outputs spend their time: ``plot_run`` and ``write_replay_html`` of one run folder, each twice
(warm), in this process; CPU (this process's user + system) and wall time.

    python -P benchmarks/bench_outputs.py RUN_DIR [TREE]

``TREE``: the folder holding the ``uvms_wbc`` to time (default: this repository), so that two checkouts can be
timed one after the other on the same run folder (before/after a change).
"""

import os
import sys
import tempfile
import time
from pathlib import Path

if __name__ == "__main__":
    run = sys.argv[1]
    sys.path.insert(0, sys.argv[2] if len(sys.argv) > 2 else str(Path(__file__).resolve().parents[1]))
    start = time.perf_counter()
    from uvms_wbc.viz import plots, replay

    print(f"import of uvms_wbc.viz: {time.perf_counter() - start:.2f} s")
    out = tempfile.mkdtemp()
    for what, step in (
        ("figures", lambda: plots.plot_run(run, out)),
        ("replay.html", lambda: replay.write_replay_html(run, os.path.join(out, "replay.html"))),
    ):
        for _ in range(2):
            cpu, wall = time.process_time(), time.perf_counter()
            step()
            print(f"{what}: CPU {time.process_time() - cpu:.2f} s, wall {time.perf_counter() - wall:.2f} s")
    print(f"replay.html: {os.path.getsize(os.path.join(out, 'replay.html')) / 1e6:.2f} MB")
