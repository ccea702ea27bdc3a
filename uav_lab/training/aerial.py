"""Training windows from the procedural aerial world: the gimbal camera pointed, the view projected, labels exact.

A pole-camera scene gives training windows by moving a crop over a fixed frame
(:class:`~uav_tracker.geometry.camera.VirtualCamera`). The aerial world has no fixed frame: every view
is the projection of the ground and the people for the vehicle's pose at that frame and the gimbal's
angles (:class:`sitl.scenes.aerial.scene.AerialView`). :class:`AerialSource` therefore points the
gimbal itself: for a window of category ``small`` or ``large`` it picks one person, computes the gimbal
angles that put the camera's axis on them (bearing and depression from the vehicle, exact), offsets the
angles by the wanted displacement, and keeps the first proposal whose *exact* label (the projected
boxes through :func:`uav_tracker.geometry.truth.view_truth`, > 50 % inside) is of that category. Empty
windows look at the ground point, of a few random ones around the vehicle, farthest from anybody.
Only the chosen view is rendered.

Zoom comes from the scene's altitude (``aerial-...:SEED:FRAMES:ALT`` sources at 10-50 m) and from
:data:`FOVS_DEG`: each source renders through cameras of a few horizontal fields of view, so people
appear at many sizes, as in the real clips.

The world is built lazily in each process (the loader's workers get a source, not a rendered scene).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from uav_lab.training.labels import OUTPUT_SIZE, category_of, target_offset
from uav_tracker.control_law import wrap_deg
from uav_tracker.errors import ConfigError
from uav_tracker.geometry.camera import CameraConfig
from uav_tracker.geometry.truth import ViewTruth, view_truth

if TYPE_CHECKING:
    from sitl.scenes.aerial.scene import AerialScene, AerialView

FOVS_DEG: tuple[float, ...] = (50.0, 60.0, 72.0)
"""Horizontal fields of view the windows are rendered through (the SITL's camera is 60 deg)."""
PERSON_CENTRE_M = 0.85
"""Aim at this height above a person's feet (about the middle of the box)."""
EMPTY_CANDIDATES = 16
EMPTY_REACH = 2.0
"""An empty window looks at the ground point farthest from anybody of ``EMPTY_CANDIDATES`` random ones
within ``EMPTY_REACH`` times the altitude of the vehicle (then checked: nobody > 50 % in view)."""


class AerialSource:
    """Windows of one aerial scene (``source`` as the command line names it) for :class:`WindowSampler`."""

    def __init__(self, source: str, *, fovs_deg: Sequence[float] = FOVS_DEG) -> None:
        from sitl.scenes.aerial.spec import parse_aerial

        parse_aerial(source)  # a bad name fails here, before any loading
        if not fovs_deg or any(not (10.0 <= f <= 120.0) for f in fovs_deg):
            raise ConfigError(f"aerial source fields of view must be in [10, 120] deg, got {tuple(fovs_deg)}")
        self.name = source
        self.fovs_deg = tuple(float(f) for f in fovs_deg)
        self._views: list[AerialView] = []  # one per FoV, built on first use in each process
        self._scene: AerialScene | None = None
        self._last: tuple[AerialView, int, float, float] | None = None
        """The last window's view, frame and angles (for :meth:`previous`)."""

    def __getstate__(self) -> dict[str, Any]:
        return {"name": self.name, "fovs_deg": self.fovs_deg, "_views": [], "_scene": None, "_last": None}

    def _open(self) -> None:
        from sitl.scenes import SceneSpec, open_scene
        from sitl.scenes.aerial.scene import AerialScene

        scene = open_scene(SceneSpec(source=self.name))
        assert isinstance(scene, AerialScene)
        self._scene = scene
        self._views = [
            scene.camera_view(CameraConfig(window_size=OUTPUT_SIZE, output_size=OUTPUT_SIZE, fov_h_deg=f))
            for f in self.fovs_deg
        ]

    @property
    def scene(self) -> AerialScene:
        if self._scene is None:
            self._open()
        assert self._scene is not None
        return self._scene

    @property
    def frame_count(self) -> int:
        return self.scene.frame_count

    def window(
        self, cat: str, rng: np.random.Generator, small_max: float, tries: int = 12
    ) -> tuple[np.ndarray, ViewTruth, str]:
        """A rendered 320x240 view, its exact truth and its category (``cat`` unless no proposal reached it)."""
        scene = self.scene
        view = self._views[int(rng.integers(len(self._views)))]
        index = int(rng.integers(scene.frame_count))
        lim = view.limits()
        best = None
        for _ in range(tries):
            pitch, yaw = self._propose(view, index, cat, rng)
            pitch = float(np.clip(pitch, lim.pitch_min_deg, lim.pitch_max_deg))
            yaw = wrap_deg(yaw)
            truth = view_truth(view.targets(index, pitch, yaw), view.window(index, pitch, yaw))
            got = category_of(truth.count, truth.label.x, truth.label.y, small_max)
            best = (pitch, yaw, truth, got)
            if got == cat:
                break
        assert best is not None
        pitch, yaw, truth, got = best
        self._last = (view, index, pitch, yaw)
        return view.render(index, pitch, yaw), truth, got

    def previous(self, motion_px: tuple[float, float] | None) -> np.ndarray:
        """The frame before the last :meth:`window`'s, seen before the camera moved by ``motion_px``.

        ``motion_px`` ``(dx, dy)``: how far the view's centre moved between the two frames, in 320x240
        pixels (x right, y down). None: the same frame, camera still (a held frame).
        """
        if self._last is None:
            raise RuntimeError("AerialSource.previous() before any window()")
        view, index, pitch, yaw = self._last
        if motion_px is None:
            return view.render(index, pitch, yaw)
        fov = view.fov
        dx, dy = motion_px
        w, h = OUTPUT_SIZE
        return view.render(max(index - 1, 0), pitch + dy / (h / 2) * fov.v_deg / 2, yaw - dx / (w / 2) * fov.h_deg / 2)

    def _propose(self, view: AerialView, index: int, cat: str, rng: np.random.Generator) -> tuple[float, float]:
        """Gimbal ``(pitch, yaw)`` (pitch vs the horizon, yaw vs the nose) for a window of category ``cat``."""
        scene = self.scene
        lim = view.limits()
        people = scene.people(index)
        if len(people.index) == 0:
            return float(rng.uniform(lim.pitch_min_deg, lim.pitch_max_deg)), float(rng.uniform(-180.0, 180.0))
        pose = scene.vehicle_pose(index)
        if cat == "empty":  # the ground point, of a few random ones, farthest from anybody
            r = pose.altitude_m * EMPTY_REACH * np.sqrt(rng.random(EMPTY_CANDIDATES))
            a = rng.uniform(0.0, 2.0 * math.pi, EMPTY_CANDIDATES)
            pts = np.stack([pose.east_m + r * np.sin(a), pose.north_m + r * np.cos(a)], axis=1)
            gap = np.linalg.norm(pts[:, None, :] - people.xy_m[None, :, :], axis=2).min(axis=1)
            e, n = pts[int(np.argmax(gap))]
            height = 0.0
        else:
            e, n = people.xy_m[int(rng.integers(len(people.index)))]
            height = PERSON_CENTRE_M
        de, dn = float(e) - pose.east_m, float(n) - pose.north_m
        ground = math.hypot(de, dn)
        depression = math.degrees(math.atan2(pose.altitude_m - height, max(ground, 1e-3)))
        bearing = math.degrees(math.atan2(de, dn))
        if cat == "empty":
            return -depression, bearing - pose.yaw_deg
        fov = view.fov
        dx, dy = target_offset(cat, rng)
        # the person at (dx, dy) of the half-image from the centre: the axis points that far the other way
        pitch = -depression + dy * fov.v_deg / 2.0
        yaw = bearing - pose.yaw_deg - dx * fov.h_deg / 2.0
        return pitch, yaw


__all__ = ["FOVS_DEG", "AerialSource"]
