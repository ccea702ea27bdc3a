"""A video file (any format OpenCV reads) + a MOT-format gt.txt (1-based frames)."""

from __future__ import annotations

import logging
import threading
from collections import OrderedDict
from pathlib import Path

import cv2
import numpy as np

from sitl.scene import Scene, Target
from sitl.scenes.mot import parse_mot_gt
from uav_tracker.errors import DataError

logger = logging.getLogger(__name__)


class VideoScene(Scene):
    """Frames decoded from a video; random access via seeking plus an LRU cache of decoded frames (read-only).

    The frame count is measured by grabbing every frame once when the scene is opened (container
    headers are often wrong).
    """

    def __init__(self, video_path: Path, gt_path: Path, cache_frames: int = 64) -> None:
        self.path = Path(video_path)
        self.name = self.path.stem
        if not self.path.is_file():
            raise DataError(f"{self.path}: video file not found")
        self._cap = cv2.VideoCapture(str(self.path))
        if not self._cap.isOpened():
            raise DataError(f"{self.path}: OpenCV cannot open this video")
        self._fps = float(self._cap.get(cv2.CAP_PROP_FPS)) or 25.0
        count = 0
        while self._cap.grab():
            count += 1
        if count == 0:
            raise DataError(f"{self.path}: no frames could be decoded")
        self._count = count
        self._cap.set(cv2.CAP_PROP_POS_FRAMES, 0)
        self._next = 0
        first = self._decode(0)
        self._size = (int(first.shape[1]), int(first.shape[0]))
        self._cache: OrderedDict[int, np.ndarray] = OrderedDict()
        self._cache_frames = max(cache_frames, 1)
        self._lock = threading.Lock()  # one capture: decode one frame at a time
        self._put(0, first)
        self._targets = parse_mot_gt(Path(gt_path), self._count)

    @property
    def frame_count(self) -> int:
        return self._count

    @property
    def fps(self) -> float:
        return self._fps

    @property
    def frame_size(self) -> tuple[int, int]:
        return self._size

    def _decode(self, index: int) -> np.ndarray:
        if index != self._next:
            self._cap.set(cv2.CAP_PROP_POS_FRAMES, index)
        ok, img = self._cap.read()
        if not ok or img is None:
            raise DataError(f"{self.path}: cannot decode frame {index}")
        self._next = index + 1
        return img

    def _put(self, index: int, img: np.ndarray) -> None:
        img.flags.writeable = False
        self._cache[index] = img
        while len(self._cache) > self._cache_frames:
            self._cache.popitem(last=False)

    def frame(self, index: int) -> np.ndarray:
        self._check_index(index)
        with self._lock:
            img = self._cache.get(index)
            if img is not None:
                self._cache.move_to_end(index)
                return img
            img = self._decode(index)
            self._put(index, img)
            return img

    def targets(self, index: int) -> tuple[Target, ...]:
        self._check_index(index)
        return tuple(self._targets.get(index, ()))

    def close(self) -> None:
        self._cap.release()
