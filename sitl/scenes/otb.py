"""Single-target sequences in the OTB / UAV123 form: an image folder + one ``x,y,w,h`` box per frame.

Line ``i`` of the box file (OTB's ``groundtruth_rect.txt``, UAV123's ``anno/UAV123/<seq>.txt``) is
the box of the ``i``-th image in sorted order: top-left corner ``x,y`` in 1-based pixels (MATLAB),
width and height, separated by commas, tabs or spaces. A row of ``NaN`` (UAV123 writes
``NaN,NaN,NaN,NaN``) means the target is hidden in that frame (occluded or out of the picture):
the frame has no box, and the single-target metrics leave it out. Every line needs an image.

Only this one target is labelled; other people in the frames are not, so these scenes are
declared ``single`` (:attr:`sitl.scene.Scene.annotation`).

Layouts: a folder holding ``groundtruth_rect.txt`` with the images in ``img/`` (OTB) or beside it,
or a box file plus an image folder (UAV123: ``anno/UAV123/person11.txt`` + ``data_seq/UAV123/person11``).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

from sitl.scene import Box, Target
from sitl.scenes.mot import ImageSequenceScene, list_images
from uav_tracker.errors import DataError

RECT_FILE = "groundtruth_rect.txt"
SINGLE_TARGET_MARKERS = (RECT_FILE, "original_groundtruth_rect.txt")
"""A MOT folder holding one of these was converted from a single-target box file (the shared UAV123
folders keep ``original_groundtruth_rect.txt`` beside ``gt.txt``): ``open_scene`` declares it ``single``."""
DEFAULT_FPS = 30.0
"""OTB's and UAV123's video rate (UAV123's 10 fps release: pass ``fps=10``)."""
TARGET_ID = 1

_SEPARATORS = re.compile(r"[,\s]+")


def is_rect_file(path: Path) -> bool:
    """True when the first non-empty line of ``path`` has exactly four fields (``x,y,w,h``)."""
    with Path(path).open() as f:
        for line in f:
            if line.strip():
                return len(_SEPARATORS.split(line.strip())) == 4
    return False


def has_single_target_marker(folder: Path) -> bool:
    """True when ``folder`` holds a single-target box file (:data:`SINGLE_TARGET_MARKERS`)."""
    return any((Path(folder) / name).is_file() for name in SINGLE_TARGET_MARKERS)


def parse_rect(path: Path, frame_count: int) -> dict[int, list[Target]]:
    """Parse an ``x,y,w,h`` box file (1-based corner) into 0-based frame -> ``[Target(1, box)]``.

    NaN rows give no target. The number of rows must equal ``frame_count``; every error names the
    file and the line.
    """
    path = Path(path)
    if not path.is_file():
        raise DataError(f"{path}: box file not found")
    out: dict[int, list[Target]] = {}
    rows = 0
    with path.open() as f:
        for lineno, line in enumerate(f, start=1):
            text = line.strip()
            if not text:
                continue
            fields = _SEPARATORS.split(text)
            if len(fields) != 4:
                raise DataError(f"{path}:{lineno}: expected 4 fields x,y,w,h; got {len(fields)}")
            try:
                x, y, w, h = (float(v) for v in fields)
            except ValueError as e:
                raise DataError(f"{path}:{lineno}: not a number in {fields}") from e
            index = rows
            rows += 1
            nan = [math.isnan(v) for v in (x, y, w, h)]
            if all(nan):
                continue  # hidden in this frame
            if any(nan) or not all(math.isfinite(v) for v in (x, y, w, h)):
                raise DataError(f"{path}:{lineno}: a box is four numbers or four NaN (hidden), got {fields}")
            if w <= 0 or h <= 0:
                raise DataError(f"{path}:{lineno}: box with non-positive size {w:g}x{h:g}")
            out[index] = [Target(TARGET_ID, Box(x - 1.0, y - 1.0, w, h))]
    if rows != frame_count:
        raise DataError(f"{path}: {rows} boxes for {frame_count} images (one line per image, NaN when hidden)")
    return out


class RectScene(ImageSequenceScene):
    """A single-target sequence: images + ``x,y,w,h`` box file (see the module docstring)."""

    annotation = "single"

    def __init__(self, box_file: Path, images_dir: Path, fps: float | None = None, name: str | None = None) -> None:
        box_file, images_dir = Path(box_file), Path(images_dir)
        images = list_images(images_dir)
        targets = parse_rect(box_file, len(images))
        super().__init__(name or box_file.stem, images, targets, fps or DEFAULT_FPS)

    @classmethod
    def from_folder(cls, folder: Path, fps: float | None = None) -> RectScene:
        """``folder/groundtruth_rect.txt`` with the images in ``folder/img/`` or in ``folder`` itself."""
        folder = Path(folder)
        box_file = folder / RECT_FILE
        if not box_file.is_file():
            raise DataError(f"{folder}: no {RECT_FILE}")
        images_dir = folder / "img" if (folder / "img").is_dir() else folder
        return cls(box_file, images_dir, fps=fps, name=folder.name)
