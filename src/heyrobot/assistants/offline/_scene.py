"""The offline model's camera answers: walls and pedestrians measured in the pixels.

The PNG is decoded by :func:`heyrobot.images.decode_png` (bounded); the fraction of
wall-coloured pixels at the image sides and the number of pedestrian-coloured blobs become
the description. Nothing about the simulator's palette is assumed.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from heyrobot import images
from heyrobot.errors import ImageError, LLMRefusal

__all__ = ["SceneStats", "analyse_image", "answer_camera", "decode_png", "describe_scene"]


def decode_png(data: bytes) -> NDArray[np.uint8]:
    """Decode a camera PNG into an ``(h, w, 3)`` ``uint8`` array for the stub.

    The decoding is :func:`heyrobot.images.decode_png`'s; an image it cannot read is a
    request the stub refuses.

    Raises:
        LLMRefusal: If the data is not a non-interlaced 8-bit PNG, is too large, or is
            corrupt or truncated (the :class:`~heyrobot.errors.ImageError` is chained).
    """
    try:
        return images.decode_png(data)
    except ImageError as exc:
        raise LLMRefusal(f"the stub cannot read the camera image: {exc}") from exc


@dataclass(frozen=True, kw_only=True)
class SceneStats:
    """What the camera heuristic measured in an image."""

    wall_sides: float
    """Fraction of wall pixels above the horizon in the left and right fifths of the image."""
    pedestrians: int
    """Number of pedestrian-like blobs: runs of columns with one saturated colour that are
    taller than wide."""
    pedestrian_area: float
    """Fraction of the image covered by those blobs."""


def analyse_image(rgb: np.ndarray) -> SceneStats:
    """Measure walls and pedestrians in a forward camera image, without knowing its palette.

    Above the horizon (the upper 45 % of a level camera's view), pixels are sky (blue-dominant
    and pale), saturated (clothing) or wall (everything else). Pedestrians are runs of image
    columns whose saturated pixels share one hue; a change of hue starts a new pedestrian, so
    people standing in front of each other in different clothes are told apart.
    """
    h, w, _ = rgb.shape
    r = rgb[:, :, 0].astype(np.float64)
    g = rgb[:, :, 1].astype(np.float64)
    b = rgb[:, :, 2].astype(np.float64)
    mx = np.maximum(np.maximum(r, g), b)
    mn = np.minimum(np.minimum(r, g), b)
    sat = (mx - mn) / np.maximum(mx, 1.0)
    skyish = (b >= g) & (b >= r + 15.0) & (sat < 0.45) & (mx > 120.0)
    colourful = (sat > 0.4) & (mx > 50.0) & ~skyish
    upper = slice(0, max(1, int(0.45 * h)))
    wall = ~skyish[upper] & ~colourful[upper]
    side = max(1, w // 5)
    wall_sides = float(np.concatenate([wall[:, :side], wall[:, -side:]], axis=1).mean())

    hue = _hue(r, g, b, mx, mn)
    counts = colourful.sum(axis=0)
    # The lowest saturated pixel of a column is clothing (heads are above it and narrower).
    lowest = (h - 1) - np.argmax(colourful[::-1, :], axis=0)
    column_hue = hue[lowest, np.arange(w)]
    runs: list[tuple[int, int]] = []  # (first column, last column) of one-hue runs
    run_hue: float | None = None
    run_start = -1
    min_pixels = max(2, h // 40)
    for col in range(w + 1):
        coloured = col < w and int(counts[col]) >= min_pixels
        hue_col = float(column_hue[col]) if coloured else None
        split = (
            run_hue is not None and hue_col is not None and _hue_distance(hue_col, run_hue) > 0.05
        )
        if run_start >= 0 and (not coloured or split):
            runs.append((run_start, col - 1))
            run_start, run_hue = -1, None
        if coloured and run_start < 0:
            run_start, run_hue = col, hue_col
    blobs = 0
    area = 0.0
    for first, last in runs:
        width = last - first + 1
        height = float(counts[first : last + 1].max())
        # people are upright and narrow; furniture and crates are wide and low
        if height >= 0.8 * width:
            blobs += 1
            area += float(counts[first : last + 1].sum())
    return SceneStats(
        wall_sides=wall_sides,
        pedestrians=blobs,
        pedestrian_area=area / float(h * w),
    )


def _hue(r: np.ndarray, g: np.ndarray, b: np.ndarray, mx: np.ndarray, mn: np.ndarray) -> np.ndarray:
    delta = np.maximum(mx - mn, 1e-9)
    hue = np.where(
        mx == r,
        ((g - b) / delta) % 6.0,
        np.where(mx == g, (b - r) / delta + 2.0, (r - g) / delta + 4.0),
    )
    return np.asarray(hue / 6.0)


def _hue_distance(a: float, b: float) -> float:
    d = abs(a - b) % 1.0
    return min(d, 1.0 - d)


def describe_scene(stats: SceneStats) -> tuple[str, list[str]]:
    """Turn :class:`SceneStats` into a reason and driving bullets."""
    narrow = stats.wall_sides > 0.5
    crowded = stats.pedestrians >= 4 or stats.pedestrian_area > 0.15
    some = stats.pedestrians >= 1
    bullets: list[str] = []
    if narrow:
        bullets.append("Narrow corridor with walls close on both sides.")
    else:
        bullets.append("Open, wide area.")
    if crowded:
        bullets.append(f"Crowded: about {stats.pedestrians} people in view.")
    elif some:
        noun = "person" if stats.pedestrians == 1 else "people"
        bullets.append(f"A few people around ({stats.pedestrians} {noun}).")
    else:
        bullets.append("Empty: no people visible.")
    reason = (
        f"Walls cover {stats.wall_sides:.0%} of the image sides above the horizon; "
        f"{stats.pedestrians} people visible."
    )
    return reason, bullets


def answer_camera(context: Mapping[str, Any], images: Sequence[bytes]) -> dict[str, Any]:
    del context
    if not images:
        raise LLMRefusal("the camera request carries no image")
    stats = analyse_image(decode_png(bytes(images[-1])))
    reason, bullets = describe_scene(stats)
    return {"reason": reason, "bullets": bullets}
