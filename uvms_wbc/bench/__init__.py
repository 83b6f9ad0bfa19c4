"""``uvms-wbc bench``: one benchmark report of the whole-body solvers against real peers, with scaling.

- :mod:`.paper_stack`: HWBC and CWBC on the paper's stack vs the textbook cascade in CasADi and through
  qpsolvers, and DAQP's hierarchical mode; OWBC vs Pink's ``solve_ik``.
- :mod:`.scaling`: cost against levels (1-20) and variables (12-48, :mod:`.multi_arm`), fitted exponents.
- :mod:`.closed_loop`: real-time factor and time split of each paper scenario; :mod:`.memory`: peak RSS.
- :mod:`.peers`: the peers, one per module (the textbook cascade through qpsolvers and as a CasADi function,
  DAQP's hierarchical mode, Pink).
- :mod:`.report`: goals and JSON; :mod:`.report_markdown`: the Markdown, one function per section;
  :mod:`.plots`: scaling PNGs; :mod:`.cli`: the command.

Peers that are optional extras (``pip install .[bench]``) are skipped with a reason (:func:`peer_availability`).
"""

from uvms_wbc.bench.cli import add_bench_parser
from uvms_wbc.bench.peers import peer_availability
from uvms_wbc.bench.report import BenchOptions, evaluate_goals, format_markdown, run_report

__all__ = ["BenchOptions", "add_bench_parser", "evaluate_goals", "format_markdown", "peer_availability",
           "run_report"]
