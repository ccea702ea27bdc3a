"""``uav-tracker eval``: the paper's Tables 2, 3 and 4 for every method, on the same frames, in one run."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from uav_lab.eval.config import EvalSettings

EPILOG = """examples:
  uav-tracker eval                                               # S2L2, TUD, synthetic seeds 0 and 900, all methods
  uav-tracker eval --methods c3net,hog,tinyyolo,pdn,oracle,static --scenes S2L2,TUD,synthetic:0,synthetic:900 \\
      --out reports/eval
  uav-tracker eval --methods c3net,hog --scenes synthetic:0:60 --tables 3 --jobs 1   # a quick look
  uav-tracker eval --scenes ../shared/data/MOT15/TUD-Stadtmitte --still ../shared/data/MOT15/TUD-Stadtmitte@0:60

SCENES (comma-separated): S2L2 and TUD (under --data-root), synthetic[:SEED[:FRAMES]] (default 300 frames)
or any MOT folder (img/ + gt.txt). Table 2 uses each scene's held-out windows (S2L2: frames 300-359 and
370-435, the model card's validation and test ranges) unless --still names the sources.
Methods: c3net (the shipped model or --model), hog (SVM-HOG + SORT), tinyyolo (YOLOv3-tiny + SORT),
pdn (the PDN trained here, models/pdn.onnx or --pdn-model, + SORT), oracle (true centroid), static (camera
never moves).
"""

DEFAULT_METHODS = "c3net,hog,tinyyolo,pdn,oracle,static"
DEFAULT_SCENES = "S2L2,TUD,synthetic:0,synthetic:900"


def default_data_root() -> Path:
    """``$UAV_TRACKER_DATA`` or ``../shared/data`` beside the repository."""
    env = os.environ.get("UAV_TRACKER_DATA")
    return Path(env) if env else Path(__file__).resolve().parents[2].parent / "shared" / "data"


def _csv(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``eval`` to the ``uav-tracker`` subcommands."""
    repo = Path(__file__).resolve().parents[2]
    p = sub.add_parser(
        "eval",
        help="C3Net vs HOG+KF / tinyYOLO+KF / PDN+KF / oracle / static: paper Tables 2-4, figures, report",
        description="Compare steering methods on the same frames: Table 2 (still-image error on held-out "
        "windows), Table 3 (closed-loop monitoring: targets in FoV, monitoring time, centroid distance, per "
        "sequence and gimbal model) and Table 4 (frames/s at 1 and 2 threads, model size, peak RSS, speed ratio "
        "to C3Net). Writes report.md, report.json and PNG figures into --out. Independent sequence x method "
        "jobs run in parallel processes; Table 4 runs afterwards, one method at a time.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--methods", default=DEFAULT_METHODS, help=f"comma-separated (default {DEFAULT_METHODS})")
    p.add_argument("--scenes", default=DEFAULT_SCENES, help=f"comma-separated (default {DEFAULT_SCENES})")
    p.add_argument("--still", action="append", default=None, metavar="SPEC",
                   help="Table 2 window source, PATH[@START:END] or synthetic:SEED:FRAMES (repeatable)")
    p.add_argument("--out", type=Path, default=Path("reports/eval"), help="output folder (default reports/eval)")
    p.add_argument("--tables", default="2,3,4", help="which tables (default 2,3,4)")
    p.add_argument("--gimbals", default="ideal,realistic", help="gimbal models for Table 3 (default ideal,realistic)")
    p.add_argument("--flavour", default="ardupilot", help="autopilot flavour of the SITL (default ardupilot)")
    p.add_argument("--frames", type=int, default=None, help="at most N frames per closed-loop run (default: all)")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                   help=f"parallel worker processes (default: the CPU count, {os.cpu_count()})")
    p.add_argument("--data-root", type=Path, default=None,
                   help="where S2L2 and TUD live (default $UAV_TRACKER_DATA or ../shared/data)")
    p.add_argument("--model", default=None, help="C3Net ONNX model (default: the shipped models/c3net.onnx)")
    p.add_argument("--yolo-dir", default=str(repo.parent / "shared" / "models" / "yolov3-tiny"),
                   help="folder with yolov3-tiny.cfg + yolov3-tiny.weights (default ../shared/models/yolov3-tiny)")
    p.add_argument("--yolo-cfg", default=None, help="YOLOv3-tiny cfg file (overrides --yolo-dir's)")
    p.add_argument("--pdn-model", default=None, help="PDN ONNX file (default: the shipped models/pdn.onnx)")
    p.add_argument("--yolo-weights", default=None, help="YOLOv3-tiny weights file (overrides --yolo-dir's)")
    p.add_argument("--windows", type=int, default=4, help="Table 2: random windows per frame (default 4)")
    p.add_argument("--stride", type=int, default=2, help="Table 2: every Nth frame (default 2)")
    p.add_argument("--computing-frames", type=int, default=40, help="Table 4: distinct frames (default 40)")
    p.add_argument("--computing-iters", type=int, default=120,
                   help="Table 4: timed calls per thread count (default 120)")
    p.add_argument("--computing-warmup", type=int, default=10, help="Table 4: untimed calls first (default 10)")
    p.add_argument("--no-figures", action="store_true", help="tables only")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.set_defaults(func=main)


def settings_from_args(args: argparse.Namespace) -> EvalSettings:
    """The :class:`uav_lab.eval.config.EvalSettings` the arguments describe."""
    from uav_lab.eval.config import EvalSettings, parse_scene, parse_still
    from uav_lab.eval.methods import MethodSettings
    from uav_tracker.errors import ConfigError

    data_root = args.data_root or default_data_root()
    try:
        tables = tuple(int(t) for t in _csv(args.tables))
    except ValueError as e:
        raise ConfigError(f"--tables must be numbers among 2,3,4, got {args.tables!r}") from e
    return EvalSettings(
        methods=tuple(_csv(args.methods)),
        scenes=tuple(parse_scene(s, data_root) for s in _csv(args.scenes)),
        out=args.out,
        still=tuple(parse_still(s) for s in args.still) if args.still else None,
        gimbals=tuple(_csv(args.gimbals)),
        flavour=args.flavour,
        frames=args.frames,
        tables=tables,
        jobs=args.jobs,
        method_settings=MethodSettings(model=args.model, yolo_dir=args.yolo_dir, yolo_cfg=args.yolo_cfg,
                                       yolo_weights=args.yolo_weights, pdn_model=args.pdn_model),
        windows_per_frame=args.windows,
        still_stride=args.stride,
        computing_frames=args.computing_frames,
        computing_iters=args.computing_iters,
        computing_warmup=args.computing_warmup,
        figures=not args.no_figures,
    )


def main(args: argparse.Namespace, argv: list[str] | None = None) -> int:
    """Run the evaluation; print where the report is and the check lines. Exit 1 if a job failed."""
    from uav_lab.eval.report import markdown
    from uav_lab.eval.runner import run_eval

    settings = settings_from_args(args)
    report = run_eval(settings, progress=not args.no_progress, argv=argv if argv is not None else sys.argv[2:])
    text = markdown(report, [])
    checks = text.split("## Checks (issue 10)", 1)
    print(f"wrote {settings.out / 'report.md'}, {settings.out / 'report.json'} ({report['wall_s']:.0f} s)")
    if len(checks) == 2:
        print(checks[1].strip())
    for e in report["errors"]:
        print(f"FAILED: {e}", file=sys.stderr)
    return 1 if report["errors"] else 0
