"""The VLM's image: six class views composed into one 6H x 2H panorama, and InternVL's dynamic tiling.

Paper Sec. III-B: each view is resized to 2H x H (width x height) and the six are laid out 3 wide x 2 high
(front-left, front, front-right over rear-left, rear, rear-right), so the panorama is 6H x 2H; InternVL's
dynamic resolution cuts it into 12 tiles of H x H plus one thumbnail (13 tiles, 256 tokens each at
H = 448). The tiling is our numpy/cv2 port of InternVL's `dynamic_preprocess` so that no torchvision or
PIL is needed: `to_pixel_values(dynamic_tiles(compose_panorama(views)))` is what the model eats.
"""

from __future__ import annotations

from functools import lru_cache

import cv2
import numpy as np

from covlm_mj.semantics import BASE_CLASS_OF, BASE_CLASSES, NUM_CLASSES, PALETTE

#: Rig order of `Query.views` (and of the panorama, row-major).
VIEW_NAMES = ("front_left", "front", "front_right", "rear_left", "rear", "rear_right")
#: How the views are labelled on the panorama (the words the prompts use).
VIEW_LABELS = ("front-left", "front", "front-right", "rear-left", "rear", "rear-right")

IMAGENET_MEAN = np.array([0.485, 0.456, 0.406], np.float32)
IMAGENET_STD = np.array([0.229, 0.224, 0.225], np.float32)


def _check_views(views: np.ndarray) -> np.ndarray:
    views = np.asarray(views)
    if views.ndim != 3 or views.shape[0] != len(VIEW_NAMES):
        raise ValueError(f"expected (6, h, w) class views, got shape {views.shape}")
    return views.astype(np.uint8, copy=False)


def _layout(views: np.ndarray, H: int, out: np.ndarray) -> np.ndarray:
    """Resize each view (nearest) to 2H x H into its slot of `out`: row-major, 3 wide x 2 high."""
    for k, view in enumerate(views):
        row, col = divmod(k, 3)
        slot = out[row * H : (row + 1) * H, col * 2 * H : (col + 1) * 2 * H]
        slot[...] = (
            view
            if view.shape[:2] == (H, 2 * H)
            else cv2.resize(view, (2 * H, H), interpolation=cv2.INTER_NEAREST)
        )
    return out


def compose_class_panorama(views: np.ndarray, H: int = 448) -> np.ndarray:
    """The (2H, 6H) panorama of class ids: each view resized (nearest) to 2H x H, laid out 3 x 2."""
    return _layout(_check_views(views), H, np.empty((2 * H, 6 * H), np.uint8))


@lru_cache(maxsize=64)
def _label_masks(
    text: str, x: int, y: int, H: int
) -> tuple[tuple[int, int, int, int], np.ndarray, np.ndarray]:
    """Where a camera name goes, its outline's darkening factor and the text's alpha (cached per size)."""
    scale = max(0.3, H / 560.0)
    pad = max(1, round(H / 224))
    (tw, th), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
    x0, y0 = max(x - 2 * pad, 0), max(y - th - 2 * pad, 0)
    x1, y1 = x + tw + 2 * pad, y + base + 2 * pad
    mask = np.zeros((y1 - y0, x1 - x0), np.uint8)
    cv2.putText(mask, text, (x - x0, y - y0), cv2.FONT_HERSHEY_SIMPLEX, scale, 255, pad, cv2.LINE_AA)
    outline = cv2.dilate(mask, np.ones((2 * pad + 1, 2 * pad + 1), np.uint8))
    keep = (1.0 - outline[..., None] / 255.0).astype(np.float32)
    alpha = (mask[..., None] / 255.0).astype(np.float32)
    return (x0, y0, x1, y1), keep, alpha


def _label(image: np.ndarray, text: str, x: int, y: int, H: int) -> None:
    """Write a small white camera name with a dark outline at (x, y) (its baseline-left corner).

    The outline is a dilated text mask: OpenCV 5's `putText` ignores `thickness`, so the classic
    "thick black text under thin white text" trick draws no outline there.
    """
    (x0, y0, x1, y1), keep, alpha = _label_masks(text, x, y, H)
    h, w = min(y1, image.shape[0]) - y0, min(x1, image.shape[1]) - x0
    keep, alpha = keep[:h, :w], alpha[:h, :w]
    region = image[y0 : y0 + h, x0 : x0 + w].astype(np.float32)
    region *= keep  # dark outline
    image[y0 : y0 + h, x0 : x0 + w] = (region * (1.0 - alpha) + 255.0 * alpha).round().astype(np.uint8)


