"""The uvms_wbc pages' own Sphinx extension: what keeps the pages equal to the code.

- ``guide/schema``: the placeholder line ``<!-- schema -->`` becomes
  :func:`uvms_wbc.sim.schema_doc.schema_markdown`, generated from the parser's tables at build time, so the
  page cannot drift from them.
- ``equations``: a label ``equations-N`` before each ``## §N`` heading (in the text Sphinx reads, not in the
  file), and every ``docs/equations.md §N`` in a docstring becomes a link to it; a section that does not exist
  is a build warning, so ``sphinx-build -W`` fails on it.
- ``api/``: one page per subpackage of the public API, with every one of its modules (found by walking the
  package, so a new module cannot be left out), written into ``api/_generated`` (not in git).
"""

from __future__ import annotations

import importlib
import pkgutil
import re
from pathlib import Path

from sphinx.application import Sphinx
from sphinx.util import logging

LOG = logging.getLogger(__name__)

#: The public API: subpackages (or modules) and a line on each, in the order the reference shows them.
API = {
    "uvms_wbc": "the top-level names: load a robot and a scenario, simulate, solve",
    "uvms_wbc.model": "the robot: URDF, dynamics with hydrodynamics, thrusters and allocation, trim, bounds",
    "uvms_wbc.vision": "camera, mount, target, reprojection, image moments and their Jacobians",
    "uvms_wbc.contact": "the spring-damper wall",
    "uvms_wbc.force_sensor": "the noisy, filtered force sensor",
    "uvms_wbc.observation": "what the tasks read: frames and Jacobians, and the vision/force observation",
    "uvms_wbc.scene": "the paper's set-up in one object: robot, camera, target, wall",
    "uvms_wbc.tasks": "the task base class, every shipped task, the registry of type names",
    "uvms_wbc.solvers": "levels, the weighted QP, the strict cascade, the transitions",
    "uvms_wbc.control": "the whole-body controller, the velocity controller, the model error",
    "uvms_wbc.sim": "scenarios, the plant, the closed loop, metrics, run files, sweeps",
    "uvms_wbc.viz": "replay in meshcat and the figures of a run",
    "uvms_wbc.claims": "the paper's Sec. 5 claims as measured statements, their verdicts over seeds, and maps",
    "uvms_wbc.bench": "the benchmark against the peers",
    "uvms_wbc.exceptions": "the error classes (all derive from UvmsWbcError)",
    "uvms_wbc.config_reader": "the TOML key tables every file reader checks against",
}

#: The theory section (docs/theory.md) each module implements: its API page links to it.
THEORY = {
    "uvms_wbc.model.robot": "theory-dynamics", "uvms_wbc.model.hydrodynamics": "theory-dynamics",
    "uvms_wbc.sim.plant": "theory-dynamics", "uvms_wbc.model.thrusters": "theory-thrusters",
    "uvms_wbc.model.thruster_frames": "theory-thrusters", "uvms_wbc.model.trim": "theory-thrusters",
    "uvms_wbc.vision.moments": "theory-vision", "uvms_wbc.vision.features": "theory-vision",
    "uvms_wbc.vision.reprojection": "theory-vision", "uvms_wbc.contact": "theory-contact",
    "uvms_wbc.force_sensor": "theory-contact", "uvms_wbc.tasks.task": "theory-tasks",
    "uvms_wbc.solvers.level": "theory-tasks", "uvms_wbc.solvers.weighted": "theory-owbc",
    "uvms_wbc.solvers.hierarchical": "theory-hwbc", "uvms_wbc.solvers.transitions": "theory-cwbc",
    "uvms_wbc.solvers.qp_pool": "theory-hwbc",
    "uvms_wbc.solvers.transition_stack": "theory-cwbc",
    "uvms_wbc.solvers.activation": "theory-cwbc", "uvms_wbc.control.whole_body": "theory-cwbc",
    "uvms_wbc.control.velocity_controller": "theory-velocity",
}

_SECTION = re.compile(r"^## §(\d+) ", re.M)
_CITE = re.compile(r"(?<![`<])docs/equations\.md(?: §(\d+))?")


def api_modules(name: str) -> list[str]:
    """``name`` and, for a package, its public modules (not starting with ``_``), recursively, sorted."""
    mod = importlib.import_module(name)
    out = [name]
    if name != "uvms_wbc" and hasattr(mod, "__path__"):
        for info in pkgutil.walk_packages(mod.__path__, prefix=name + "."):
            if not any(part.startswith("_") for part in info.name.split(".")):
                out.append(info.name)
    return out


def _api_page(name: str, summary: str) -> str:
    title = f"``{name}``: {summary}"
    lines = [title, "=" * len(title), ""]
    mods = api_modules(name)
    if name == "uvms_wbc":           # the package's docstring and its re-exports, documented where they live
        lines += [".. automodule:: uvms_wbc", "   :no-members:", "", "Names:", ""]
        lines += [f"- :py:obj:`uvms_wbc.{n}`" for n in sorted(uvms_wbc_names())]
        return "\n".join(lines) + "\n"
    for i, mod in enumerate(mods):
        if i:
            sub = f"``{mod}``"
            lines += [sub, "-" * len(sub), ""]
        # a package with modules (at any depth): those below document its names, re-exported or not
        only_docstring = _is_package(mod) and any(m.startswith(mod + ".") for m in mods)
        if mod in THEORY:
            lines += [f"The equations: :ref:`{THEORY[mod]}`.", ""]
        lines += [f".. automodule:: {mod}", *(["   :no-members:"] if only_docstring else []), ""]
    return "\n".join(lines) + "\n"


def _is_package(name: str) -> bool:
    """Whether the module ``name`` is a package (it has modules of its own)."""
    return hasattr(importlib.import_module(name), "__path__")


def uvms_wbc_names() -> list[str]:
    """The top-level ``uvms_wbc.__all__``."""
    import uvms_wbc

    return list(uvms_wbc.__all__)


def _write_api(app: Sphinx) -> None:
    known = {mod for name in API for mod in api_modules(name)}
    for mod in sorted(set(THEORY) - known):
        LOG.warning(f"THEORY names {mod}, which is not a module of the public API")
    out = Path(app.srcdir) / "api" / "_generated"
    out.mkdir(parents=True, exist_ok=True)
    for name, summary in API.items():
        path = out / f"{name}.rst"
        text = _api_page(name, summary)
        if not path.is_file() or path.read_text() != text:     # untouched files keep the build incremental
            path.write_text(text)


def _source_read(app: Sphinx, docname: str, source: list[str]) -> None:
    if docname == "guide/schema":
        from uvms_wbc.sim.schema_doc import schema_markdown

        if "<!-- schema -->" not in source[0]:
            LOG.warning("guide/schema has no <!-- schema --> placeholder")
        source[0] = source[0].replace("<!-- schema -->", schema_markdown())
    elif docname == "equations":
        source[0] = _SECTION.sub(lambda m: f"(equations-{m.group(1)})=\n{m.group(0)}", source[0])


def _docstring(app: Sphinx, what: str, name: str, obj: object, options: dict, lines: list[str]) -> None:
    def link(m: re.Match) -> str:
        n = m.group(1)
        return f":ref:`{m.group(0)} <equations-{n}>`" if n else f":doc:`{m.group(0)} </equations>`"

    lines[:] = [_CITE.sub(link, line) for line in lines]


def setup(app: Sphinx) -> dict:
    app.connect("builder-inited", _write_api)
    app.connect("source-read", _source_read)
    app.connect("autodoc-process-docstring", _docstring)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
