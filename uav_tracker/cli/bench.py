"""``uav-tracker bench model|controller``: benchmarks that print numbers (never timed assertions)."""

from __future__ import annotations

import argparse
import importlib

BENCHES = {
    "model": ("uav_tracker.bench.model", "C3Net: parameters, MACs, file size, latency p50/p99 (torch, onnxruntime)"),
    "controller": ("uav_tracker.bench.controller", "controller: per-stage latency frame-in to MAVLink-out; replay fps"),
    "sitl": ("sitl.bench", "SITL: lock-step frames/s and video stream latency"),
    "recorder": ("uav_tracker.log.bench", "MCAP recorder cost per frame at 30 fps"),
}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="run a benchmark and print its numbers", description=__doc__)
    bsub = p.add_subparsers(dest="bench", metavar="WHAT")
    bsub.required = True
    for name, (module_name, help_text) in BENCHES.items():
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as e:
            if e.name is not None and (module_name + ".").startswith(e.name + "."):
                continue  # benchmark not built yet
            raise
        bp = bsub.add_parser(name, help=help_text, description=help_text)
        module.add_arguments(bp)
        bp.set_defaults(func=module.main)
