"""``uav-tracker bench controller``: per-frame latency from frame in to MAVLink bytes out, and replay frames/s.

Latency: the controller as it runs onboard -- frames from memory (camera windows of the scene),
C3Net, WMA, MAVLink over UDP to the SITL running in **another process** (as the autopilot is on a
real vehicle, so the simulator does not share the controller's interpreter) -- per-stage latency
of every step: ``resize`` (preprocessing to the network input), ``infer`` (the network), ``wma``
(smoothing + Eq. 1 + clamping), ``send`` (MAVLink encode + send) and ``total`` (frame in -> bytes
out).

Replay frames/s: the real closed loop (SITL + controller in one process over UDP, lock-step) on
the scene preloaded into memory, so that it measures the loop (SITL gimbal + render crop + ground
truth, MAVLink both ways, controller), not JPEG decoding or the procedural generator; the frames/s
with the scene rendered on the fly are reported too, and the in-process latencies for comparison.
Targets (2 cores): p50 <= 2 ms, p99 <= 10 ms, replay >= 300 frames/s. Numbers, never assertions.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any

import numpy as np

from sitl.flavours import FLAVOUR_NAMES
from sitl.scene import Scene, Target
from uav_tracker.sources.base import FrameSource, SourceStats
from uav_tracker.steering import SteeringMethod
from uav_tracker.types import Frame

TARGET_P50_MS = 2.0
TARGET_P99_MS = 10.0
TARGET_REPLAY_FPS = 300.0
STAGES = ("sync", "resize", "infer", "wma", "send", "total")


class PreloadedScene(Scene):
    """The first ``frames`` frames and targets of a scene, held in memory."""

    def __init__(self, scene: Scene, frames: int) -> None:
        n = min(frames, scene.frame_count)
        self.name = f"{getattr(scene, 'name', 'scene')} (preloaded)"
        self.annotation = scene.annotation
        self._fps = scene.fps
        self._size = scene.frame_size
        self._frames = [scene.frame(i) for i in range(n)]
        self._targets = [scene.targets(i) for i in range(n)]

    @property
    def frame_count(self) -> int:
        return len(self._frames)

    @property
    def fps(self) -> float:
        return self._fps

    @property
    def frame_size(self) -> tuple[int, int]:
        return self._size

    def frame(self, index: int) -> np.ndarray:
        self._check_index(index)
        return self._frames[index]

    def targets(self, index: int) -> tuple[Target, ...]:
        self._check_index(index)
        return self._targets[index]


class _BlankScene(Scene):
    """An empty plaza for the SITL child process of the latency run (it only has to be the autopilot)."""

    name = "blank"

    @property
    def frame_count(self) -> int:
        return 1_000_000

    @property
    def fps(self) -> float:
        return 7.0

    @property
    def frame_size(self) -> tuple[int, int]:
        return (768, 576)

    def frame(self, index: int) -> np.ndarray:
        return np.zeros((576, 768, 3), np.uint8)

    def targets(self, index: int) -> tuple[Target, ...]:
        return ()


def _sitl_child(port: int, flavour: str, stop: Any) -> None:
    """Child process: a free-running SITL talking to ``udpin:127.0.0.1:port`` until ``stop`` is set."""
    from sitl.vehicle import SitlConfig, SitlVehicle

    sitl = SitlVehicle(
        _BlankScene(), SitlConfig(mavlink_url=f"udpout:127.0.0.1:{port}", flavour=flavour, lockstep=False)
    )
    sitl.start()
    stop.wait(600)
    sitl.stop()


class MemorySource(FrameSource):
    """Frames from a list, stamped when read (the camera delivered them just now)."""

    def __init__(self, images: list[np.ndarray]) -> None:
        self.images = images
        self.stats = SourceStats()
        self._i = 0
        self._open = False

    def open(self) -> None:
        self._i = 0
        self._open = True

    @property
    def is_open(self) -> bool:
        return self._open

    def read(self, timeout_s: float = 1.0) -> Frame | None:
        img = self.images[self._i % len(self.images)]
        frame = Frame(image=img, t_ns=time.monotonic_ns(), index=self._i)
        self._i += 1
        self.stats.frames_read += 1
        return frame

    def close(self) -> None:
        self._open = False


def latency_bench(scene: Scene, *, frames: int, steering: SteeringMethod, flavour: str) -> dict[str, Any]:
    """Per-stage latency of the onboard loop against a SITL in a separate process."""
    import multiprocessing

    from uav_lab.replay import free_udp_port
    from uav_tracker.controller import Controller, ControllerConfig
    from uav_tracker.geometry.camera import VirtualCamera
    from uav_tracker.link.mavlink import MavlinkGimbalLink, MavlinkLinkConfig

    camera = VirtualCamera(scene.frame_size)
    images = [camera.render(scene.frame(i), 0.0, 0.0) for i in range(min(frames, scene.frame_count))]
    port = free_udp_port()
    ctx = multiprocessing.get_context("spawn")
    stop = ctx.Event()
    link = MavlinkGimbalLink(MavlinkLinkConfig(url=f"udpin:127.0.0.1:{port}"))  # the default heartbeat timeout
    link.open()
    child = ctx.Process(target=_sitl_child, args=(port, flavour, stop), daemon=True)
    child.start()
    samples: dict[str, list[float]] = {s: [] for s in STAGES}

    def on_step(record: Any, stats: Any) -> None:
        for stage in STAGES:
            if stage in record.latency_ms:
                samples[stage].append(record.latency_ms[stage])

    try:
        link.connect(timeout_s=60)
        source = MemorySource(images)
        source.open()
        controller = Controller(source, steering, link, ControllerConfig(fov=camera.fov))
        controller.run(max_frames=20)  # warm-up (first inference allocates)
        samples = {s: [] for s in STAGES}
        controller.run(max_frames=frames, on_step=on_step)
        protocol = link.protocol
    finally:
        link.disconnect()
        stop.set()
        child.join(timeout=10)
        if child.is_alive():
            child.terminate()
    return {"protocol": protocol, "latency_ms": {s: _percentiles(v) for s, v in samples.items() if v}}


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``bench controller``."""
    p.formatter_class = argparse.RawDescriptionHelpFormatter
    p.epilog = """examples:
  uav-tracker bench controller                       # shipped model, synthetic scene, 300 frames
  uav-tracker bench controller --scene ../shared/data/PETS2009/S2L2 --flavour px4 --json
  uav-tracker bench controller --method static       # the loop without the model
"""
    p.add_argument("--scene", default="synthetic", help="scene: 'synthetic' or a MOT folder (default synthetic)")
    p.add_argument("--frames", type=int, default=300, help="frames to run (default 300)")
    p.add_argument(
        "--method", choices=("c3net", "oracle", "static"), default="c3net", help="steering method (default c3net)"
    )
    p.add_argument("--model", default=None, help="C3Net model (default: the shipped models/c3net.onnx)")
    p.add_argument("--backend", choices=("onnx", "torch"), default="onnx", help="inference backend (default onnx)")
    p.add_argument("--threads", type=int, default=1, help="inference threads (default 1)")
    p.add_argument("--flavour", choices=FLAVOUR_NAMES, default="ardupilot", help="SITL flavour")
    p.add_argument("--no-live-scene", action="store_true", help="skip the run with the scene rendered on the fly")
    p.add_argument("--json", action="store_true", help="print the numbers as JSON")


