"""A top view of a simulated world drawn with numpy only (the ``rgb_array`` render mode)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from heyrobot._validate import is_int
from heyrobot.errors import ConfigError
from heyrobot.robots import HumanState, RobotState
from heyrobot.robots.sim import Scene

__all__ = ["TopView", "check_render_size"]

Color = tuple[int, int, int]

RenderSize = int | tuple[int, int]

_BLOCK = 16  # video encoders work on 16 x 16 pixel blocks (and resize other frames)
_WIDEST = 16.0 / 9.0  # a padded picture is at most this wide (or tall), as video players show


def check_render_size(size: object) -> RenderSize:
    """``size`` if it is a valid render size (module docstring of :class:`TopView`).

    Raises:
        ConfigError: Otherwise.
    """
    if is_int(size):
        if not 64 <= size <= 4096:
            raise ConfigError(f"render size must be an integer in 64..4096 pixels, got {size!r}")
        return size
    if (
        isinstance(size, tuple)
        and len(size) == 2
        and all(is_int(side) and 64 <= side <= 4096 and side % _BLOCK == 0 for side in size)
    ):
        return (int(size[0]), int(size[1]))
    raise ConfigError(
        "render size must be an integer in 64..4096 (pixels along the longer side) or "
        f"(width, height), each a multiple of {_BLOCK} in 64..4096, got {size!r}"
    )


def _blocks(pixels: float) -> int:
    """``pixels`` rounded up to a whole number of 16-pixel blocks."""
    return int(math.ceil(pixels / _BLOCK - 1e-9)) * _BLOCK


_FLOOR: Color = (236, 236, 232)
_GRID: Color = (222, 222, 216)
_WALL: Color = (40, 40, 40)
_FURNITURE: Color = (150, 96, 58)
_PATH: Color = (150, 150, 150)
_GOAL: Color = (44, 160, 44)
_ROBOT: Color = (20, 20, 20)
_HEADING: Color = (255, 255, 255)
_PEOPLE: tuple[Color, ...] = (
    (220, 50, 47),
    (38, 139, 210),
    (133, 153, 0),
    (211, 54, 130),
    (181, 137, 0),
    (42, 161, 152),
    (108, 113, 196),
    (203, 75, 22),
)


class TopView:
    """Draws the scene seen from above into an ``(H, W, 3)`` ``uint8`` image.

    Walls, furniture, the reference path and the goal are drawn once (the background); each
    frame adds the people (a disc in a colour per track id, a line for the velocity, a dark
    ring round the person being followed) and the robot (a black disc with a white heading
    line); x points right, y up. Both sides are multiples of 16 pixels, so that video
    encoders take the frames as they are; the scene is centred, the rest is floor.
    """

    def __init__(self, scene: Scene, *, robot_radius: float, size: RenderSize = 480) -> None:
        """Prepare the background.

        Args:
            scene: The world to draw.
            robot_radius: Radius of the robot's disc [m].
            size: An integer (64..4096): the pixels along the scene's longer side, rounded up
                to a multiple of 16, the shorter side padded so that the picture is at most
                16:9 (or 9:16). Or ``(width, height)``, each a multiple of 16 in 64..4096:
                the image's size, the scene fitted in it.

        Raises:
            ConfigError: For an invalid size.
        """
        size = check_render_size(size)
        points = [np.asarray(scene.start[:2], dtype=float).reshape(1, 2)]
        segments = scene.all_segments
        if len(segments):
            points.append(segments.reshape(-1, 2))
        if len(scene.task.path):
            points.append(scene.task.path)
        if scene.task.goal is not None:
            points.append(np.asarray(scene.task.goal, dtype=float).reshape(1, 2))
        cloud = np.concatenate(points)
        low, high = cloud.min(axis=0), cloud.max(axis=0)
        span = np.maximum(high - low, 4.0)  # a world without walls still gets 4 m
        centre = (low + high) / 2.0
        span = span + 1.0  # half a metre of floor round the scene
        if isinstance(size, tuple):
            self.width, self.height = size
            self.scale = min(self.width / float(span[0]), self.height / float(span[1]))
        else:
            self.scale = size / float(span.max())
            width = _blocks(span[0] * self.scale)
            height = _blocks(span[1] * self.scale)
            if width >= height:
                height = max(height, _blocks(width / _WIDEST))
            else:
                width = max(width, _blocks(height / _WIDEST))
            self.width, self.height = width, height
        # The world point at pixel (0, 0): the scene's centre at the image's.
        self.origin = (
            float(centre[0]) - self.width / (2.0 * self.scale),
            float(centre[1]) + self.height / (2.0 * self.scale),
        )
        self.robot_radius = robot_radius
        self.follow_id = scene.task.follow_id
        self.background = self._background(scene)

    # --- geometry -------------------------------------------------------------------------
    def _pixel(self, x: float, y: float) -> tuple[float, float]:
        """Pixel coordinates (column, row) of a world point, continuous."""
        return (x - self.origin[0]) * self.scale, (self.origin[1] - y) * self.scale

    def _disc(
        self, image: NDArray[np.uint8], x: float, y: float, radius_px: float, color: Color
    ) -> None:
        cx, cy = self._pixel(x, y)
        self._disc_px(image, cx, cy, radius_px, color)

    def _disc_px(
        self, image: NDArray[np.uint8], cx: float, cy: float, r: float, color: Color
    ) -> None:
        r = max(r, 0.75)
        c0, c1 = max(int(cx - r - 1), 0), min(int(cx + r + 2), self.width)
        r0, r1 = max(int(cy - r - 1), 0), min(int(cy + r + 2), self.height)
        if c0 >= c1 or r0 >= r1:
            return
        cols = np.arange(c0, c1) + 0.5
        rows = np.arange(r0, r1) + 0.5
        inside = (cols[None, :] - cx) ** 2 + (rows[:, None] - cy) ** 2 <= r * r
        image[r0:r1, c0:c1][inside] = color

    def _ring_px(
        self, image: NDArray[np.uint8], cx: float, cy: float, r: float, width: float, color: Color
    ) -> None:
        outer = r + width
        c0, c1 = max(int(cx - outer - 1), 0), min(int(cx + outer + 2), self.width)
        r0, r1 = max(int(cy - outer - 1), 0), min(int(cy + outer + 2), self.height)
        if c0 >= c1 or r0 >= r1:
            return
        cols = np.arange(c0, c1) + 0.5
        rows = np.arange(r0, r1) + 0.5
        d2 = (cols[None, :] - cx) ** 2 + (rows[:, None] - cy) ** 2
        image[r0:r1, c0:c1][(d2 <= outer * outer) & (d2 > r * r)] = color

    def _line_px(
        self,
        image: NDArray[np.uint8],
        p0: tuple[float, float],
        p1: tuple[float, float],
        width: float,
        color: Color,
    ) -> None:
        half = max(width / 2.0, 0.5)
        (x0, y0), (x1, y1) = p0, p1
        c0 = max(int(min(x0, x1) - half - 1), 0)
        c1 = min(int(max(x0, x1) + half + 2), self.width)
        r0 = max(int(min(y0, y1) - half - 1), 0)
        r1 = min(int(max(y0, y1) + half + 2), self.height)
        if c0 >= c1 or r0 >= r1:
            return
        cols = np.arange(c0, c1) + 0.5
        rows = np.arange(r0, r1) + 0.5
        dx, dy = x1 - x0, y1 - y0
        length2 = dx * dx + dy * dy
        px = cols[None, :] - x0
        py = rows[:, None] - y0
        t = np.clip((px * dx + py * dy) / length2, 0.0, 1.0) if length2 > 1e-12 else 0.0
        d2 = (px - t * dx) ** 2 + (py - t * dy) ** 2
        image[r0:r1, c0:c1][d2 <= half * half] = color

    def _line(
        self,
        image: NDArray[np.uint8],
        a: Sequence[float],
        b: Sequence[float],
        width: float,
        color: Color,
    ) -> None:
        self._line_px(image, self._pixel(a[0], a[1]), self._pixel(b[0], b[1]), width, color)

    # --- layers ---------------------------------------------------------------------------
    def _background(self, scene: Scene) -> NDArray[np.uint8]:
        image = np.empty((self.height, self.width, 3), dtype=np.uint8)
        image[:] = _FLOOR
        # A 1 m grid, so distances can be read off the picture.
        x0, y1 = self.origin
        x1 = x0 + self.width / self.scale
        y0 = y1 - self.height / self.scale
        if self.scale >= 8.0:
            for gx in np.arange(math.ceil(x0), math.floor(x1) + 1):
                col = int((gx - x0) * self.scale)
                if 0 <= col < self.width:
                    image[:, col] = _GRID
            for gy in np.arange(math.ceil(y0), math.floor(y1) + 1):
                row = int((y1 - gy) * self.scale)
                if 0 <= row < self.height:
                    image[row, :] = _GRID
        path = scene.task.path
        for a, b in zip(path[:-1], path[1:], strict=True):
            self._line(image, a, b, max(1.5, 0.06 * self.scale), _PATH)
        if scene.task.goal is not None:
            goal_x, goal_y = (float(v) for v in scene.task.goal)
            self._ring_px(image, *self._pixel(goal_x, goal_y), 0.25 * self.scale, 2.0, _GOAL)
            self._disc(image, goal_x, goal_y, max(2.0, 0.12 * self.scale), _GOAL)
        for segment in scene.furniture:
            self._line(image, segment[0], segment[1], max(2.0, 0.08 * self.scale), _FURNITURE)
        for segment in scene.walls:
            self._line(image, segment[0], segment[1], max(2.0, 0.12 * self.scale), _WALL)
        image.setflags(write=False)
        return image

    def frame(self, robot: RobotState, humans: Sequence[HumanState]) -> NDArray[np.uint8]:
        """A new image of the world with ``robot`` and ``humans`` where they are now."""
        image: NDArray[np.uint8] = self.background.copy()
        line = max(1.5, 0.05 * self.scale)
        for person in humans:
            color = _PEOPLE[person.id % len(_PEOPLE)]
            cx, cy = self._pixel(person.x, person.y)
            radius = person.radius * self.scale
            if person.id == self.follow_id:
                self._ring_px(image, cx, cy, radius, max(2.0, 0.06 * self.scale), _ROBOT)
            self._disc_px(image, cx, cy, radius, color)
            tip = self._pixel(person.x + 0.8 * person.vx, person.y + 0.8 * person.vy)
            self._line_px(image, (cx, cy), tip, line, color)
        cx, cy = self._pixel(robot.x, robot.y)
        radius = self.robot_radius * self.scale
        self._disc_px(image, cx, cy, radius, _ROBOT)
        tip = self._pixel(
            robot.x + self.robot_radius * math.cos(robot.theta),
            robot.y + self.robot_radius * math.sin(robot.theta),
        )
        self._line_px(image, (cx, cy), tip, max(1.5, 0.3 * radius), _HEADING)
        return image
