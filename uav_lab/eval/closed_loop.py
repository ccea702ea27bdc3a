"""Table 3: closed-loop monitoring per sequence, gimbal model and method, with per-frame traces.

One job is one real replay (:func:`uav_lab.replay.run_replay`: SITL + controller over MAVLink/UDP
on 127.0.0.1, lock-step) from the same initial camera position (the scene centre). Its aggregate
metrics come from the SITL; the per-frame curves of the figures come from the SITL's ground truth
too, through the recorder seam: :class:`TraceRecorder` keeps, for every rendered frame, the number
of visible targets and the centroid distance from the image centre (``/sitl/truth``), and for every
controller step its total latency (frame in -> MAVLink bytes out).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from uav_lab.eval.config import SceneRef
from uav_lab.eval.methods import MethodSettings, steering_factory
from uav_tracker.geometry.camera import CameraConfig
from uav_tracker.recording import NullRecorder, StepRecord, TruthRecord

METHOD_COST = {"hog": 100.0, "tinyyolo": 70.0, "pdn": 6.0, "c3net": 3.0}
"""Rough ms per frame, to start the longest jobs first."""


class TraceRecorder(NullRecorder):
    """A :class:`uav_tracker.recording.Recorder` that keeps per-frame truth and step latency in memory.

    Cheap and never raises (the recorder contract); MAVLink traffic, frames and events are ignored
    (:class:`~uav_tracker.recording.NullRecorder`'s no-ops).
    """

    def __init__(self, window_size: tuple[int, int] = (320, 240)) -> None:
        self.window_size = window_size
        self.visible: dict[int, int] = {}
        self.distance_px: dict[int, float | None] = {}
        self.total_ms: list[float] = []

    def record_step(self, t_ns: int, step: StepRecord) -> None:
        total = step.latency_ms.get("total") if step.latency_ms else None
        if total is not None and math.isfinite(total):
            self.total_ms.append(float(total))

    def record_truth(self, t_ns: int, truth: TruthRecord) -> None:
        k = int(truth.frame_index)
        self.visible[k] = len(truth.visible_ids)
        c = truth.centroid_px
        w, h = self.window_size
        self.distance_px[k] = None if c is None else math.hypot(c[0] - w / 2.0, c[1] - h / 2.0)

    def series(self) -> dict[str, list]:
        """``frame``, ``visible`` and ``distance_px`` (None where nobody was visible), in frame order."""
        frames = sorted(self.visible)
        return {
            "frame": frames,
            "visible": [self.visible[k] for k in frames],
            "distance_px": [self.distance_px[k] for k in frames],
        }


@dataclass(frozen=True, kw_only=True)
class ClosedLoopJob:
    """One Table 3 cell: a sequence, a gimbal model and a method."""

    scene: SceneRef
    method: str
    gimbal: str
    flavour: str
    frames: int | None
    settings: MethodSettings

    @property
    def label(self) -> str:
        return f"table 3 {self.scene.name} {self.gimbal} {self.method}"

    @property
    def cost(self) -> float:
        n = self.frames or self.scene.frames or 400
        return n * METHOD_COST.get(self.method, 2.0)


def open_scene_ref(ref: SceneRef) -> Any:
    """Open the scene ``ref`` names (``sitl.scenes.open_scene``)."""
    from sitl.scenes import SceneSpec, open_scene

    if ref.is_synthetic:
        return open_scene(SceneSpec(source="synthetic", seed=ref.seed, frames=ref.frames))
    return open_scene(SceneSpec(source=ref.source))


def run_closed_loop(job: ClosedLoopJob) -> dict[str, Any]:
    """Replay ``job`` and return its metrics, per-frame trace and replay step latency."""
    from uav_lab.replay import ReplayConfig, run_replay

    t0 = time.perf_counter()
    factory = steering_factory(job.method, job.settings)
    camera = CameraConfig()
    trace = TraceRecorder(camera.window_size)
    scene = open_scene_ref(job.scene)
    try:
        n = scene.frame_count if job.frames is None else min(job.frames, scene.frame_count)
        config = ReplayConfig(flavour=job.flavour, gimbal=job.gimbal, frames=n, camera=camera)
        result = run_replay(scene, config, factory, trace)
    finally:
        scene.close()
    steps = np.asarray(trace.total_ms)
    return {
        "scene": job.scene.name,
        "gimbal": job.gimbal,
        "flavour": job.flavour,
        "method": job.method,
        "avg_targets_in_fov": result["avg_targets_in_fov"],
        "monitoring_time": result["monitoring_time"],
        "avg_centroid_distance_px": result["avg_centroid_distance_px"],
        "frames": result["frames"],
        "fps": result["fps"],
        "holds": result.get("holds"),
        "frames_skipped": result.get("frames_skipped"),
        "not_sent": result.get("not_sent"),
        "bad_frames": result.get("bad_frames"),
        "step_p50_ms": float(np.percentile(steps, 50)) if len(steps) else None,
        "step_p99_ms": float(np.percentile(steps, 99)) if len(steps) else None,
        "series": trace.series(),
        "seconds": time.perf_counter() - t0,
    }