def _percentiles(values: list[float]) -> dict[str, float]:
    a = np.asarray(values, dtype=np.float64)
    if a.size == 0:
        return {"p50": float("nan"), "p99": float("nan"), "mean": float("nan"), "max": float("nan")}
    return {
        "p50": float(np.percentile(a, 50)),
        "p99": float(np.percentile(a, 99)),
        "mean": float(a.mean()),
        "max": float(a.max()),
    }


def _oracle_free() -> SteeringMethod:
    """The oracle needs the SITL's truth, which the latency run does not have: steer nowhere."""
    from uav_tracker.steering import StaticSteering

    return StaticSteering()


def run_bench(
    scene: Scene, *, frames: int, method: str, model: str | None, backend: str, threads: int, flavour: str, live: bool
) -> dict[str, Any]:
    """Run the closed loop and return the latency percentiles per stage and the frames/s."""
    from uav_lab.replay import ReplayConfig, run_replay, steering_factory

    factory = steering_factory(method, model=model, backend=backend, threads=threads)
    preloaded = PreloadedScene(scene, frames)
    onboard = latency_bench(
        preloaded, frames=frames, steering=factory(None) if method != "oracle" else _oracle_free(), flavour=flavour
    )
    samples: dict[str, list[float]] = {s: [] for s in STAGES}

    def on_step(record: Any, stats: Any) -> None:
        for stage in STAGES:
            if stage in record.latency_ms:
                samples[stage].append(record.latency_ms[stage])

    config = ReplayConfig(flavour=flavour, frames=preloaded.frame_count)
    result = run_replay(preloaded, config, factory, on_step=on_step)
    out: dict[str, Any] = {
        "scene": getattr(scene, "name", "scene"),
        "method": method,
        "flavour": flavour,
        "protocol": result["protocol"],
        "frames": result["frames"],
        "latency_ms": onboard["latency_ms"],
        "latency_ms_in_process_replay": {s: _percentiles(v) for s, v in samples.items() if v},
        "replay_fps": result["fps"],
        "targets": {"p50_ms": TARGET_P50_MS, "p99_ms": TARGET_P99_MS, "replay_fps": TARGET_REPLAY_FPS},
    }
    if live:
        t0 = time.perf_counter()
        live_result = run_replay(scene, config, factory)
        out["replay_fps_live_scene"] = live_result["fps"]
        out["live_wall_s"] = time.perf_counter() - t0
    return out


