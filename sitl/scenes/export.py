"""Write any :class:`~sitl.scene.Scene` out as recorded data.

Formats: a MOT folder, a video + gt.txt, a PETS (CVML) XML or a VisDrone-MOT annotation file.
The loaders read these back with identical boxes (to the 3 decimals written).
"""

from __future__ import annotations

import logging
from pathlib import Path
from xml.sax.saxutils import quoteattr

import cv2

from sitl.scene import Scene
from uav_tracker.errors import DataError

logger = logging.getLogger(__name__)


def _gt_rows(scene: Scene) -> list[str]:
    rows = []
    for i in range(scene.frame_count):
        for t in scene.targets(i):
            b = t.box
            rows.append(f"{i + 1},{t.id},{b.left:.3f},{b.top:.3f},{b.width:.3f},{b.height:.3f},1,-1,-1,-1")
    return rows


def write_mot_gt(scene: Scene, gt_path: Path) -> int:
    """Write the scene's boxes as a MOTChallenge gt.txt (1-based frames); returns the row count."""
    gt_path = Path(gt_path)
    gt_path.parent.mkdir(parents=True, exist_ok=True)
    rows = _gt_rows(scene)
    gt_path.write_text("\n".join(rows) + ("\n" if rows else ""))
    return len(rows)


def write_mot(scene: Scene, out_dir: Path, *, jpeg_quality: int = 95) -> Path:
    """Write ``out_dir/img/000001.jpg ...``, ``out_dir/gt.txt`` and ``seqinfo.ini``; returns ``out_dir``."""
    out_dir = Path(out_dir)
    img_dir = out_dir / "img"
    img_dir.mkdir(parents=True, exist_ok=True)
    for i in range(scene.frame_count):
        path = img_dir / f"{i + 1:06d}.jpg"
        if not cv2.imwrite(str(path), scene.frame(i), [cv2.IMWRITE_JPEG_QUALITY, jpeg_quality]):
            raise DataError(f"{path}: cannot write image")
    n = write_mot_gt(scene, out_dir / "gt.txt")
    w, h = scene.frame_size
    (out_dir / "seqinfo.ini").write_text(
        f"[Sequence]\nname={scene.name}\nimDir=img\nframeRate={scene.fps:g}\nseqLength={scene.frame_count}\n"
        f"imWidth={w}\nimHeight={h}\nimExt=.jpg\n"
    )
    logger.info("wrote %d frames, %d boxes to %s", scene.frame_count, n, out_dir)
    return out_dir


def write_video(scene: Scene, out_path: Path, gt_path: Path, *, fourcc: str | None = None) -> Path:
    """Write the frames as a video file (MJPG for ``.avi``, mp4v otherwise) and the boxes as gt.txt."""
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    code = fourcc or ("MJPG" if out_path.suffix.lower() == ".avi" else "mp4v")
    writer = cv2.VideoWriter(str(out_path), cv2.VideoWriter_fourcc(*code), float(scene.fps), scene.frame_size)
    if not writer.isOpened():
        raise DataError(f"{out_path}: OpenCV cannot write a {code} video here")
    try:
        for i in range(scene.frame_count):
            writer.write(scene.frame(i))
    finally:
        writer.release()
    write_mot_gt(scene, gt_path)
    return out_path


def write_pets_xml(scene: Scene, xml_path: Path) -> Path:
    """Write the boxes in Milan's CVML format (0-based ``<frame number>``, box centre + size)."""
    xml_path = Path(xml_path)
    xml_path.parent.mkdir(parents=True, exist_ok=True)
    out = ['<?xml version="1.0" encoding="utf-8"?>', f"<dataset name={quoteattr(scene.name)}>"]
    for i in range(scene.frame_count):
        out.append(f'   <frame number="{i}">')
        out.append("      <objectlist>")
        for t in scene.targets(i):
            b = t.box
            xc, yc = b.left + b.width / 2, b.top + b.height / 2
            out.append(f'         <object id="{t.id}">')
            out.append(f'            <box h="{b.height:.4f}" w="{b.width:.4f}" xc="{xc:.4f}" yc="{yc:.4f}"/>')
            out.append("         </object>")
        out.append("      </objectlist>")
        out.append("   </frame>")
    out.append("</dataset>")
    xml_path.write_text("\n".join(out) + "\n")
    return xml_path


def write_visdrone(scene: Scene, txt_path: Path, *, category: int = 1) -> Path:
    """Write the boxes as a VisDrone-MOT annotation file (``frame,id,left,top,w,h,1,category,0,0``)."""
    txt_path = Path(txt_path)
    txt_path.parent.mkdir(parents=True, exist_ok=True)
    rows = []
    for i in range(scene.frame_count):
        for t in scene.targets(i):
            b = t.box
            rows.append(f"{i + 1},{t.id},{b.left:.3f},{b.top:.3f},{b.width:.3f},{b.height:.3f},1,{category},0,0")
    txt_path.write_text("\n".join(rows) + ("\n" if rows else ""))
    return txt_path


def write_images(scene: Scene, img_dir: Path, *, jpeg_quality: int = 95) -> Path:
    """Write only the frames as ``img_dir/000001.jpg ...`` (for XML / VisDrone annotations)."""
    img_dir = Path(img_dir)
    img_dir.mkdir(parents=True, exist_ok=True)
    for i in range(scene.frame_count):
        path = img_dir / f"{i + 1:06d}.jpg"
        if not cv2.imwrite(str(path), scene.frame(i), [cv2.IMWRITE_JPEG_QUALITY, jpeg_quality]):
            raise DataError(f"{path}: cannot write image")
    return img_dir
