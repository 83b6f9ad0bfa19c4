"""Docstring coverage of the public API: every public module, class, function, method and property of the
modules the API reference documents (docs/_ext/uvms_docs.py's API table) has a docstring (an override inherits
its base's). The figure: ``python tests/test_docstring_coverage.py``."""

from __future__ import annotations

import ast
import dataclasses
import importlib
import inspect
import pkgutil
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def api_packages() -> list[str]:
    """The API table's names, read from the docs extension without importing Sphinx."""
    tree = ast.parse((ROOT / "docs" / "_ext" / "uvms_docs.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.AnnAssign | ast.Assign):
            target = node.target if isinstance(node, ast.AnnAssign) else node.targets[0]
            if isinstance(target, ast.Name) and target.id == "API":
                return list(ast.literal_eval(node.value))
    raise AssertionError("no API table in docs/_ext/uvms_docs.py")


def api_modules() -> list[str]:
    """Every public module of the API table's packages (as the docs extension walks them)."""
    out = []
    for name in api_packages():
        mod = importlib.import_module(name)
        out.append(name)
        if name != "uvms_wbc" and hasattr(mod, "__path__"):
            out += [i.name for i in pkgutil.walk_packages(mod.__path__, prefix=name + ".")
                    if not any(part.startswith("_") for part in i.name.split("."))]
    return out


def public_objects() -> dict[str, bool]:
    """Qualified name -> has a docstring, for every public object the API reference shows."""
    seen: dict[str, bool] = {}
    for modname in api_modules():
        mod = importlib.import_module(modname)
        seen[modname] = bool(inspect.getdoc(mod))
        for name, obj in vars(mod).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != modname:
                continue
            if not (inspect.isclass(obj) or inspect.isfunction(obj)):
                continue
            seen[f"{modname}.{name}"] = bool(inspect.getdoc(obj))
            if inspect.isclass(obj):
                fields = {f.name for f in dataclasses.fields(obj)} if dataclasses.is_dataclass(obj) else set()
                for attr, member in vars(obj).items():
                    if attr.startswith("_") or attr in fields:      # a field's default is not a method
                        continue
                    if isinstance(member, property | staticmethod | classmethod) or inspect.isfunction(member):
                        seen[f"{modname}.{name}.{attr}"] = bool(inspect.getdoc(getattr(obj, attr, member))
                                                                or inspect.getdoc(member))
    return seen


def test_every_public_object_has_a_docstring():
    seen = public_objects()
    assert len(seen) > 500                                 # the walk found the API
    missing = sorted(name for name, documented in seen.items() if not documented)
    assert missing == [], f"{len(missing)} of {len(seen)} public objects have no docstring"


if __name__ == "__main__":
    seen = public_objects()
    done = sum(seen.values())
    print(f"docstring coverage of the public API: {done}/{len(seen)} = {100.0 * done / len(seen):.1f} %")
    for name in sorted(n for n, d in seen.items() if not d):
        print("  missing:", name)