def main(args: argparse.Namespace) -> int:
    """Print the controller benchmark."""
    from sitl.scenes import SceneSpec, open_scene

    scene = open_scene(SceneSpec(source=args.scene, frames=args.frames if args.scene == "synthetic" else None))
    try:
        out = run_bench(
            scene,
            frames=args.frames,
            method=args.method,
            model=args.model,
            backend=args.backend,
            threads=args.threads,
            flavour=args.flavour,
            live=not args.no_live_scene,
        )
    finally:
        scene.close()
    if args.json:
        sys.stdout.write(json.dumps(out) + "\n")
        return 0
    lines = [
        f"controller bench: {out['scene']}, {out['method']}, {out['flavour']} ({out['protocol']}), "
        f"{out['frames']} frames",
        f"{'stage':8s} {'p50 ms':>8s} {'p99 ms':>8s} {'mean ms':>8s} {'max ms':>8s}",
    ]
    for stage, p in out["latency_ms"].items():
        lines.append(f"{stage:8s} {p['p50']:8.3f} {p['p99']:8.3f} {p['mean']:8.3f} {p['max']:8.3f}")
    ip = out["latency_ms_in_process_replay"].get("total")
    if ip:
        lines.append(
            f"(in-process lock-step replay, SITL sharing the interpreter: total p50 {ip['p50']:.3f} ms, "
            f"p99 {ip['p99']:.3f} ms)"
        )
    total = out["latency_ms"].get("total", {})
    lines.append(
        f"frame in -> MAVLink out: p50 {total.get('p50', float('nan')):.3f} ms (target <= {TARGET_P50_MS:g}), "
        f"p99 {total.get('p99', float('nan')):.3f} ms (target <= {TARGET_P99_MS:g})"
    )
    lines.append(f"replay (preloaded scene): {out['replay_fps']:.1f} frames/s (target >= {TARGET_REPLAY_FPS:g})")
    if "replay_fps_live_scene" in out:
        lines.append(f"replay (scene rendered on the fly): {out['replay_fps_live_scene']:.1f} frames/s")
    sys.stdout.write("\n".join(lines) + "\n")
    return 0
