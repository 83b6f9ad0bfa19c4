"""The stack overlay of the static replay file: an HTML panel over the 3D view, driven by meshcat's
animation clock.

meshcat 0.3.2 has no text in its Python API, so the replay file carries the per-frame state of the run as
JSON (time, phase, active stack order, level in transition and ``alpha``, each level's solver status,
contact force, events) and a small script that reads ``viewer.animator.time`` (the time slider and the
playback both set it) on every browser frame and writes the row of frame ``round(time * fps)`` into the
panel. The panel is therefore in step with the robot whether the animation plays or is scrubbed.

The script also reads the URL fragment: ``replay.html#t=4.5`` pauses the animation at 4.5 s and
``#hide=robot`` (comma-separated node names under ``/meshcat/replay``) hides nodes; the README screenshot
and the tests use both. The 3D text sprites of the live viewer (``labels``) repeat what the panel says, so the
page hides them unless the fragment has ``labels=1``.
"""

from __future__ import annotations

import html as html_lib
import json
import math
from collections.abc import Collection
from typing import Any

import numpy as np

from uvms_wbc.viz.run_data import ReplayRun
from uvms_wbc.viz.scene_geometry import LEGEND, color_name
from uvms_wbc.viz.stack_state import STATUS_NAMES, StackState

OVERLAY_ID = "uvms-overlay"
DATA_ID = "uvms-replay-data"


def _clean(values: np.ndarray, digits: int = 4) -> list[Any]:
    """A list for JSON: floats rounded to ``digits``, NaN/inf as None."""
    out: list[Any] = []
    for v in np.asarray(values, float).tolist():
        out.append(round(v, digits) if math.isfinite(v) else None)
    return out


def _events(run: ReplayRun) -> list[dict[str, Any]]:
    """The run's ``events`` attribute as ``[{"t": s, "what": text}]`` sorted by time (malformed ones dropped)."""
    raw = run.attrs.get("events")
    out = []
    for e in raw if isinstance(raw, list) else []:
        try:
            t = float(e["t"])
        except (TypeError, KeyError, ValueError):
            continue
        if math.isfinite(t):
            out.append({"t": t, "what": str(e.get("what", ""))})
    return sorted(out, key=lambda e: e["t"])


def overlay_payload(run: ReplayRun, state: StackState | None, rows: np.ndarray, fps: float,
                    legend: Collection[int] | None = None) -> dict[str, Any]:
    """The per-frame data of the overlay (frame ``k`` shows row ``rows[k]``, at animation time ``k / fps``);
    ``legend``: the colours of the parts drawn (default: every part of the legend)."""
    t = run.t
    payload: dict[str, Any] = {
        "fps": fps, "title": run.title(), "status": run.status_line(), "complete": run.complete,
        "notes": list(run.notes), "t": _clean(t[rows], 3),
        "events": _events(run),
        "status_names": {str(k): v for k, v in STATUS_NAMES.items()},
        "legend": [{"color": color_name(c), "text": text} for c, _, text in LEGEND if legend is None or c in legend],
    }
    for name in ("force_true", "force_measured", "force_ref"):
        a = run.get(name)
        payload[name] = _clean(a.reshape(-1)[rows], 2) if a is not None and a.ndim == 1 else None
    if state is None:
        payload.update(levels=[], orders=[], transitions=[], order=None, transition=None, alpha=None,
                       phase=None, phases=[], level_status=None)
        return payload
    payload.update(
        levels=state.level_names,
        orders=[list(o) for o in state.orders],
        transitions=[state.transition_text(i) for i in range(len(state.transitions))],
        order=state.order[rows].tolist(),
        transition=state.in_transition[rows].tolist(),
        alpha=_clean(state.alpha[rows], 3),
        phases=state.phase_names,
        phase=None if state.phase is None else state.phase[rows].tolist(),
        level_status=state.status[rows].tolist(),
    )
    return payload


_STYLE = """
#uvms-overlay { position: fixed; left: 8px; top: 8px; z-index: 10; max-width: 470px; padding: 8px 10px;
  background: rgba(10, 20, 35, 0.78); color: #f0f0f0; font: 13px/1.35 monospace; border-radius: 4px;
  pointer-events: none; white-space: pre-wrap; }
#uvms-overlay .title { font-weight: bold; font-size: 14px; }
#uvms-overlay .stopped { color: #ff6060; font-weight: bold; }
#uvms-overlay .note { color: #c0c0c0; }
#uvms-overlay .moving { color: #ffd040; }
#uvms-overlay .swatch { display: inline-block; width: 18px; height: 4px; vertical-align: middle; }
#uvms-overlay .bar { display: inline-block; height: 9px; background: #f0c000; vertical-align: middle; }
"""

