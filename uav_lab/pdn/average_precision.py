"""COCO average precision of person boxes on labelled windows, with pycocotools (no hand-written AP).

Ground truth: the visible people of each window (>50 % inside, boxes clipped to the window, as the
training targets are). ``ap50`` is AP at IoU 0.5 (VOC-style, what the paper's detectors report),
``ap`` the COCO mean over IoU 0.5:0.95, both with up to 100 detections per window, all sizes.
"""

from __future__ import annotations

import contextlib
import io
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ApResult:
    """AP at IoU 0.5, COCO AP (0.5:0.95), recall at IoU 0.5 (100 detections), windows and people scored."""

    ap50: float
    ap: float
    recall50: float
    windows: int
    people: int

    def to_dict(self) -> dict[str, float | int]:
        return {"ap50": self.ap50, "ap": self.ap, "recall50": self.recall50, "windows": self.windows,
                "people": self.people}


def average_precision(gt_boxes: Sequence[np.ndarray], det_boxes: Sequence[np.ndarray],
                      det_scores: Sequence[np.ndarray]) -> ApResult:
    """AP of detections ``(N, 4)`` xywh + scores against ground truth ``(M, 4)`` xywh, per window."""
    from pycocotools.coco import COCO
    from pycocotools.cocoeval import COCOeval

    if not (len(gt_boxes) == len(det_boxes) == len(det_scores)):
        raise ValueError("gt_boxes, det_boxes and det_scores need one entry per window")
    images, anns, dets = [], [], []
    for i, (g, d, s) in enumerate(zip(gt_boxes, det_boxes, det_scores)):
        images.append({"id": i, "width": 320, "height": 240})
        for b in np.asarray(g, np.float64).reshape(-1, 4):
            anns.append({"id": len(anns) + 1, "image_id": i, "category_id": 1, "bbox": b.tolist(),
                         "area": float(b[2] * b[3]), "iscrowd": 0})
        for b, sc in zip(np.asarray(d, np.float64).reshape(-1, 4), np.asarray(s, np.float64).reshape(-1)):
            dets.append({"image_id": i, "category_id": 1, "bbox": b.tolist(), "score": float(sc)})
    if not anns:
        raise ValueError("no ground-truth person in the windows: AP is undefined")
    quiet = io.StringIO()
    with contextlib.redirect_stdout(quiet):  # pycocotools prints its progress
        gt = COCO()
        gt.dataset = {"images": images, "annotations": anns, "categories": [{"id": 1, "name": "person"}]}
        gt.createIndex()
        if dets:
            dt = gt.loadRes(dets)
        else:
            return ApResult(0.0, 0.0, 0.0, len(images), len(anns))
        ev = COCOeval(gt, dt, iouType="bbox")
        ev.params.maxDets = [100]
        ev.params.areaRng = [[0.0, 1e10]]
        ev.params.areaRngLbl = ["all"]
        ev.evaluate()
        ev.accumulate()
    prec = ev.eval["precision"][:, :, 0, 0, 0]  # [iou, recall, class, area, maxdet]
    rec = ev.eval["recall"][:, 0, 0, 0]

    def mean_valid(a: np.ndarray) -> float:
        v = a[a > -1]
        return float(v.mean()) if v.size else 0.0

    return ApResult(ap50=mean_valid(prec[0]), ap=mean_valid(prec), recall50=float(max(rec[0], 0.0)),
                    windows=len(images), people=len(anns))
