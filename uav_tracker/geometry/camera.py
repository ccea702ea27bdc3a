"""A virtual pan/tilt camera: a fixed-size window moved inside a larger scene frame.

The window is the image a pinhole camera on the gimbal would see. With the focal length in
scene pixels ``f_x = (window_w / 2) / tan(FoV_h / 2)``, the window centre is

    cx = W / 2 + f_x * tan(yaw),    cy = H / 2 - f_y * tan(pitch)

(yaw positive right, pitch positive up, image y down; yaw = pitch = 0 looks at the scene centre).
For small angles this is ``window_w / FoV_h`` pixels per degree. The window is clamped inside the
scene, and the angle limits that follow from the scene size are reported.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import cv2
import numpy as np

from uav_tracker.errors import ConfigError
from uav_tracker.geometry.boxes import Box
from uav_tracker.geometry.image import FieldOfView, vertical_fov_deg
from uav_tracker.types import AngleLimits


class RegionSource(Protocol):
    """What :meth:`VirtualCamera.render_scene` needs of a scene (``sitl.scene.Scene`` is one)."""

    name: str

    @property
    def frame_size(self) -> tuple[int, int]:
        """``(width, height)`` of the full frame in pixels."""
        ...

    def frame_region(self, index: int, window: Box) -> np.ndarray:
        """BGR pixels of frame ``index`` inside ``window``."""
        ...


@dataclass(frozen=True, kw_only=True)
class CameraConfig:
    """Virtual camera settings.

    ``window_size`` is the crop in scene pixels; ``output_size`` is the rendered image size.
    ``fov_v_deg`` defaults to the value that keeps pixels square for the window's aspect.
    """

    window_size: tuple[int, int] = (320, 240)
    output_size: tuple[int, int] = (320, 240)
    fov_h_deg: float = 60.0
    fov_v_deg: float | None = None

    def __post_init__(self) -> None:
        for name, (w, h) in (("window_size", self.window_size), ("output_size", self.output_size)):
            if w <= 0 or h <= 0:
                raise ConfigError(f"camera {name} must be positive, got {w}x{h}")
        FieldOfView(h_deg=self.fov_h_deg, v_deg=self.fov_v_deg or 1.0)

    @property
    def fov(self) -> FieldOfView:
        v = self.fov_v_deg if self.fov_v_deg is not None else vertical_fov_deg(self.fov_h_deg, self.window_size)
        return FieldOfView(h_deg=self.fov_h_deg, v_deg=v)


class VirtualCamera:
    """Maps gimbal angles to a window in a scene of ``scene_size`` and renders it."""

    def __init__(self, scene_size: tuple[int, int], config: CameraConfig | None = None) -> None:
        self.config = config or CameraConfig()
        self.scene_size = scene_size
        sw, sh = scene_size
        ww, wh = self.config.window_size
        if ww > sw or wh > sh:
            raise ConfigError(f"camera window {ww}x{wh} does not fit in the scene {sw}x{sh}")
        fov = self.config.fov
        self.fov = fov
        self.focal_px = (
            (ww / 2.0) / math.tan(math.radians(fov.h_deg) / 2.0),
            (wh / 2.0) / math.tan(math.radians(fov.v_deg) / 2.0),
        )

    # --- geometry -------------------------------------------------------------------------
    @property
    def window_size(self) -> tuple[int, int]:
        return self.config.window_size

    def limits(self) -> AngleLimits:
        """The angles at which the window touches the scene borders."""
        sw, sh = self.scene_size
        ww, wh = self.window_size
        yaw = math.degrees(math.atan(((sw - ww) / 2.0) / self.focal_px[0]))
        pitch = math.degrees(math.atan(((sh - wh) / 2.0) / self.focal_px[1]))
        return AngleLimits(pitch_min_deg=-pitch, pitch_max_deg=pitch, yaw_min_deg=-yaw, yaw_max_deg=yaw)

    def window_centre(self, pitch_deg: float, yaw_deg: float) -> tuple[float, float]:
        """Window centre in scene pixels for the given angles, clamped so the window stays inside."""
        sw, sh = self.scene_size
        ww, wh = self.window_size
        cx = sw / 2.0 + self.focal_px[0] * math.tan(math.radians(yaw_deg))
        cy = sh / 2.0 - self.focal_px[1] * math.tan(math.radians(pitch_deg))
        cx = min(max(cx, ww / 2.0), sw - ww / 2.0)
        cy = min(max(cy, wh / 2.0), sh - wh / 2.0)
        return cx, cy

    def angles_for_centre(self, cx: float, cy: float) -> tuple[float, float]:
        """Inverse of :meth:`window_centre` (unclamped): ``(pitch_deg, yaw_deg)`` that look at ``(cx, cy)``."""
        sw, sh = self.scene_size
        yaw = math.degrees(math.atan((cx - sw / 2.0) / self.focal_px[0]))
        pitch = -math.degrees(math.atan((cy - sh / 2.0) / self.focal_px[1]))
        return pitch, yaw

    def window(self, pitch_deg: float, yaw_deg: float) -> Box:
        """The window in scene pixels, with integer-pixel corners (what :meth:`render` crops)."""
        cx, cy = self.window_centre(pitch_deg, yaw_deg)
        ww, wh = self.window_size
        left = round(cx - ww / 2.0)
        top = round(cy - wh / 2.0)
        sw, sh = self.scene_size
        left = min(max(left, 0), sw - ww)
        top = min(max(top, 0), sh - wh)
        return Box(float(left), float(top), float(ww), float(wh))

    # --- rendering ------------------------------------------------------------------------
    def render(self, frame: np.ndarray, pitch_deg: float, yaw_deg: float) -> np.ndarray:
        """Crop the window out of ``frame`` (BGR) and resize it to the output size."""
        if frame.shape[1] != self.scene_size[0] or frame.shape[0] != self.scene_size[1]:
            raise ConfigError(
                f"frame is {frame.shape[1]}x{frame.shape[0]}, camera expects {self.scene_size[0]}x{self.scene_size[1]}"
            )
        win = self.window(pitch_deg, yaw_deg)
        x0, y0, w, h = int(win.left), int(win.top), int(win.width), int(win.height)
        crop = frame[y0 : y0 + h, x0 : x0 + w]
        if (w, h) != self.config.output_size:
            crop = cv2.resize(crop, self.config.output_size, interpolation=cv2.INTER_AREA)
        return np.ascontiguousarray(crop)

    def render_scene(self, scene: RegionSource, index: int, pitch_deg: float, yaw_deg: float) -> np.ndarray:
        """Same image as ``render(scene.frame(index), pitch_deg, yaw_deg)``, from ``scene.frame_region``.

        Only the window is asked of the scene, which lets a procedural scene draw just that part.
        """
        if tuple(scene.frame_size) != tuple(self.scene_size):
            raise ConfigError(
                f"scene {scene.name} is {scene.frame_size[0]}x{scene.frame_size[1]}, "
                f"camera expects {self.scene_size[0]}x{self.scene_size[1]}"
            )
        win = self.window(pitch_deg, yaw_deg)
        crop = scene.frame_region(index, win)
        if (crop.shape[1], crop.shape[0]) != self.window_size:
            raise ConfigError(f"scene {scene.name}: region {crop.shape[1]}x{crop.shape[0]} is not the window {win}")
        if tuple(self.window_size) != tuple(self.config.output_size):
            crop = cv2.resize(crop, self.config.output_size, interpolation=cv2.INTER_AREA)
        return np.ascontiguousarray(crop)
