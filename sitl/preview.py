"""Looking at a scene: summary statistics and a preview image of one camera view."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from sitl.scene import Box, Scene
from sitl.view import WindowView
from uav_tracker.errors import ConfigError
from uav_tracker.geometry.camera import CameraConfig
from uav_tracker.geometry.truth import ViewTruth, view_truth


def scene_info(scene: Scene) -> dict[str, object]:
    """Frames, size, fps, annotation kind, box and id counts, people per frame (min/mean/max), boxes partly outside."""
    w, h = scene.frame_size
    counts = []
    ids: set[int] = set()
    outside = 0
    heights: list[float] = []
    for i in range(scene.frame_count):
        ts = scene.targets(i)
        counts.append(len(ts))
        for t in ts:
            ids.add(t.id)
            b = t.box
            heights.append(b.height)
            if b.left < 0 or b.top < 0 or b.right > w or b.bottom > h:
                outside += 1
    c = np.asarray(counts, float) if counts else np.zeros(1)
    return {
        "name": scene.name,
        "frames": scene.frame_count,
        "size": [w, h],
        "fps": scene.fps,
        "annotation": scene.annotation,
        "boxes": int(sum(counts)),
        "targets": len(ids),
        "ids": sorted(ids),
        "per_frame": {"min": int(c.min()), "mean": round(float(c.mean()), 3), "max": int(c.max())},
        "frames_without_targets": int((c == 0).sum()),
        "boxes_partly_outside": outside,
        "box_height_px": (
            {
                "min": round(min(heights), 1),
                "median": round(float(np.median(heights)), 1),
                "max": round(max(heights), 1),
            }
            if heights
            else None
        ),
    }


ANNOTATION_TEXT = {
    "multi": "multi-target (every person in view is boxed)",
    "single": "single-target (one labelled target per frame, others unlabelled: metrics score only it)",
}


def format_info(info: dict[str, object]) -> str:
    """Human-readable lines for :func:`scene_info`."""
    pf: dict = info["per_frame"]  # type: ignore[assignment]
    ids: list = info["ids"]  # type: ignore[assignment]
    shown = ", ".join(str(i) for i in ids[:20]) + (" ..." if len(ids) > 20 else "")
    size = info["size"]
    lines = [
        f"scene      {info['name']}",
        f"frames     {info['frames']}  ({size[0]}x{size[1]} px, {info['fps']:g} fps)",  # type: ignore[index]
        f"annotation {ANNOTATION_TEXT.get(str(info.get('annotation')), info.get('annotation'))}",
        f"boxes      {info['boxes']}  ({info['boxes_partly_outside']} partly outside the frame)",
        f"targets    {info['targets']} ids: {shown}",
        f"per frame  min {pf['min']}  mean {pf['mean']:.2f}  max {pf['max']}  "
        f"({info['frames_without_targets']} frames "
        f"{'with the target hidden' if info.get('annotation') == 'single' else 'with nobody'})",
    ]
    if info.get("box_height_px"):
        bh = info["box_height_px"]
        lines.append(f"box height min {bh['min']}  median {bh['median']}  max {bh['max']} px")  # type: ignore[index]
    return "\n".join(lines)


@dataclass(frozen=True, slots=True)
class Preview:
    """A preview image and the ground truth of its view."""

    image: np.ndarray
    truth: ViewTruth
    camera_view: np.ndarray


def _rect(img: np.ndarray, b: Box, colour: tuple[int, int, int], thickness: int) -> None:
    cv2.rectangle(img, (round(b.left), round(b.top)), (round(b.right), round(b.bottom)), colour, thickness, cv2.LINE_AA)


def render_preview(
    scene: Scene,
    frame_index: int,
    *,
    pitch_deg: float = 0.0,
    yaw_deg: float = 0.0,
    camera: CameraConfig | None = None,
) -> Preview:
    """The full frame with every box, the camera window, visible targets, their centroid and the label arrow.

    Below the frame: the camera's rendered view and a legend with the label values. A scene that
    projects its own views (the aerial world) gets its top-down map instead
    (:func:`sitl.scenes.aerial.preview.aerial_preview`), the angles being offsets from its home.
    """
    view = scene.camera_view(camera or CameraConfig())
    if not isinstance(view, WindowView):
        from sitl.scenes.aerial.preview import aerial_preview
        from sitl.scenes.aerial.scene import AerialView

        if not isinstance(view, AerialView):
            raise ConfigError(f"scene {scene.name}: no preview for its view ({type(view).__name__})")
        home_pitch, home_yaw = view.home
        image, truth, seen = aerial_preview(view, frame_index, home_pitch + pitch_deg, home_yaw + yaw_deg)
        return Preview(image=image, truth=truth, camera_view=seen)
    cam = view.camera
    frame = scene.frame(frame_index)
    targets = scene.targets(frame_index)
    win = cam.window(pitch_deg, yaw_deg)
    truth = view_truth(targets, win)
    img = np.array(frame, copy=True)
    visible_ids = {t.id for t in truth.visible}
    for t in targets:
        if t.id not in visible_ids:
            _rect(img, t.box, (0, 200, 255), 1)  # other targets: amber
    for t in truth.visible:
        _rect(img, t.box, (0, 255, 0), 2)  # visible: green
    _rect(img, win, (255, 255, 0), 2)  # camera window: cyan
    wc = (win.left + win.width / 2.0, win.top + win.height / 2.0)
    cv2.drawMarker(img, (int(wc[0]), int(wc[1])), (255, 255, 0), cv2.MARKER_CROSS, 16, 2)
    if truth.centroid_px is not None:
        c = (win.left + truth.centroid_px[0], win.top + truth.centroid_px[1])
        cv2.arrowedLine(img, (int(wc[0]), int(wc[1])), (int(c[0]), int(c[1])), (0, 0, 255), 2, cv2.LINE_AA, 0, 0.15)
        cv2.circle(img, (int(c[0]), int(c[1])), 5, (0, 0, 255), -1, cv2.LINE_AA)
    view = cam.render(frame, pitch_deg, yaw_deg)
    vv = np.array(view, copy=True)
    if truth.centroid_px is not None:
        sx = view.shape[1] / win.width
        sy = view.shape[0] / win.height
        ctr = (int(view.shape[1] / 2), int(view.shape[0] / 2))
        cpt = (int(truth.centroid_px[0] * sx), int(truth.centroid_px[1] * sy))
        cv2.arrowedLine(vv, ctr, cpt, (0, 0, 255), 2, cv2.LINE_AA, 0, 0.15)
    # legend panel below the frame
    _h, w = img.shape[:2]
    ph = max(view.shape[0], 150)
    panel = np.full((ph, w, 3), 30, np.uint8)
    vw = min(view.shape[1], w // 2)
    panel[: min(view.shape[0], ph), :vw] = vv[: min(view.shape[0], ph), :vw]
    lab = truth.label
    dist = truth.centroid_distance_px
    lines = [
        f"{scene.name}  frame {frame_index}/{scene.frame_count - 1}",
        f"pitch {pitch_deg:+.2f} deg  yaw {yaw_deg:+.2f} deg",
        f"window {int(win.left)},{int(win.top)} {int(win.width)}x{int(win.height)}",
        f"visible {truth.count} of {len(targets)}",
        f"label x {lab.x:+.3f}  y {lab.y:+.3f}",
        f"centroid dist {dist:.1f} px" if dist is not None else "centroid: none (label 0,0)",
        "green visible  amber other  cyan window  red label",
    ]
    for k, text in enumerate(lines):
        cv2.putText(panel, text, (vw + 12, 24 + 20 * k), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (235, 235, 235), 1, cv2.LINE_AA)
    return Preview(image=np.vstack([img, panel]), truth=truth, camera_view=view)
