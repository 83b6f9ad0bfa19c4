"""Which peers can run here, with their versions, and why not where they cannot."""

from __future__ import annotations

import importlib
import importlib.metadata
from typing import Any

from uvms_wbc.bench.peers.common import CASADI_PLUGINS, QPSOLVERS_BACKENDS

_NOT_BESIDE_PIN4 = {
    "tsid": "TSID: no wheel works beside pin 4.1 (pip would replace pin 4.1.0 by 3.7.0 for tsid 1.7.1's wheel, "
            "and tsid 1.10's source build fails), and its HQP solvers take one hard and one weighted level, not a "
            "strict stack of six",
    "placo": "PlaCo 0.10 pins pin==3.8.0, so it cannot share this environment with pin 4.1",
}


def _version(dist: str) -> str | None:
    """The installed version of distribution ``dist``, or None."""
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return None


def peer_availability() -> dict[str, dict[str, Any]]:
    """Every peer by name: ``{"available": bool, "version": str | None, "reason": str}``.

    ``reason`` says why a peer cannot run (empty when it can). The optional ones come with the
    project's ``bench`` extra (``pip install .[bench]``); TSID and PlaCo cannot be installed beside pin 4.1.
    """
    out: dict[str, dict[str, Any]] = {}

    def probe(name: str, module: str, dist: str, hint: str) -> None:
        try:
            importlib.import_module(module)
        except Exception as exc:  # ImportError, or a broken binary
            out[name] = {"available": False, "version": _version(dist),
                         "reason": f"{module} does not import ({type(exc).__name__}: {exc}); {hint}"}
            return
        out[name] = {"available": True, "version": _version(dist), "reason": ""}

    probe("qpsolvers", "qpsolvers", "qpsolvers", "a core dependency: reinstall the project")
    probe("casadi", "casadi", "casadi", "install the bench extra: pip install '.[bench]'")
    probe("daqp", "daqp", "daqp", "install the bench extra: pip install '.[bench]'")
    probe("pink", "pink", "pin-pink", "install the bench extra: pip install '.[bench]'")
    if out["qpsolvers"]["available"]:
        import qpsolvers

        for b in QPSOLVERS_BACKENDS:
            ok = b in qpsolvers.available_solvers
            out[f"qpsolvers/{b}"] = {"available": ok, "version": _version(b if b != "proxqp" else "proxsuite"),
                                     "reason": "" if ok else f"qpsolvers has no {b} back-end installed"}
    if out["casadi"]["available"]:
        import casadi

        for p in CASADI_PLUGINS:
            ok = bool(casadi.has_conic(p))
            out[f"casadi/{p}"] = {"available": ok, "version": out["casadi"]["version"],
                                  "reason": "" if ok else f"this CasADi build has no conic plugin {p!r}"}
    for name, why in _NOT_BESIDE_PIN4.items():
        try:
            importlib.import_module(name)
        except Exception:
            out[name] = {"available": False, "version": None, "reason": why}
        else:
            out[name] = {"available": False, "version": _version(name),
                         "reason": f"{name} imports, but no adapter is written for it here"}
    return out

