"""Semantic classes shared by every layer: fixed ids (DESIGN.md) and a CARLA-like palette."""

from __future__ import annotations

from enum import IntEnum

import numpy as np


class SemanticClass(IntEnum):
    """Semantic class ids carried by every geom (``geom_user[:, 0]``) and every segmentation pixel."""

    NONE = 0
    ROAD = 1
    LANE_MARKING = 2
    SIDEWALK = 3
    BUILDING = 4
    VEGETATION = 5
    VEHICLE = 6
    PEDESTRIAN = 7
    POLE = 8
    STATIC_OBSTACLE = 9
    TERRAIN = 10
    EGO = 11
    LIGHT_RED = 12  # the lit face of a traffic light, by its state (its pole and housing are POLE)
    LIGHT_YELLOW = 13
    LIGHT_GREEN = 14


NUM_CLASSES = len(SemanticClass)
#: The classes a policy's camera sees by default: a lamp counts as POLE there, as in CARLA's semantic
#: camera, whose traffic-light class carries no state (EnvConfig.seg_light_states shows the state).
BASE_CLASSES = 12
LIGHT_CLASSES = (SemanticClass.LIGHT_RED, SemanticClass.LIGHT_YELLOW, SemanticClass.LIGHT_GREEN)
#: class id -> the class a policy camera without light states sees
BASE_CLASS_OF = np.array([*range(BASE_CLASSES), *(int(SemanticClass.POLE),) * len(LIGHT_CLASSES)], np.uint8)

#: RGB colour per class id, close to CARLA's CityScapes palette.
PALETTE = np.array(
    [
        (0, 0, 0),  # none / sky
        (128, 64, 128),  # road
        (157, 234, 50),  # lane marking
        (244, 35, 232),  # sidewalk
        (70, 70, 70),  # building
        (107, 142, 35),  # vegetation
        (0, 0, 142),  # vehicle
        (220, 20, 60),  # pedestrian
        (220, 220, 0),  # traffic sign / light / pole
        (250, 170, 30),  # static obstacle (cones, barriers)
        (152, 251, 152),  # terrain / grass
        (255, 255, 255),  # ego
        (255, 0, 0),  # traffic light: red lamp
        (255, 200, 0),  # traffic light: yellow lamp
        (0, 230, 60),  # traffic light: green lamp
    ],
    dtype=np.uint8,
)


def colorize(class_image: np.ndarray) -> np.ndarray:
    """Map an (H, W) uint8 class image to an (H, W, 3) RGB image with :data:`PALETTE`."""
    return PALETTE[class_image]
