"""Monitoring metrics through the camera bridge (free-running, real time) vs ``replay`` (lock-step) on one scene.

The bridge loop is :func:`uav_lab.bridged.run_bridged`: our SITL with no camera as the autopilot, the
bridge (``--set-limits``) and the controller (C3Net) on its MJPEG stream. It takes the scene's real time.

    python benchmarks/bridge_vs_replay.py --seed 0 --frames 300
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from sitl.scenes import SceneSpec, open_scene  # noqa: E402
from uav_lab.bridged import run_bridged  # noqa: E402
from uav_lab.replay import ReplayConfig, run_replay, steering_factory  # noqa: E402
from uav_tracker.steering import C3NetSteering  # noqa: E402

METRICS = ("avg_targets_in_fov", "monitoring_time", "avg_centroid_distance_px")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seed", type=int, default=0, help="synthetic scene seed (default 0)")
    p.add_argument("--frames", type=int, default=300, help="synthetic scene length (default 300)")
    p.add_argument("--speed", type=float, default=1.0, help="bridge frame-rate multiplier (default 1: real time)")
    args = p.parse_args()
    spec = SceneSpec(source="synthetic", seed=args.seed, frames=args.frames)
    replay = run_replay(open_scene(spec), ReplayConfig(flavour="ardupilot"), steering_factory("c3net"))
    t0 = time.perf_counter()
    bridged = run_bridged(open_scene(spec), C3NetSteering.from_path(None), speed=args.speed)
    wall_s = time.perf_counter() - t0
    print(f"synthetic:{args.seed}:{args.frames}, ArduPilot flavour, ideal gimbal, C3Net")
    print(f"{'metric':28s} {'replay':>10s} {'bridge':>10s} {'diff':>8s}")
    for key in METRICS:
        r, b = replay[key], bridged[key]
        print(f"{key:28s} {r:10.2f} {b:10.2f} {100.0 * (b - r) / r:+7.1f} %")
    age = bridged["attitude_age_ms"]
    print(
        f"bridge: {bridged['frames']} frames in {wall_s:.1f} s, {bridged['steps']} controller steps, fresh attitude "
        f"{bridged['fresh_attitude_pct']:.0f} %, attitude age p50 {age['p50']:.1f} / p95 {age['p95']:.1f} / max "
        f"{age['max']:.1f} ms, limits set {json.dumps(bridged['limits_set'])}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
