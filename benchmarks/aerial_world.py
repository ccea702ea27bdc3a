"""How fast the procedural aerial world renders: frames/s of the SITL camera's view at 320x240.

Each frame is what the SITL does per lock-step frame: the view for the vehicle's pose at that
frame and a gimbal attitude (a slow sweep around the home attitude, so the pyramid bands and the
people's culling vary), then its targets (the people's projected boxes). Prints the scene's build
time (ground texture, walkers) once and the frames/s of the render loop (median of ``--repeats``).
Issue 12 asks for >= 200 frames/s for lock-step replay.

    python benchmarks/aerial_world.py                       # 300 frames, seed 0, the programme path
    python benchmarks/aerial_world.py --path orbit --frames 600 --repeats 5
    python benchmarks/aerial_world.py --tracks ../shared/data/SDD/hyang-video7/gt_pedestrian.txt
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from sitl.scenes.aerial import PATH_KINDS, AerialConfig, AerialScene  # noqa: E402
from uav_tracker.geometry.camera import CameraConfig  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--frames", type=int, default=300, help="frames rendered per repeat (default 300)")
    p.add_argument("--repeats", type=int, default=3, help="timed repeats; the median is reported (default 3)")
    p.add_argument("--seed", type=int, default=0, help="scene seed (default 0)")
    p.add_argument("--path", choices=PATH_KINDS, default="programme", help="the vehicle's path (default programme)")
    p.add_argument("--altitude", type=float, default=30.0, help="altitude in metres, 10-50 (default 30)")
    p.add_argument("--tracks", type=Path, default=None, help="MOT-form real tracks to add (e.g. SDD gt_pedestrian.txt)")
    p.add_argument("--no-noise", action="store_true", help="without sensor noise")
    args = p.parse_args(argv)
    t0 = time.perf_counter()
    scene = AerialScene(
        AerialConfig(
            seed=args.seed,
            frames=args.frames,
            path=args.path,
            altitude_m=args.altitude,
            tracks_path=args.tracks,
            sensor_noise=not args.no_noise,
        )
    )
    build_s = time.perf_counter() - t0
    view = scene.camera_view(CameraConfig())
    home_pitch, home_yaw = view.home
    rates = []
    targets = 0
    for _ in range(args.repeats):
        t = time.perf_counter()
        for k in range(args.frames):
            pitch = home_pitch + 12.0 * math.sin(k / 37.0)
            yaw = home_yaw + 25.0 * math.sin(k / 53.0)
            view.render(k, pitch, yaw)
            targets += len(view.targets(k, pitch, yaw))
        rates.append(args.frames / (time.perf_counter() - t))
    w, h = view.output_size
    print(f"scene          {scene.name}  ({len(scene.crowd)} people, ground {scene.ground.image.shape[1]} px square)")
    print(f"build          {build_s:.2f} s")
    print(f"view           {w}x{h}, {targets / (args.frames * args.repeats):.1f} boxes per frame")
    print(
        f"frames/s       {statistics.median(rates):.0f}  (median of {args.repeats} x {args.frames} frames; "
        f"min {min(rates):.0f}, max {max(rates):.0f})"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
