"""Soak: the lock-step closed loop for one simulated hour with the flight log on; does anything grow?

A real replay (:func:`uav_lab.replay.run_replay`: the SITL and the controller over UDP on 127.0.0.1,
lock-step) on the synthetic scene at 30 fps simulated time -- 108,000 frames is one hour -- with
the MCAP recorder on (every Nth camera frame, every step, truth and MAVLink message). It samples
the process as it goes and reports:

* RSS at the start, after the warm-up, at the end (and the peak), with a few samples between;
* open file descriptors and threads (Python threads and the OS threads of the process, which
  include the recorder's Rust threads), during the run and after everything is closed;
* frames dropped (the lock-step feed, lock-step timeouts, the recorder's dropped frames/messages),
  the log's size, and the loop's frames per second.

Pass criteria (printed, and the exit status): RSS growth after the warm-up <= 10 %; no more fds or
threads at the end of the run than after the warm-up (one fewer is fine: the SITL's frame thread may
have finished with the last frame); after closing, no more fds or threads than at the start. The
warm-up covers the bounded caches filling up (the synthetic scene keeps the boxes of 20,000 frames
and 20,000 person templates, the SITL the truth of the last 1,024 frames); after it the scene's LRU
churn still adds some 20 MB, flat from about 55,000 frames on.

A benchmark that prints numbers, not a test. At ~280 frames/s (static steering, 2 cores) it takes
about 7 minutes; ``--method c3net`` runs the shipped model on every frame (~180 frames/s, 10 min).

    python benchmarks/soak.py                                  # 1 h simulated, static steering
    python benchmarks/soak.py --method c3net --json-out /tmp/soak.json
    python benchmarks/soak.py --frames 20000 --warmup-frames 5000 --log-every 100   # a quick look
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import tempfile
import threading
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from sitl.scenes.synthetic import SyntheticConfig, SyntheticScene  # noqa: E402
from uav_lab.replay import ReplayConfig, run_replay, steering_factory  # noqa: E402
from uav_tracker.log import open_recorder  # noqa: E402

FPS = 30.0
ONE_HOUR_FRAMES = int(3600 * FPS)
RSS_GROWTH_LIMIT = 0.10


@dataclass(frozen=True)
class Sample:
    """The process at one moment of the run."""

    label: str
    frame: int
    t_s: float
    rss_mb: float
    fds: int
    py_threads: int
    os_threads: int


def _status() -> dict[str, str]:
    out = {}
    with open("/proc/self/status") as f:
        for line in f:
            key, _, value = line.partition(":")
            out[key] = value.strip()
    return out


def sample(label: str, frame: int, t0: float) -> Sample:
    """RSS, fds and threads of this process now (Linux ``/proc``)."""
    st = _status()
    return Sample(
        label=label,
        frame=frame,
        t_s=time.perf_counter() - t0,
        rss_mb=int(st["VmRSS"].split()[0]) / 1024.0,
        fds=len(os.listdir("/proc/self/fd")),
        py_threads=threading.active_count(),
        os_threads=int(st["Threads"]),
    )


def peak_rss_mb() -> float:
    return int(_status()["VmHWM"].split()[0]) / 1024.0


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--frames", type=int, default=ONE_HOUR_FRAMES, help=f"frames (default {ONE_HOUR_FRAMES}: 1 h)")
    p.add_argument("--warmup-frames", type=int, default=None, help="warm-up (default: 25,000 or 1/4 of the frames)")
    p.add_argument("--method", choices=("static", "c3net", "oracle"), default="static", help="steering (static)")
    p.add_argument("--flavour", choices=("ardupilot", "px4"), default="ardupilot")
    p.add_argument("--gimbal", choices=("ideal", "realistic"), default="realistic")
    p.add_argument("--log", default=None, help="flight log path (default: a temporary file, deleted after)")
    p.add_argument("--log-every", type=int, default=300, help="log every Nth camera frame (default 300: 10 s)")
    p.add_argument("--samples", type=int, default=10, help="RSS samples printed over the run (default 10)")
    p.add_argument("--seed", type=int, default=0, help="synthetic scene seed")
    p.add_argument("--json-out", default=None, help="also write the numbers as JSON")
    args = p.parse_args()
    logging.basicConfig(level=logging.WARNING, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    warmup = args.warmup_frames if args.warmup_frames is not None else min(25_000, args.frames // 4)
    if not 0 < warmup < args.frames:
        p.error(f"--warmup-frames must be in 1..{args.frames - 1}")

    t0 = time.perf_counter()
    scene = SyntheticScene(SyntheticConfig(seed=args.seed, frames=args.frames, fps=FPS))
    factory = steering_factory(args.method)
    tmp = None
    if args.log is None:
        tmp = tempfile.TemporaryDirectory(prefix="soak-")
        log_path = Path(tmp.name) / "soak.mcap"
    else:
        log_path = Path(args.log)
    samples: list[Sample] = [sample("start", 0, t0)]
    every = max(args.frames // max(args.samples, 1), 1)
    recorder = open_recorder(log_path, every_nth_frame=args.log_every)

    def on_step(record: Any, stats: Any) -> None:
        n = stats.frames
        if n == warmup:
            samples.append(sample("warm-up", n, t0))
        elif n == args.frames:
            samples.append(sample("end", n, t0))
        elif n % every == 0:
            samples.append(sample("", n, t0))

    config = ReplayConfig(flavour=args.flavour, gimbal=args.gimbal, frames=args.frames)
    print(
        f"soak: {args.frames} frames ({args.frames / FPS / 60:.0f} min simulated at {FPS:g} fps), {args.method}, "
        f"{args.flavour}/{args.gimbal}, log every {args.log_every}th frame to {log_path}",
        file=sys.stderr,
        flush=True,
    )
    try:
        result = run_replay(scene, config, factory, recorder, on_step=on_step)
    finally:
        recorder.close()
        scene.close()
    rec_stats = recorder.stats()
    log_bytes = sum(Path(f).stat().st_size for f in rec_stats.files if Path(f).exists())
    if tmp is not None:
        tmp.cleanup()
    samples.append(sample("closed", args.frames, t0))
    peak = peak_rss_mb()

    by = {s.label: s for s in samples if s.label}
    start, warm, end, closed = by["start"], by["warm-up"], by["end"], by["closed"]
    growth = (end.rss_mb - warm.rss_mb) / warm.rss_mb
    checks = {
        f"RSS growth after warm-up {growth * 100:+.1f} % <= {RSS_GROWTH_LIMIT * 100:.0f} %": growth <= RSS_GROWTH_LIMIT,
        f"fds at the end {end.fds} <= after warm-up {warm.fds}": end.fds <= warm.fds,
        f"threads at the end {end.os_threads} OS / {end.py_threads} Python <= after warm-up "
        f"{warm.os_threads} / {warm.py_threads}": end.os_threads <= warm.os_threads
        and end.py_threads <= warm.py_threads,
        f"after closing: fds {closed.fds} <= {start.fds} at the start": closed.fds <= start.fds,
        f"after closing: threads {closed.os_threads} OS / {closed.py_threads} Python <= {start.os_threads} / "
        f"{start.py_threads} at the start": closed.os_threads <= start.os_threads
        and closed.py_threads <= start.py_threads,
        f"all {args.frames} frames ran (bad frames {result['bad_frames']})": result["frames"] == args.frames,
    }
    dropped = {
        "lockstep_feed_dropped": result["source_dropped"],
        "lockstep_timeouts": result["lockstep_timeouts"],
        "recorder_frames_dropped": rec_stats.frames_dropped,
        "recorder_messages_dropped": rec_stats.messages_dropped,
    }

    print(f"\n{'':8s} {'frame':>7s} {'time s':>7s} {'RSS MB':>7s} {'fds':>4s} {'threads (OS/py)':>16s}")
    for s in samples:
        print(f"{s.label:8s} {s.frame:7d} {s.t_s:7.1f} {s.rss_mb:7.1f} {s.fds:4d} {s.os_threads:9d} / {s.py_threads}")
    print(f"\npeak RSS {peak:.1f} MB")
    print(f"loop {result['fps']:.1f} frames/s; wall {closed.t_s:.0f} s for {args.frames} frames")
    print(f"log {log_bytes / 1e6:.1f} MB in {len(rec_stats.files)} file(s): {rec_stats.frames_written} frames written")
    print("dropped: " + ", ".join(f"{k} {v}" for k, v in dropped.items()))
    print(
        f"metrics: targets {result['avg_targets_in_fov']:.2f}, monitoring {result['monitoring_time']:.1f} %, "
        f"setpoints {result['setpoints_sent']}, holds {result['holds']}, not sent {result['not_sent']}"
    )
    for text, ok in checks.items():
        print(f"{'PASS' if ok else 'FAIL'}  {text}")
    ok = all(checks.values())
    print("SOAK " + ("PASSED" if ok else "FAILED"))
    if args.json_out:
        Path(args.json_out).write_text(
            json.dumps(
                {
                    "args": vars(args),
                    "samples": [asdict(s) for s in samples],
                    "peak_rss_mb": peak,
                    "rss_growth_after_warmup": growth,
                    "fps": result["fps"],
                    "log_bytes": log_bytes,
                    "recorder": rec_stats.as_dict(),
                    "dropped": dropped,
                    "checks": checks,
                    "passed": ok,
                },
                indent=2,
            )
        )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
