"""``uav-tracker bench controller``: per-frame latency from frame in to MAVLink bytes out, and replay frames/s.

Latency: the controller as it runs onboard -- frames from memory (camera windows of the scene),
C3Net, WMA, MAVLink over UDP to the SITL running in **another process** (as the autopilot is on a
real vehicle, so the simulator does not share the controller's interpreter) -- per-stage latency
of every step: ``resize`` (preprocessing to the network input), ``infer`` (the network), ``wma``
(smoothing + Eq. 1 + clamping), ``send`` (MAVLink encode + send) and ``total`` (frame in -> bytes
out).
``--frame-size 1280x720`` feeds full-size camera frames (the window scaled up) instead of the
network-sized window, so preprocessing costs what it costs onboard; in the same run the network is
timed on a ready input tensor (what ``bench model`` times), and the report gives the step's total over
it (issue 22's target: total p50 <= 1.25 x the network's p50 with 1280x720 frames in).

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
from pathlib import Path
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
TARGET_TOTAL_OVER_NETWORK = 1.25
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


def parse_frame_size(text: str) -> tuple[int, int]:
    """``WxH`` (``1280x720``) -> ``(w, h)``; ArgumentTypeError naming the text otherwise."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"frame size must be WxH, e.g. 1280x720, got {text!r}") from None
    if w < 2 or h < 2:
        raise argparse.ArgumentTypeError(f"frame size must be at least 2x2, got {text!r}")
    return w, h


def _network_ms(steering: SteeringMethod, frame: np.ndarray, iters: int) -> dict[str, float] | None:
    """The network alone on a ready input tensor (``bench model``'s measurement), None without a predictor."""
    predictor = getattr(steering, "predictor", None)
    forward = getattr(predictor, "forward", None)
    if forward is None:
        return None
    from uav_tracker.model.preprocess import as_stills, preprocess

    x = as_stills(preprocess(frame, size=predictor.input_size), getattr(predictor, "frames", 1))
    for _ in range(20):
        forward(x)
    ts = []
    for _ in range(iters):
        t0 = time.perf_counter_ns()
        forward(x)
        ts.append((time.perf_counter_ns() - t0) / 1e6)
    return _percentiles(ts)


def latency_bench(
    scene: Scene, *, frames: int, steering: SteeringMethod, flavour: str, frame_size: tuple[int, int] | None = None
) -> dict[str, Any]:
    """Per-stage latency of the onboard loop against a SITL in a separate process.

    ``frame_size``: the camera windows scaled to this size (full-size camera frames in); None: as rendered.
    """
    import multiprocessing

    import cv2

    from uav_tracker.control_loop import Controller, ControllerConfig
    from uav_tracker.geometry.camera import VirtualCamera
    from uav_tracker.link.mavlink import MavlinkGimbalLink, MavlinkLinkConfig

    camera = VirtualCamera(scene.frame_size)
    images = [camera.render(scene.frame(i), 0.0, 0.0) for i in range(min(frames, scene.frame_count))]
    if frame_size is not None:
        images = [cv2.resize(im, frame_size, interpolation=cv2.INTER_LINEAR) for im in images]
    ctx = multiprocessing.get_context("spawn")
    stop = ctx.Event()
    link = MavlinkGimbalLink(MavlinkLinkConfig(url="udpin:127.0.0.1:0"))  # the default heartbeat timeout
    link.open()  # bound before the SITL child exists: it sends to the port the link got
    child = ctx.Process(target=_sitl_child, args=(link.local_port, flavour, stop), daemon=True)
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
        network = _network_ms(steering, images[0], frames)
    finally:
        link.disconnect()
        stop.set()
        child.join(timeout=10)
        if child.is_alive():
            child.terminate()
    out: dict[str, Any] = {"protocol": protocol, "latency_ms": {s: _percentiles(v) for s, v in samples.items() if v},
                           "frame_size": list(images[0].shape[1::-1])}
    if network is not None:
        out["network_ms"] = network
        out["total_over_network_p50"] = out["latency_ms"]["total"]["p50"] / network["p50"]
    return out


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``bench controller``."""
    p.formatter_class = argparse.RawDescriptionHelpFormatter
    p.epilog = """examples:
  uav-tracker bench controller                       # shipped model, synthetic scene, 300 frames
  uav-tracker bench controller --scene ../shared/data/PETS2009/S2L2 --flavour px4 --json
  uav-tracker bench controller --method static       # the loop without the model
  uav-tracker bench controller --threads 1 --frame-size 1280x720 --no-live-scene   # full-size frames in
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
    p.add_argument("--frame-size", type=parse_frame_size, default=None, metavar="WxH",
                   help="feed camera frames of this size (e.g. 1280x720; default: the network-sized window)")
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
    scene: Scene,
    *,
    frames: int,
    method: str,
    model: str | None,
    backend: str,
    threads: int,
    flavour: str,
    live: bool,
    frame_size: tuple[int, int] | None = None,
) -> dict[str, Any]:
    """Run the closed loop and return the latency percentiles per stage and the frames/s."""
    from uav_lab.replay import ReplayConfig, run_replay
    from uav_tracker.methods import MethodOptions, steering_factory

    options = MethodOptions(model=Path(model) if model else None, backend=backend, threads=threads)
    factory = steering_factory(method, options)
    preloaded = PreloadedScene(scene, frames)
    onboard = latency_bench(
        preloaded,
        frames=frames,
        steering=factory(None) if method != "oracle" else _oracle_free(),
        flavour=flavour,
        frame_size=frame_size,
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
        "frame_size": onboard["frame_size"],
        "latency_ms": onboard["latency_ms"],
        **{k: onboard[k] for k in ("network_ms", "total_over_network_p50") if k in onboard},
        "latency_ms_in_process_replay": {s: _percentiles(v) for s, v in samples.items() if v},
        "replay_fps": result["fps"],
        "targets": {"p50_ms": TARGET_P50_MS, "p99_ms": TARGET_P99_MS, "replay_fps": TARGET_REPLAY_FPS,
                    "total_over_network_p50": TARGET_TOTAL_OVER_NETWORK},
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
            frame_size=args.frame_size,
        )
    finally:
        scene.close()
    if args.json:
        sys.stdout.write(json.dumps(out) + "\n")
        return 0
    lines = [
        f"controller bench: {out['scene']}, {out['method']}, {out['flavour']} ({out['protocol']}), "
        f"{out['frames']} frames of {out['frame_size'][0]}x{out['frame_size'][1]}",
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
    net = out.get("network_ms")
    if net is not None:
        lines.append(
            f"network alone on a ready tensor: p50 {net['p50']:.3f} ms, p99 {net['p99']:.3f} ms; step total / network "
            f"p50 {out['total_over_network_p50']:.2f}x (target <= {TARGET_TOTAL_OVER_NETWORK:g}x with 1280x720 in)"
        )
    lines.append(f"replay (preloaded scene): {out['replay_fps']:.1f} frames/s (target >= {TARGET_REPLAY_FPS:g})")
    if "replay_fps_live_scene" in out:
        lines.append(f"replay (scene rendered on the fly): {out['replay_fps_live_scene']:.1f} frames/s")
    sys.stdout.write("\n".join(lines) + "\n")
    return 0
