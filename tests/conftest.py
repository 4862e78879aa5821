"""Test session set-up: headless rendering through EGL unless the caller chose a backend; the plan
embedding store in a fresh folder, so that no test reads vectors an earlier session left on disk."""

import os
import tempfile

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("COVLM_CACHE_DIR", tempfile.mkdtemp(prefix="covlm-cache-"))
