"""YOLOv3-tiny (COCO, class person) through OpenCV's DNN module: no torch, nothing downloaded.

The Darknet config and weights are given as paths (:class:`YoloConfig`); a missing or unreadable
file raises :class:`uav_tracker.errors.ModelError` naming it. The image is resized (no letterbox)
to :attr:`YoloConfig.input_size`, which should keep the view's 4:3 aspect and be a multiple of 32;
upscaling the 320x240 view helps with the small people of PETS2009. Of each YOLO output row
``[cx, cy, w, h, objectness, 80 class scores]`` (normalised to the input), the person score
(OpenCV's region layer already multiplies it by the objectness) must reach
:attr:`YoloConfig.conf_threshold` (also written into the config's ``[yolo]`` sections as the region
layer's ``thresh``, which would otherwise drop every score below 0.2); greedy NMS
(:attr:`YoloConfig.nms_iou`) then removes duplicates.

The defaults were tuned on PETS2009 S2L2 frames 0-289 (the training split) by
``benchmarks/tune_detectors.py`` (36 settings on 196 random views; still-image centroid error
0.104 mean |error|, recall 0.92, precision 0.97). The COCO weights are the Darknet release (see
``../shared/models/yolov3-tiny/PROVENANCE.md`` for where this project's copy comes from).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from uav_tracker.errors import ConfigError, ModelError
from uav_tracker.perception.detection import Detections, Detector, check_image, select

PERSON_CLASS = 0
"""Index of "person" in COCO's 80 classes (``coco.names``)."""
CFG_NAME = "yolov3-tiny.cfg"
WEIGHTS_NAME = "yolov3-tiny.weights"


@dataclass(frozen=True, kw_only=True)
class YoloConfig:
    """Model files, input size and thresholds of :class:`YoloDetector`."""

    cfg_path: Path
    """Darknet network description (``yolov3-tiny.cfg``)."""
    weights_path: Path
    """Darknet weights (``yolov3-tiny.weights``, 35 MB)."""
    input_size: tuple[int, int] = (512, 384)
    """``(width, height)`` of the network input, multiples of 32 (the 320x240 view upscaled 1.6x)."""
    conf_threshold: float = 0.1
    """Minimum person score (objectness x class probability)."""
    nms_iou: float = 0.45
    """Boxes overlapping a better one by more than this IoU are dropped."""
    class_id: int = PERSON_CLASS
    threads: int | None = None
    """OpenCV's worker threads (``cv2.setNumThreads``, process-wide); None leaves the setting alone."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "cfg_path", Path(self.cfg_path))
        object.__setattr__(self, "weights_path", Path(self.weights_path))
        w, h = self.input_size
        if w <= 0 or h <= 0 or w % 32 or h % 32:
            raise ConfigError(f"YOLO input_size must be positive multiples of 32, got {self.input_size}")
        if not (math.isfinite(self.conf_threshold) and 0.0 < self.conf_threshold < 1.0):
            raise ConfigError(f"YOLO conf_threshold must be in (0, 1), got {self.conf_threshold}")
        if not 0.0 < self.nms_iou <= 1.0:
            raise ConfigError(f"YOLO nms_iou must be in (0, 1], got {self.nms_iou}")
        if not 0 <= self.class_id < 80:
            raise ConfigError(f"YOLO class_id must be a COCO class 0..79, got {self.class_id}")
        if self.threads is not None and self.threads < 1:
            raise ConfigError(f"threads must be >= 1, got {self.threads}")

    @classmethod
    def from_dir(cls, folder: str | Path, **kwargs: Any) -> YoloConfig:
        """The config for ``folder/yolov3-tiny.cfg`` + ``folder/yolov3-tiny.weights``."""
        folder = Path(folder)
        return cls(cfg_path=folder / CFG_NAME, weights_path=folder / WEIGHTS_NAME, **kwargs)


class YoloDetector(Detector):
    """YOLOv3-tiny person detector on OpenCV DNN (CPU); see the module docstring."""

    name = "tinyyolo"

    def __init__(self, config: YoloConfig) -> None:
        self.config = config
        for what, path in (("config", config.cfg_path), ("weights", config.weights_path)):
            if not path.is_file():
                raise ModelError(f"YOLOv3-tiny {what} file not found: {path}")
        try:
            cfg_text = config.cfg_path.read_text()
            weights = np.fromfile(config.weights_path, np.uint8)
        except (OSError, UnicodeDecodeError) as e:
            raise ModelError(f"cannot read YOLOv3-tiny files {config.cfg_path} + {config.weights_path}: {e}") from e
        if "[yolo]" not in cfg_text:
            raise ModelError(f"{config.cfg_path}: not a Darknet YOLO config (no [yolo] section)")
        cfg_text = with_score_floor(cfg_text, config.conf_threshold)
        try:
            net = cv2.dnn.readNetFromDarknet(np.frombuffer(cfg_text.encode(), np.uint8), weights)
        except cv2.error as e:
            raise ModelError(
                f"cannot load YOLOv3-tiny from {config.cfg_path} + {config.weights_path}: {str(e).strip()}"
            ) from e
        if net.empty():
            raise ModelError(f"cannot load YOLOv3-tiny from {config.cfg_path} + {config.weights_path}: empty network")
        _check_weights_size(net, config, len(weights))
        net.setPreferableBackend(cv2.dnn.DNN_BACKEND_OPENCV)
        net.setPreferableTarget(cv2.dnn.DNN_TARGET_CPU)
        self._net = net
        self._outputs = list(net.getUnconnectedOutLayersNames())
        if config.threads is not None:
            cv2.setNumThreads(config.threads)
        try:  # a first pass catches weights that do not fit the config before the first real frame
            self.raw(np.zeros((config.input_size[1], config.input_size[0], 3), np.uint8))
        except cv2.error as e:
            raise ModelError(
                f"YOLOv3-tiny {config.weights_path} does not run with {config.cfg_path}: {str(e).strip()}"
            ) from e

    @property
    def model_bytes(self) -> int:
        """Size of the weights file."""
        return self.config.weights_path.stat().st_size

    def raw(self, image_bgr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Every candidate box (xywh, image pixels) with its person score, before thresholds and NMS."""
        img = check_image(image_bgr)
        h, w = img.shape[:2]
        blob = cv2.dnn.blobFromImage(img, 1.0 / 255.0, self.config.input_size, swapRB=True, crop=False)
        self._net.setInput(blob)
        rows = np.concatenate([o.reshape(-1, o.shape[-1]) for o in self._net.forward(self._outputs)])
        scores = rows[:, 5 + self.config.class_id]
        rows, scores = rows[scores > 0], scores[scores > 0]
        boxes = np.empty((len(rows), 4), np.float32)
        boxes[:, 2] = rows[:, 2] * w
        boxes[:, 3] = rows[:, 3] * h
        boxes[:, 0] = rows[:, 0] * w - boxes[:, 2] / 2.0
        boxes[:, 1] = rows[:, 1] * h - boxes[:, 3] / 2.0
        return boxes, scores.astype(np.float32)

    def detect(self, image_bgr: np.ndarray) -> Detections:
        """Person boxes in ``image_bgr``'s pixels, scores = objectness x person probability."""
        boxes, scores = self.raw(image_bgr)
        return select(boxes, scores, self.config.conf_threshold, self.config.nms_iou)

    def run_info(self) -> dict[str, Any]:
        """The detector's settings and model files."""
        c = self.config
        return {
            "detector": self.name,
            "cfg_path": str(c.cfg_path),
            "weights_path": str(c.weights_path),
            "input_size": list(c.input_size),
            "conf_threshold": c.conf_threshold,
            "nms_iou": c.nms_iou,
            "class_id": c.class_id,
        }


