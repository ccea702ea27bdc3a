"""Where a closed loop loses its people: per block of frames, who is in view, the presence, the aim.

Replays one suite scene (ideal gimbal, ArduPilot, from the scene centre) with the shipped C3Net and
each given model, and prints per block of ``--block`` frames the mean number of people in view, the
network's presence, its raw output and the recovery states seen. A block with nobody in view and
presence near 1 is a false positive the camera rests on.

    python benchmarks/presence_trace.py UAV123-group1_1+teacher --model W96Q=models/experiments/c3net-v2-w96q.onnx
"""

from __future__ import annotations

import argparse
import logging
import sys
from typing import Any

import cv2
import numpy as np

from uav_lab.eval.closed_loop import TraceRecorder, open_scene_ref
from uav_lab.eval.config import default_data_root
from uav_lab.eval.methods import MethodSettings, steering_factory
from uav_lab.eval.suite import SUITES
from uav_lab.replay import ReplayConfig, run_replay
from uav_tracker.geometry.camera import CameraConfig
from uav_tracker.recorder import StepRecord

log = logging.getLogger("presence_trace")


class _Trace(TraceRecorder):
    """The suite's trace (who is in view per frame) plus every step record (presence, raw aim)."""

    def __init__(self) -> None:
        super().__init__()
        self.steps: dict[int, StepRecord] = {}
        self.views: dict[int, np.ndarray] = {}
        self.keep_every = 0
        """Keep every ``keep_every``-th camera view (0: none), for the contact sheet."""

    def record_frame(self, t_ns: int, frame_index: int, image_bgr: np.ndarray) -> None:
        if self.keep_every and frame_index % self.keep_every == 0:
            self.views[int(frame_index)] = image_bgr.copy()

    def record_step(self, t_ns: int, step: StepRecord) -> None:
        super().record_step(t_ns, step)
        self.steps[int(step.frame_index)] = step


def trace(scene_name: str, model: str | None, block: int,
          views: dict[int, np.ndarray] | None = None) -> list[dict[str, Any]]:
    """One replay of ``scene_name`` with ``model`` (None: the shipped one), summarised per block of frames.

    ``views``, when given, receives the camera view at the start of every block.
    """
    refs = {r.name: r for suite in SUITES.values() for r in suite(default_data_root())}
    if scene_name not in refs:
        raise SystemExit(f"unknown suite scene {scene_name!r}; known: {', '.join(refs)}")
    rec = _Trace()
    rec.keep_every = block if views is not None else 0
    scene = open_scene_ref(refs[scene_name])
    try:
        config = ReplayConfig(flavour="ardupilot", gimbal="ideal", frames=scene.frame_count, camera=CameraConfig())
        run_replay(scene, config, steering_factory("c3net", MethodSettings(model=model)), rec)
    finally:
        scene.close()
    frames = sorted(rec.steps)
    if views is not None:
        views.update(rec.views)
    out = []
    for i in range(0, len(frames), block):
        ks = frames[i:i + block]
        presence = [rec.steps[k].presence for k in ks if rec.steps[k].presence is not None]
        out.append({
            "frames": f"{ks[0]}-{ks[-1]}",
            "in_view": float(np.mean([rec.visible.get(k, 0) for k in ks])),
            "presence": float(np.mean(presence)) if presence else None,
            "raw": (float(np.mean([rec.steps[k].raw_x for k in ks])), float(np.mean([rec.steps[k].raw_y for k in ks]))),
            "states": sorted({str(rec.steps[k].recovery_state) for k in ks}),
        })
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene", help="a suite scene name, e.g. UAV123-group1_1+teacher or synthetic-stranding")
    ap.add_argument("--model", action="append", default=[], metavar="NAME=PATH", help="a C3Net ONNX file (repeatable)")
    ap.add_argument("--block", type=int, default=40, help="frames per printed row (default 40)")
    ap.add_argument("--sheet", metavar="PNG", help="also write a contact sheet: the camera view at each block's "
                    "start, one row per model, captioned with the block's people in view and presence")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(message)s", stream=sys.stdout)
    log.setLevel(logging.INFO)
    models: list[tuple[str, str | None]] = [("shipped", None)]
    for text in args.model:
        name, sep, path = text.partition("=")
        if not sep:
            ap.error(f"--model {text!r}: expected NAME=PATH")
        models.append((name, path))
    sheet_rows = []
    for name, path in models:
        views: dict[int, np.ndarray] | None = {} if args.sheet else None
        rows = trace(args.scene, path, args.block, views)
        for row in rows:
            p = "—" if row["presence"] is None else f"{row['presence']:.2f}"
            log.info("%-8s frames %-9s in view %.1f  presence %s  raw %+.2f, %+.2f  %s", name, row["frames"],
                     row["in_view"], p, *row["raw"], ",".join(row["states"]))
        if views is not None:
            sheet_rows.append(_sheet_row(name, rows, views))
    if args.sheet:
        cv2.imwrite(args.sheet, np.vstack(sheet_rows))
        log.info("contact sheet: %s", args.sheet)
    return 0


def _sheet_row(name: str, rows: list[dict[str, Any]], views: dict[int, np.ndarray]) -> np.ndarray:
    """One model's views at each block start, half size, captioned ``name frame: in view / presence``."""
    tiles = []
    for row in rows:
        k = int(row["frames"].split("-")[0])
        view = views.get(k)
        if view is None:
            continue
        tile = cv2.resize(view, (view.shape[1] // 2, view.shape[0] // 2), interpolation=cv2.INTER_AREA)
        p = "-" if row["presence"] is None else f"{row['presence']:.2f}"
        for colour, width in (((0, 0, 0), 3), ((255, 255, 255), 1)):
            cv2.putText(tile, f"{name} {k}: {row['in_view']:.1f} p{p}", (3, 12), cv2.FONT_HERSHEY_SIMPLEX, 0.35,
                        colour, width, cv2.LINE_AA)
        tiles.append(tile)
    return np.hstack(tiles)


if __name__ == "__main__":
    raise SystemExit(main())
