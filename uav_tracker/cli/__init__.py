"""The ``uav-tracker`` command line. Each subcommand lives in its own module with a ``register``."""

from __future__ import annotations

import argparse
import importlib
import logging
import signal
import sys
import threading
from collections.abc import Sequence

from uav_tracker import __version__
from uav_tracker.errors import UavTrackerError

# Module name under uav_tracker.cli -> registers one top-level subcommand.
COMMAND_MODULES = (
    "scene",
    "dataset",
    "train",
    "export",
    "explain",
    "bench",
    "sitl_cmd",
    "run",
    "replay",
    "log",
    "replay_log",
)

EPILOG = """examples:
  uav-tracker replay synthetic --frames 300            # closed loop against the SITL
  uav-tracker scene preview synthetic --frame 0 --out preview.png
  uav-tracker run --connect udpin:0.0.0.0:14550 --video http://127.0.0.1:5600/video.mjpg
"""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="uav-tracker",
        description="Point a UAV camera gimbal at people with C3Net, over MAVLink; simulate it with the SITL.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"uav-tracker {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output (-vv for debug)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(f"uav_tracker.cli.{name}")
        except ModuleNotFoundError as e:
            if e.name == f"uav_tracker.cli.{name}":
                continue  # subcommand not built yet
            raise
        module.register(sub)
    return parser


def _sigterm_as_interrupt(signum: int, frame: object) -> None:
    """SIGTERM unwinds like Ctrl-C, so every command releases the gimbal and closes its log."""
    raise KeyboardInterrupt


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: parse, configure logging, run, and turn project errors into one-line messages."""
    if threading.current_thread() is threading.main_thread() and signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:
        signal.signal(signal.SIGTERM, _sigterm_as_interrupt)
    parser = build_parser()
    args = parser.parse_args(argv)
    level = logging.WARNING - 10 * min(args.verbose, 2)
    logging.basicConfig(level=level, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    try:
        rc = args.func(args)
    except UavTrackerError as e:
        print(f"uav-tracker: error: {e}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # e.g. `uav-tracker log info x.mcap | head`
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        print("uav-tracker: interrupted", file=sys.stderr)
        return 130
    return int(rc or 0)


if __name__ == "__main__":
    sys.exit(main())
