"""The ``uav-tracker`` command line. Each subcommand lives in its own module with a ``register``.

The onboard commands (``run``, ``log``, ``replay-log``, ``bench``) live here. Packages that build on
this one add theirs through the ``uav_tracker.commands`` entry point group (a callable taking the
subparsers): the lab (:mod:`uav_lab.cli`: ``sitl``, ``replay``, ``scene``, ``dataset``, ``train``,
``export``, ``explain``). An install without them, or with the simulator missing, lacks those
commands and nothing else.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import signal
import sys
import threading
from collections.abc import Sequence
from importlib.metadata import entry_points
from typing import Any

from uav_tracker import __version__
from uav_tracker.errors import UavTrackerError

# Module name under uav_tracker.cli -> registers one top-level subcommand.
COMMAND_MODULES = ("run", "log", "replay_log", "bench")
COMMAND_ENTRY_POINTS = "uav_tracker.commands"
_logger = logging.getLogger(__name__)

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
        importlib.import_module(f"uav_tracker.cli.{name}").register(sub)
    for _name, register in load_plugins(COMMAND_ENTRY_POINTS):
        register(sub)
    return parser


def load_plugins(group: str) -> list[tuple[str, Any]]:
    """``(name, object)`` of every entry point in a group, sorted by name; failed imports are skipped.

    A plug-in that needs a package this install lacks (the simulator, on a vehicle) is left out
    rather than breaking the onboard commands.
    """
    loaded = []
    for ep in sorted(entry_points(group=group), key=lambda e: e.name):
        try:
            loaded.append((ep.name, ep.load()))
        except ImportError as e:
            _logger.debug("entry point %s = %s left out: %s", ep.name, ep.value, e)
    return loaded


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
