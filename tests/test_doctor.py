"""`covlm doctor` as a user runs it (its own process): EGL found with its renderer, the embedder loaded
offline, and a missing libOSMesa or a wrong PYOPENGL_PLATFORM diagnosed with the line that fixes it."""

from __future__ import annotations

import ctypes.util
import json
import os
import subprocess
import sys

from hide_libs import hiding_env

from covlm_mj.bench import doctor


def _doctor(*args: str, **env: str | None) -> subprocess.CompletedProcess:
    """`covlm doctor ARGS` in a fresh interpreter with `env` applied (None removes a variable)."""
    full = {k: v for k, v in {**os.environ, "PYOPENGL_PLATFORM": None, **env}.items() if v is not None}
    cmd = [sys.executable, "-m", "covlm_mj.cli.main", "doctor", *args]
    return subprocess.run(cmd, env=full, capture_output=True, text=True, timeout=600)


def _checks(proc: subprocess.CompletedProcess) -> dict[tuple[str, str], dict]:
    report = json.loads(proc.stdout)
    return {(c["section"], c["name"]): c for c in report["checks"]}


def test_doctor_reports_egl_renderer_versions_and_embedder():
    proc = _doctor("--json", MUJOCO_GL="egl")
    assert proc.returncode == 0, proc.stdout + proc.stderr[-2000:]
    checks = _checks(proc)
    egl = checks["gl", "egl"]
    assert egl["ok"] and egl["required"] and egl["data"]["drew"]
    assert egl["data"]["renderer"] and not egl["data"]["renderer"].startswith("unknown")
    assert egl["data"]["renderer"] in egl["detail"]
    for name in ("python", *doctor.PACKAGES):
        assert checks["packages", name]["ok"], name
    assert checks["environment", "MUJOCO_GL"]["detail"] == "egl"
    assert checks["environment", "torch threads"]["data"]["threads"] >= 1
    embedder = checks["embedder", "MiniLM"]
    assert embedder["ok"] and embedder["data"]["dim"] == 384, embedder


def test_doctor_diagnoses_missing_osmesa(tmp_path):
    """libOSMesa hidden from every process doctor starts, installed here or not."""
    hidden = hiding_env(tmp_path / "shim", "OSMesa")
    proc = _doctor("--no-embedder", MUJOCO_GL="osmesa", **hidden)
    assert proc.returncode == 1, proc.stdout + proc.stderr[-2000:]
    lines = proc.stdout.splitlines()
    at = next(i for i, x in enumerate(lines) if "osmesa (selected):" in x)
    assert lines[at].split()[0] == "FAIL" and "libOSMesa.so not found" in lines[at]
    assert (
        lines[at + 1].strip() == "fix: apt-get install libosmesa6 (or export MUJOCO_GL=egl, which works here)"
    )
    assert "not ready: osmesa" in proc.stdout
    egl = next(x for x in lines if x.split()[1:2] == ["egl:"])
    assert egl.split()[0] == "ok" and "OpenGL" in egl


def test_doctor_flags_a_pyopengl_platform_for_the_other_backend():
    proc = _doctor("--json", "--no-embedder", MUJOCO_GL="egl", PYOPENGL_PLATFORM="osmesa")
    assert proc.returncode == 1, proc.stdout + proc.stderr[-2000:]
    check = _checks(proc)["gl", "egl as set here"]
    assert not check["ok"] and "PYOPENGL_PLATFORM is 'osmesa'" in check["detail"]
    assert check["fix"] == "unset PYOPENGL_PLATFORM (or export PYOPENGL_PLATFORM=egl)"


def test_gl_fix_lines(monkeypatch):
    monkeypatch.setattr(ctypes.util, "find_library", lambda name: None)
    assert doctor.gl_fix("osmesa", {}, []) == "apt-get install libosmesa6"
    assert doctor.gl_fix("egl", {}, ["osmesa"]).startswith(
        "apt-get install libegl1 (or export MUJOCO_GL=osmesa"
    )
    monkeypatch.undo()
    if ctypes.util.find_library("EGL") is not None:
        fix = doctor.gl_fix("egl", {"PYOPENGL_PLATFORM": "x11"}, [])
        assert fix == "unset PYOPENGL_PLATFORM (or export PYOPENGL_PLATFORM=egl)"
    name, check = doctor.selected_backend({"MUJOCO_GL": "vulkan"})
    assert not check.ok and check.required and check.fix == "export MUJOCO_GL=egl"
    name, check = doctor.selected_backend({})
    assert name == "egl" and check.ok and check.fix == "export MUJOCO_GL=egl"
