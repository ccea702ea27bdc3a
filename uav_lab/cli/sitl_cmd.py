"""``uav-tracker sitl``: run the simulated autopilot + gimbal + camera on a scene, free-running."""

from __future__ import annotations

import argparse
import json
import signal
import threading
from typing import Any

from uav_lab.cli._scene_args import SCENE_HELP, add_scene_arguments, add_vehicle_arguments
from uav_tracker.cli._log_args import add_log_arguments, open_log
from uav_tracker.errors import ConfigError

EPILOG = """examples:
  uav-tracker sitl synthetic --mavlink udpout:127.0.0.1:14550 --video http://127.0.0.1:5600/video.mjpg
  uav-tracker sitl ../shared/data/PETS2009/S2L2 --mavlink udpin:0.0.0.0:14550 --flavour px4 --gimbal realistic
  uav-tracker sitl synthetic --mavlink tcpin:127.0.0.1:5760 --speed 2 --frames 300 --json --log logs/sitl.mcap
  uav-tracker sitl synthetic --mavlink udpout:127.0.0.1:14550 --flavour px4 --signing-key ~/.mavlink.key
  uav-tracker sitl synthetic --mavlink /dev/ttyUSB0:921600     # a serial line (or one end of a pty pair)

then point a client at it, e.g. `uav-tracker run --connect udpin:0.0.0.0:14550 --video http://127.0.0.1:5600/video.mjpg`
(or MAVSDK: add_any_connection("udpin://0.0.0.0:14550")). The SITL streams frames at the scene's frame
rate times --speed and prints the monitoring metrics when the scene ends or on Ctrl-C / SIGTERM.
"""


def _scene_arguments(p: argparse.ArgumentParser) -> None:
    add_scene_arguments(p)
    p.epilog = (p.epilog or "") + "\n" + SCENE_HELP


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sitl",
        help="simulated autopilot + gimbal (MAVLink gimbal v2) + camera stream on a scene",
        description="Run the SITL: a simulated ArduPilot or PX4 autopilot that is the gimbal manager of a simulated "
        "gimbal (Gimbal Protocol v2 and legacy DO_MOUNT_CONTROL over real MAVLink), rendering the virtual camera's "
        "window of the scene at the gimbal angles, optionally streamed as MJPEG over HTTP for cv2.VideoCapture. "
        "Runs free (frames at the scene rate x --speed) until the scene ends or it is interrupted, then reports "
        "the monitoring metrics (targets in FoV, monitoring time, centroid distance).",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    _scene_arguments(p)
    p.add_argument(
        "--mavlink",
        required=True,
        metavar="URL",
        help="MAVLink endpoint: udpout:HOST:PORT, udpin:HOST:PORT, tcp:HOST:PORT, tcpin:HOST:PORT "
        "or a serial DEVICE[:BAUD]",
    )
    add_vehicle_arguments(p)
    p.add_argument(
        "--video",
        metavar="URL",
        default=None,
        help="serve the camera as MJPEG over HTTP at this URL, e.g. http://127.0.0.1:5600/video.mjpg "
        "(announced in VIDEO_STREAM_INFORMATION); default: no stream",
    )
    p.add_argument("--speed", type=float, default=1.0, help="frame rate multiplier (default 1: the scene's rate)")
    p.add_argument("--sysid", type=int, default=1, help="MAVLink system id of the vehicle (default 1)")
    p.add_argument(
        "--signing-key",
        metavar="FILE",
        default=None,
        help="MAVLink2 signing key (32 bytes or 64 hex): sign everything, drop unsigned messages "
        "(give the client the same key: `run --signing-key FILE`)",
    )
    p.add_argument("--json", action="store_true", help="print the metrics as one JSON object")
    add_log_arguments(p)
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from sitl.scenes import open_scene
    from sitl.vehicle import SitlConfig, SitlVehicle
    from uav_lab.cli._scene_args import scene_spec_from_args
    from uav_tracker.geometry.camera import CameraConfig

    spec = scene_spec_from_args(args)
    if args.frames is not None and args.frames < 1:
        raise ConfigError(f"--frames must be >= 1, got {args.frames}")
    cfg = SitlConfig(
        mavlink_url=args.mavlink,
        flavour=args.flavour,
        gimbal=args.gimbal,
        camera=CameraConfig(fov_h_deg=args.fov_h),
        lockstep=False,
        initial_pitch_deg=args.initial_pitch,
        initial_yaw_deg=args.initial_yaw,
        max_frames=args.frames,
        speed=args.speed,
        video_url=args.video,
        system_id=args.sysid,
        signing_key_path=args.signing_key,
    )
    scene = open_scene(spec)
    recorder = open_log(args)
    sitl = SitlVehicle(scene, cfg, recorder=recorder)
    interrupted = threading.Event()

    def on_signal(signum: int, _frame: Any) -> None:
        interrupted.set()

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        sitl.start()
        if not args.json:
            print(
                f"SITL {cfg.flavour} ({cfg.gimbal} gimbal) on {cfg.mavlink_url}: {sitl.frame_count} frames of "
                f"{getattr(scene, 'name', 'scene')} at {sitl.fps * cfg.speed:.1f} fps"
                + (f", video {sitl.video_uri}" if sitl.video_uri else "")
                + (", MAVLink2 signing on" if cfg.signing_key_path else ""),
                flush=True,
            )
        while not interrupted.is_set() and not sitl.wait_finished(0.2):
            pass
    finally:
        sitl.stop()
        for s, h in old.items():
            signal.signal(s, h)
        recorder.close()
        scene.close()
    result = sitl.result().as_dict()
    single = sitl.single_target_result()
    scored = result if single is None else {"annotation": "single", **single.as_dict()}
    report = {
        **scored,
        "frames_delivered": sitl.frames_delivered,
        "bad_frames": sitl.bad_frames,
        "interrupted": interrupted.is_set(),
        "flavour": cfg.flavour,
        "gimbal": cfg.gimbal,
        "dropped": sitl.dropped(),
    }
    if sitl.error is not None:  # never partial metrics as if complete: a one-line error, exit 2
        from uav_lab.replay import SimulationError

        raise SimulationError(f"{sitl.error} ({result['frames']} of {sitl.frame_count} frames; no metrics reported)")
    if args.json:
        print(json.dumps(report))
        return 0
    bad = f" (+{sitl.bad_frames} bad skipped, see the log)" if sitl.bad_frames else ""
    print(f"frames           {result['frames']}{bad}{' (interrupted)' if interrupted.is_set() else ''}")
    from uav_lab.cli.replay import metric_lines

    for line in metric_lines(report):
        print(line)
    return 0
