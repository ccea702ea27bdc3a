"""The steering seam: one frame in, a normalised displacement out.

:class:`SteeringMethod` is what the controller calls. C3Net is one implementation
(:class:`C3NetSteering`); the ground-truth oracle and the static camera are the baselines the closed
loop is compared with; later baselines (SVM-HOG, tinyYOLO + Kalman) plug in here too.
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any, Protocol

from uav_tracker.types import Displacement, Frame

if TYPE_CHECKING:
    from uav_tracker.geometry.truth import ViewTruth


class DisplacementModel(Protocol):
    """What :class:`C3NetSteering` needs from a model (:class:`uav_tracker.model.predictor.Predictor`).

    A model that also has ``predict_timed(image_bgr) -> (Displacement, {stage: ms})`` (the model
    package's predictors do: ``resize``, ``infer``) is timed per stage; any other is timed as a whole.
    """

    def predict(self, image_bgr: Any) -> Displacement:
        """Displacement for one BGR image; raises ModelError (NaN output) or FrameError (bad frame)."""
        ...


class TimedDisplacementModel(DisplacementModel, Protocol):
    """A :class:`DisplacementModel` that reports the latency of its own stages."""

    def predict_timed(self, image_bgr: Any) -> tuple[Displacement, Mapping[str, float]]:
        """:meth:`predict` and the time of each stage in ms (e.g. ``{"resize": .., "infer": ..}``)."""
        ...


class SteeringMethod(ABC):
    """Decides where the target centroid is, as a normalised displacement from the image centre."""

    name: str = "steering"

    @abstractmethod
    def predict(self, frame: Frame) -> Displacement:
        """Displacement in [-1, 1] for ``frame``; may raise FrameError or ModelError."""

    def reset(self) -> None:  # noqa: B027 - stateless methods need no reset
        """Forget any state (tracker history) after a mode change or a link loss."""

    @property
    def last_latency_ms(self) -> Mapping[str, float]:
        """Per-stage latency of the last :meth:`predict` (e.g. ``resize``, ``infer``); may be empty."""
        return {}

    def last_group_box(self) -> tuple[float, float, float, float] | None:
        """The box around the group the last :meth:`predict` steered to, or None when the method has none.

        ``(left, top, right, bottom)`` as fractions of the image width and height (0 = left / top).
        C3Net has none (it outputs the centroid only); the detector baselines know their tracks' boxes.
        """
        return None

    def run_info(self) -> dict[str, Any]:
        """What a flight log records about this method (name; model path and hash where there is one)."""
        return {"method": self.name}


class C3NetSteering(SteeringMethod):
    """C3Net through a :class:`DisplacementModel` (onnxruntime by default, torch optional).

    A model with ``predict_timed`` (:class:`uav_tracker.model.predictor.Predictor`) reports its
    stages separately (``resize``: preprocessing to the network input; ``infer``: the network); any
    other model is timed as a whole (``infer``).
    """

    name = "c3net"

    def __init__(self, predictor: DisplacementModel) -> None:
        self.predictor = predictor
        self._latency: Mapping[str, float] = {}
        timed = getattr(predictor, "predict_timed", None)
        self._predict_timed: Callable[[Any], tuple[Displacement, Mapping[str, float]]] | None = (
            timed if callable(timed) else None
        )

    @classmethod
    def from_path(cls, path: str | None = None, *, backend: str = "onnx", threads: int = 1) -> C3NetSteering:
        """Load a model file with ``uav_tracker.model.predictor.load_predictor`` (None: the shipped one)."""
        from uav_tracker.model.predictor import load_predictor

        return cls(load_predictor(path, backend=backend, threads=threads))

    def predict(self, frame: Frame) -> Displacement:
        if self._predict_timed is not None:
            out, self._latency = self._predict_timed(frame.image)
            return out
        t0 = time.perf_counter_ns()
        out = self.predictor.predict(frame.image)
        self._latency = {"infer": (time.perf_counter_ns() - t0) / 1e6}
        return out

    @property
    def last_latency_ms(self) -> Mapping[str, float]:
        return self._latency

    def run_info(self) -> dict[str, Any]:
        return {
            "method": self.name,
            "model_path": str(getattr(self.predictor, "path", "")),
            "model_hash": getattr(self.predictor, "model_hash", ""),
            "backend": getattr(self.predictor, "name", type(self.predictor).__name__),
        }


class OracleSteering(SteeringMethod):
    """Ground truth: the label of the true centroid of the frame (the SITL's ``truth(k).label``).

    Built :meth:`from_truth`, its presence is 1.0 when any target is visible and 0.0 when none is.
    """

    name = "oracle"

    def __init__(self, truth_fn: Callable[[int], Displacement]) -> None:
        self.truth_fn = truth_fn

    @classmethod
    def from_truth(cls, truth_fn: Callable[[int], ViewTruth]) -> OracleSteering:
        """The oracle of a view-truth function (the SITL's ``truth``): label and presence of frame ``k``."""

        def label(k: int) -> Displacement:
            truth = truth_fn(k)
            return Displacement(truth.label.x, truth.label.y, presence=1.0 if truth.count else 0.0)

        return cls(label)

    def predict(self, frame: Frame) -> Displacement:
        return self.truth_fn(frame.index)


class StaticSteering(SteeringMethod):
    """A static camera: never moves (and cannot tell whether anyone is in view: presence None)."""

    name = "static"

    def predict(self, frame: Frame) -> Displacement:
        return Displacement(0.0, 0.0)


class ConstantSteering(SteeringMethod):
    """Always the same displacement (tests, bench)."""

    name = "constant"

    def __init__(self, d: Displacement) -> None:
        self.d = d

    def predict(self, frame: Frame) -> Displacement:
        return self.d
