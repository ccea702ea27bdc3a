"""The scene contract: an annotated image sequence seen by a fixed camera.

Frames are **BGR** uint8 ``HxWx3`` arrays (OpenCV order). Frame indices are 0-based here;
loaders translate from their file format's numbering. :class:`Box` and :class:`Target` live in
:mod:`uav_tracker.geometry.boxes` (the onboard package shares them) and are re-exported here.

A scene declares how it is annotated (:attr:`Scene.annotation`, one of
:data:`uav_tracker.metrics.ANNOTATION_KINDS`): ``multi`` (every person in view is boxed) or
``single`` (one labelled target per frame, others unlabelled: OTB, UAV123). The SITL and
``replay`` report the metrics that fit it.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from sitl.view import CameraView, WindowView
from uav_tracker.errors import ConfigError, DataError
from uav_tracker.geometry.boxes import Box, Target
from uav_tracker.geometry.camera import CameraConfig, VirtualCamera
from uav_tracker.metrics import ANNOTATION_KINDS, AnnotationKind


class Scene(ABC):
    """An annotated sequence. Subclasses: MOT folder, PETS XML, video + gt, VisDrone, synthetic."""

    name: str = "scene"
    annotation: AnnotationKind = "multi"
    """``multi``: every person in view is boxed; ``single``: at most one (labelled) target per frame."""

    @property
    @abstractmethod
    def frame_count(self) -> int:
        """Number of frames."""

    @property
    @abstractmethod
    def fps(self) -> float:
        """Frame rate of the recording."""

    @property
    @abstractmethod
    def frame_size(self) -> tuple[int, int]:
        """``(width, height)`` of every frame in pixels."""

    @abstractmethod
    def frame(self, index: int) -> np.ndarray:
        """Frame ``index`` (0-based) as BGR uint8 ``HxWx3``."""

    @abstractmethod
    def targets(self, index: int) -> tuple[Target, ...]:
        """The annotated targets of frame ``index`` (0-based)."""

    def frame_region(self, index: int, window: Box) -> np.ndarray:
        """Pixels of :meth:`frame` inside ``window`` (integer corners, clipped to the frame), a copy.

        The default crops :meth:`frame`; scenes that can draw only part of a frame (the synthetic
        one) override it with something cheaper that returns the same pixels.
        """
        img = self.frame(index)
        h, w = img.shape[:2]
        c0, r0 = max(int(window.left), 0), max(int(window.top), 0)
        c1, r1 = min(int(window.right), w), min(int(window.bottom), h)
        return np.array(img[r0:r1, c0:c1])

    def camera_view(self, camera: CameraConfig) -> CameraView:
        """How the SITL's camera sees this scene at gimbal angles (:mod:`sitl.view`).

        The default moves the virtual camera's window over :meth:`frame`; a scene whose view is made
        by the camera's pose (the aerial world) returns its own.
        """
        return WindowView(self, VirtualCamera(self.frame_size, camera))

    def _check_index(self, index: int) -> None:
        if not 0 <= index < self.frame_count:
            raise IndexError(f"{self.name}: frame {index} outside 0..{self.frame_count - 1}")

    def box_count(self) -> int:
        """Total number of annotated boxes over all frames."""
        return sum(len(self.targets(i)) for i in range(self.frame_count))

    def close(self) -> None:  # noqa: B027 - optional hook
        """Release files or captures held by the scene."""

    def __enter__(self) -> Scene:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def declare_annotation(scene: Scene, kind: str) -> Scene:
    """Declare ``scene``'s annotation kind (``multi`` or ``single``); returns the scene.

    ``single`` is checked: a frame with more than one box raises :class:`DataError` naming it (the
    labelled target would be ambiguous).
    """
    if kind not in ANNOTATION_KINDS:
        raise ConfigError(f"annotation must be one of {ANNOTATION_KINDS}, got {kind!r}")
    if kind == "single":
        for i in range(scene.frame_count):
            n = len(scene.targets(i))
            if n > 1:
                raise DataError(
                    f"{scene.name}: frame {i} has {n} boxes; a single-target scene has at most one per frame "
                    "(use --annotation multi)"
                )
    scene.annotation = kind  # type: ignore[assignment]  # checked against ANNOTATION_KINDS above
    return scene


__all__ = ["Box", "Scene", "Target", "declare_annotation"]
