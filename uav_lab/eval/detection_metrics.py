"""Detection recall and precision on labelled windows (the evidence behind the detector settings).

A detection *hits* a visible person when its centre lies inside the person's ground-truth box
(one detection per person, best score first). Centre-in-box rather than IoU: what steering uses
is the box centre, and it does not depend on how a detector's box is drawn around the person
(HOG's 64x128 window carries a margin). Detections on people that only touch the window (less
than half inside, not "visible") are neither hits nor false positives.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

HEIGHT_BINS_PX = (0.0, 60.0, 75.0, 90.0, 110.0, 10_000.0)
"""Person-height bins [px] for recall by size (PETS2009 S2L2 people are 57-111 px tall, 5th-95th pct)."""


@dataclass
class DetectionCounts:
    """Accumulated matches: hits and misses per height bin, false positives, box-size ratios."""

    bins: tuple[float, ...] = HEIGHT_BINS_PX
    gt: np.ndarray = field(default_factory=lambda: np.zeros(len(HEIGHT_BINS_PX) - 1, np.int64))
    hit: np.ndarray = field(default_factory=lambda: np.zeros(len(HEIGHT_BINS_PX) - 1, np.int64))
    detections: int = 0
    false_positives: int = 0
    size_ratio: list[tuple[float, float]] = field(default_factory=list)
    """(gt width / det width, gt height / det height) of every hit."""

    def update(self, det_boxes: np.ndarray, det_scores: np.ndarray, gt_boxes: np.ndarray,
               ignore_boxes: np.ndarray | None = None) -> None:
        """Add one window: detections (xywh, scores), visible people and people to ignore (xywh)."""
        order = np.argsort(-np.asarray(det_scores)) if len(det_scores) else np.zeros(0, np.int64)
        centres = det_boxes[:, :2] + det_boxes[:, 2:4] / 2.0 if len(det_boxes) else np.zeros((0, 2))
        free = np.ones(len(gt_boxes), bool)
        which = np.digitize(gt_boxes[:, 3], self.bins[1:-1]) if len(gt_boxes) else np.zeros(0, np.int64)
        np.add.at(self.gt, which, 1)
        self.detections += len(det_boxes)
        for k in order:
            cx, cy = centres[k]
            inside = free & _contains(gt_boxes, cx, cy)
            if inside.any():
                j = int(np.flatnonzero(inside)[np.argmin(_centre_dist(gt_boxes[inside], cx, cy))])
                free[j] = False
                self.hit[which[j]] += 1
                self.size_ratio.append(
                    (float(gt_boxes[j, 2] / det_boxes[k, 2]), float(gt_boxes[j, 3] / det_boxes[k, 3]))
                )
            elif ignore_boxes is not None and len(ignore_boxes) and _contains(ignore_boxes, cx, cy).any():
                continue
            elif _contains(gt_boxes, cx, cy).any():
                continue  # a second detection on an already found person: a duplicate, not a new false alarm
            else:
                self.false_positives += 1

    @property
    def recall(self) -> float:
        """Hits over visible people."""
        return float(self.hit.sum() / max(self.gt.sum(), 1))

    @property
    def precision(self) -> float:
        """Detections that are not false positives, over all detections."""
        return float(1.0 - self.false_positives / self.detections) if self.detections else float("nan")

    def recall_by_height(self) -> list[dict[str, float | int]]:
        """Recall per height bin: ``[{"min_px", "max_px", "people", "recall"}]``."""
        return [
            {"min_px": self.bins[i], "max_px": self.bins[i + 1], "people": int(self.gt[i]),
             "recall": float(self.hit[i] / self.gt[i]) if self.gt[i] else float("nan")}
            for i in range(len(self.gt))
        ]


def _contains(boxes: np.ndarray, x: float, y: float) -> np.ndarray:
    return (boxes[:, 0] <= x) & (x <= boxes[:, 0] + boxes[:, 2]) & (boxes[:, 1] <= y) & (y <= boxes[:, 1] + boxes[:, 3])


def _centre_dist(boxes: np.ndarray, x: float, y: float) -> np.ndarray:
    return np.hypot(boxes[:, 0] + boxes[:, 2] / 2.0 - x, boxes[:, 1] + boxes[:, 3] / 2.0 - y)
