"""Inspect a flight log (MCAP), complete or truncated: info, plot, export, metrics."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

EPILOG = """examples:
  uav-tracker log info logs/20261213-051500.mcap
  uav-tracker log info flight.mcap --json
  uav-tracker log plot flight.mcap --out flight.png
  uav-tracker log export flight.mcap --video flight.mp4
  uav-tracker log export flight.mcap --csv flight_csv/ --tlog flight.tlog
  uav-tracker log metrics flight.mcap --json
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("log", help="inspect, plot and export flight logs (MCAP)", description=__doc__, epilog=EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    lsub = p.add_subparsers(dest="log_command", metavar="WHAT")
    lsub.required = True

    pi = lsub.add_parser("info", help="duration, channels, gaps, commands/acks, metrics",
                         description="Summarise a flight log: duration, channels with counts and rates, gaps "
                                     "(missing frames, link-loss periods), commands and acks, metrics.",
                         epilog="example:\n  uav-tracker log info flight.mcap --json\n",
                         formatter_class=argparse.RawDescriptionHelpFormatter)
    pi.add_argument("file", type=Path, help="flight log (.mcap)")
    pi.add_argument("--json", action="store_true", help="print the summary as JSON")
    pi.set_defaults(func=_info)

    pp = lsub.add_parser("plot", help="PNG: commands vs attitude, C3Net raw vs WMA, latency, targets in FoV",
                         description="Plot commanded vs reported pitch/yaw, C3Net raw vs WMA output, per-stage "
                                     "latency and (SITL logs) targets in the field of view over time.",
                         epilog="example:\n  uav-tracker log plot flight.mcap --out flight.png\n",
                         formatter_class=argparse.RawDescriptionHelpFormatter)
    pp.add_argument("file", type=Path, help="flight log (.mcap)")
    pp.add_argument("--out", type=Path, required=True, help="PNG file to write")
    pp.set_defaults(func=_plot)

    pe = lsub.add_parser("export", help="video with overlays, CSV of numeric channels, MAVLink .tlog",
                         description="Export a flight log: the camera with overlays as a video (mp4v; MJPG .avi "
                                     "fallback), numeric channels as CSV files, the MAVLink traffic as a .tlog "
                                     "that pymavlink/MAVExplorer read.",
                         epilog="example:\n  uav-tracker log export flight.mcap --video flight.mp4 --csv out/\n",
                         formatter_class=argparse.RawDescriptionHelpFormatter)
    pe.add_argument("file", type=Path, help="flight log (.mcap)")
    pe.add_argument("--video", type=Path, default=None, help="video file to write (.mp4, or .avi for MJPG)")
    pe.add_argument("--no-overlays", action="store_true", help="video without the annotation overlays")
    pe.add_argument("--csv", type=Path, default=None, metavar="DIR", help="folder for one CSV per numeric channel")
    pe.add_argument("--tlog", type=Path, default=None, help="telemetry log (.tlog) of all MAVLink traffic")
    pe.add_argument("--json", action="store_true", help="print what was written as JSON")
    pe.set_defaults(func=_export)

    pm = lsub.add_parser("metrics", help="recompute the monitoring metrics from a SITL log",
                         description="Recompute targets in FoV, monitoring time and centroid distance from the "
                                     "ground truth of a SITL log, and compare with the recorded metrics.",
                         epilog="example:\n  uav-tracker log metrics flight.mcap --json\n",
                         formatter_class=argparse.RawDescriptionHelpFormatter)
    pm.add_argument("file", type=Path, help="flight log (.mcap) of a SITL run")
    pm.add_argument("--json", action="store_true", help="print the metrics as JSON")
    pm.set_defaults(func=_metrics)


def _info(args: argparse.Namespace) -> int:
    from uav_tracker.log.info import format_info, summarize

    info = summarize(args.file)
    print(json.dumps(info.as_dict(), indent=2) if args.json else format_info(info))
    return 0


def _plot(args: argparse.Namespace) -> int:
    from uav_tracker.log.plot import plot_log

    out = plot_log(args.file, args.out)
    print(f"wrote {out}")
    return 0


def _export(args: argparse.Namespace) -> int:
    from uav_tracker.errors import ConfigError
    from uav_tracker.log.export import export_csv, export_tlog, export_video

    if args.video is None and args.csv is None and args.tlog is None:
        raise ConfigError("log export needs at least one of --video FILE, --csv DIR, --tlog FILE")
    results = []
    if args.video is not None:
        results.append(("video", export_video(args.file, args.video, overlays=not args.no_overlays)))
    if args.csv is not None:
        results.extend(("csv", r) for r in export_csv(args.file, args.csv))
    if args.tlog is not None:
        results.append(("tlog", export_tlog(args.file, args.tlog)))
    if args.json:
        print(json.dumps([{"kind": k, **r.as_dict()} for k, r in results], indent=2))
        return 0
    units = {"video": "frames", "csv": "rows", "tlog": "packets"}
    for kind, r in results:
        print(f"wrote {r.path} ({r.count} {units[kind]})" + (f"  note: {r.note}" if r.note else ""))
    return 0


def _metrics(args: argparse.Namespace) -> int:
    from uav_tracker.log.metrics import format_metrics, recompute_metrics

    m = recompute_metrics(args.file)
    print(json.dumps(m.as_dict(), indent=2) if args.json else format_metrics(m))
    return 0
