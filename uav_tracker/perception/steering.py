"""Detect, then track: the paper's "+KF" baselines behind the same steering seam as C3Net.

:class:`DetectorSteering` runs a :class:`uav_tracker.perception.detection.Detector` on the frame,
feeds its boxes to a :class:`uav_tracker.perception.sort.SortTracker` and steers towards the
centroid of the *confirmed* tracks' box centres, normalised exactly like the ground-truth label
(:func:`uav_tracker.geometry.normalised_displacement`). With no confirmed track in view it returns
``(0, 0)``: the camera holds, as C3Net does on an empty view; its presence is 1.0 with confirmed
tracks in view and 0.0 without, so the controller's lost-target recovery applies to it as to any
method. The controller then applies the same WMA, Eq. 1 and MAVLink path as for C3Net, so rows of
the evaluation differ only in perception.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import asdict
from typing import Any

import numpy as np

from uav_tracker.geometry.image import normalised_displacement
from uav_tracker.perception.detection import Detections, Detector, box_centroid_px, check_image
from uav_tracker.perception.motion import GlobalShift
from uav_tracker.perception.sort import SortConfig, SortTracker, Track
from uav_tracker.steering import SteeringMethod
from uav_tracker.types import Displacement, Frame


def still_displacement(detections: Detections, image_size_wh: tuple[float, float]) -> Displacement:
    """The displacement of one frame's detections with no tracking (paper Table 2 for the detectors)."""
    return normalised_displacement(detections.centroid_px(), image_size_wh)


class DetectorSteering(SteeringMethod):
    """A detector + SORT; steers to the centroid of the confirmed tracks (see the module docstring).

    ``last_latency_ms`` has ``detect`` (the detector, preprocessing included), ``motion`` (the
    camera's image shift, :class:`uav_tracker.perception.motion.GlobalShift`, when
    ``motion_compensation``) and ``track`` (association, filters, centroid). Confirmed tracks whose
    centre has left the image (coasting past the border) are not counted.
    """

    def __init__(
        self, detector: Detector, tracker: SortConfig | None = None, *, name: str | None = None,
        motion_compensation: bool = True,
    ) -> None:
        self.detector = detector
        self.motion = GlobalShift() if motion_compensation else None
        self.tracker_config = tracker or SortConfig()
        self.tracker = SortTracker(self.tracker_config)
        self.name = name or detector.name
        self._latency: Mapping[str, float] = {}
        self.last_detections: Detections = Detections.empty()
        self.last_tracks: tuple[Track, ...] = ()
        """The confirmed tracks the last :meth:`predict` steered to."""
        self._image_wh: tuple[int, int] | None = None

    def predict(self, frame: Frame) -> Displacement:
        """Detect, track, and return the confirmed tracks' centroid as a normalised displacement (with presence)."""
        image = check_image(frame.image)
        h, w = image.shape[:2]
        t0 = time.perf_counter_ns()
        dets = self.detector.detect(image)
        t1 = time.perf_counter_ns()
        shift = self.motion(image) if self.motion is not None else (0.0, 0.0)
        tm = time.perf_counter_ns()
        self.tracker.update(dets.boxes_xywh, dets.scores, shift)
        tracks = tuple(
            t for t in self.tracker.confirmed() if 0.0 <= t.centre[0] < w and 0.0 <= t.centre[1] < h
        )
        centroid = box_centroid_px(np.asarray([t.box_xywh for t in tracks], np.float64).reshape(-1, 4))
        d = normalised_displacement(centroid, (w, h))
        out = Displacement(d.x, d.y, presence=1.0 if tracks else 0.0)
        t2 = time.perf_counter_ns()
        self.last_detections, self.last_tracks, self._image_wh = dets, tracks, (w, h)
        self._latency = {"detect": (t1 - t0) / 1e6, "track": (t2 - tm) / 1e6}
        if self.motion is not None:
            self._latency["motion"] = (tm - t1) / 1e6
        return out

    def last_group_box(self) -> tuple[float, float, float, float] | None:
        """The bounding box of the confirmed tracks the last :meth:`predict` steered to, normalised (None: none)."""
        if not self.last_tracks or self._image_wh is None:
            return None
        w, h = self._image_wh
        boxes = np.asarray([t.box_xywh for t in self.last_tracks], np.float64).reshape(-1, 4)
        left, top = boxes[:, 0].min(), boxes[:, 1].min()
        right, bottom = (boxes[:, 0] + boxes[:, 2]).max(), (boxes[:, 1] + boxes[:, 3]).max()
        return (
            float(np.clip(left / w, 0.0, 1.0)),
            float(np.clip(top / h, 0.0, 1.0)),
            float(np.clip(right / w, 0.0, 1.0)),
            float(np.clip(bottom / h, 0.0, 1.0)),
        )

    def reset(self) -> None:
        """Forget every track."""
        self.tracker.reset()
        if self.motion is not None:
            self.motion.reset()
        self.last_tracks = ()
        self.last_detections = Detections.empty()

    @property
    def last_latency_ms(self) -> Mapping[str, float]:
        """``detect`` and ``track`` of the last :meth:`predict`, in ms."""
        return self._latency

    def run_info(self) -> dict[str, Any]:
        """Method name, the detector's settings and the tracker's."""
        return {
            "method": self.name,
            "detector": self.detector.run_info(),
            "tracker": {"name": "sort", **asdict(self.tracker_config),
                        "motion_compensation": self.motion is not None},
            "model_bytes": self.detector.model_bytes,
        }
