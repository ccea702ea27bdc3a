"""The stranding scenario: a group is followed out of the frame while others stay in the middle.

The test of lost-target recovery (:mod:`uav_tracker.recovery`, issue 11). On the plaza of a seed
(layout, lighting and looks follow the seed as in the PETS-like generator), in frame pixels of a
768 x 576 scene whose camera window is 320 x 240 and starts at the centre:

1. a group of three or four walks from the centre of the scene towards its left edge; a camera that
   follows them turns left until its window meets the scene's edge (the gimbal's yaw limit);
2. there the group stands for 10-14 s, at about 100-130 px from the edge, inside that window. Two
   or three other people walk in from the right meanwhile and stop in the middle of the scene, right
   of the window (never inside it while it is at the edge), and stay there to the end;
3. the group walks out of the scene to the left. A camera that holds now looks at nobody for the
   rest of the scene; one that goes home (the centre) finds the others at once.

A static camera at the centre sees the group leave its view early and the others only once they
have arrived, so it misses the ten seconds or more between. Everything else is empty: no other
arrivals, so the monitoring time measures the recovery alone. The events take about the first
30 s; the rest of the scene (its ``frames``) is the others standing in the middle, so a longer scene
weighs the stranding less (the default 1400 frames at 7 fps is 200 s).
"""

from __future__ import annotations

import math

import numpy as np

from sitl.scenes.synth.crowd import ROUTE_POINTS, Agent, random_look
from sitl.scenes.synth.layout import Layout, polyline_lengths

STRANDING_FRAMES = 1400
"""Default length of the scenario (200 s at 7 fps): the stranding is about 1 % of it for ``home``."""


def _line(x0: float, x1: float, z: float) -> tuple[np.ndarray, np.ndarray]:
    route = np.stack([np.linspace(x0, x1, ROUTE_POINTS), np.full(ROUTE_POINTS, z)], axis=1)
    return route, polyline_lengths(route)


def make_stranding_agents(rng: np.random.Generator, layout: Layout, frames: int, fps: float) -> list[Agent]:
    """The people of the stranding scenario (see the module docstring) for a scene of ``frames`` frames."""
    cam = layout.camera
    w, h = cam.width, cam.height

    def world(u: float, v: float) -> tuple[float, float]:
        """Ground point ``(X, Z)`` whose foot is at image point ``(u, v)``."""
        z = cam.depth_at_row(v)
        return (u - w / 2.0) * z / cam.focal_px, z

    agents: list[Agent] = []
    end_t = float(frames) + 10.0

    # 1-3: the group -- walk to the left edge, stand, walk out of the scene
    n_group = int(rng.choice([3, 3, 4]))
    v_group = rng.uniform(0.58, 0.64) * h
    u_start = w / 2.0 + rng.uniform(-0.01, 0.01) * w
    u_stand = rng.uniform(0.13, 0.17) * w
    speed = rng.uniform(1.0, 1.3) / fps  # metres per frame
    stand_frames = rng.uniform(10.0, 14.0) * fps
    x_centre, _ = world(u_start, v_group)
    t_stand = (x_centre - world(u_stand, v_group)[0]) / speed  # the group stops together
    t_leave = t_stand + stand_frames
    for k in range(n_group):
        du = (k - (n_group - 1) / 2.0) * 0.045 * w
        dv = rng.uniform(-0.012, 0.012) * h
        x0, z = world(u_start + du, v_group + dv)
        x_stand, _ = world(u_stand + du, v_group + dv)
        x_out = -(cam.half_width_m(z) + 3.0) + (k - (n_group - 1) / 2.0) * 0.6
        route, cum = _line(x0, x_out, z)
        s_stand = x0 - x_stand
        t_out = t_leave + (float(cum[-1]) - s_stand) / speed
        agents.append(_agent(len(agents) + 1, route, cum, [0.0, t_stand, t_leave, t_out],
                             [0.0, s_stand, s_stand, float(cum[-1])], rng))

    # 2: the others -- walk in from the right while the group stands, stop in the middle, stay
    n_others = int(rng.choice([2, 3]))
    for k in range(n_others):
        u_dest = (0.47 + 0.055 * k + rng.uniform(0.0, 0.015)) * w
        v = rng.uniform(0.56, 0.66) * h
        x_dest, z = world(u_dest, v)
        x_in = cam.half_width_m(z) + 1.5 + 0.8 * k
        route, cum = _line(x_in, x_dest, z)
        t0 = t_stand + rng.uniform(0.0, 1.5) * fps
        t_arrive = t0 + float(cum[-1]) / speed
        agents.append(_agent(len(agents) + 1, route, cum, [t0, t_arrive, max(t_arrive, end_t - 1.0), end_t],
                             [0.0, float(cum[-1]), float(cum[-1]), float(cum[-1])], rng))
    return [a for a in agents if a.t0 < frames]


def _agent(
    agent_id: int, route: np.ndarray, cum: np.ndarray, knots_t: list[float], knots_s: list[float],
    rng: np.random.Generator,
) -> Agent:
    kt = np.maximum.accumulate(np.asarray(knots_t, float))
    return Agent(
        id=agent_id,
        t0=float(kt[0]),
        t1=float(kt[-1]),
        route=route,
        cum=cum,
        knots_t=kt,
        knots_s=np.asarray(knots_s, float),
        lateral_m=0.0,
        phase0=float(rng.uniform(0, 2 * math.pi)),
        look=random_look(rng),
    )
