"""VisDrone-MOT annotations + image folder.

Rows ``frame,id,left,top,w,h,score,category,truncation,occlusion`` with 1-based frames (the
``frame``-th image in sorted order). Categories 1 (pedestrian) and 2 (people) are targets; rows
with ``score == 0`` (ignored regions) are skipped.
"""

from __future__ import annotations

import csv
from collections import defaultdict
from pathlib import Path

from sitl.scene import Box, Target
from sitl.scenes.mot import ImageSequenceScene, list_images
from uav_tracker.errors import DataError

PERSON_CATEGORIES = (1, 2)


def parse_visdrone(path: Path, frame_count: int) -> dict[int, list[Target]]:
    """Parse a VisDrone-MOT annotation file into 0-based frame -> person targets."""
    path = Path(path)
    if not path.is_file():
        raise DataError(f"{path}: annotation file not found")
    out: dict[int, list[Target]] = defaultdict(list)
    with path.open(newline="") as f:
        for lineno, row in enumerate(csv.reader(f), start=1):
            if not row or not "".join(row).strip():
                continue
            if len(row) < 8:
                raise DataError(
                    f"{path}:{lineno}: expected 10 columns frame,id,left,top,w,h,score,category,truncation,occlusion;"
                    f" got {len(row)}"
                )
            try:
                frame, tid = int(float(row[0])), int(float(row[1]))
                left, top, w, h = (float(v) for v in row[2:6])
                score, category = float(row[6]), int(float(row[7]))
            except ValueError as e:
                raise DataError(f"{path}:{lineno}: not a number in {row[:8]}") from e
            if w <= 0 or h <= 0:
                raise DataError(f"{path}:{lineno}: box with non-positive size {w}x{h}")
            if not 1 <= frame <= frame_count:
                raise DataError(f"{path}:{lineno}: frame {frame} outside the {frame_count} images (1-based)")
            if score == 0 or category not in PERSON_CATEGORIES:
                continue
            out[frame - 1].append(Target(tid, Box(left, top, w, h)))
    return out


class VisDroneScene(ImageSequenceScene):
    """A VisDrone-MOT sequence: annotation txt + its image folder."""

    def __init__(self, annotation_txt: Path, images_dir: Path, fps: float = 25.0) -> None:
        annotation_txt, images_dir = Path(annotation_txt), Path(images_dir)
        name = annotation_txt.stem
        images = list_images(images_dir)
        targets = parse_visdrone(annotation_txt, len(images))
        super().__init__(name, images, targets, fps)
