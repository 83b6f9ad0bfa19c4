"""Headless Chromium for replay files: a PNG screenshot, or the DOM after the page's scripts ran.

Chromium renders the meshcat scene with its software WebGL (SwiftShader) under ``--headless``; with
``--virtual-time-budget`` it runs the page's timers and animation frames for that much virtual time before
taking the shot, so the animation and the overlay have moved on. A URL fragment of the replay file
(``replay.html#t=4.5&hide=robot``, see :mod:`uvms_wbc.viz.overlay`) pauses at a given time or hides nodes.

    python -m uvms_wbc.viz.screenshot RUN_DIR/replay.html shot.png --time 4.5
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import tempfile
from pathlib import Path
from urllib.parse import urlencode

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable", "chrome")
CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--hide-scrollbars", "--mute-audio")


class ChromiumError(RuntimeError):
    """Chromium is not installed, or it failed or timed out on a page."""


def find_chromium() -> str | None:
    """Path of a Chromium (or Chrome) executable on PATH (``$CHROMIUM`` first), or None."""
    env = os.environ.get("CHROMIUM")
    if env and shutil.which(env):
        return shutil.which(env)
    for name in CHROMIUM_NAMES:
        path = shutil.which(name)
        if path:
            return path
    return None


def replay_url(html_path: str | Path, time: float | None = None, hide: tuple[str, ...] = ()) -> str:
    """``file://`` URL of a replay file, with the fragment that pauses at ``time`` [s] and hides nodes."""
    params = {}
    if time is not None:
        params["t"] = f"{float(time):g}"
    if hide:
        params["hide"] = ",".join(hide)
    url = Path(html_path).resolve().as_uri()
    return f"{url}#{urlencode(params, safe=',')}" if params else url


def _run(args: list[str], timeout: float) -> subprocess.CompletedProcess:
    exe = find_chromium()
    if exe is None:
        raise ChromiumError(f"no Chromium found on PATH (tried {', '.join(CHROMIUM_NAMES)}; or set $CHROMIUM)")
    with tempfile.TemporaryDirectory(prefix="uvms-chromium-") as profile:
        cmd = [exe, *CHROMIUM_FLAGS, f"--user-data-dir={profile}", *args]
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
        try:
            out, err = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)       # Chromium and the helpers it started, nothing else
            proc.communicate()
            raise ChromiumError(f"Chromium timed out after {timeout:g} s on {args[-1]}") from None
    if proc.returncode != 0:
        tail = err.decode(errors="replace")[-600:]
        raise ChromiumError(f"Chromium exited with {proc.returncode} on {args[-1]}: {tail}")
    return subprocess.CompletedProcess(cmd, proc.returncode, out, err)


def screenshot(url: str, png_path: str | Path, size: tuple[int, int] = (1024, 768), budget_ms: int = 4000,
               timeout: float = 90.0) -> Path:
    """Load ``url`` in headless Chromium, run it for ``budget_ms`` ms of virtual time, save a PNG."""
    png = Path(png_path).resolve()
    png.parent.mkdir(parents=True, exist_ok=True)
    png.unlink(missing_ok=True)
    _run([f"--window-size={size[0]},{size[1]}", f"--virtual-time-budget={int(budget_ms)}",
          f"--screenshot={png}", url], timeout)
    if not png.is_file():
        raise ChromiumError(f"Chromium wrote no screenshot for {url}")
    return png


def dump_dom(url: str, budget_ms: int = 3000, size: tuple[int, int] = (1024, 768), timeout: float = 90.0) -> str:
    """The page's DOM (HTML text) after ``budget_ms`` ms of virtual time."""
    result = _run([f"--window-size={size[0]},{size[1]}", f"--virtual-time-budget={int(budget_ms)}",
                   "--dump-dom", url], timeout)
    return result.stdout.decode("utf-8", errors="replace")


def main(argv: list[str] | None = None) -> int:
    """Command line: screenshot a replay HTML file with headless Chromium; the exit code."""
    parser = argparse.ArgumentParser(description="Screenshot a replay HTML file with headless Chromium.")
    parser.add_argument("html", type=Path)
    parser.add_argument("png", type=Path)
    parser.add_argument("--time", type=float, default=None, help="pause the animation at this sim time [s]")
    parser.add_argument("--hide", default="", help="comma-separated nodes to hide (robot, wall, camera, ...)")
    parser.add_argument("--size", default="1024x768", help="window size WxH [px]")
    parser.add_argument("--budget", type=int, default=4000, help="virtual time budget [ms]")
    args = parser.parse_args(argv)
    w, h = (int(x) for x in args.size.lower().split("x"))
    hide = tuple(n for n in args.hide.split(",") if n)
    out = screenshot(replay_url(args.html, args.time, hide), args.png, (w, h), args.budget)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