DARKNET_HEADER_BYTES = (16, 20)
"""Darknet weights start with major, minor, revision (int32) and ``seen`` (int32 before 0.2, int64 after)."""


def _check_weights_size(net: Any, config: YoloConfig, size_bytes: int) -> None:
    """ModelError unless the weights file holds exactly the parameters the config describes.

    OpenCV reads a short or mismatched weights file without complaint (and runs on whatever it
    got); the convolution and batch-norm blobs it built tell how many float32 the file must hold.
    """
    params = 0
    for name in net.getLayerNames():
        layer = net.getLayer(net.getLayerId(name))
        if layer.type in ("Convolution", "BatchNorm"):
            params += sum(int(b.size) for b in layer.blobs)
    header = size_bytes - 4 * params
    if header not in DARKNET_HEADER_BYTES:
        raise ModelError(
            f"{config.weights_path}: {size_bytes} bytes, but {config.cfg_path} needs {params} float32 parameters "
            f"({4 * params + 20} bytes with the header): truncated file or weights of another network"
        )


def with_score_floor(cfg_text: str, floor: float) -> str:
    """``cfg_text`` with ``thresh=floor`` in every ``[yolo]`` section (replacing any ``thresh`` there).

    OpenCV's region layer zeroes class scores below the section's ``thresh`` (0.2 when absent);
    setting it to the detector's own threshold makes :attr:`YoloConfig.conf_threshold` the one that applies.
    """
    out: list[str] = []
    in_yolo = False
    for line in cfg_text.splitlines():
        stripped = line.strip()
        if stripped.startswith("["):
            in_yolo = stripped == "[yolo]"
            out.append(line)
            if in_yolo:
                out.append(f"thresh={floor:g}")
            continue
        if in_yolo and stripped.replace(" ", "").startswith("thresh="):
            continue
        out.append(line)
    return "\n".join(out) + "\n"


