"""The detector + tracker steering methods by name: ``hog`` and ``tinyyolo``.

A new baseline is one more entry here and a :class:`uav_tracker.perception.detection.Detector`
of its own. The paper's third baseline, **PDN + KF** (a small pedestrian detection network trained
on the same 320x240 windows as C3Net, run through onnxruntime like C3Net, shipped as
``models/pdn.onnx``), is not built yet: it will be ``"pdn"`` in :data:`DETECTOR_METHODS`, a
``PdnDetector`` in ``uav_tracker/perception/pdn.py`` and a branch in :func:`build_detector`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from uav_tracker.errors import ConfigError
from uav_tracker.perception.detection import Detector
from uav_tracker.perception.hog import HogConfig, HogDetector
from uav_tracker.perception.sort import SortConfig
from uav_tracker.perception.steering import DetectorSteering
from uav_tracker.perception.yolo import YoloConfig, YoloDetector

DETECTOR_METHODS = ("hog", "tinyyolo")
"""Steering methods made of a detector and SORT ("pdn" joins them once models/pdn.onnx exists)."""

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
    """The detector of ``method`` (``hog`` or ``tinyyolo``); ModelError for missing model files."""
    config = config or DetectorMethodConfig()
    if method == "hog":
        hog = config.hog
        if config.threads is not None:
            from dataclasses import replace

            hog = replace(hog, threads=config.threads)
        return HogDetector(hog)
    if method == "tinyyolo":
        return YoloDetector(config.yolo_config())
    raise ConfigError(f"detector method must be one of {DETECTOR_METHODS}, got {method!r}")


def detector_steering(method: str, config: DetectorMethodConfig | None = None) -> DetectorSteering:
    """``method``'s detector with its SORT settings, as a steering method."""
    config = config or DetectorMethodConfig()
    hog = method == "hog"
    return DetectorSteering(
        build_detector(method, config),
        config.hog_sort if hog else config.yolo_sort,
        name=method,
        motion_compensation=config.hog_motion_compensation if hog else config.yolo_motion_compensation,
    )
