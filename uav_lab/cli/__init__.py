"""The lab's ``uav-tracker`` subcommands (simulator, replay, scenes, data, training, model tools).

:func:`register` is the ``uav_tracker.commands`` entry point: ``uav_tracker.cli`` calls it with its
subparsers, so these commands appear beside the onboard ones without the onboard package importing
the simulator.
"""

from __future__ import annotations

import argparse
import importlib

COMMAND_MODULES = ("scene", "dataset", "train", "train_pdn", "export", "explain", "sitl_cmd", "replay", "eval")


def register(sub: argparse._SubParsersAction) -> None:
    """Add every lab subcommand to ``sub``."""
    for name in COMMAND_MODULES:
        importlib.import_module(f"uav_lab.cli.{name}").register(sub)
