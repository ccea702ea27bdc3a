"""PETS2009 / CVML XML annotations (Anton Milan's format) + an image folder.

``<frame number="n"><objectlist><object id="k"><box h w xc yc/>``; frames are 0-based and XML
frame ``n`` is the ``n+1``-th image in sorted order. Boxes are given by centre and size.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from xml.parsers import expat

from sitl.scene import Box, Target
from sitl.scenes.mot import ImageSequenceScene, list_images
from uav_tracker.errors import DataError


def parse_cvml(path: Path, frame_count: int) -> dict[int, list[Target]]:
    """Parse a CVML XML file into 0-based frame -> targets; DataError names file and line."""
    path = Path(path)
    if not path.is_file():
        raise DataError(f"{path}: annotation file not found")
    out: dict[int, list[Target]] = defaultdict(list)
    state: dict[str, int | None] = {"frame": None, "object": None}
    parser = expat.ParserCreate()

    def where() -> str:
        return f"{path}:{parser.CurrentLineNumber}"

    def number(attrs: dict[str, str], key: str, tag: str) -> float:
        if key not in attrs:
            raise DataError(f"{where()}: <{tag}> without the {key!r} attribute")
        try:
            return float(attrs[key])
        except ValueError as e:
            raise DataError(f"{where()}: <{tag} {key}={attrs[key]!r}> is not a number") from e

    def start(tag: str, attrs: dict[str, str]) -> None:
        if tag == "frame":
            n = int(number(attrs, "number", tag))
            if not 0 <= n < frame_count:
                raise DataError(f"{where()}: frame {n} outside the {frame_count} images (0-based)")
            state["frame"] = n
        elif tag == "object":
            state["object"] = int(number(attrs, "id", tag))
        elif tag == "box":
            if state["frame"] is None or state["object"] is None:
                raise DataError(f"{where()}: <box> outside <frame>/<object>")
            h, w = number(attrs, "h", tag), number(attrs, "w", tag)
            xc, yc = number(attrs, "xc", tag), number(attrs, "yc", tag)
            if w <= 0 or h <= 0:
                raise DataError(f"{where()}: box with non-positive size {w}x{h}")
            out[state["frame"]].append(Target(state["object"], Box(xc - w / 2.0, yc - h / 2.0, w, h)))

    def end(tag: str) -> None:
        if tag == "frame":
            state["frame"] = None
        elif tag == "object":
            state["object"] = None

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    try:
        with path.open("rb") as f:
            parser.ParseFile(f)
    except expat.ExpatError as e:
        raise DataError(f"{path}:{e.lineno}: malformed XML ({expat.ErrorString(e.code)})") from e
    return out


class PetsXmlScene(ImageSequenceScene):
    """CVML XML annotations over a folder of images (sorted by name)."""

    def __init__(self, xml_path: Path, images_dir: Path, fps: float = 7.0) -> None:
        xml_path, images_dir = Path(xml_path), Path(images_dir)
        name = xml_path.stem if xml_path.stem not in ("original", "gt") else xml_path.parent.name
        images = list_images(images_dir)
        targets = parse_cvml(xml_path, len(images))
        super().__init__(name, images, targets, fps)