_SCRIPT = """
(function () {
  var D = JSON.parse(document.getElementById("uvms-replay-data").textContent);
  var box = document.getElementById("uvms-overlay");
  var last = -1;
  function esc(s) { return String(s).replace(/[&<>]/g, function (c) {
    return {"&": "&amp;", "<": "&lt;", ">": "&gt;"}[c]; }); }
  function num(v, d) { return (v === null || v === undefined) ? "-" : v.toFixed(d); }
  function render(k) {
    var out = ['<div class="title">' + esc(D.title) + '</div>'];
    if (!D.complete) { out.push('<div class="stopped">' + esc(D.status) + '</div>'); }
    var line = "t = " + num(D.t[k], 2) + " s";
    if (D.phase) { var p = D.phase[k]; line += "   phase: " + esc(D.phases[p] !== undefined ? D.phases[p] : p); }
    out.push(line);
    if (D.order) {
      var moving = D.transitions[D.transition[k]] || "";
      var alpha = D.alpha[k];
      out.push("stack of tasks, highest priority first:");
      var order = D.orders[D.order[k]];
      for (var i = 0; i < order.length; i++) {
        var j = order[i];
        var name = D.levels[j];
        var st = D.status_names[String(D.level_status[k][j])] || "?";
        var row = "  " + (i + 1) + ". " + esc(name) + "  (" + st + ")";
        if (alpha !== null && moving.split(", ").indexOf(name) >= 0) {
          row = '<span class="moving">' + row + "  in transition, alpha = " + num(alpha, 2) +
                ' <span class="bar" style="width:' + Math.round(60 * alpha) + 'px"></span></span>';
        }
        out.push(row);
      }
      if (alpha !== null) {
        var listed = order.map(function (j) { return D.levels[j]; });
        var outside = moving ? moving.split(", ").filter(function (m) { return listed.indexOf(m) < 0; }) : [];
        if (!moving) { outside = ["a level"]; }
        outside.forEach(function (m) {
          out.push('<span class="moving">  ~ ' + esc(m) + " in transition, alpha = " + num(alpha, 2) +
                   ' <span class="bar" style="width:' + Math.round(60 * alpha) + 'px"></span>' +
                   " (blended, outside the strict order)</span>");
        });
      }
    }
    if (D.force_true) {
      var f = "contact force: " + num(D.force_true[k], 2) + " N";
      if (D.force_measured) { f += " (measured " + num(D.force_measured[k], 2) + " N)"; }
      if (D.force_ref) { f += ", ref " + num(D.force_ref[k], 2) + " N"; }
      out.push(f);
    }
    var ev = null;
    for (var e = 0; e < D.events.length; e++) { if (D.events[e].t <= D.t[k] + 1e-9) { ev = D.events[e]; } }
    if (ev) { out.push("last event (t = " + num(ev.t, 2) + " s): " + esc(ev.what)); }
    var keys = (D.legend || []).map(function (l) {
      return '<span class="swatch" style="background:' + l.color + '"></span> ' + esc(l.text); });
    if (keys.length) { out.push("colours: " + keys.join("  ")); }
    for (var n = 0; n < D.notes.length; n++) { out.push('<span class="note">note: ' + esc(D.notes[n]) + '</span>'); }
    box.innerHTML = out.join("\\n");
    box.setAttribute("data-frame", String(k));
  }
  function tick() {
    var a = (typeof viewer !== "undefined") ? viewer.animator : null;
    var time = a ? (a.time || 0) : 0;
    var k = Math.max(0, Math.min(D.t.length - 1, Math.round(time * D.fps)));
    if (k !== last) { render(k); last = k; }
    window.requestAnimationFrame(tick);
  }
  var tries = 0;
  function applyFragment() {
    var a = (typeof viewer !== "undefined") ? viewer.animator : null;
    if ((!a || a.actions.length === 0) && tries++ < 500) { window.setTimeout(applyFragment, 20); return; }
    var h = new URLSearchParams(window.location.hash.slice(1));
    if (h.get("labels") !== "1") { viewer.set_property(["meshcat", "replay", "labels"], "visible", false); }
    if (h.has("hide")) {
      h.get("hide").split(",").forEach(function (name) {
        viewer.set_property(["meshcat", "replay", name], "visible", false); });
    }
    if (h.has("t") && a) {
      var t = parseFloat(h.get("t"));
      a.pause(); a.seek(t); a.display_progress(t);
    }
  }
  render(0); last = 0;
  window.requestAnimationFrame(tick);
  applyFragment();
})();
"""


def inject_overlay(page: str, payload: dict[str, Any]) -> str:
    """``page`` (meshcat's static HTML) with the overlay panel, its data and its script added at the end
    of the body. The JSON is escaped so that no ``</script>`` can end its element early."""
    data = json.dumps(payload, allow_nan=False).replace("</", "<\\/")
    title = html_lib.escape(str(payload.get("title", "replay")))
    block = (f'<style>{_STYLE}</style>\n<div id="{OVERLAY_ID}"></div>\n'
             f'<script type="application/json" id="{DATA_ID}">{data}</script>\n<script>{_SCRIPT}</script>\n')
    page = page.replace("<title>MeshCat</title>", f"<title>{title} - uvms_wbc replay</title>", 1)
    marker = page.rfind("</body>")
    if marker < 0:
        return page + block
    return page[:marker] + block + page[marker:]
