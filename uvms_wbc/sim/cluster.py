"""Where a sweep's cases run: an existing dask.distributed cluster (``--scheduler tcp://host:8786``) or a
``LocalCluster`` of worker processes on this machine, both behind the same :class:`distributed.Client`.

A cluster is a scheduler (``dask scheduler``, port 8786) and any number of workers on any machines
(``dask worker tcp://scheduler-host:8786``) that have this package installed; nothing else is needed there.
"""

from __future__ import annotations

import importlib.util
import logging
import os
import socket
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from uvms_wbc._version import __version__
from uvms_wbc.exceptions import ParameterError, UvmsWbcError

CONNECT_TIMEOUT_S = 10.0
"""How long to wait for a scheduler to answer before giving up (our choice: long enough for a remote host,
short enough that a mistyped address is reported promptly)."""


class ClusterError(UvmsWbcError):
    """The scheduler could not be reached, or the local cluster could not start."""


def default_jobs() -> int:
    """Worker processes of a local cluster when ``--jobs`` is not given: the cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:        # not on Linux
        return os.cpu_count() or 1


def parse_jobs(text: str | int | None) -> int:
    """``--jobs``: a whole number >= 1 (None = :func:`default_jobs`)."""
    if text is None:
        return default_jobs()
    try:
        jobs = int(str(text).strip())
    except ValueError:
        raise ParameterError(f"--jobs {text!r}: expected a whole number of worker processes >= 1") from None
    if jobs < 1:
        raise ParameterError(f"--jobs {text!r}: expected a whole number of worker processes >= 1")
    return jobs


def dashboard_link(client, local: bool = False) -> str | None:
    """The cluster's dashboard address, or None if it has none. A scheduler always serves HTTP (health checks);
    the dashboard page needs ``bokeh`` where the scheduler runs, which ``local`` = this process checks."""
    if local and importlib.util.find_spec("bokeh") is None:
        return None
    try:
        if "dashboard" not in client.scheduler_info().get("services", {}):
            return None
        return client.dashboard_link
    except Exception:             # a scheduler that cannot say: no link to print
        return None


def worker_version() -> tuple[str, str]:
    """This package's version and folder where it runs (a worker: sent by reference, so it fails where the
    package is not installed)."""
    import uvms_wbc._version as here

    return here.__version__, str(Path(here.__file__).resolve().parent)


def check_workers(client, local: bool = False) -> int:
    """The number of workers connected now, after checking that each runs this package's version: a worker
    without it, or with another, would fail or differ case by case. A ``local`` cluster's workers must also
    have imported the very folder this process did (not, say, a source checkout in the current folder).
    Workers that join later are not checked."""
    try:
        found = client.run(worker_version)
    except Exception as exc:
        raise ClusterError(f"a worker of the cluster cannot run uvms_wbc ({type(exc).__name__}: {_first_line(exc)}):"
                           " install this package on every worker machine") from None
    other = {w: v for w, (v, _) in found.items() if v != __version__}
    if other:
        listed = ", ".join(f"{w} has {v}" for w, v in sorted(other.items()))
        raise ClusterError(f"workers run another uvms_wbc than this client's {__version__}: {listed}")
    if local:
        _, here = worker_version()
        elsewhere = {w: d for w, (_, d) in found.items() if d != here}
        if elsewhere:
            listed = ", ".join(f"{w} from {d}" for w, d in sorted(elsewhere.items()))
            raise ClusterError(f"local workers imported another uvms_wbc than this process's {here}: {listed}")
    return len(found)


def _first_line(exc: BaseException) -> str:
    return str(exc).splitlines()[0] if str(exc) else type(exc).__name__


def _check_reachable(address: str) -> None:
    """Refuse a malformed address, or a TCP one where nothing listens, before a :class:`Client` is made (a client
    that fails to connect lingers and reports its own failure again at exit)."""
    from distributed.comm.addressing import parse_address, parse_host_port

    where = f"--scheduler {address!r}"
    try:
        scheme, location = parse_address(address, strict=False)
        if scheme not in ("tcp", "tls", "ws", "wss"):
            raise ValueError(f"unknown scheme {scheme!r}; tcp:// is the scheduler's")
        host, port = parse_host_port(location)
    except (ValueError, TypeError) as exc:
        raise ParameterError(f"{where}: expected an address such as tcp://scheduler-host:8786 "
                             f"({_first_line(exc)})") from None
    if port is None or not 0 < int(port) < 65536:
        raise ParameterError(f"{where}: no port in 1-65535 (the scheduler's default: tcp://{host}:8786)")
    try:
        socket.create_connection((host, int(port)), timeout=CONNECT_TIMEOUT_S).close()
    except OSError as exc:
        raise ClusterError(f"{where}: nothing answers there ({_first_line(exc)}); is `dask scheduler` running?"
                           ) from None


@contextmanager
def open_client(scheduler: str | None = None, jobs: int | None = None) -> Iterator:
    """A connected :class:`distributed.Client`, closed (with its local cluster, if it made one) on exit.

    ``scheduler``: the address of a running scheduler, e.g. ``tcp://scheduler-host:8786``; None starts a
    ``LocalCluster`` of ``jobs`` single-threaded worker processes with every socket on 127.0.0.1 (the
    dashboard's too, on a free port)."""
    from distributed import Client, LocalCluster

    if scheduler is not None:
        address = scheduler.strip()
        if not address:
            raise ParameterError("--scheduler '': expected an address such as tcp://scheduler-host:8786")
        _check_reachable(address)
        try:
            client = Client(address, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
        except (OSError, ValueError, TypeError) as exc:
            raise ClusterError(f"--scheduler {scheduler!r}: no dask scheduler answered there: "
                               f"{_first_line(exc)}") from None
        try:
            yield client
        finally:
            client.close()
        return
    try:
        # the scheduler serves HTTP in any case: on 127.0.0.1 and a free port, like every other socket here
        cluster = LocalCluster(n_workers=parse_jobs(jobs), threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR,
                               preload=["uvms_wbc.sim.worker_setup", "uvms_wbc.sim.warm_up"])
    except (OSError, RuntimeError) as exc:
        raise ClusterError(f"cannot start a local dask cluster: {exc}") from None
    try:
        client = Client(cluster, set_as_default=False)
        try:
            yield client
        finally:
            client.close()
    finally:
        cluster.close()
