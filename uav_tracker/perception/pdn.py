"""PDN (the paper's pedestrian detection network) through onnxruntime: ``models/pdn.onnx``, no torch.

The network (trained by ``uav-tracker train-pdn``, see ``models/PDN_CARD.md``) takes the same
``1x3x240x320`` RGB input as C3Net (:func:`uav_tracker.model.preprocess.preprocess`) and returns,
on a stride-8 grid, the person-centre probabilities with non-maxima already zeroed (``peaks``),
the box size as ``log(w / 8), log(h / 8)`` (``size``) and the centre offset in the cell
(``offset``). :func:`decode` turns them into boxes; OpenCV's NMS then drops duplicates.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uav_tracker.errors import ConfigError, ModelError
from uav_tracker.model.predictor import open_onnx_session
from uav_tracker.model.preprocess import INPUT_SIZE, preprocess
from uav_tracker.perception.detection import Detections, Detector, check_image, select
from uav_tracker.resources import shipped_model

STRIDE = 8
OUTPUTS = ("peaks", "size", "offset")

DEFAULT_PDN_PATH = shipped_model("pdn.onnx")
"""The shipped PDN (ONNX): the installed package's data, or a checkout's ``models/`` (:mod:`uav_tracker.resources`)."""


@dataclass(frozen=True, kw_only=True)
class PdnConfig:
    """Model file and thresholds of :class:`PdnDetector`."""

    model_path: Path = DEFAULT_PDN_PATH
    score_threshold: float = 0.4
    """Minimum centre probability of a detection (tuned on the training frames, see ``methods.PDN_SCORE_THRESHOLD``)."""
    nms_iou: float = 0.5
    max_people: int = 100
    threads: int = 1
    """onnxruntime intra-op threads."""

    def __post_init__(self) -> None:
        if not 0.0 < self.score_threshold < 1.0:
            raise ConfigError(f"PDN score_threshold must be in (0, 1), got {self.score_threshold}")
        if not 0.0 < self.nms_iou <= 1.0:
            raise ConfigError(f"PDN nms_iou must be in (0, 1], got {self.nms_iou}")
        if self.max_people < 1 or self.threads < 1:
            raise ConfigError(f"PDN max_people and threads must be >= 1, got {self.max_people}, {self.threads}")


def decode(peaks: np.ndarray, size: np.ndarray, offset: np.ndarray, score_threshold: float,
           max_people: int = 100) -> tuple[np.ndarray, np.ndarray]:
    """Boxes ``(N, 4)`` xywh in network-input pixels and scores ``(N,)`` of one image's outputs.

    ``peaks`` ``1xHxW`` (or ``HxW``), ``size`` and ``offset`` ``2xHxW``: the network's outputs for one image.
    """
    heat = peaks.reshape(peaks.shape[-2:])
    iy, ix = np.nonzero(heat >= score_threshold)
    if len(iy) == 0:
        return np.zeros((0, 4), np.float32), np.zeros(0, np.float32)
    scores = heat[iy, ix]
    order = np.argsort(-scores)[:max_people]
    iy, ix, scores = iy[order], ix[order], scores[order]
    cx = (ix + offset[0, iy, ix]) * STRIDE
    cy = (iy + offset[1, iy, ix]) * STRIDE
    w = np.exp(np.clip(size[0, iy, ix], -4.0, 6.0)) * STRIDE
    h = np.exp(np.clip(size[1, iy, ix], -4.0, 6.0)) * STRIDE
    boxes = np.stack([cx - w / 2, cy - h / 2, w, h], axis=1).astype(np.float32)
    return boxes, scores.astype(np.float32)


class PdnDetector(Detector):
    """The PDN: person boxes in the given image's pixels (the network sees it resized to 320x240)."""

    name = "pdn"

    def __init__(self, config: PdnConfig | None = None) -> None:
        self.config = config or PdnConfig()
        path = Path(self.config.model_path)
        if not path.is_file():
            raise ModelError(f"{path}: PDN model file not found (train one with `uav-tracker train-pdn`)")
        self._session = open_onnx_session(path, self.config.threads, "the PDN ONNX model")
        names = tuple(o.name for o in self._session.get_outputs())
        if names != OUTPUTS:
            raise ModelError(f"{path}: not a PDN model (outputs {names}, expected {OUTPUTS})")
        self._input = self._session.get_inputs()[0].name
        self._bytes = path.stat().st_size
        self.path = path

    @property
    def model_bytes(self) -> int:
        return self._bytes

    def raw(self, image_bgr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Boxes (network-input pixels) and scores before NMS, for evaluation."""
        x = preprocess(check_image(image_bgr))
        peaks, size, offset = self._session.run(None, {self._input: x})
        if not (np.isfinite(peaks).all() and np.isfinite(size).all() and np.isfinite(offset).all()):
            raise ModelError(f"{self.path}: PDN output is not finite")
        return decode(peaks[0], size[0], offset[0], self.config.score_threshold, self.config.max_people)

    def detect(self, image_bgr: np.ndarray) -> Detections:
        boxes, scores = self.raw(image_bgr)
        d = select(boxes, scores, self.config.score_threshold, self.config.nms_iou)
        h, w = image_bgr.shape[:2]
        if len(d) == 0 or (w, h) == INPUT_SIZE:
            return d
        sx, sy = w / INPUT_SIZE[0], h / INPUT_SIZE[1]
        return Detections.of(d.boxes_xywh * np.array([sx, sy, sx, sy], np.float32), d.scores)

    def run_info(self) -> dict[str, Any]:
        c = self.config
        return {"detector": self.name, "model": str(self.path), "score_threshold": c.score_threshold,
                "nms_iou": c.nms_iou}
