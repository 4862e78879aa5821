"""The CO-CoT VLM shipped in the package, and what names a VLM in result files.

The shipped model is `results/vlm/model` (a tiny InternVL trained by `covlm vlm train`, about 5 MB), copied
into `covlm_mj.assets.vlm` so that `--backend hf` works from an installed wheel without a path. A result
file names the VLM it ran by folder (or Hub id) and by the SHA-256 of its weight files."""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

from covlm_mj.resources import assets_dir
from covlm_mj.vlm.backends.label_offsets import load_label_offsets
from covlm_mj.vlm.config import GuidanceConfig
from covlm_mj.vlm.meta_actions import MetaAction

SHIPPED = "shipped"  # `--model shipped`: the packaged model (also the hf backend's default)
WEIGHT_GLOBS = ("*.safetensors", "*.bin", "*.pt")


def shipped_model_dir() -> Path:
    """The folder of the packaged model (a wheel's site-packages or the checkout's assets/vlm)."""
    return assets_dir("vlm")


def resolve_model(model: str | None) -> str:
    """The hf backend's model: a Hub id or folder as given, the packaged model for None or `shipped`."""
    return str(shipped_model_dir()) if model in (None, "", SHIPPED) else str(model)


def weights_sha256(folder: Path | str) -> str | None:
    """SHA-256 over a model folder's weight files (name and bytes, in name order); None for a folder
    without weights or a path that is not a folder (a Hub id, a served model's name)."""
    path = Path(folder).expanduser()
    files = sorted({f for g in WEIGHT_GLOBS for f in path.glob(g)}) if path.is_dir() else []
    if not files:
        return None
    digest = hashlib.sha256()
    for f in files:
        digest.update(f.name.encode())
        with open(f, "rb") as stream:
            for block in iter(lambda: stream.read(1 << 20), b""):
                digest.update(block)
    return digest.hexdigest()


def vlm_identity(cfg: GuidanceConfig | None) -> dict[str, Any] | None:
    """What guided a run, for metrics.json: the backend, the rules (seg, oracle) or the model (hf:
    its folder, resolved, its weights' SHA-256 and the label offsets its choice applies; openai: the
    served name and URL). None: no VLM."""
    if cfg is None:
        return None
    out: dict[str, Any] = {"backend": cfg.backend, "reasoner": cfg.reasoner, "model": None}
    if cfg.backend == "hf":
        model = resolve_model(cfg.model)
        local = Path(model).expanduser()
        out["model"] = str(local.resolve()) if local.is_dir() else model
        out["shipped"] = local.is_dir() and local.resolve() == shipped_model_dir().resolve()
        out["weights_sha256"] = weights_sha256(local)
        offsets = load_label_offsets(model)  # zeros for a Hub id or a folder without offsets
        out["label_offsets"] = {a.name: float(v) for a, v in zip(MetaAction, offsets, strict=True) if v}
    elif cfg.backend == "openai":
        out.update(model=cfg.model, base_url=cfg.base_url)
    return out
