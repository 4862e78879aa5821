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


NUM_CLASSES = len(SemanticClass)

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
    ],
    dtype=np.uint8,
)


def colorize(class_image: np.ndarray) -> np.ndarray:
    """Map an (H, W) uint8 class image to an (H, W, 3) RGB image with :data:`PALETTE`."""
    return PALETTE[class_image]
