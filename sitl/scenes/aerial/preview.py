"""The aerial world's preview: a top-down map of the vehicle, its camera's footprint and the people.

Left, the map (North up, a scale bar): the ground texture around the action; the vehicle's whole
path (white) and where it is now (a yellow arrow along its nose, the line to the ground point the
camera centre looks at); the camera's footprint on the ground (cyan outline, its rays cut 150 m
out); every person present, green when counted as in view (> 50 % of their box inside), amber
otherwise. Right, the camera's view at those angles with the people's boxes (green in view, amber
partly), the centroid and the control label (red), and a legend.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from sitl.scenes.aerial.scene import AerialView
from uav_tracker.geometry.truth import ViewTruth, view_truth

MAP_PX = 720
FOOTPRINT_RANGE_M = 150.0
MARGIN_M = 8.0
GREEN = (0, 220, 0)
AMBER = (0, 190, 255)
CYAN = (255, 255, 0)
RED = (0, 0, 255)
YELLOW = (0, 230, 255)
WHITE = (245, 245, 245)


def aerial_preview(
    view: AerialView, index: int, pitch_deg: float, yaw_deg: float
) -> tuple[np.ndarray, ViewTruth, np.ndarray]:
    """``(preview image, the view's ground truth, the camera's view)`` at frame ``index`` and these angles."""
    scene = view.scene
    image = view.render(index, pitch_deg, yaw_deg)
    targets = view.targets(index, pitch_deg, yaw_deg)
    truth = view_truth(targets, view.window(index, pitch_deg, yaw_deg))
    proj = view.projector(index, pitch_deg, yaw_deg)
    vehicle = scene.vehicle_pose(index)
    people = scene.people(index)
    footprint = proj.footprint(FOOTPRINT_RANGE_M)
    trace = np.array([[p.east_m, p.north_m] for p in (scene.vehicle_pose(k) for k in range(0, scene.frame_count, 2))])
    here = np.array([vehicle.east_m, vehicle.north_m])
    pts = np.concatenate([footprint, trace, here[None], people.xy_m.reshape(-1, 2)])
    lo, hi = pts.min(axis=0) - MARGIN_M, pts.max(axis=0) + MARGIN_M
    side = float(max(hi - lo))
    centre = (lo + hi) / 2.0
    px_per_m = MAP_PX / side
    origin = centre + np.array([-side / 2.0, side / 2.0])  # the map's top-left corner (east, north)

    def to_map(p: np.ndarray) -> np.ndarray:
        q = np.atleast_2d(p)
        return np.stack([(q[:, 0] - origin[0]) * px_per_m, (origin[1] - q[:, 1]) * px_per_m], axis=1)

    def ipt(p: np.ndarray) -> tuple[int, int]:
        q = to_map(p)[0]
        return round(float(q[0])), round(float(q[1]))

    # the ground under the map, from the pyramid level nearest the map's scale
    ground = scene.ground
    level = min(max(math.floor(math.log2(max(1.0 / (px_per_m * ground.res_m), 1.0))), 0), len(ground.levels) - 1)
    g = ground.texture_to_ground(level)
    m_from_g = np.array([[px_per_m, 0.0, -origin[0] * px_per_m], [0.0, -px_per_m, origin[1] * px_per_m]])
    affine = m_from_g @ g
    canvas = cv2.warpAffine(
        ground.levels[level], affine, (MAP_PX, MAP_PX), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT_101
    )
    canvas = cv2.addWeighted(canvas, 0.8, np.zeros_like(canvas), 0.2, 0.0)  # dim: the overlay reads better
    # footprint (filled lightly, outlined), path, vehicle, people
    fp = np.round(to_map(footprint)).astype(np.int32)
    overlay = canvas.copy()
    cv2.fillPoly(overlay, [fp], CYAN)
    canvas = cv2.addWeighted(overlay, 0.18, canvas, 0.82, 0.0)
    cv2.polylines(canvas, [fp], True, CYAN, 2, cv2.LINE_AA)
    cv2.polylines(canvas, [np.round(to_map(trace)).astype(np.int32)], False, WHITE, 1, cv2.LINE_AA)
    look = proj.ground_point(proj.intrinsics.width / 2.0, proj.intrinsics.height / 2.0)
    if look is not None:
        cv2.line(canvas, ipt(here), ipt(np.array(look)), YELLOW, 1, cv2.LINE_AA)
        cv2.drawMarker(canvas, ipt(np.array(look)), CYAN, cv2.MARKER_CROSS, 14, 2)
    visible = {t.id for t in truth.visible}
    r_px = max(3, round(0.45 * px_per_m))
    for pid, xy in zip(people.ids, people.xy_m, strict=True):
        colour = GREEN if int(pid) in visible else AMBER
        cv2.circle(canvas, ipt(xy), r_px, colour, -1, cv2.LINE_AA)
        cv2.circle(canvas, ipt(xy), r_px, (20, 20, 20), 1, cv2.LINE_AA)
    _vehicle_icon(canvas, to_map(here)[0], vehicle.yaw_deg, max(10.0, 2.5 * px_per_m))
    _north_and_scale(canvas, px_per_m)
    # right: the camera view (x2) with boxes, and the legend
    zoom = 2
    cam = cv2.resize(image, None, fx=zoom, fy=zoom, interpolation=cv2.INTER_NEAREST)
    for t in targets:
        colour = GREEN if t.id in visible else AMBER
        b = t.box
        cv2.rectangle(
            cam,
            (round(b.left * zoom), round(b.top * zoom)),
            (round(b.right * zoom), round(b.bottom * zoom)),
            colour,
            1,
            cv2.LINE_AA,
        )
    ctr = (cam.shape[1] // 2, cam.shape[0] // 2)
    cv2.drawMarker(cam, ctr, CYAN, cv2.MARKER_CROSS, 16, 1)
    if truth.centroid_px is not None:
        c = (round(truth.centroid_px[0] * zoom), round(truth.centroid_px[1] * zoom))
        cv2.arrowedLine(cam, ctr, c, RED, 2, cv2.LINE_AA, 0, 0.15)
    legend = np.full((MAP_PX - cam.shape[0], cam.shape[1], 3), 30, np.uint8)
    pose = proj.pose
    dist = truth.centroid_distance_px
    lines = [
        f"{scene.name}  frame {index}/{scene.frame_count - 1}  t {scene.time_s(index):.1f} s",
        f"vehicle E {vehicle.east_m:+.1f} N {vehicle.north_m:+.1f} m  alt {vehicle.altitude_m:.1f} m  "
        f"yaw {vehicle.yaw_deg:.1f} deg",
        f"gimbal pitch {pitch_deg:+.1f} deg  yaw {yaw_deg:+.1f} deg (camera heading {pose.heading_deg:.1f})",
        f"people {len(people.ids)}  in view {truth.count}  boxes touching the view {len(targets)}",
        f"label x {truth.label.x:+.3f}  y {truth.label.y:+.3f}  "
        + (f"centroid dist {dist:.1f} px" if dist is not None else "no centroid"),
        f"sun az {scene.layout.sun.azimuth_deg:.0f} deg, elev {scene.layout.sun.elevation_deg:.0f} deg",
        "map: yellow vehicle, white path, cyan footprint",
        "green in view (>50% of box), amber other people",
    ]
    for k, text in enumerate(lines):
        cv2.putText(legend, text, (10, 24 + 24 * k), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (235, 235, 235), 1, cv2.LINE_AA)
    right = np.vstack([cam, legend])
    return np.hstack([canvas, right]), truth, image


def _vehicle_icon(img: np.ndarray, at: np.ndarray, yaw_deg: float, size_px: float) -> None:
    a = math.radians(yaw_deg)
    fwd = np.array([math.sin(a), -math.cos(a)])  # map y is down
    right = np.array([-fwd[1], fwd[0]])
    tri = np.array(
        [
            at + fwd * size_px,
            at - fwd * size_px * 0.6 + right * size_px * 0.6,
            at - fwd * size_px * 0.6 - right * size_px * 0.6,
        ]
    )
    cv2.fillConvexPoly(img, np.round(tri).astype(np.int32), YELLOW, cv2.LINE_AA)
    cv2.polylines(img, [np.round(tri).astype(np.int32)], True, (20, 20, 20), 1, cv2.LINE_AA)


def _north_and_scale(img: np.ndarray, px_per_m: float) -> None:
    h = img.shape[0]
    cv2.arrowedLine(img, (30, 60), (30, 22), WHITE, 2, cv2.LINE_AA, 0, 0.3)
    cv2.putText(img, "N", (24, 78), cv2.FONT_HERSHEY_SIMPLEX, 0.55, WHITE, 1, cv2.LINE_AA)
    metres = next((m for m in (5, 10, 20, 50, 100, 200) if m * px_per_m >= 60), 500)
    x1 = 20 + round(metres * px_per_m)
    cv2.line(img, (20, h - 20), (x1, h - 20), WHITE, 3, cv2.LINE_AA)
    cv2.putText(img, f"{metres} m", (20, h - 28), cv2.FONT_HERSHEY_SIMPLEX, 0.5, WHITE, 1, cv2.LINE_AA)


__all__ = ["aerial_preview"]
