"""Where the shipped data lives: towns, eval routes, scenarios (``covlm_mj.assets``) and training presets
(``covlm_mj.configs``), found through importlib.resources so a wheel and a source checkout read the same."""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path


def _package_dir(package: str) -> Path:
    """The folder of a data package; the package is installed as plain files (wheel or editable)."""
    return Path(str(files(package)))


def assets_dir(kind: str) -> Path:
    """A folder of shipped assets: ``towns``, ``eval_routes`` or ``scenarios``."""
    return _package_dir("covlm_mj.assets") / kind


def configs_dir() -> Path:
    """The folder of the shipped training presets (``paper.yaml``, ``fast.yaml``)."""
    return _package_dir("covlm_mj.configs")
