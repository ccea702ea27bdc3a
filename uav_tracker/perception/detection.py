"""The detector seam: one BGR window in, person boxes and scores out (window pixels).

:class:`Detector` is what :class:`uav_tracker.perception.steering.DetectorSteering` runs before
its tracker. Implementations: :class:`uav_tracker.perception.hog.HogDetector` (OpenCV's SVM-HOG
people detector) and :class:`uav_tracker.perception.yolo.YoloDetector` (YOLOv3-tiny COCO through
OpenCV DNN); a trained pedestrian detection network (PDN) plugs in here the same way.

Boxes are ``(left, top, width, height)`` float32 in the pixel coordinates of the image given to
:meth:`Detector.detect` (x right, y down), scores are the detector's own confidence (HOG: SVM
margin; YOLO: objectness x class probability), so they are comparable only within one detector.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from uav_tracker.errors import FrameError


@dataclass(frozen=True, slots=True)
class Detections:
    """The people found in one image: ``boxes_xywh`` ``(N, 4)`` float32 and ``scores`` ``(N,)`` float32."""

    boxes_xywh: np.ndarray
    scores: np.ndarray

    def __post_init__(self) -> None:
        if self.boxes_xywh.shape != (len(self.scores), 4):
            raise ValueError(f"boxes {self.boxes_xywh.shape} do not match {len(self.scores)} scores")

    def __len__(self) -> int:
        return len(self.scores)

    @classmethod
    def empty(cls) -> Detections:
        """No detection."""
        return cls(np.zeros((0, 4), np.float32), np.zeros(0, np.float32))

    @classmethod
    def of(cls, boxes_xywh: Any, scores: Any) -> Detections:
        """Build from any array-likes (``(N, 4)`` boxes, ``N`` scores)."""
        b = np.asarray(boxes_xywh, np.float32).reshape(-1, 4)
        s = np.asarray(scores, np.float32).reshape(-1)
        return cls(b, s)

    def centroid_px(self) -> tuple[float, float] | None:
        """Centre of mass of the box centres (how the ground truth defines the target centroid); None if empty."""
        return box_centroid_px(self.boxes_xywh)


def box_centroid_px(boxes_xywh: np.ndarray) -> tuple[float, float] | None:
    """Mean of the centres of ``(N, 4)`` xywh boxes, None for no box."""
    if len(boxes_xywh) == 0:
        return None
    c = boxes_xywh[:, :2] + boxes_xywh[:, 2:4] / 2.0
    return float(c[:, 0].mean()), float(c[:, 1].mean())


def nms(boxes_xywh: np.ndarray, scores: np.ndarray, iou_threshold: float, score_threshold: float) -> np.ndarray:
    """Indices kept by greedy non-maximum suppression (OpenCV's ``cv2.dnn.NMSBoxes``), best first.

    Boxes scoring below ``score_threshold`` are dropped first. Scores may be negative (HOG's SVM
    margin): they are shifted to be positive for OpenCV (which drops scores not above its threshold),
    which keeps their order.
    """
    idx = np.flatnonzero(np.asarray(scores) >= score_threshold)
    if len(idx) == 0:
        return np.zeros(0, np.int64)
    s = scores[idx].astype(np.float32)
    shifted = (s - s.min() + 1.0).tolist()
    keep = cv2.dnn.NMSBoxes(boxes_xywh[idx].astype(np.float32).tolist(), shifted, 0.0, iou_threshold)
    return idx[np.asarray(keep, np.int64).reshape(-1)]


def select(boxes_xywh: np.ndarray, scores: np.ndarray, score_threshold: float, nms_iou: float) -> Detections:
    """The candidates scoring at least ``score_threshold`` that survive NMS at ``nms_iou``."""
    keep = nms(boxes_xywh, scores, nms_iou, score_threshold)
    return Detections(boxes_xywh[keep], scores[keep])


def check_image(image: Any) -> np.ndarray:
    """``image`` if it is a BGR uint8 ``HxWx3`` array of non-zero size; FrameError (saying what is wrong) if not."""
    if not isinstance(image, np.ndarray):
        raise FrameError(f"frame must be a numpy array, got {type(image).__name__}")
    if image.dtype != np.uint8:
        raise FrameError(f"frame dtype must be uint8, got {image.dtype}")
    if image.ndim != 3 or image.shape[2] != 3:
        raise FrameError(f"frame must be HxWx3 colour, got shape {image.shape}")
    if image.shape[0] == 0 or image.shape[1] == 0:
        raise FrameError(f"frame has size 0: shape {image.shape}")
    return image


class Detector(ABC):
    """Finds people in one image. Stateless between calls (the tracker holds the history)."""

    name: str = "detector"

    @abstractmethod
    def detect(self, image_bgr: np.ndarray) -> Detections:
        """Person boxes in ``image_bgr``'s pixels; raises FrameError for an unusable image."""

    @property
    def model_bytes(self) -> int:
        """Size of the model's parameters on disk (bytes): what Table 4's model size reports."""
        return 0

    def run_info(self) -> dict[str, Any]:
        """The settings a report or a flight log records (name, thresholds, model paths)."""
        return {"detector": self.name}
