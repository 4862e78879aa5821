"""Post-hoc logit adjustment of the constrained choice: an offset per meta-action label, added to the
labels' log-probabilities before their argmax (Menon et al., 2021, "Long-tail learning via logit
adjustment"). A model imitating the oracle says its rare labels (SLOW) less often than the oracle does;
an offset chosen on a validation town corrects that without retraining. The offsets live beside the
weights (`covlm_choice.json` in the model folder), so every use of the model applies them.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from covlm_mj.atomic import atomic_write
from covlm_mj.vlm.meta_actions import MetaAction

CHOICE_FILE = "covlm_choice.json"


def load_label_offsets(model: str | Path | None) -> np.ndarray:
    """(5,) float offsets in MetaAction order from the model folder's CHOICE_FILE; zeros without one
    (a Hub id, or a folder without the file). A bad file is a ValueError naming the key or value."""
    offsets = np.zeros(len(MetaAction))
    path = Path(model).expanduser() / CHOICE_FILE if model else None
    if path is None or not path.is_file():
        return offsets
    try:
        given = json.loads(path.read_text())["label_offsets"]
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise ValueError(f"{path}: no readable 'label_offsets' ({type(err).__name__}: {err})") from None
    names = [a.name for a in MetaAction]
    for name, value in dict(given).items():
        if name not in names:
            raise ValueError(f"{path}: unknown label {name!r} in label_offsets; allowed: {', '.join(names)}")
        if not isinstance(value, int | float) or not math.isfinite(value):
            raise ValueError(f"{path}: label_offsets[{name!r}] = {value!r} is not a finite number")
        offsets[names.index(name)] = float(value)
    return offsets


def save_label_offsets(model: str | Path, offsets: dict[str, float], note: str = "") -> Path:
    """Write the offsets (label name -> log-probability offset) into the model folder, atomically."""
    path = Path(model).expanduser() / CHOICE_FILE
    text = json.dumps({"label_offsets": offsets, "note": note}, indent=2) + "\n"
    atomic_write(path, lambda p: Path(p).write_text(text))
    return path


def offset_for_recall(scores: np.ndarray, is_label: np.ndarray, label: MetaAction, target: int) -> float:
    """The smallest offset b >= 0 on `label` at which at least `target` of the moments where the oracle
    said `label` (`is_label`) choose it, given each moment's (5,) label scores; inf when even every such
    moment would not reach `target` (moments without scores, -inf rows, never count). Ties go to the lower
    MetaAction index, as numpy's argmax does."""
    k = int(label)
    rows = np.asarray(scores, np.float64)[np.asarray(is_label, bool)]
    if target <= 0:
        return 0.0
    if target > len(rows):
        return math.inf
    others = np.delete(rows, k, axis=1)
    lower = others[:, :k].max(axis=1) if k else np.full(len(rows), -np.inf)  # must beat these strictly
    higher = others[:, k:].max(axis=1) if k < len(MetaAction) - 1 else np.full(len(rows), -np.inf)
    with np.errstate(invalid="ignore"):
        need = np.maximum(np.maximum(_above(rows[:, k], lower), higher - rows[:, k]), 0.0)
    need[~np.isfinite(rows[:, k])] = math.inf  # a moment without scores (a fallback) never turns
    return float(np.sort(need)[target - 1])  # each moment turns to `label` from its `need` on


def _above(score: np.ndarray, lower: np.ndarray) -> np.ndarray:
    """The smallest offsets b with score + b > lower in floating point (-inf where lower is -inf)."""
    b = np.nextafter(lower - score, np.inf)
    for _ in range(4):  # the sum rounds: step up until it lands strictly above
        short = np.isfinite(lower) & (score + b <= lower)
        if not short.any():
            break
        b[short] = np.nextafter(b[short], np.inf)
    return b
