"""``uav-tracker replay-log``: replay a recorded flight's frames open-loop through a model and compare."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

EPILOG = """examples:
  uav-tracker replay-log tests/fixtures/flight.mcap
  uav-tracker replay-log logs/20261213-051500.mcap --model runs/new/c3net.onnx --json
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "replay-log", help="feed a flight log's frames through a model open-loop and compare the commands",
        description="Feed the recorded frames of a flight log through predictor -> WMA -> angles (no gimbal) and "
                    "report how the commands differ from the recorded ones (mean/max difference, sign "
                    "agreement): a regression test of a model or code change against a real flight.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("file", type=Path, help="flight log (.mcap) with /camera/image and /controller/step")
    p.add_argument("--model", type=Path, default=None,
                   help="model to replay with (default: the model the log names if present, else the shipped one)")
    p.add_argument("--backend", choices=("onnx", "torch"), default="onnx", help="predictor backend (default onnx)")
    p.add_argument("--wma-k", type=int, default=3, help="WMA window (default 3, the paper's)")
    p.add_argument("--json", action="store_true", help="print the comparison as JSON")
    p.set_defaults(func=_replay_log)


def _replay_log(args: argparse.Namespace) -> int:
    from uav_tracker.replay_log import ReplayLogConfig, format_replay, replay_log

    result = replay_log(ReplayLogConfig(path=args.file, model_path=args.model, backend=args.backend,
                                        wma_k=args.wma_k))
    print(json.dumps(result.as_dict(), indent=2) if args.json else format_replay(result))
    return 0
