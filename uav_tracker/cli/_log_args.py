"""``--log`` options shared by ``run``, ``replay`` and ``sitl``."""

from __future__ import annotations

import argparse

from uav_tracker.recording import NullRecorder, Recorder

AUTO = "auto"


def add_log_arguments(p: argparse.ArgumentParser) -> None:
    """``--log [FILE.mcap]`` (no file: ``logs/<timestamp>.mcap``), JPEG quality and frame decimation."""
    p.add_argument(
        "--log",
        metavar="FILE.mcap",
        nargs="?",
        const=AUTO,
        default=None,
        help="record the run to an MCAP flight log (Foxglove schemas); without FILE: logs/<timestamp>.mcap",
    )
    p.add_argument("--log-jpeg-quality", type=int, default=80, help="JPEG quality of logged frames (default 80)")
    p.add_argument("--log-every", type=int, default=1, metavar="N", help="log every Nth camera frame (default 1)")


def open_log(args: argparse.Namespace) -> Recorder:
    """The MCAP recorder that the ``--log`` options ask for (a NullRecorder without ``--log``)."""
    if args.log is None:
        return NullRecorder()
    from uav_tracker.log import open_recorder

    return open_recorder(
        None if args.log == AUTO else args.log,
        jpeg_quality=args.log_jpeg_quality,
        every_nth_frame=args.log_every,
    )
