"""``uav-tracker scene info|preview``: look at a scene and at one camera view inside it."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from sitl.scenes import open_scene
from uav_lab.cli._scene_args import SCENE_HELP, add_scene_arguments, scene_spec_from_args
from uav_tracker.errors import ConfigError, DataError
from uav_tracker.geometry.camera import CameraConfig

INFO_EPILOG = (
    SCENE_HELP
    + """
examples:
  uav-tracker scene info synthetic --seed 3
  uav-tracker scene info ../shared/data/PETS2009/S2L2 --json
  uav-tracker scene info S2L2/original.xml --images S2L2/img
"""
)

PREVIEW_EPILOG = (
    SCENE_HELP
    + """
The preview shows the whole frame with every box (amber), the camera window (cyan), the targets
counted as visible (green, > 50% of the box inside), their centroid and the label arrow (red);
below it the camera's view and the label values.

For the aerial world the preview is a top-down map instead: the vehicle (yellow) and its path (white),
the camera's footprint on the ground (cyan), every person (green when in view, amber otherwise), and
beside it the camera's view with the boxes; --pitch / --yaw are offsets from the mount's home attitude.

examples:
  uav-tracker scene preview synthetic --frame 100 --out synth.png
  uav-tracker scene preview aerial-orbit --frame 150 --yaw 20 --out aerial.png
  uav-tracker scene preview ../shared/data/PETS2009/S2L2 --frame 100 --yaw 12 --pitch 3 --out pets.png
"""
)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "scene",
        help="inspect a scene: statistics or a preview image",
        description="Look at a scene: statistics (info) or one camera view drawn over the full frame (preview).",
        epilog="examples:\n  uav-tracker scene info synthetic --seed 3\n"
        "  uav-tracker scene preview synthetic --frame 100 --yaw 10 --out synth.png\n",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ssub = p.add_subparsers(dest="scene_command", metavar="ACTION")
    ssub.required = True

    info = ssub.add_parser(
        "info",
        help="frames, size, fps, boxes, ids, people per frame",
        description="Print a scene's frame count, size, fps, boxes, ids and people per frame.",
        epilog=INFO_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_scene_arguments(info)
    info.add_argument("--json", action="store_true", help="print JSON instead of text")
    info.set_defaults(func=run_info)

    prev = ssub.add_parser(
        "preview",
        help="draw one frame with the camera window, boxes and label",
        description="Write a PNG of one frame with boxes, the camera window, visible targets and the label arrow.",
        epilog=PREVIEW_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_scene_arguments(prev)
    prev.add_argument("--frame", type=int, required=True, metavar="K", help="frame index (0-based)")
    prev.add_argument("--yaw", type=float, default=0.0, metavar="DEG", help="gimbal yaw, + right (default 0)")
    prev.add_argument("--pitch", type=float, default=0.0, metavar="DEG", help="gimbal pitch, + up (default 0)")
    prev.add_argument(
        "--fov-h", type=float, default=60.0, metavar="DEG", help="camera horizontal field of view (default 60)"
    )
    prev.add_argument("--out", required=True, metavar="PNG", help="output image file")
    prev.set_defaults(func=run_preview)


def run_info(args: argparse.Namespace) -> int:
    from sitl.preview import format_info, scene_info

    with open_scene(scene_spec_from_args(args)) as scene:
        info = scene_info(scene)
    if args.json:
        print(json.dumps(info))
    else:
        print(format_info(info))
    return 0


def run_preview(args: argparse.Namespace) -> int:
    import cv2

    from sitl.preview import render_preview

    out = Path(args.out)
    if out.suffix.lower() not in (".png", ".jpg", ".jpeg"):
        raise ConfigError(f"--out {out}: use a .png or .jpg file name")
    with open_scene(scene_spec_from_args(args)) as scene:
        if not 0 <= args.frame < scene.frame_count:
            raise ConfigError(f"--frame {args.frame} outside 0..{scene.frame_count - 1} of {scene.name}")
        pv = render_preview(
            scene, args.frame, pitch_deg=args.pitch, yaw_deg=args.yaw, camera=CameraConfig(fov_h_deg=args.fov_h)
        )
    out.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(out), pv.image):
        raise DataError(f"{out}: cannot write image")
    t = pv.truth
    print(f"{out}: frame {args.frame}, visible {t.count}, label ({t.label.x:+.3f}, {t.label.y:+.3f})", file=sys.stdout)
    return 0
