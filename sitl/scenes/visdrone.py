"""VisDrone-MOT annotations + image folder.

Rows ``frame,id,left,top,w,h,score,category,truncation,occlusion`` with 1-based frames (the
``frame``-th image in sorted order). Categories 1 (pedestrian) and 2 (people) are targets; rows
with ``score == 0`` (ignored regions) are skipped.
"""

from __future__ import annotations

import csv
from collections import defaultdict
from functools import lru_cache
from pathlib import Path

import numpy as np

from sitl.scene import Box, Scene, Target
from sitl.scenes.mot import list_images, read_image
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


class VisDroneScene(Scene):
    """A VisDrone-MOT sequence: annotation txt + its image folder."""

    def __init__(self, annotation_txt: Path, images_dir: Path, fps: float = 25.0) -> None:
        annotation_txt, images_dir = Path(annotation_txt), Path(images_dir)
        self.name = annotation_txt.stem
        self._images = list_images(images_dir)
        self._targets = parse_visdrone(annotation_txt, len(self._images))
        first = read_image(self._images[0])
        self._size = (int(first.shape[1]), int(first.shape[0]))
        self._fps = fps
        self._cached = lru_cache(maxsize=64)(self._load)

    @property
    def frame_count(self) -> int:
        return len(self._images)

    @property
    def fps(self) -> float:
        return self._fps

    @property
    def frame_size(self) -> tuple[int, int]:
        return self._size

    def _load(self, index: int) -> np.ndarray:
        img = read_image(self._images[index])
        if (img.shape[1], img.shape[0]) != self._size:
            raise DataError(f"{self._images[index]}: size {img.shape[1]}x{img.shape[0]} differs from {self._size}")
        return img

    def frame(self, index: int) -> np.ndarray:
        self._check_index(index)
        return self._cached(index)

    def targets(self, index: int) -> tuple[Target, ...]:
        self._check_index(index)
        return tuple(self._targets.get(index, ()))
