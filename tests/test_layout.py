"""The house's layout rules, read off the source: no file over 450 lines, imports one way (no cycle among the
package's modules, nothing below the package root importing the root's own names), no module-level
``__getattr__`` (no shims for old homes)."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "uvms_wbc"
MAX_LINES = 450


def _modules() -> dict[str, Path]:
    """Every module of the package by dotted name."""
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


MODULES = _modules()


def _module_level_imports(name: str, path: Path) -> set[str]:
    """The package modules ``name`` imports when it is imported (top-level statements, not inside functions)."""
    tree = ast.parse(path.read_text(), str(path))
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    found = set()
    for node in tree.body:
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:                  # a relative import: from the package ``level - 1`` levels up
                parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(parts + ([base] if base else []))
            targets = [f"{base}.{a.name}" for a in node.names]
            # `from uvms_wbc.model import hydrodynamics`: a submodule (its package is being imported anyway);
            # `from uvms_wbc.model import UVMS`: a name the package's __init__ defines or re-exports
            if any(t not in MODULES for t in targets) and base != "uvms_wbc":
                targets.append(base)
        else:
            continue
        found |= {t for t in targets if t in MODULES and t != name}
    return found


def test_no_source_file_is_over_450_lines():
    sources = [*PACKAGE.rglob("*.py"), *(ROOT / "cpp").rglob("*.cpp"), *(ROOT / "cpp").rglob("*.hpp")]
    long = {str(p.relative_to(ROOT)): n for p in sources if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert not long, f"over {MAX_LINES} lines: {long}"


def test_the_package_modules_import_one_way():
    graph = {name: _module_level_imports(name, path) for name, path in MODULES.items()}
    # a cycle: a module reachable from one of its own imports (packages import their children: skip those edges)
    def reach(start: str) -> set[str]:
        seen, todo = set(), [start]
        while todo:
            for nxt in graph[todo.pop()]:
                if nxt not in seen and not nxt.startswith(start + "."):
                    seen.add(nxt)
                    todo.append(nxt)
        return seen

    cycles = sorted(n for n in graph if n != "uvms_wbc" and n in reach(n))
    assert not cycles, f"modules on an import cycle: {cycles}"


def test_nothing_below_the_root_imports_the_roots_own_names():
    offenders = []
    for name, path in MODULES.items():
        if name == "uvms_wbc":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module == "uvms_wbc" and not node.level:
                offenders += [f"{name}: {a.name}" for a in node.names if f"uvms_wbc.{a.name}" not in MODULES
                              and a.name not in ("_core", "_sim")]
    assert not offenders, offenders


def test_no_module_level_getattr():
    def has_getattr(path: Path) -> bool:
        return any(isinstance(n, ast.FunctionDef) and n.name == "__getattr__" for n in ast.parse(path.read_text()).body)

    shims = [name for name, path in MODULES.items() if has_getattr(path)]
    assert not shims, shims
