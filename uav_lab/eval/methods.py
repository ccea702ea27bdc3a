"""The steering methods the evaluation compares, built by name inside any worker process.

Jobs cross process boundaries, so a method travels as its name plus :class:`MethodSettings`
(plain paths and numbers) and is built where it runs, for the closed loop by
:func:`uav_lab.replay.steering_factory` (the one that ``replay`` uses).

C3Net may run as several models side by side: ``c3net`` is the shipped model (or ``--model PATH``),
``c3net:NAME`` the model ``--model NAME=PATH`` names (:attr:`MethodSettings.models`), e.g. a candidate
beside the shipped one in one run.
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
    models: tuple[tuple[str, str], ...] = ()
    """``(NAME, PATH)`` of the extra C3Net models, run as the methods ``c3net:NAME``."""

    def c3net_model(self, method: str) -> str | None:
        """The ONNX file of the C3Net method ``method`` (``c3net`` or ``c3net:NAME``); None: the shipped one."""
        if method == "c3net":
            return self.model
        name = method.partition(":")[2]
        for n, path in self.models:
            if n == name:
                return path
        known = ", ".join(f"c3net:{n}" for n, _ in self.models) or "none (give --model NAME=PATH)"
        raise ConfigError(f"unknown C3Net model {method!r}; named models: {known}")

    def detector_config(self, threads: int | None = None) -> DetectorMethodConfig:
        """The perception package's config for these paths."""
        return DetectorMethodConfig(
            yolo_dir=Path(self.yolo_dir) if self.yolo_dir else None,
            yolo_cfg=Path(self.yolo_cfg) if self.yolo_cfg else None,
            yolo_weights=Path(self.yolo_weights) if self.yolo_weights else None,
            threads=threads,
            **({"pdn_model": Path(self.pdn_model)} if self.pdn_model else {}),
        )


def base_method(method: str) -> str:
    """The kind of ``method``: ``c3net`` for every C3Net model (``c3net:NAME``), else the name itself."""
    return "c3net" if method.startswith("c3net:") else method


def check_methods(methods: list[str] | tuple[str, ...], settings: MethodSettings | None = None) -> tuple[str, ...]:
    """``methods`` if every name is known; ConfigError naming the first one that is not.

    ``c3net:NAME`` is known when ``settings`` names that model (without settings, any NAME passes).
    """
    for m in methods:
        if base_method(m) not in METHODS:
            raise ConfigError(f"unknown method {m!r}; available: {', '.join(METHODS)} (and c3net:NAME with "
                              "--model NAME=PATH)")
        if m.startswith("c3net:") and settings is not None:
            settings.c3net_model(m)
    if len(set(methods)) != len(methods):
        raise ConfigError(f"a method is named twice in {', '.join(methods)}")
    if not methods:
        raise ConfigError("no method given")
    return tuple(methods)


def steering_factory(method: str, settings: MethodSettings, *, threads: int | None = None) -> Callable[[Any], Any]:
    """The replay's steering factory for ``method`` (model files are loaded now: errors come early)."""
    from uav_lab.replay import steering_factory as replay_factory

    model = settings.c3net_model(method) if base_method(method) == "c3net" else settings.model
    return replay_factory(
        base_method(method), model=model, threads=settings.threads, detectors=settings.detector_config(threads)
    )


StillPredictor = Callable[[list[np.ndarray], np.ndarray], np.ndarray]
"""``(images, labels (N, 2)) -> predictions (N, 2)`` on single frames, no history; a C3Net model with a presence
output answers ``(N, 3)``, the presence in the last column."""


def still_predictor(method: str, settings: MethodSettings) -> StillPredictor:
    """How ``method`` answers on a single still window (paper Table 2): no WMA, no tracking history."""
    if method == "oracle":
        return lambda images, labels: np.asarray(labels, np.float32).reshape(-1, 2)
    if method == "static":
        return lambda images, labels: np.zeros((len(images), 2), np.float32)
    if base_method(method) == "c3net":
        from uav_tracker.model.predictor import load_predictor

        predictor = load_predictor(settings.c3net_model(method), threads=settings.threads)

        def c3net(images: list[np.ndarray], labels: np.ndarray) -> np.ndarray:
            if not images:
                return np.zeros((0, 2), np.float32)
            return np.concatenate([predictor.predict_batch(images[k : k + 64]) for k in range(0, len(images), 64)])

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
    if base_method(method) == "c3net":
        from uav_tracker.model.predictor import DEFAULT_MODEL_PATH

        return Path(settings.c3net_model(method) or DEFAULT_MODEL_PATH).stat().st_size
    if method in DETECTOR_METHODS:
        return build_detector(method, settings.detector_config()).model_bytes
    return 0
