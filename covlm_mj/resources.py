"""Where the shipped data lives: towns, eval routes, scenarios, the shipped VLM (``covlm_mj.assets``) and
training presets (``covlm_mj.configs``). Installed (a wheel), they are subpackages of covlm_mj, found
through importlib.resources. In a source tree they are the top-level ``assets/`` and ``configs/`` beside
the imported ``covlm_mj/``: a git worktree pinned at another commit (``PYTHONPATH=WORKTREE``) then reads
its own data, not the editable install's checkout that importlib's finder would map them to."""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

PACKAGE_ROOT = Path(__file__).resolve().parent


def _package_dir(package: str) -> Path:
    """The folder of a data package (``covlm_mj.assets``, ``covlm_mj.configs``): inside the imported
    covlm_mj when it is there (a wheel), else beside it in its source tree, else where importlib finds it."""
    parts = package.split(".")[1:]
    inside = PACKAGE_ROOT.joinpath(*parts)
    if inside.is_dir():
        return inside
    tree = PACKAGE_ROOT.parent
    beside = tree.joinpath(*parts)
    if beside.is_dir() and (tree / "pyproject.toml").is_file():
        return beside
    return Path(str(files(package)))


def assets_dir(kind: str) -> Path:
    """A folder of shipped assets: ``towns``, ``eval_routes``, ``scenarios`` or ``vlm``."""
    return _package_dir("covlm_mj.assets") / kind


def configs_dir() -> Path:
    """The folder of the shipped training presets (``paper.yaml``, ``fast.yaml``)."""
    return _package_dir("covlm_mj.configs")
