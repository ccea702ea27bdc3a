"""``uav-tracker explain``: Grad-CAM of both outputs + the B5xB6 activity map + the motion arrow (PNG)."""

from __future__ import annotations

import argparse
from pathlib import Path

from uav_lab.cli._scene_args import SCENE_HELP, add_scene_arguments, scene_spec_from_args

EPILOG = """examples:
  uav-tracker explain ../shared/data/PETS2009/S2L2 --frame 400 --yaw 10 --pitch -5 --out explain.png
  uav-tracker explain synthetic --frame 30 --out explain_synth.png
  uav-tracker explain photo.jpg --out explain_photo.png --block 4
"""

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".bmp")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "explain", help="explain a C3Net prediction (Grad-CAM, activity map)", description=__doc__, epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.epilog = EPILOG + "\nSCENE may also be an image file (.jpg/.png/.bmp).\n" + SCENE_HELP
    add_scene_arguments(p)
    p.add_argument("--frame", type=int, default=0, help="scene frame, 0-based (default 0)")
    p.add_argument("--yaw", type=float, default=0.0, help="camera yaw in degrees, + right (default 0: centre)")
    p.add_argument("--pitch", type=float, default=0.0, help="camera pitch in degrees, + up (default 0)")
    p.add_argument("--model", type=Path, default=None, help="torch checkpoint (default: the shipped models/c3net.pt)")
    p.add_argument("--block", type=int, default=None, help="conv block for Grad-CAM, 1-based (default: last)")
    p.add_argument("--out", type=Path, required=True, help="PNG to write")
    p.set_defaults(func=_explain)


def _explain(args: argparse.Namespace) -> int:
    from uav_tracker.model.checkpoint import load_checkpoint
    from uav_tracker.model.explain import explain, save_explanation_png
    from uav_tracker.model.predictor import DEFAULT_TORCH_MODEL_PATH

    ck = load_checkpoint(args.model or DEFAULT_TORCH_MODEL_PATH)
    image, label, title = _input(args)
    e = explain(ck.model, image, block=args.block, label=label)
    save_explanation_png(e, args.out, title=title)
    print(f"wrote {args.out}: predicted ({e.prediction[0]:+.3f}, {e.prediction[1]:+.3f})"
          + ("" if label is None else f", truth ({label[0]:+.3f}, {label[1]:+.3f})"))
    return 0


def _input(args: argparse.Namespace):
    from sitl.scenes import open_scene
    from sitl.scenes.mot import read_image
    from uav_tracker.geometry.camera import VirtualCamera
    from uav_tracker.geometry.truth import view_truth

    src = Path(args.scene)
    if src.suffix.lower() in IMAGE_SUFFIXES:
        return read_image(src), None, src.name
    with open_scene(scene_spec_from_args(args)) as scene:
        frame = scene.frame(args.frame)
        cam = VirtualCamera(scene.frame_size)
        pitch, yaw = cam.limits().clamp(args.pitch, args.yaw)
        truth = view_truth(scene.targets(args.frame), cam.window(pitch, yaw))
        title = f"{scene.name} frame {args.frame} pitch {pitch:+.1f} yaw {yaw:+.1f} ({truth.count} visible)"
        return cam.render(frame, pitch, yaw), (truth.label.x, truth.label.y), title
