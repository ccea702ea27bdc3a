"""Drawing one pedestrian with OpenCV primitives, and the exact extent of what is drawn.

A person is built from a few strokes around the foot point: legs (scissoring with the gait
phase when seen from the side), torso or coat, arms swinging against the legs, head with
hair, optional bag and hat. :func:`pose` returns the strokes and their bounding box; :func:`draw`
paints them. Coordinates use OpenCV's fixed-point ``shift`` for sub-pixel placement.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from sitl.scenes.synth.crowd import Appearance

SHIFT = 3
ONE = 1 << SHIFT
AA = cv2.LINE_AA
LINE = cv2.LINE_8


@dataclass(slots=True)
class Pose:
    """Strokes of one person in drawing order and their extent ``(left, top, right, bottom)``."""

    ops: list[tuple]  # (0, p0, p1, colour, thickness) line; (1, points, colour) polygon; (2, c, r, colour) disc
    extent: tuple[float, float, float, float]


def _shade(c: tuple[int, int, int], k: float) -> tuple[int, int, int]:
    return (min(255, int(c[0] * k)), min(255, int(c[1] * k)), min(255, int(c[2] * k)))


def pose(
    look: Appearance, foot_x: float, foot_y: float, h_px: float, heading_img: tuple[float, float],
    walking: float, phase: float, light_bgr: tuple[float, float, float],
) -> Pose:
    """The strokes of a person of ``h_px`` pixels standing at ``(foot_x, foot_y)``.

    ``heading_img`` is the walking direction in the image (x right, y down, unit or zero);
    ``walking`` in [0, 1] scales the gait; ``light_bgr`` multiplies every colour.
    """
    u = h_px / 100.0
    hx, hy = heading_img
    side = min(1.0, abs(hx) * 1.3)  # 1 = seen in profile, 0 = walking towards / away from the camera
    dirx = 1.0 if hx >= 0 else -1.0
    away = hy < -0.3  # walking away: we see the back of the head
    swing = walking * math.sin(phase)
    b = look.build

    lb, lg, lr = light_bgr

    def col(c: tuple[int, int, int], k: float = 1.0) -> tuple[int, int, int]:
        return (min(255, int(c[0] * lb * k)), min(255, int(c[1] * lg * k)), min(255, int(c[2] * lr * k)))

    top_c, bot_c = col(look.top_bgr), col(look.bottom_bgr)
    skin_c, hair_c, shoe_c = col(look.skin_bgr), col(look.hair_bgr), col(look.shoe_bgr)

    r_head = 6.3 * u
    head_y = foot_y - h_px + r_head
    sh_y = foot_y - 81 * u
    hip_y = foot_y - 49 * u
    sh_half = (13.5 - 4.5 * side) * b * u
    hip_half = (9.5 - 2.5 * side) * b * u
    leg_t = max(1.0, 8.8 * b * u * (1.15 if look.skirt else 1.0))
    arm_t = max(1.0, 6.0 * b * u)

    ops: list[tuple] = []
    ex: list[float] = []  # x of every drawn extreme point
    ey: list[float] = []

    def L(x0, y0, x1, y1, t, c):  # type: ignore[no-untyped-def]  # noqa: N802
        t = max(1, round(t))
        rr = t / 2.0
        ex.extend((x0 - rr, x0 + rr, x1 - rr, x1 + rr))
        ey.extend((y0 - rr, y0 + rr, y1 - rr, y1 + rr))
        ops.append((0, (int(x0 * ONE), int(y0 * ONE)), (int(x1 * ONE), int(y1 * ONE)), c, int(t)))

    def P(pts, c):  # type: ignore[no-untyped-def]  # noqa: N802
        for q in pts:
            ex.append(q[0])
            ey.append(q[1])
        ops.append((1, np.array([(int(q[0] * ONE), int(q[1] * ONE)) for q in pts], np.int32), c))

    def C(x, y, r, c):  # type: ignore[no-untyped-def]  # noqa: N802
        ex.extend((x - r, x + r))
        ey.extend((y - r, y + r))
        ops.append((2, (int(x * ONE), int(y * ONE)), max(1, int(r * ONE)), c))

    # legs: profile -> scissor along x; frontal -> feet apart, small vertical offset
    stride = 15.0 * u * side
    leg_dx = (hip_half * 0.55) * (1 - side)
    feet = []
    for k, sgn in enumerate((1.0, -1.0)):
        fx = foot_x + sgn * leg_dx + sgn * swing * stride * dirx
        fy = foot_y - (1 - side) * (2.0 * u) * max(0.0, sgn * swing) - side * 1.2 * u * abs(swing) * (k == 0)
        feet.append((fx, fy))
    back_leg = 0 if swing * dirx < 0 else 1
    arm_swing = -swing * 11.0 * u * side
    hand_y = foot_y - 45 * u
    # far arm first (behind the body)
    sh_x_far = foot_x - dirx * sh_half * 0.2 if side > 0.5 else foot_x - sh_half * 0.9
    far_hand_x = sh_x_far - arm_swing * dirx if side > 0.5 else sh_x_far - 1.5 * u
    L(sh_x_far, sh_y + 2 * u, far_hand_x, hand_y, arm_t, col(look.top_bgr, 0.75))
    if look.bag == 1 and side > 0.4:  # backpack behind the torso
        bx = foot_x - dirx * (sh_half + 3.5 * u)
        P([(bx - 4 * u, sh_y + 2 * u), (bx + 4 * u, sh_y + 2 * u), (bx + 4 * u, sh_y + 24 * u), (bx - 4 * u, sh_y + 24 * u)],
          col(look.bag_bgr))
    for k in (back_leg, 1 - back_leg):
        fx, fy = feet[k]
        hx0 = foot_x + (1 if k == 0 else -1) * hip_half * 0.45
        kshade = 0.8 if (k == back_leg and side > 0.4) else 1.0
        L(hx0, hip_y, fx, fy - 2.0 * u, leg_t, _shade(bot_c, kshade))
        L(fx - dirx * 1.0 * u * side, fy - 1.2 * u, fx + dirx * 3.5 * u * side, fy - 1.0 * u, max(1.0, 3.0 * u), shoe_c)
    # torso / coat
    bottom_y = hip_y + 4 * u + look.coat_len * h_px
    flare = 1.0 + (0.25 if look.coat_len > 0 else 0.0)
    if look.skirt:
        bottom_y = hip_y + 18 * u
        flare = 1.5
    lean = dirx * side * 1.5 * u
    P([(foot_x - sh_half + lean, sh_y), (foot_x + sh_half + lean, sh_y),
       (foot_x + hip_half * flare, bottom_y), (foot_x - hip_half * flare, bottom_y)],
      top_c if not look.skirt else top_c)
    # shaded side of the torso
    P([(foot_x + sh_half * 0.35 + lean, sh_y), (foot_x + sh_half + lean, sh_y),
       (foot_x + hip_half * flare, bottom_y), (foot_x + hip_half * flare * 0.35, bottom_y)], _shade(top_c, 0.78))
    if look.bag == 2:
        bx = foot_x + (-dirx if side > 0.5 else 1.0) * (hip_half + 2.5 * u)
        P([(bx - 3 * u, hip_y - 2 * u), (bx + 3 * u, hip_y - 2 * u), (bx + 3.5 * u, hip_y + 8 * u), (bx - 3.5 * u, hip_y + 8 * u)],
          col(look.bag_bgr))
    # near arm
    sh_x_near = foot_x + dirx * sh_half * 0.2 if side > 0.5 else foot_x + sh_half * 0.9
    hand_x = sh_x_near + arm_swing * dirx if side > 0.5 else sh_x_near + 1.5 * u
    L(sh_x_near, sh_y + 2 * u, hand_x, hand_y, arm_t, top_c)
    C(hand_x, hand_y + 1.0 * u, max(0.8, arm_t * 0.45), skin_c)
    # neck + head
    L(foot_x + lean, sh_y + 1.0 * u, foot_x + lean, head_y + r_head * 0.6, max(1.0, 4.0 * u), skin_c)
    head_x = foot_x + lean * 1.3
    C(head_x, head_y, r_head, hair_c)
    if not away:
        fx = head_x + dirx * side * r_head * 0.3
        C(fx, head_y + r_head * 0.25, r_head * 0.78, skin_c)
    top_y = head_y - r_head
    if look.hat:
        P([(head_x - r_head * 1.05, head_y - r_head * 0.3), (head_x + r_head * 1.05, head_y - r_head * 0.3),
           (head_x + r_head * 0.8, head_y - r_head * 1.25), (head_x - r_head * 0.8, head_y - r_head * 1.25)],
          col((40, 40, 45)))
        top_y = head_y - r_head * 1.25

    ey.append(top_y)
    return Pose(ops=ops, extent=(min(ex), min(ey), max(ex), max(ey)))


def draw(img: np.ndarray, p: Pose) -> None:
    """Paint the strokes of ``p`` into ``img`` (the frame is blurred afterwards, so only discs are anti-aliased)."""
    for op in p.ops:
        kind = op[0]
        if kind == 0:
            cv2.line(img, op[1], op[2], op[3], op[4], LINE, SHIFT)
        elif kind == 1:
            cv2.fillConvexPoly(img, op[1], op[2], LINE, SHIFT)
        else:
            cv2.circle(img, op[1], op[2], op[3], -1, AA, SHIFT)
