"""A pure-numpy perspective camera: floor, walls, furniture and pedestrians.

The renderer casts one ray per image column (like a classic ray-casting engine) against the
wall segments and the pedestrians' cylinders and draws every hit as a vertical span through
a depth buffer, so low furniture hides only what is behind it and below its top.
Pedestrians are drawn as cylinders with dark legs, a coloured shirt (a distinct colour per
track id) and a narrower head; the floor is a 1 m checkerboard; distance fades into a haze
so depth is visible. The result is an RGB ``uint8`` image.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from heyrobot._typing import FloatArray
from heyrobot.errors import ConfigError

__all__ = ["CameraConfig", "render_view"]

AnyFloat = NDArray[np.floating[Any]]

_SHIRTS = np.array(
    [
        (220, 50, 47),
        (38, 139, 210),
        (133, 153, 0),
        (211, 54, 130),
        (181, 137, 0),
        (42, 161, 152),
        (108, 113, 196),
        (203, 75, 22),
        (60, 180, 75),
        (145, 30, 180),
        (240, 50, 230),
        (0, 128, 128),
    ],
    dtype=float,
)
_SKIN = np.array((224, 172, 105), dtype=float)
_TROUSERS = np.array((45, 45, 60), dtype=float)
_SKY_TOP = np.array((150, 190, 235), dtype=float)
_SKY_LOW = np.array((215, 228, 240), dtype=float)
_HAZE = np.array((205, 210, 215), dtype=float)
_FLOOR_A = np.array((150, 150, 150), dtype=float)
_FLOOR_B = np.array((115, 115, 115), dtype=float)


@dataclass(frozen=True, kw_only=True)
class CameraConfig:
    """The simulated forward-looking camera."""

    width: int = 160
    """Image width [pixels]."""
    height: int = 120
    """Image height [pixels]."""
    fov_deg: float = 90.0
    """Horizontal field of view [degrees]."""
    mount_height: float = 1.0
    """Height of the camera above the floor [m]."""
    human_height: float = 1.75
    """Height of a pedestrian [m]."""
    max_range: float = 60.0
    """Nothing farther than this is drawn [m]."""
    haze: float = 0.03
    """Exponential haze coefficient [1/m]; 0 disables it."""

    def __post_init__(self) -> None:
        if not (8 <= self.width <= 4096 and 8 <= self.height <= 4096):
            raise ConfigError(f"camera size must be 8..4096 pixels, got {self.width}x{self.height}")
        if not 10.0 <= self.fov_deg <= 170.0:
            raise ConfigError(f"camera fov_deg must be in [10, 170], got {self.fov_deg}")
        if not 0.0 < self.mount_height < self.human_height:
            raise ConfigError("camera mount_height must be positive and below human_height")
        if not (self.max_range > 0.0 and self.haze >= 0.0):
            raise ConfigError("camera max_range must be positive and haze >= 0")

    @property
    def focal(self) -> float:
        """Focal length [pixels]."""
        return 0.5 * self.width / math.tan(math.radians(self.fov_deg) / 2.0)


def _shade(color: AnyFloat, light: AnyFloat, depth: AnyFloat, haze: float) -> FloatArray:
    fade = np.exp(-haze * depth)[..., None]
    shaded: FloatArray = (color * light[..., None]) * fade + _HAZE * (1.0 - fade)
    return shaded


def render_view(
    config: CameraConfig,
    pose: tuple[float, float, float],
    segments: FloatArray,
    segment_heights: FloatArray,
    segment_colors: FloatArray,
    humans: FloatArray,
    radii: FloatArray,
    ids: NDArray[np.int64],
) -> NDArray[np.uint8]:
    """Render the view from ``pose`` as an RGB image.

    Args:
        config: Camera geometry.
        pose: Camera position and heading ``(x, y, theta)``.
        segments: Wall and furniture segments ``(M, 2, 2)``.
        segment_heights: Height of each segment [m], ``(M,)``.
        segment_colors: RGB colour of each segment, ``(M, 3)`` in 0..255.
        humans: Pedestrian centres ``(n, 2)``.
        radii: Pedestrian radii ``(n,)``.
        ids: Track ids ``(n,)`` (choose the shirt colour).

    Returns:
        ``uint8`` image of shape ``(height, width, 3)``.
    """
    w, h = config.width, config.height
    f = config.focal
    ch = config.mount_height
    ox, oy, theta = pose
    origin = np.array([ox, oy])

    offsets = np.arctan(((w - 1) / 2.0 - np.arange(w)) / f)  # left column looks left
    cos_off = np.cos(offsets)
    angles = theta + offsets
    rays = np.stack([np.cos(angles), np.sin(angles)], axis=1)  # (W, 2)
    tan_v = ((h - 1) / 2.0 - np.arange(h)) / f  # (H,), positive above the horizon
    tv = tan_v[:, None]

    # --- background: sky above the horizon, a checkerboard floor below ---------------------
    image = np.empty((h, w, 3))
    sky_mix = np.clip(tan_v / max(tan_v.max(), 1e-9), 0.0, 1.0)[:, None, None]
    image[:] = _SKY_LOW * (1.0 - sky_mix) + _SKY_TOP * sky_mix
    below = tan_v < 0.0
    if below.any():
        depth = ch / -tan_v[below]  # perpendicular depth of each floor row
        dist = depth[:, None] / cos_off[None, :]
        fx = ox + dist * rays[None, :, 0]
        fy = oy + dist * rays[None, :, 1]
        checker = (np.floor(fx) + np.floor(fy)) % 2.0 == 0.0
        floor = np.where(checker[..., None], _FLOOR_A, _FLOOR_B)
        floor_depth = np.broadcast_to(depth[:, None], checker.shape)
        image[below] = _shade(floor, np.ones(checker.shape), floor_depth, config.haze)

    # --- walls and furniture, then pedestrians, through a depth buffer ---------------------
    zbuf = np.full((h, w), np.inf)
    m = segments.shape[0]
    if m:
        a = segments[:, 0]
        d = segments[:, 1] - a
        denom = rays[:, None, 0] * d[None, :, 1] - rays[:, None, 1] * d[None, :, 0]  # (W, M)
        ao = a - origin
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (ao[None, :, 0] * d[None, :, 1] - ao[None, :, 1] * d[None, :, 0]) / denom
            s = (ao[None, :, 0] * rays[:, None, 1] - ao[None, :, 1] * rays[:, None, 0]) / denom
        valid = (np.abs(denom) > 1e-12) & (t > 1e-6) & (s >= 0.0) & (s <= 1.0)
        valid &= t < config.max_range
        seg_len = np.sqrt(np.einsum("mi,mi->m", d, d))
        normal = np.stack([-d[:, 1], d[:, 0]], axis=1) / seg_len[:, None]
        for k in np.flatnonzero(valid.any(axis=0)):
            cols = valid[:, k]
            depth = np.where(cols, t[:, k] * cos_off, np.inf)
            height_at = ch + tv * depth[None, :]  # (H, W) height of each pixel on the wall
            mask = (height_at >= 0.0) & (height_at <= segment_heights[k]) & (depth < zbuf)
            if not mask.any():
                continue
            facing = np.abs(rays @ normal[k])
            along = np.where(cols, s[:, k], 0.0) * seg_len[k]
            seam = np.abs(along - np.round(along / 2.0) * 2.0) < 0.04 * np.maximum(1.0, depth / 4.0)
            light = np.broadcast_to(0.55 + 0.45 * facing, (h, w)).copy()
            light[:, seam] *= 0.8
            light[height_at < 0.12] *= 0.55  # skirting board
            color = np.broadcast_to(segment_colors[k], (h, w, 3))
            shaded = _shade(color, light, np.broadcast_to(depth, (h, w)), config.haze)
            image[mask] = shaded[mask]
            zbuf[mask] = np.broadcast_to(depth, (h, w))[mask]

    n = humans.shape[0]
    if n:
        rel = humans - origin  # (n, 2)
        b = rays @ rel.T  # (W, n) distance along the ray to the closest approach
        c2 = np.einsum("ni,ni->n", rel, rel)[None, :] - b**2  # squared miss distance
        r2 = (radii**2)[None, :]
        t_h = b - np.sqrt(np.maximum(r2 - c2, 0.0))
        visible = (c2 < r2) & (t_h > 0.05) & (t_h < config.max_range)
        depth_h: FloatArray = np.where(visible, t_h * cos_off[:, None], np.inf)
        lateral: FloatArray = np.sqrt(
            np.clip(c2 / r2, 0.0, 1.0)
        )  # 0 at the centre line, 1 at the rim
        for k in np.flatnonzero(visible.any(axis=0)):
            z = depth_h[:, k]
            height_at = ch + tv * z[None, :]
            body = (height_at >= 0.0) & (height_at <= config.human_height) & (z < zbuf)
            head_zone = height_at > config.human_height - 0.25
            body &= ~head_zone | (lateral[None, :, k] < 0.6)
            if not body.any():
                continue
            shirt = _SHIRTS[int(ids[k]) % len(_SHIRTS)]
            color = np.where(
                (height_at < 0.85)[..., None],
                _TROUSERS,
                np.where(head_zone[..., None], _SKIN, shirt),
            )
            light = np.broadcast_to(1.0 - 0.5 * np.square(lateral[None, :, k]), (h, w))
            depth = np.broadcast_to(z, (h, w))
            shaded = _shade(color, light, depth, config.haze)
            image[body] = shaded[body]
            zbuf[body] = depth[body]

    out: NDArray[np.uint8] = np.clip(np.rint(image), 0, 255).astype(np.uint8)
    return out
