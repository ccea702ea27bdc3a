"""Hard negatives: the empty windows a model fires on, mined from clean plates, as a dataset folder.

Random empty windows are mostly easy (grass, paving); the ones that make C3Net steer are specific
(cones, signs, boards, poles, shadows, bright clothing left in a plate). :func:`mine` draws many
empty windows of the training sources' clean plates (the same zoom range as training), scores each
with the model (largest |output| component), and keeps the ones above a threshold, worst first.
:func:`write_dataset` writes them as a dataset folder (``images/`` + ``labels.csv``, label 0, not
visible) that ``uav-tracker train --data DIR`` mixes in like any other source.
"""

from __future__ import annotations

import csv
import json
import logging
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from uav_lab.training.data import WindowSampler
from uav_tracker.errors import DataError

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class HardNegative:
    """One mined window: the image (BGR 320x240), the model's |output| on it and its plate."""

    image: np.ndarray
    score: float
    plate: int


def mine(
    predict_batch: Callable[[list[np.ndarray]], np.ndarray], sampler: WindowSampler, *, candidates: int,
    threshold: float, keep: int, seed: int = 0, progress: bool = False,
) -> tuple[list[HardNegative], np.ndarray]:
    """The up to ``keep`` plate windows scoring at least ``threshold``, worst first, and every candidate's score."""
    if not sampler.plates:
        raise DataError("no clean plates to mine: give scene sources (their plates) or --plates")
    rng = np.random.default_rng([seed, 424242])
    found: list[HardNegative] = []
    scores: list[float] = []
    batch: list[tuple[np.ndarray, int]] = []
    it = range(candidates)
    if progress:
        from tqdm import tqdm

        it = tqdm(it, desc="mining", unit="window")

    def flush() -> None:
        if not batch:
            return
        out = predict_batch([b[0] for b in batch])
        s = np.abs(out[:, :2]).max(axis=1)
        scores.extend(s.tolist())
        found.extend(HardNegative(img, float(v), k) for (img, k), v in zip(batch, s) if v >= threshold)
        batch.clear()

    for _ in it:
        got = sampler.plate_window(rng)
        if got is not None:
            batch.append(got)
        if len(batch) >= 64:
            flush()
    flush()
    found.sort(key=lambda h: -h.score)
    return found[:keep], np.asarray(scores, np.float32)


def write_dataset(out: Path, negatives: list[HardNegative], scores: np.ndarray, meta: dict) -> Path:
    """``out/images/*.png`` + ``out/labels.csv`` (split ``train``, label 0, visible 0) + ``out/mining.json``."""
    if not negatives:
        raise DataError("no window reached the threshold: nothing to write (lower --threshold?)")
    images = out / "images"
    images.mkdir(parents=True, exist_ok=True)
    with (out / "labels.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["file", "split", "label_x", "label_y", "visible", "score", "plate"])
        for i, h in enumerate(negatives):
            name = f"hn_{i:05d}.png"
            cv2.imwrite(str(images / name), h.image)
            w.writerow([name, "train", 0.0, 0.0, 0, f"{h.score:.4f}", h.plate])
    summary = {**meta, "kept": len(negatives), "candidates_scored": len(scores),
               "candidate_p50": float(np.percentile(scores, 50)), "candidate_p99": float(np.percentile(scores, 99)),
               "kept_min_score": negatives[-1].score, "kept_max_score": negatives[0].score}
    (out / "mining.json").write_text(json.dumps(summary, indent=1))
    log.info("wrote %d hard negatives to %s (candidate p99 |output| %.3f)", len(negatives), out,
             summary["candidate_p99"])
    return out
