"""Drawing a decoded ``foxglove.ImageAnnotations`` on a frame with OpenCV (the video export's overlays)."""

from __future__ import annotations

import math
from typing import Any

import cv2
import numpy as np


def _bgr(color: dict[str, float] | None) -> tuple[int, int, int] | None:
    if not color or float(color.get("a", 1.0)) <= 0.0:
        return None
    return (int(255 * color.get("b", 0.0)), int(255 * color.get("g", 0.0)), int(255 * color.get("r", 0.0)))


def _pt(p: dict[str, float]) -> tuple[int, int]:
    return (round(p.get("x", 0.0)), round(p.get("y", 0.0)))


def _finite(*points: dict[str, float] | None) -> bool:
    """True when every point has finite coordinates (older logs drew a held step's arrow at NaN)."""
    return all(math.isfinite(p.get("x", 0.0)) and math.isfinite(p.get("y", 0.0)) for p in points if p)


def draw_annotations(image: np.ndarray, ann: dict[str, Any]) -> np.ndarray:
    """Draw a decoded ``foxglove.ImageAnnotations`` on a BGR image (in place) with cv2; skip non-finite shapes."""
    for c in ann.get("circles", []):
        if not _finite(c.get("position")):
            continue
        centre = _pt(c.get("position") or {})
        radius = max(1, round(float(c.get("diameter", 0.0)) / 2.0))
        fill = _bgr(c.get("fill_color"))
        if fill is not None:
            cv2.circle(image, centre, radius, fill, -1, cv2.LINE_AA)
        outline = _bgr(c.get("outline_color"))
        if outline is not None:
            cv2.circle(image, centre, radius, outline, max(1, round(float(c.get("thickness", 1.0)))), cv2.LINE_AA)
    for p in ann.get("points", []):
        if not _finite(*p.get("points", [])):
            continue
        pts = [_pt(q) for q in p.get("points", [])]
        color = _bgr(p.get("outline_color")) or (255, 255, 255)
        thickness = max(1, round(float(p.get("thickness", 1.0))))
        kind = int(p.get("type", 0))
        if kind == 1:  # POINTS
            for q in pts:
                cv2.circle(image, q, thickness, color, -1)
        elif kind in (2, 3) and len(pts) >= 2:  # LINE_LOOP, LINE_STRIP
            cv2.polylines(image, [np.array(pts, dtype=np.int32)], kind == 2, color, thickness, cv2.LINE_AA)
        elif kind == 4:  # LINE_LIST
            for a, b in zip(pts[0::2], pts[1::2]):
                cv2.line(image, a, b, color, thickness, cv2.LINE_AA)
    for t in ann.get("texts", []):
        if not _finite(t.get("position")):
            continue
        org = _pt(t.get("position") or {})
        scale = max(0.3, float(t.get("font_size", 12.0)) / 30.0)
        text = str(t.get("text", ""))
        bg = _bgr(t.get("background_color"))
        if bg is not None:  # Foxglove draws the label on its background box
            (tw, th), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
            alpha = float((t.get("background_color") or {}).get("a", 1.0))
            x0, y0 = max(0, org[0] - 2), max(0, org[1] - th - 2)
            x1, y1 = min(image.shape[1], org[0] + tw + 2), min(image.shape[0], org[1] + base)
            if x1 > x0 and y1 > y0:
                roi = image[y0:y1, x0:x1]
                roi[:] = (roi * (1.0 - alpha) + np.array(bg) * alpha).astype(np.uint8)
        cv2.putText(image, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale,
                    _bgr(t.get("text_color")) or (255, 255, 255), 1, cv2.LINE_AA)
    return image
