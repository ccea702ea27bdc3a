"""VisDrone-MOT annotations + image folder.

Rows ``frame,id,left,top,w,h,score,category,truncation,occlusion`` with 1-based frames (the
``frame``-th image in sorted order). Categories 1 (pedestrian) and 2 (people) are targets; rows
with ``score == 0`` (ignored regions) are skipped.
"""

from __future__ import annotations

from pathlib import Path

from sitl.scene import Target
from sitl.scenes.mot import ImageSequenceScene, list_images, parse_box_csv
from uav_tracker.errors import DataError

PERSON_CATEGORIES = (1, 2)


def parse_visdrone(path: Path, frame_count: int) -> dict[int, list[Target]]:
    """Parse a VisDrone-MOT annotation file into 0-based frame -> person targets."""
    path = Path(path)
    if not path.is_file():
        raise DataError(f"{path}: annotation file not found")
    return parse_box_csv(
        path,
        frame_count,
        min_columns=8,
        columns_error="expected 10 columns frame,id,left,top,w,h,score,category,truncation,occlusion",
        keep=_visdrone_row_kept,
        shown_columns=8,
    )


def _visdrone_row_kept(row: list[str]) -> bool:
    """Pedestrian/people categories with a non-zero score are targets."""
    score, category = float(row[6]), int(float(row[7]))
    return score != 0 and category in PERSON_CATEGORIES


class VisDroneScene(ImageSequenceScene):
    """A VisDrone-MOT sequence: annotation txt + its image folder."""

    def __init__(self, annotation_txt: Path, images_dir: Path, fps: float = 25.0) -> None:
        annotation_txt, images_dir = Path(annotation_txt), Path(images_dir)
        name = annotation_txt.stem
        images = list_images(images_dir)
        targets = parse_visdrone(annotation_txt, len(images))
        super().__init__(name, images, targets, fps)
