"""``uav-tracker dataset``: draw labelled camera views of a scene for training C3Net."""

from __future__ import annotations

import argparse
from pathlib import Path

from sitl.scenes import open_scene
from uav_lab.cli._scene_args import SCENE_HELP, add_scene_arguments, scene_spec_from_args
from uav_tracker.geometry.camera import CameraConfig

EPILOG = (
    SCENE_HELP
    + """
Writes DIR/images/*.jpg (the camera views), DIR/labels.csv
(file,split,scene,frame,pitch_deg,yaw_deg,label_x,label_y,visible) and DIR/manifest.json
(scene, seed, camera, split frame ranges, counts, label histogram). Train and validation come
from different time ranges of the scene, with a gap between them. --seed seeds both the
synthetic scene and the drawing of the views.

examples:
  uav-tracker dataset synthetic --seed 3 --frames 2000 --out data/synth3 --samples 20000 --empty-fraction 0.15
  uav-tracker dataset ../shared/data/PETS2009/S2L2 --out data/pets --samples 2000 --seed 1
"""
)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "dataset",
        help="generate a labelled training set from a scene",
        description=__doc__,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_scene_arguments(p)
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created)")
    p.add_argument("--samples", type=int, required=True, metavar="N", help="number of views to draw")
    p.add_argument(
        "--val-fraction",
        type=float,
        default=0.2,
        metavar="F",
        help="share of samples (and of the timeline) for validation (default 0.2)",
    )
    p.add_argument(
        "--empty-fraction",
        type=float,
        default=None,
        metavar="F",
        help="share of views with nobody visible (default: whatever random views give)",
    )
    p.add_argument(
        "--gap-frames",
        type=int,
        default=None,
        metavar="N",
        help="frames left out after each train/val boundary (default: 2 s of the scene)",
    )
    p.add_argument("--fov-h", type=float, default=60.0, metavar="DEG", help="camera horizontal FoV (default 60)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from sitl.dataset import DatasetConfig, generate_dataset

    spec = scene_spec_from_args(args)
    # --seed seeds both the synthetic scene and the sampling of views
    cfg = DatasetConfig(
        samples=args.samples,
        seed=args.seed,
        val_fraction=args.val_fraction,
        empty_fraction=args.empty_fraction,
        gap_frames=args.gap_frames,
        camera=CameraConfig(fov_h_deg=args.fov_h),
    )
    with open_scene(spec) as scene, tqdm(total=cfg.samples, unit="view", disable=args.no_progress) as bar:
        summary = generate_dataset(
            scene,
            Path(args.out),
            cfg,
            scene_info={
                "source": spec.source,
                "gt": spec.gt,
                "images": spec.images,
                "seed": spec.seed,
                "frames": spec.frames,
            },
            progress=bar.update,
        )
    c = summary.counts
    print(f"{summary.out_dir}: {c['train']} train, {c['val']} val, {c['empty']} with nobody visible")
    return 0
