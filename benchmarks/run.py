"""The benchmark report, as ``uvms-wbc bench`` (same options); by default it writes into ``benchmarks/``:
``RESULTS.md``, ``results.json`` and the scaling PNGs.

    python benchmarks/run.py            # the full run (under 15 min on 2 cores)
    python benchmarks/run.py --quick    # under two minutes
"""

import sys
from pathlib import Path

from uvms_wbc.bench.cli import main

if __name__ == "__main__":
    here = Path(__file__).resolve().parent
    argv = sys.argv[1:]
    if "--md" not in argv:
        argv += ["--md", str(here / "RESULTS.md")]
    if "--json" not in argv:
        argv += ["--json", str(here / "results.json")]
    sys.exit(main(argv))
