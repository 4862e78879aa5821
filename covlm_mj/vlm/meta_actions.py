"""The five meta-actions of the paper's Table I (highway-env's DiscreteMetaAction vocabulary)."""

from __future__ import annotations

from enum import IntEnum

import numpy as np


class MetaAction(IntEnum):
    """High-level ego decision that the VLM's plan is converted to (the paper spells IDLE as IDEL)."""

    SLOW = 0
    FAST = 1
    LEFT = 2
    RIGHT = 3
    IDLE = 4


#: Table I: what each meta-action means; also the texts embedded as prototypes for the consistency loss.
DESCRIPTIONS: dict[MetaAction, str] = {
    MetaAction.SLOW: "reduce speed or keep a lower velocity",
    MetaAction.FAST: "accelerate or keep a higher speed",
    MetaAction.LEFT: "steer or move to the left",
    MetaAction.RIGHT: "steer or move to the right",
    MetaAction.IDLE: "keep the current state",
}

NUM_META_ACTIONS = len(MetaAction)


def one_hot(action: MetaAction | int) -> np.ndarray:
    """The meta-action as a float32 one-hot vector of length 5 (the paper's m_t)."""
    out = np.zeros(NUM_META_ACTIONS, np.float32)
    out[int(action)] = 1.0
    return out
