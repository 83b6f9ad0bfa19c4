"""Peak resident memory of a child process, read by the parent from ``/proc``.

The parent polls the child's ``/proc/PID/status`` ``VmHWM`` (the high-water mark of the resident set of
the process's own address space, made fresh by ``exec``) until the child exits. ``getrusage`` is not
used for the figure: on Linux a child's ``ru_maxrss`` (``RUSAGE_CHILDREN``, or per child from
``os.wait4``) also counts the parent's resident set at the time of the fork, so a large measuring process
would be counted; it is kept as ``ru_maxrss_bytes`` for reference. A child may also print its own final
``VmHWM`` (see :func:`own_peak_rss_bytes`), which catches growth after the parent's last poll.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path


@dataclass
class ChildRun:
    """What a measured child left: exit code, output, peak RSS [bytes] and wall time [s]."""

    returncode: int
    stdout: str
    stderr: str
    peak_rss_bytes: int
    wall_s: float
    ru_maxrss_bytes: int = 0

    @property
    def peak_rss_mib(self) -> float:
        """The child's peak resident memory [MiB]."""
        return self.peak_rss_bytes / 2**20


def run_measured(args: list[str], *, timeout_s: float = 900.0, cwd: str | Path | None = None) -> ChildRun:
    """Run ``[sys.executable, *args]`` and return its :class:`ChildRun` (peak RSS from ``os.wait4``)."""
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        t0 = time.perf_counter()
        proc = subprocess.Popen([sys.executable, *args], stdout=out, stderr=err, cwd=cwd)
        deadline = t0 + timeout_s
        peak = 0
        status_file = Path(f"/proc/{proc.pid}/status")
        while True:  # reap it ourselves (Popen.wait would take the rusage away)
            peak = max(peak, _vm_hwm(status_file))
            pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            if pid == proc.pid:
                break
            if time.perf_counter() > deadline:
                proc.kill()
                pid, status, usage = os.wait4(proc.pid, 0)
                break
            time.sleep(0.02)
        wall = time.perf_counter() - t0
        proc.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        err.seek(0)
        return ChildRun(proc.returncode, out.read(), err.read(), peak, wall, int(usage.ru_maxrss) * 1024)


def _vm_hwm(status_file: Path) -> int:
    """``VmHWM`` of a ``/proc/.../status`` file [bytes] (0 if unreadable)."""
    try:
        for line in status_file.read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return 0


def own_peak_rss_bytes() -> int:
    """This process's ``VmHWM`` [bytes] (0 where ``/proc`` is missing)."""
    return _vm_hwm(Path("/proc/self/status"))
