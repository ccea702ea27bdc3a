"""The steering methods the evaluation compares, built by name inside any worker process.

Jobs cross process boundaries, so a method travels as its name plus :class:`MethodSettings`
(plain paths and numbers) and is built where it runs, for the closed loop by
:func:`uav_lab.replay.steering_factory` (the one that ``replay`` uses).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uav_tracker.errors import ConfigError
from uav_tracker.perception.methods import DETECTOR_METHODS, DetectorMethodConfig, build_detector
from uav_tracker.perception.steering import still_displacement

REFERENCE_METHODS = ("oracle", "static")
"""Ground truth and a camera that never moves: references, not onboard perception."""
PERCEPTION_METHODS = ("c3net", *DETECTOR_METHODS)
"""Methods that see only pixels (they get Table 4 rows)."""
METHODS = (*PERCEPTION_METHODS, *REFERENCE_METHODS)


@dataclass(frozen=True, kw_only=True)
class MethodSettings:
    """Model files and threads shared by every method of one evaluation (picklable)."""

    model: str | None = None
    """C3Net ONNX file (None: the shipped ``models/c3net.onnx``)."""
    yolo_dir: str | None = None
    """Folder with ``yolov3-tiny.cfg`` + ``yolov3-tiny.weights``."""
    yolo_cfg: str | None = None
    yolo_weights: str | None = None
    pdn_model: str | None = None
    """PDN ONNX file (None: the shipped ``models/pdn.onnx``)."""
    threads: int = 1
    """Inference threads of each job (onnxruntime; OpenCV's are set per worker process)."""

    def detector_config(self, threads: int | None = None) -> DetectorMethodConfig:
        """The perception package's config for these paths."""
        return DetectorMethodConfig(
            yolo_dir=Path(self.yolo_dir) if self.yolo_dir else None,
            yolo_cfg=Path(self.yolo_cfg) if self.yolo_cfg else None,
            yolo_weights=Path(self.yolo_weights) if self.yolo_weights else None,
            threads=threads,
            **({"pdn_model": Path(self.pdn_model)} if self.pdn_model else {}),
        )


def check_methods(methods: list[str] | tuple[str, ...]) -> tuple[str, ...]:
    """``methods`` if every name is known; ConfigError naming the first one that is not."""
    for m in methods:
        if m not in METHODS:
            raise ConfigError(f"unknown method {m!r}; available: {', '.join(METHODS)}")
    if not methods:
        raise ConfigError("no method given")
    return tuple(methods)


def steering_factory(method: str, settings: MethodSettings, *, threads: int | None = None) -> Callable[[Any], Any]:
    """The replay's steering factory for ``method`` (model files are loaded now: errors come early)."""
    from uav_lab.replay import steering_factory as replay_factory

    return replay_factory(
        method, model=settings.model, threads=settings.threads, detectors=settings.detector_config(threads)
    )


StillPredictor = Callable[[list[np.ndarray], np.ndarray], np.ndarray]
"""``(images, labels (N, 2)) -> predictions (N, 2)`` on single frames, no history."""


def still_predictor(method: str, settings: MethodSettings) -> StillPredictor:
    """How ``method`` answers on a single still window (paper Table 2): no WMA, no tracking history."""
    if method == "oracle":
        return lambda images, labels: np.asarray(labels, np.float32).reshape(-1, 2)
    if method == "static":
        return lambda images, labels: np.zeros((len(images), 2), np.float32)
    if method == "c3net":
        from uav_tracker.model.predictor import load_predictor

        predictor = load_predictor(settings.model, threads=settings.threads)

        def c3net(images: list[np.ndarray], labels: np.ndarray) -> np.ndarray:
            if not images:
                return np.zeros((0, 2), np.float32)
            out = [predictor.predict_batch(images[k : k + 64]) for k in range(0, len(images), 64)]
            return np.concatenate(out)[:, :2]  # a presence output, where there is one, is not a displacement

        return c3net
    if method in DETECTOR_METHODS:
        detector = build_detector(method, settings.detector_config())

        def detect(images: list[np.ndarray], labels: np.ndarray) -> np.ndarray:
            out = np.zeros((len(images), 2), np.float32)
            for i, img in enumerate(images):
                d = still_displacement(detector.detect(img), (img.shape[1], img.shape[0]))
                out[i] = (d.x, d.y)
            return out

        return detect
    check_methods([method])
    raise ConfigError(f"no still predictor for {method!r}")


def model_bytes(method: str, settings: MethodSettings) -> int:
    """Size on disk of the method's model (Table 4): ONNX file, SVM weights or Darknet weights."""
    if method == "c3net":
        from uav_tracker.model.predictor import DEFAULT_MODEL_PATH

        return Path(settings.model or DEFAULT_MODEL_PATH).stat().st_size
    if method in DETECTOR_METHODS:
        return build_detector(method, settings.detector_config()).model_bytes
    return 0
