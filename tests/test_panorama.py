"""Panorama layout and InternVL dynamic tiling, checked against a literal copy of InternVL's rule."""

from __future__ import annotations

import numpy as np
import pytest

from covlm_mj.semantics import PALETTE, SemanticClass
from covlm_mj.vlm.panorama import (
    IMAGENET_MEAN,
    IMAGENET_STD,
    VIEW_NAMES,
    closest_grid,
    compose_class_panorama,
    compose_panorama,
    dynamic_tiles,
    panorama_pixel_values,
    to_pixel_values,
)


def internvl_grid(width: int, height: int, min_num: int = 1, max_num: int = 12, image_size: int = 448):
    """InternVL's `dynamic_preprocess` grid choice, written as in its README (reference for the tests)."""
    aspect_ratio = width / height
    target_ratios = set(
        (i, j)
        for n in range(min_num, max_num + 1)
        for i in range(1, n + 1)
        for j in range(1, n + 1)
        if i * j <= max_num and i * j >= min_num
    )
    target_ratios = sorted(target_ratios, key=lambda x: x[0] * x[1])
    best_ratio_diff = float("inf")
    best_ratio = (1, 1)
    area = width * height
    for ratio in target_ratios:
        target_aspect_ratio = ratio[0] / ratio[1]
        ratio_diff = abs(aspect_ratio - target_aspect_ratio)
        if ratio_diff < best_ratio_diff:
            best_ratio_diff = ratio_diff
            best_ratio = ratio
        elif ratio_diff == best_ratio_diff:
            if area > 0.5 * image_size * image_size * ratio[0] * ratio[1]:
                best_ratio = ratio
    return best_ratio


def expected_tiles(width: int, height: int, **kw) -> int:
    cols, rows = internvl_grid(width, height, **kw)
    return cols * rows + (cols * rows != 1)


def test_panorama_gives_twelve_tiles_plus_thumbnail():
    views = np.ones((6, 64, 128), np.uint8)
    pano = compose_panorama(views, H=448)
    assert pano.shape == (896, 2688, 3) and pano.dtype == np.uint8
    assert closest_grid(2688, 896) == (6, 2)
    tiles = dynamic_tiles(pano)
    assert tiles.shape == (13, 448, 448, 3)
    pv = panorama_pixel_values(views, H=448)
    assert pv.shape == (13, 3, 448, 448) and pv.dtype == np.float32


@pytest.mark.parametrize(
    "size",
    [(2688, 896), (448, 448), (896, 448), (1000, 300), (300, 1000), (640, 480), (1920, 1080), (100, 100),
     (1344, 448), (4000, 200), (50, 3000), (800, 533), (672, 448), (1200, 900), (168, 56), (336, 112)],
)  # fmt: skip
@pytest.mark.parametrize("max_tiles", [6, 12])
def test_tile_counts_match_internvl(size, max_tiles):
    width, height = size
    assert closest_grid(width, height, 448, 1, max_tiles) == internvl_grid(width, height, max_num=max_tiles)
    image = np.zeros((height, width, 3), np.uint8)
    tiles = dynamic_tiles(image, tile=56, max_tiles=max_tiles)  # small tiles: the grid rule uses tile=56 here
    cols, rows = internvl_grid(width, height, max_num=max_tiles, image_size=56)
    assert tiles.shape == (cols * rows + (cols * rows != 1), 56, 56, 3)


def test_exhaustive_grid_choice_on_a_size_sweep():
    for width in range(28, 3000, 97):
        for height in range(28, 1500, 89):
            assert closest_grid(width, height) == internvl_grid(width, height), (width, height)
    assert expected_tiles(448, 448) == 1  # one tile: no thumbnail


def test_small_panorama_picks_fewer_tiles_like_internvl():
    # Well below the tile size InternVL prefers the 3 x 1 grid (area tie-break): compose at the tile size.
    assert closest_grid(6 * 224, 2 * 224) == internvl_grid(6 * 224, 2 * 224) == (3, 1)


def test_tiles_are_row_major_and_thumbnail_last():
    image = np.zeros((2 * 10, 6 * 10, 3), np.uint8)
    for k in range(12):
        row, col = divmod(k, 6)
        image[row * 10 : (row + 1) * 10, col * 10 : (col + 1) * 10] = k
    tiles = dynamic_tiles(image, tile=10)
    assert tiles.shape == (13, 10, 10, 3)
    for k in range(12):
        assert (tiles[k] == k).all()
    assert tiles[12].shape == (10, 10, 3)


def test_no_thumbnail_option():
    assert dynamic_tiles(np.zeros((20, 60, 3), np.uint8), tile=10, thumbnail=False).shape[0] == 12


def test_pixel_values_normalisation():
    tiles = np.zeros((2, 4, 4, 3), np.uint8)
    tiles[1] = 255
    pv = to_pixel_values(tiles)
    assert pv.shape == (2, 3, 4, 4) and pv.dtype == np.float32
    np.testing.assert_allclose(pv[0, :, 0, 0], -IMAGENET_MEAN / IMAGENET_STD, rtol=1e-6)
    np.testing.assert_allclose(pv[1, :, 0, 0], (1 - IMAGENET_MEAN) / IMAGENET_STD, rtol=1e-6)
    np.testing.assert_allclose(pv[1, 0, 0, 0], (1 - 0.485) / 0.229, rtol=1e-6)
    np.testing.assert_allclose(pv[0, 2, 0, 0], -0.406 / 0.225, rtol=1e-6)


