"""The VLM shipped in the package: where it is found, that it is results/vlm/model, and how result files
name a VLM (folder and weights' SHA-256)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from covlm_mj.vlm.backends.label_offsets import save_label_offsets
from covlm_mj.vlm.config import GuidanceConfig
from covlm_mj.vlm.shipped import SHIPPED, resolve_model, shipped_model_dir, vlm_identity, weights_sha256

RESULTS_MODEL = Path(__file__).resolve().parents[1] / "results" / "vlm" / "model"


def test_no_model_or_shipped_means_the_packaged_folder_and_others_pass_through():
    folder = shipped_model_dir()
    assert resolve_model(None) == resolve_model(SHIPPED) == resolve_model("") == str(folder)
    assert {"config.json", "model.safetensors", "tokenizer.json"} <= {p.name for p in folder.iterdir()}
    assert sum(p.stat().st_size for p in folder.iterdir()) < 6e6  # "under 5 MB" of weights, small configs
    assert resolve_model("org/name") == "org/name" and resolve_model("/abs/m") == "/abs/m"


@pytest.mark.skipif(not (RESULTS_MODEL / "model.safetensors").is_file(), reason="outside the checkout")
def test_the_packaged_model_is_the_one_results_vlm_documents():
    """The package ships exactly results/vlm/model's weights and configs (the copy cannot drift)."""
    for f in shipped_model_dir().iterdir():
        assert f.read_bytes() == (RESULTS_MODEL / f.name).read_bytes(), f.name
    assert weights_sha256(shipped_model_dir()) == weights_sha256(RESULTS_MODEL)


def test_weights_hash_follows_the_bytes_and_is_none_without_weights(tmp_path):
    copy = tmp_path / "m"
    shutil.copytree(shipped_model_dir(), copy)
    before = weights_sha256(copy)
    assert before is not None and len(before) == 64 and before == weights_sha256(shipped_model_dir())
    data = bytearray((copy / "model.safetensors").read_bytes())
    data[-1] ^= 1
    (copy / "model.safetensors").write_bytes(bytes(data))
    assert weights_sha256(copy) != before
    (copy / "model.safetensors").unlink()
    assert weights_sha256(copy) is None and weights_sha256("org/name") is None


def test_vlm_identity_names_the_backend_and_for_hf_the_folder_and_its_hash(tmp_path):
    assert vlm_identity(None) is None
    seg = vlm_identity(GuidanceConfig(backend="seg", reasoner="v2"))
    assert seg == {"backend": "seg", "reasoner": "v2", "model": None}
    default = vlm_identity(GuidanceConfig(backend="hf"))
    assert default["shipped"] is True and Path(default["model"]) == shipped_model_dir().resolve()
    assert default["weights_sha256"] == weights_sha256(shipped_model_dir())
    other = tmp_path / "other"
    shutil.copytree(shipped_model_dir(), other)
    mine = vlm_identity(GuidanceConfig(backend="hf", model=str(other)))
    assert mine["shipped"] is False and mine["model"] == str(other.resolve())
    assert mine["weights_sha256"] == default["weights_sha256"]  # same bytes, same hash, wherever they are
    assert default["label_offsets"] == mine["label_offsets"] == {}  # the shipped model is not adjusted
    save_label_offsets(other, {"SLOW": 0.75})
    assert vlm_identity(GuidanceConfig(backend="hf", model=str(other)))["label_offsets"] == {"SLOW": 0.75}
    hub = vlm_identity(GuidanceConfig(backend="hf", model="org/name"))
    assert hub["model"] == "org/name" and hub["weights_sha256"] is None and hub["shipped"] is False