def compose_panorama(views: np.ndarray, H: int = 448, labels: bool = True) -> np.ndarray:
    """The (2H, 6H, 3) uint8 RGB panorama: views coloured with PALETTE, each labelled with its camera name."""
    views = _check_views(views)
    if views[0].size <= 2 * H * H:  # colour the views (few pixels), then resize: same as nearest on ids
        pano = _layout(PALETTE[views], H, np.empty((2 * H, 6 * H, 3), np.uint8))
    else:  # shrinking: resize the ids, then colour the smaller panorama
        pano = PALETTE[compose_class_panorama(views, H)]
    if labels:
        margin = max(2, H // 40)
        baseline = margin + round(22 * max(0.3, H / 560.0))
        for k, text in enumerate(VIEW_LABELS):
            row, col = divmod(k, 3)
            view = pano[row * H : (row + 1) * H, col * 2 * H : (col + 1) * 2 * H]  # a view: clipped to it
            _label(view, text, margin, baseline, H)
    return pano


def target_ratios(min_tiles: int = 1, max_tiles: int = 12) -> list[tuple[int, int]]:
    """InternVL's candidate grids (columns, rows) with min <= i*j <= max, in InternVL's order (by area)."""
    ratios = {
        (i, j)
        for n in range(min_tiles, max_tiles + 1)
        for i in range(1, n + 1)
        for j in range(1, n + 1)
        if min_tiles <= i * j <= max_tiles
    }
    return sorted(ratios, key=lambda r: r[0] * r[1])


def closest_grid(
    width: int, height: int, tile: int = 448, min_tiles: int = 1, max_tiles: int = 12
) -> tuple[int, int]:
    """InternVL's `find_closest_aspect_ratio`: grid nearest the image's aspect; ties to larger areas."""
    aspect = width / height
    best_diff, best = float("inf"), (1, 1)
    area = width * height
    for cols, rows in target_ratios(min_tiles, max_tiles):
        diff = abs(aspect - cols / rows)
        if diff < best_diff:
            best_diff, best = diff, (cols, rows)
        elif diff == best_diff and area > 0.5 * tile * tile * cols * rows:
            best = (cols, rows)
    return best


def _resize(image: np.ndarray, width: int, height: int) -> np.ndarray:
    """Resize like PIL's antialiased bicubic: area averaging to shrink, bicubic to enlarge."""
    h, w = image.shape[:2]
    if (w, h) == (width, height):
        return image
    shrink = width * height < w * h
    if shrink and image.dtype == np.float32 and h % height == 0 and w % width == 0:  # whole blocks
        fy, fx = h // height, w // width  # the box average INTER_AREA computes, without its copies
        rows = image.reshape(height, fy, -1).sum(axis=1)  # contiguous sums first: the fast order
        blocks = rows.reshape(height, width, fx, -1).sum(axis=2) * np.float32(1.0 / (fy * fx))
        return blocks.reshape(height, width, *image.shape[2:])
    return _cv_resize(image, width, height, cv2.INTER_AREA if shrink else cv2.INTER_CUBIC)


def _cv_resize(image: np.ndarray, width: int, height: int, interpolation: int) -> np.ndarray:
    """cv2.resize for any channel count (OpenCV's general resize takes at most 4: resize 4 at a time)."""
    if image.ndim == 2 or image.shape[2] <= 4:
        return cv2.resize(image, (width, height), interpolation=interpolation)
    parts = [cv2.resize(image[..., c : c + 4], (width, height), interpolation=interpolation)
             for c in range(0, image.shape[2], 4)]  # fmt: skip
    return np.concatenate([p.reshape(height, width, -1) for p in parts], axis=2)


def dynamic_tiles(
    image: np.ndarray, tile: int = 448, max_tiles: int = 12, min_tiles: int = 1, thumbnail: bool = True
) -> np.ndarray:
    """InternVL's `dynamic_preprocess` on an (h, w, 3) image: (n, tile, tile, 3) tiles, thumbnail last
    (any channel count works: (h, w, c) -> (n, tile, tile, c))."""
    image = np.asarray(image)
    if image.ndim != 3:
        raise ValueError(f"expected an (h, w, 3) image, got shape {image.shape}")
    height, width, c = image.shape
    cols, rows = closest_grid(width, height, tile, min_tiles, max_tiles)
    resized = _resize(image, cols * tile, rows * tile)
    tiles = resized.reshape(rows, tile, cols, tile, c).transpose(0, 2, 1, 3, 4).reshape(-1, tile, tile, c)
    if thumbnail and len(tiles) != 1:
        tiles = np.concatenate([tiles, _resize(image, tile, tile)[None]], axis=0)
    return np.ascontiguousarray(tiles)


def to_pixel_values(tiles: np.ndarray) -> np.ndarray:
    """(n, t, t, 3) uint8 RGB tiles -> (n, 3, t, t) float32, scaled to [0, 1] and ImageNet-normalised."""
    x = np.ascontiguousarray(np.asarray(tiles).transpose(0, 3, 1, 2)).astype(np.float32)
    x *= (1.0 / (255.0 * IMAGENET_STD))[:, None, None]  # (x / 255 - mean) / std as one multiply-add
    x += (-IMAGENET_MEAN / IMAGENET_STD)[:, None, None]
    return x


def panorama_pixel_values(
    views: np.ndarray, H: int = 448, max_tiles: int = 12, labels: bool = True
) -> np.ndarray:
    """The model input for one decision: panorama at tile size H, tiled and normalised: (13, 3, H, H)."""
    return to_pixel_values(dynamic_tiles(compose_panorama(views, H, labels), tile=H, max_tiles=max_tiles))


#: Channels of the class-fraction input of new models: one per semantic class id, the lamp states
#: included (models trained before the traffic lights read the first BASE_CLASSES, a lamp as its pole).
N_CLASSES = NUM_CLASSES
#: Class fractions are fed scaled by this (a patch of one class is 2 in its channel, 0 elsewhere).
CLASS_SCALE = 2.0


@lru_cache(maxsize=8)
def _block_index(h: int, w: int, H: int, n_classes: int) -> np.ndarray:
    """For six h x w views shrunk by whole blocks to H x 2H: each pixel's (view, block) bin times
    n_classes, so that adding a class id gives its bincount bin (read-only, cached per shape)."""
    f = h // H
    rows = (np.arange(h) // f)[:, None] * (2 * H) + (np.arange(w) // f)[None, :]  # block index in a view
    index = ((np.arange(6)[:, None, None] * (2 * H * H) + rows[None]) * n_classes).astype(np.intp)
    index.flags.writeable = False
    return index


def class_fraction_panorama(
    views: np.ndarray, H: int = 448, n_classes: int = N_CLASSES, scale: float = 1.0
) -> np.ndarray:
    """The (2H, 6H, n_classes) float32 panorama of class fractions (times `scale`): each view one-hot
    encoded, area-resized to 2H x H (so a pixel holds the share of each class it covers), laid out 3 x 2
    like `compose_panorama`."""
    views = _check_views(views)
    if n_classes <= BASE_CLASSES and views.max(initial=0) >= BASE_CLASSES:
        views = BASE_CLASS_OF[views]  # a 12-class model sees a lamp as its pole, as CARLA's camera does
    views = np.minimum(views, n_classes - 1)
    _, h, w = views.shape
    if h % H == 0 and w % (2 * H) == 0 and h // H == w // (2 * H):  # whole blocks: one bincount
        f = h // H
        counts = np.bincount(
            (_block_index(h, w, H, n_classes) + views).ravel(), minlength=12 * H * H * n_classes
        )
        out = np.empty((2, H, 3, 2 * H, n_classes), np.float32)
        blocks = counts.reshape(2, 3, H, 2 * H, n_classes).transpose(0, 2, 1, 3, 4)
        np.multiply(blocks, np.float32(scale / (f * f)), out=out, casting="unsafe")
        return out.reshape(2 * H, 6 * H, n_classes)
    out = np.empty((2 * H, 6 * H, n_classes), np.float32)
    eye = np.eye(n_classes, dtype=np.float32) * np.float32(scale)
    for k, view in enumerate(views):
        row, col = divmod(k, 3)
        onehot = eye[view]
        if view.shape[:2] != (H, 2 * H):
            shrink = view.size > 2 * H * H
            onehot = _cv_resize(onehot, 2 * H, H, cv2.INTER_AREA if shrink else cv2.INTER_NEAREST)
        out[row * H : (row + 1) * H, col * 2 * H : (col + 1) * 2 * H] = onehot
    return out


def class_pixel_values(views: np.ndarray, H: int = 448, max_tiles: int = 12, n_classes: int = N_CLASSES,
                       previous: np.ndarray | None = None) -> np.ndarray:  # fmt: skip
    """The class-fraction model input (for vision towers with `num_channels == n_classes`): the panorama of
    class fractions at tile size H, tiled like the RGB one: (13, n_classes, H, H) float32, a view of the
    (13, H, H, n_classes) tiles (channels-last memory, as `pixel_tensor` feeds the tower). With `previous`
    (the same stream's views one query earlier) both moments, this one first: (13, 2 n_classes, H, H), so
    the tower sees motion (a tower with `num_channels == 2 n_classes`)."""
    panorama = class_fraction_panorama(views, H, n_classes, CLASS_SCALE)
    if previous is not None:
        before = class_fraction_panorama(previous, H, n_classes, CLASS_SCALE)
        panorama = np.concatenate([panorama, before], -1)
    return dynamic_tiles(panorama, tile=H, max_tiles=max_tiles).transpose(0, 3, 1, 2)  # channels-last memory


def class_input(channels: int) -> tuple[int, int]:
    """(moments, classes) a vision tower with this many input channels reads: (0, 0) for palette RGB (3
    channels); 1 moment of NUM_CLASSES (15, the lamp states included) or BASE_CLASSES (12: models trained
    before the traffic lights) class fractions, or 2 of them (this moment and the one before)."""
    if channels == 3:
        return 0, 0
    for n in (NUM_CLASSES, BASE_CLASSES):
        if channels in (n, 2 * n):
            return channels // n, n
    allowed = f"3 (RGB), {NUM_CLASSES} or {2 * NUM_CLASSES}, {BASE_CLASSES} or {2 * BASE_CLASSES}"
    raise ValueError(f"vision tower num_channels {channels}: expected {allowed}")


def class_frames(channels: int) -> int:
    """How many moments a vision tower with this many input channels reads as class fractions (0: RGB)."""
    return class_input(channels)[0]
