"""``uav-tracker bench model|recorder|controller|sitl``: benchmarks that print numbers (never timed assertions).

``model`` and ``recorder`` are onboard; the lab adds ``controller`` and ``sitl`` (they need the
simulator) through the ``uav_tracker.benchmarks`` entry point group (name -> module with
``add_arguments(parser)`` and ``main(args)``).
"""

from __future__ import annotations

import argparse
import importlib

from uav_tracker.cli import load_plugins

BENCHES = {
    "model": ("uav_tracker.bench.model", "C3Net: parameters, MACs, file size, latency p50/p99 (torch, onnxruntime)"),
    "recorder": ("uav_tracker.log.bench", "MCAP recorder cost per frame at 30 fps"),
}

BENCH_ENTRY_POINTS = "uav_tracker.benchmarks"


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="run a benchmark and print its numbers", description=__doc__)
    bsub = p.add_subparsers(dest="bench", metavar="WHAT")
    bsub.required = True
    modules = [(name, importlib.import_module(module_name), text) for name, (module_name, text) in BENCHES.items()]
    for name, module in load_plugins(BENCH_ENTRY_POINTS):
        modules.append((name, module, (module.__doc__ or name).strip().splitlines()[0]))
    for name, module, help_text in modules:
        bp = bsub.add_parser(name, help=help_text, description=module.__doc__ or help_text,
                             formatter_class=argparse.RawDescriptionHelpFormatter)
        module.add_arguments(bp)
        bp.set_defaults(func=module.main)
