"""The detector + tracker steering methods by name: ``hog``, ``tinyyolo`` and ``pdn``.

A new baseline is one more entry here and a :class:`uav_tracker.perception.detection.Detector`
of its own. ``pdn`` is the paper's third baseline, **PDN + KF**: a small pedestrian detection
network trained here on the same 320x240 windows as C3Net (``uav-tracker train-pdn``), shipped as
``models/pdn.onnx`` and run through onnxruntime like C3Net (:mod:`uav_tracker.perception.pdn`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from uav_tracker.errors import ConfigError
from uav_tracker.perception.detection import Detector
from uav_tracker.perception.hog import HogConfig, HogDetector
from uav_tracker.perception.names import DETECTOR_METHODS
from uav_tracker.perception.pdn import DEFAULT_PDN_PATH, PdnConfig, PdnDetector
from uav_tracker.perception.sort import SortConfig
from uav_tracker.perception.steering import DetectorSteering
from uav_tracker.perception.yolo import YoloConfig, YoloDetector

# SORT's birth / death and the camera-motion compensation, chosen by closed-loop replays on the
# training frames (S2L2 0-289, ideal gimbal; benchmarks/tune_detectors.py --closed-loop). In this
# loop a birth filter costs targets (a late-born track is a person the camera does not steer to):
# min_hits 3 -> 12.4 (HOG) / 8.6-13.4 (tinyYOLO) targets against 13.7 / 14.1 with min_hits 1, so
# tracking here bridges missed detections (max_age 3) rather than filtering false ones.
HOG_SORT = SortConfig(min_hits=1, max_age=3, iou_threshold=0.3)
"""SORT settings of HOG + KF (13.72 targets, 23.0 px on the training frames)."""
HOG_MOTION_COMPENSATION = False
"""HOG + KF without camera-motion compensation (13.50 targets with it)."""
YOLO_SORT = SortConfig(min_hits=1, max_age=3, iou_threshold=0.3)
"""SORT settings of tinyYOLO + KF (14.10 targets, 19.2 px on the training frames)."""
YOLO_MOTION_COMPENSATION = True
"""tinyYOLO + KF with camera-motion compensation (13.82 targets without)."""
PDN_SORT = SortConfig(min_hits=1, max_age=3, iou_threshold=0.3)
"""SORT settings of PDN + KF (13.97 targets, 24.7 px on the training frames; min_hits 3 -> 10.3-13.9)."""
PDN_MOTION_COMPENSATION = False
"""PDN + KF without camera-motion compensation (13.87 targets with it)."""
PDN_SCORE_THRESHOLD = 0.4
"""PDN's centre-probability threshold (still-window score 0.062 on the training frames: recall 0.83, precision
1.00; ``benchmarks/tune_detectors.py --detectors pdn``), with NMS IoU 0.5 (:class:`PdnConfig`'s default)."""


@dataclass(frozen=True, kw_only=True)
class DetectorMethodConfig:
    """Everything needed to build a detector steering method by name.

    ``yolo_dir`` holds ``yolov3-tiny.cfg`` + ``yolov3-tiny.weights``; ``yolo_cfg`` / ``yolo_weights``
    override either file. ``threads`` sets OpenCV's thread count (process-wide) when given.
    """

    hog: HogConfig = field(default_factory=HogConfig)
    yolo_dir: Path | None = None
    yolo_cfg: Path | None = None
    yolo_weights: Path | None = None
    yolo_input_size: tuple[int, int] | None = None
    yolo_conf_threshold: float | None = None
    pdn_model: Path = DEFAULT_PDN_PATH
    pdn_score_threshold: float = PDN_SCORE_THRESHOLD
    pdn_sort: SortConfig = PDN_SORT
    pdn_motion_compensation: bool = PDN_MOTION_COMPENSATION
    hog_sort: SortConfig = HOG_SORT
    yolo_sort: SortConfig = YOLO_SORT
    hog_motion_compensation: bool = HOG_MOTION_COMPENSATION
    yolo_motion_compensation: bool = YOLO_MOTION_COMPENSATION
    threads: int | None = None

    def yolo_config(self) -> YoloConfig:
        """The YOLO config these paths name; ConfigError when none is given."""
        cfg, weights = self.yolo_cfg, self.yolo_weights
        if self.yolo_dir is not None:
            d = YoloConfig.from_dir(self.yolo_dir)
            cfg, weights = cfg or d.cfg_path, weights or d.weights_path
        if cfg is None or weights is None:
            raise ConfigError(
                "tinyyolo needs the YOLOv3-tiny files: give a folder (--yolo-dir) or --yolo-cfg and --yolo-weights"
            )
        kwargs: dict = {"threads": self.threads}
        if self.yolo_input_size is not None:
            kwargs["input_size"] = tuple(self.yolo_input_size)
        if self.yolo_conf_threshold is not None:
            kwargs["conf_threshold"] = self.yolo_conf_threshold
        return YoloConfig(cfg_path=Path(cfg), weights_path=Path(weights), **kwargs)


def build_detector(method: str, config: DetectorMethodConfig | None = None) -> Detector:
    """The detector of ``method`` (``hog``, ``tinyyolo`` or ``pdn``); ModelError for missing model files."""
    config = config or DetectorMethodConfig()
    if method == "hog":
        hog = config.hog
        if config.threads is not None:
            from dataclasses import replace

            hog = replace(hog, threads=config.threads)
        return HogDetector(hog)
    if method == "tinyyolo":
        return YoloDetector(config.yolo_config())
    if method == "pdn":
        return PdnDetector(PdnConfig(model_path=Path(config.pdn_model), score_threshold=config.pdn_score_threshold,
                                     threads=config.threads or 1))
    raise ConfigError(f"detector method must be one of {DETECTOR_METHODS}, got {method!r}")


def detector_steering(method: str, config: DetectorMethodConfig | None = None) -> DetectorSteering:
    """``method``'s detector with its SORT settings, as a steering method."""
    config = config or DetectorMethodConfig()
    sort, compensate = {
        "hog": (config.hog_sort, config.hog_motion_compensation),
        "tinyyolo": (config.yolo_sort, config.yolo_motion_compensation),
        "pdn": (config.pdn_sort, config.pdn_motion_compensation),
    }.get(method, (config.yolo_sort, False))
    return DetectorSteering(build_detector(method, config), sort, name=method, motion_compensation=compensate)
