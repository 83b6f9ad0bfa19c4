"""Where the package's data files are, found one way: the model files through
:func:`uvms_wbc.model.loader.model_dir` (``models/`` of the repository, shipped in the wheel as
``uvms_wbc/_models``) and the scenarios in ``uvms_wbc/scenarios``, inside the package."""

from __future__ import annotations

from pathlib import Path

from uvms_wbc.exceptions import ModelFileError
from uvms_wbc.model.loader import model_dir


def model_file(name: str) -> Path:
    """A shipped model file by name (``uvms.urdf``, ``uvms.toml``, ``vision.toml``, ...)."""
    path = model_dir() / name
    if not path.is_file():
        raise ModelFileError(f"no shipped model file '{name}' in {model_dir()}")
    return path


def scenarios_dir() -> Path:
    """The folder of the shipped scenarios."""
    return Path(__file__).resolve().parent / "scenarios"