@pytest.mark.parametrize("k", range(6))
def test_layout_puts_each_view_in_place(k):
    H = 32
    views = np.full((6, 16, 24), SemanticClass.ROAD, np.uint8)
    views[k] = SemanticClass.VEHICLE
    ids = compose_class_panorama(views, H)
    assert ids.shape == (2 * H, 6 * H)
    row, col = divmod(k, 3)
    block = (slice(row * H, (row + 1) * H), slice(col * 2 * H, (col + 1) * 2 * H))
    assert (ids[block] == SemanticClass.VEHICLE).all()
    assert (ids == SemanticClass.VEHICLE).sum() == 2 * H * H
    rgb = compose_panorama(views, H, labels=False)
    assert (rgb[block] == PALETTE[6]).all()
    assert (rgb[0 if row else H, col * 2 * H] == PALETTE[1]).all()  # the other row is still road


def test_nearest_resize_keeps_class_ids():
    rng = np.random.default_rng(0)
    views = rng.integers(0, 12, (6, 64, 128), dtype=np.uint8)
    ids = compose_class_panorama(views, 100)
    assert set(np.unique(ids)) <= set(range(12))
    assert (compose_class_panorama(views, 64) == np.block([[*views[:3]], [*views[3:]]])).all()


def test_labels_are_drawn_in_each_view_and_stay_local():
    H = 448
    views = np.full((6, 64, 128), SemanticClass.ROAD, np.uint8)
    plain = compose_panorama(views, H, labels=False)
    labelled = compose_panorama(views, H, labels=True)
    changed = (plain != labelled).any(-1)
    assert len(VIEW_NAMES) == 6
    for k in range(6):
        row, col = divmod(k, 3)
        view = changed[row * H : (row + 1) * H, col * 2 * H : (col + 1) * 2 * H]
        assert view[: H // 8, :H].any()  # a label in the top-left corner
        assert view.mean() < 0.05  # small
        assert not view[H // 4 :].any()
    white = (labelled == 255).all(-1) & changed
    dark = (labelled < 40).all(-1) & changed
    assert white.any() and dark.any()  # white text, dark outline


def test_rejects_bad_shapes():
    with pytest.raises(ValueError):
        compose_panorama(np.zeros((5, 8, 8), np.uint8))
    with pytest.raises(ValueError):
        dynamic_tiles(np.zeros((8, 8), np.uint8))


def test_colour_panorama_is_palette_of_class_panorama():
    rng = np.random.default_rng(1)
    views = rng.integers(0, 12, (6, 48, 80), dtype=np.uint8)
    for H in (32, 100):
        assert (compose_panorama(views, H, labels=False) == PALETTE[compose_class_panorama(views, H)]).all()


def test_class_fraction_input_counts_the_share_of_each_class():
    import cv2

    from covlm_mj.vlm.panorama import N_CLASSES, class_fraction_panorama, class_pixel_values

    views = np.random.default_rng(1).integers(0, N_CLASSES, (6, 64, 128), dtype=np.uint8)
    fast = class_fraction_panorama(views, 32)  # whole 2 x 2 blocks: the bincount path
    eye = np.eye(N_CLASSES, dtype=np.float32)
    for k in range(6):
        row, col = divmod(k, 3)
        ref = cv2.resize(eye[views[k]], (64, 32), interpolation=cv2.INTER_AREA)
        assert np.allclose(fast[row * 32 : (row + 1) * 32, col * 64 : (col + 1) * 64], ref)
    assert np.allclose(fast.sum(-1), 1.0)
    odd = class_fraction_panorama(views[:, :48, :96], 32)  # not whole blocks: the resize path
    assert odd.shape == (64, 192, N_CLASSES) and np.allclose(odd.sum(-1), 1.0, atol=1e-5)
    x = class_pixel_values(views, 32)
    assert x.shape == (13, N_CLASSES, 32, 32) and x.dtype == np.float32
    assert x.transpose(0, 2, 3, 1).flags.c_contiguous  # channels-last memory: stacked without reordering


def test_two_moment_input_stacks_this_moment_then_the_previous_one():
    import pytest

    from covlm_mj.vlm.panorama import N_CLASSES, class_frames, class_input, class_pixel_values

    rng = np.random.default_rng(3)
    now, before = rng.integers(0, N_CLASSES, (2, 6, 64, 128), dtype=np.uint8)
    x = class_pixel_values(now, 32, previous=before)
    assert x.shape == (13, 2 * N_CLASSES, 32, 32)
    assert (x[:, :N_CLASSES] == class_pixel_values(now, 32)).all()
    assert (x[:, N_CLASSES:] == class_pixel_values(before, 32)).all()
    assert [class_frames(c) for c in (3, N_CLASSES, 2 * N_CLASSES)] == [0, 1, 2]
    assert [class_input(c) for c in (12, 24, 15, 30)] == [(1, 12), (2, 12), (1, 15), (2, 15)]
    with pytest.raises(ValueError, match="num_channels 5: expected 3 \\(RGB\\), 15 or 30, 12 or 24"):
        class_frames(5)


def test_whole_block_shrinks_of_float_images_equal_opencvs_area_resize():
    import cv2

    from covlm_mj.vlm.panorama import _cv_resize, _resize

    image = np.random.default_rng(2).random((128, 384, 12), dtype=np.float32)
    for width, height in ((64, 64), (192, 32), (384, 64)):  # the class input's thumbnail and others
        ref = _cv_resize(image, width, height, cv2.INTER_AREA)
        assert np.allclose(_resize(image, width, height), ref, atol=1e-6)
    odd = _resize(image, 100, 50)  # not whole blocks: OpenCV's own
    assert np.array_equal(odd, _cv_resize(image, 100, 50, cv2.INTER_AREA))
