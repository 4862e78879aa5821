"""Where the data is read from: a source tree reads its own assets/ and configs/, so that a git worktree
pinned at another commit (the experiments' `PYTHONPATH=WORKTREE`) does not read the editable install's."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import covlm_mj
from covlm_mj.resources import assets_dir, configs_dir

REPO = Path(covlm_mj.__file__).resolve().parent.parent


def test_this_checkout_reads_its_own_top_level_folders():
    assert assets_dir("towns") == REPO / "assets" / "towns" and configs_dir() == REPO / "configs"
    assert (assets_dir("scenarios") / "default.yaml").is_file() and (configs_dir() / "fast.yaml").is_file()


def test_a_second_source_tree_on_pythonpath_reads_its_own_data(tmp_path):
    tree = tmp_path / "worktree"
    (tree / "covlm_mj").mkdir(parents=True)
    shutil.copy(REPO / "covlm_mj" / "resources.py", tree / "covlm_mj" / "resources.py")
    (tree / "covlm_mj" / "__init__.py").write_text("")
    (tree / "pyproject.toml").write_text("[project]\nname = 'covlm-mj'\n")
    for folder in ("assets/scenarios", "configs"):
        (tree / folder).mkdir(parents=True)
    code = (
        "from covlm_mj.resources import assets_dir as a, configs_dir as c; print(a('scenarios')); print(c())"
    )
    env = {**os.environ, "PYTHONPATH": str(tree)}
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True, cwd=tmp_path
    )
    assert out.stdout.split() == [str(tree / "assets" / "scenarios"), str(tree / "configs")]
