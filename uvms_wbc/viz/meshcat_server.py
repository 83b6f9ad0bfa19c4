"""A meshcat server that listens on the loopback interface only, and the visualizer that talks to it.

meshcat 0.3's own server binds its ZeroMQ socket to 127.0.0.1 but its web server (tornado's
``Application.listen(port)``) to every interface, 0.0.0.0 and [::]: anyone on the network could watch
and drive the viewer. This module's server is meshcat's bridge with both sockets bound to ``HOST``;
:func:`start_visualizer` runs it as a subprocess (``python -P -m uvms_wbc.viz.meshcat_server``: the same
``uvms_wbc`` as its parent, never one in the current folder, which the server checks) and returns a
``meshcat.Visualizer`` connected to it, whose ``window.server_proc`` is that subprocess.
"""

from __future__ import annotations

import atexit
import functools
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import meshcat
from meshcat.servers.zmqserver import ZMQWebSocketBridge
from meshcat.visualizer import ViewerWindow

HOST = "127.0.0.1"


class LoopbackBridge(ZMQWebSocketBridge):
    """meshcat's ZeroMQ-to-websocket bridge with its web server bound to ``host`` as well."""

    def make_app(self):
        """meshcat's web application, listening on the bridge's host only."""
        app = super().make_app()
        app.listen = functools.partial(app.listen, address=self.host)   # tornado's default: every interface
        return app


class _LoopbackWindow(ViewerWindow):
    """A meshcat ``ViewerWindow`` on a server subprocess of ours (already started)."""

    def __init__(self, server_proc: subprocess.Popen, zmq_url: str, web_url: str) -> None:
        self.server_proc, self.zmq_url, self.web_url = server_proc, zmq_url, web_url
        self.connect_zmq()


def _read_url(proc: subprocess.Popen, log, key: str) -> str:
    """The ``key=...`` line the server prints at start-up (it exits with its stderr on failure)."""
    while True:
        line = proc.stdout.readline().decode("utf-8", "replace").strip()
        if not line and proc.poll() is not None:
            log.seek(0)
            err = log.read().decode("utf-8", "replace").strip().splitlines()
            raise RuntimeError(f"the meshcat server exited with code {proc.returncode}: "
                               f"{err[-1] if err else 'no message'}")
        match = re.match(rf"^{key}=(.*)$", line)
        if match:
            return match.group(1)


PACKAGE_ENV = "UVMS_WBC_PARENT_PACKAGE"
"""The environment variable through which the server learns which ``uvms_wbc`` folder its parent imported."""


def _package_dir() -> str:
    """The folder of the ``uvms_wbc`` package this process imported."""
    return str(Path(__file__).resolve().parents[1])


def server_command() -> list[str]:
    """How the server subprocess is started: ``-P`` keeps the current folder off its ``sys.path`` (with ``-m``
    Python would put it first, and a source checkout there would shadow the installed package)."""
    return [sys.executable, "-P", "-u", "-m", "uvms_wbc.viz.meshcat_server"]


def start_visualizer() -> meshcat.Visualizer:
    """Start a loopback-only meshcat server subprocess and return a visualizer connected to it."""
    env = dict(os.environ)
    root = str(Path(_package_dir()).parent)               # so the subprocess imports this uvms_wbc
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env[PACKAGE_ENV] = _package_dir()                     # checked by the server (main)
    log = tempfile.TemporaryFile()                        # its stderr: read only if it fails to start
    proc = subprocess.Popen(server_command(), stdout=subprocess.PIPE, stderr=log, env=env, start_new_session=True)
    try:
        zmq_url = _read_url(proc, log, "zmq_url")
        web_url = _read_url(proc, log, "web_url")
    except BaseException:
        proc.kill()
        proc.wait()
        raise
    atexit.register(_kill, proc)
    return meshcat.Visualizer(window=_LoopbackWindow(proc, zmq_url, web_url))


def _kill(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.kill()
        proc.wait()


def main() -> None:
    """Serve until killed; print ``zmq_url=...`` and ``web_url=...`` first (what :func:`start_visualizer` reads).
    Exit with code 3 and a message, before serving, if this process imported another ``uvms_wbc`` than the
    parent that started it."""
    expected = os.environ.get(PACKAGE_ENV)
    if expected is not None and Path(expected).resolve() != Path(_package_dir()):
        print(f"the meshcat server imported uvms_wbc from {_package_dir()}, its parent from {expected}",
              file=sys.stderr)
        sys.exit(3)
    bridge = LoopbackBridge(host=HOST)
    print(f"zmq_url={bridge.zmq_url}")
    print(f"web_url={bridge.web_url}")
    sys.stdout.flush()
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main()
