"""Who walks where in the aerial world: the generator's own walkers and, optionally, real SDD tracks.

Every person's whole trajectory is computed up front at the scene's frame times (positions in
metres, NaN while absent), so any frame is available on its own, in any order.

* **Walkers** wander around the plaza: waypoint to waypoint on the paving, along the footpaths
  and over the grass inside the activity area, at their own speed, stopping now and then; some
  walk in groups (followers keep a place beside or behind their leader). Each walker draws from
  its own generator (spawned from the seed), so a longer scene starts with the same walks.
* **Tracks** (``tracks_path``): real top-down pedestrian trajectories in MOT form, e.g. the
  Stanford Drone Dataset's ``hyang/video7`` (``gt_pedestrian.txt``). A box centre in the
  annotation's pixel space becomes a ground point ``scale_m_per_px`` metres per pixel East /
  North (image y down = South) of the origin, the middle of the tracks' extent landing on the
  plaza. The default scale is the one OpenTraj estimates for that video
  (``datasets/SDD/estimated_scales.yaml``: hyang video7, 0.0354 m/px); the tracks are read at
  ``tracks_fps`` (SDD: 30). The clip (19 s for video7) is replayed from its start as often as the
  scene needs; each replay is a new set of people (ids ``1000 * (replay + 1) + track id``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sitl.scenes.aerial.ground import Layout
from sitl.scenes.mot import parse_mot_gt
from sitl.scenes.synth.crowd import Appearance, random_look
from uav_tracker.errors import DataError

SDD_HYANG7_SCALE_M_PER_PX = 0.0354
"""OpenTraj's estimate for SDD hyang/video7 (``estimated_scales.yaml``: 0.03540000856831795)."""
SDD_FPS = 30.0
TRACK_MAX_GAP_FRAMES = 15
"""A track is interpolated across a gap up to this many of its frames; beyond it the person is absent."""
TRACK_ID_BASE = 1000
SHOULDER_M = 0.46
BODY_DEPTH_M = 0.26


@dataclass(frozen=True, slots=True)
class PeopleFrame:
    """The people present in one frame: indices into the :class:`Crowd`, ids, ground positions, headings."""

    index: np.ndarray
    ids: np.ndarray
    xy_m: np.ndarray
    """``(N, 2)`` East, North in metres: the feet."""
    heading_rad: np.ndarray
    """``(N,)`` walking direction, clockwise from North."""


class Crowd:
    """Everyone's trajectory at the frame times, and how each person looks."""

    def __init__(self, ids: np.ndarray, looks: list[Appearance], xy_m: np.ndarray, heading_rad: np.ndarray) -> None:
        """``xy_m`` is ``(frames, people, 2)`` (NaN while a person is absent), ``heading_rad`` ``(frames, people)``."""
        shapes_ok = xy_m.ndim == 3 and xy_m.shape[1] == len(ids) == len(looks) and heading_rad.shape == xy_m.shape[:2]
        if not shapes_ok:
            raise ValueError(
                f"crowd arrays disagree: ids {len(ids)}, looks {len(looks)}, xy {xy_m.shape}, "
                f"heading {heading_rad.shape}"
            )
        self.ids = np.asarray(ids, np.int64)
        self.looks = looks
        self.xy_m = xy_m.astype(np.float64)
        self.present = ~np.isnan(self.xy_m[..., 0])
        self.heading_rad = heading_rad
        self.height_m = np.array([lk.height_m for lk in looks], float)
        self.build = np.array([lk.build for lk in looks], float)
        self.top_bgr = np.array([lk.top_bgr for lk in looks], float).reshape(-1, 3)
        self.bottom_bgr = np.array([lk.bottom_bgr for lk in looks], float).reshape(-1, 3)
        self.hair_bgr = np.array([(45, 45, 50) if lk.hat else lk.hair_bgr for lk in looks], float).reshape(-1, 3)

    @property
    def frame_count(self) -> int:
        return self.xy_m.shape[0]

    def __len__(self) -> int:
        return len(self.ids)

    def at(self, index: int) -> PeopleFrame:
        idx = np.flatnonzero(self.present[index])
        return PeopleFrame(
            index=idx, ids=self.ids[idx], xy_m=self.xy_m[index, idx], heading_rad=self.heading_rad[index, idx]
        )

    @classmethod
    def from_samples(cls, ids: np.ndarray, looks: list[Appearance], xy_m: np.ndarray) -> Crowd:
        """A crowd from positions at the frame times *and one more frame at each end* ``(frames + 2, people, 2)``.

        The headings come from the motion over +-1 frame (so the last frame's needs the frame after
        it: a longer scene starts with the same headings), held while a person stands (North before
        their first step).
        """
        heading = _headings(xy_m)
        return cls(ids, looks, xy_m[1:-1], heading[1:-1])

    @staticmethod
    def merge(*crowds: Crowd) -> Crowd:
        parts = [c for c in crowds if len(c)]
        if not parts:
            return crowds[0]
        return Crowd(
            np.concatenate([c.ids for c in parts]),
            [lk for c in parts for lk in c.looks],
            np.concatenate([c.xy_m for c in parts], axis=1),
            np.concatenate([c.heading_rad for c in parts], axis=1),
        )


def _headings(xy: np.ndarray) -> np.ndarray:
    """Walking direction (clockwise from North) from the motion over +-1 frame; held while standing."""
    f = xy.shape[0]
    nxt = np.concatenate([xy[1:], xy[-1:]])
    prv = np.concatenate([xy[:1], xy[:-1]])
    d = np.where(np.isnan(nxt), xy, nxt) - np.where(np.isnan(prv), xy, prv)
    moving = ~np.isnan(xy[..., 0]) & (np.hypot(d[..., 0], d[..., 1]) > 0.02)
    # rounded to a micro-radian: numpy's vectorised arctan2 may differ in the last bit with the array's
    # length, and a longer scene must start with the same headings
    ang = np.round(np.arctan2(d[..., 0], d[..., 1]), 6)
    # hold the last moving heading: index of the last moving frame so far, per person (causal)
    rows = np.where(moving, np.arange(f)[:, None], -1)
    last = np.maximum.accumulate(rows, axis=0)
    cols = np.arange(xy.shape[1])[None, :]
    return np.where(last >= 0, ang[np.maximum(last, 0), cols], 0.0)


# --- walkers ----------------------------------------------------------------------------------


def _waypoint(rng: np.random.Generator, layout: Layout, activity_r: float) -> np.ndarray:
    kind = rng.random()
    if kind < 0.5:  # on the plaza, off the fountain
        r = math.sqrt(rng.uniform((4.0 / layout.plaza_radius_m) ** 2, 1.0)) * (layout.plaza_radius_m - 1.0)
        a = rng.uniform(0, 2 * math.pi)
        return np.array([r * math.sin(a), r * math.cos(a)])
    if kind < 0.85:  # along a footpath inside the activity area
        path = layout.paths[int(rng.integers(len(layout.paths)))]
        inside = path[np.hypot(path[:, 0], path[:, 1]) < activity_r - 2.0]
        if len(inside):
            p = inside[int(rng.integers(len(inside)))]
            return p + rng.normal(0, layout.path_width_m * 0.2, 2)
    r = math.sqrt(rng.random()) * (activity_r - 3.0)
    a = rng.uniform(0, 2 * math.pi)
    return np.array([r * math.sin(a), r * math.cos(a)])


def _walk(rng: np.random.Generator, layout: Layout, activity_r: float, duration_s: float) -> tuple[np.ndarray, ...]:
    """Knots ``(t_s, east, north)`` of one wander from ``t < 0`` past ``duration_s``."""
    speed = float(np.clip(rng.normal(1.3, 0.18), 0.8, 1.8))
    p = _waypoint(rng, layout, activity_r)
    q = _waypoint(rng, layout, activity_r)
    t = -float(rng.uniform(0.0, 1.0)) * float(np.linalg.norm(q - p)) / speed
    ts, xs = [t], [p]
    while t <= duration_s:
        t += float(np.linalg.norm(q - p)) / speed + 1e-3
        ts.append(t)
        xs.append(q)
        p = q
        if rng.random() < 0.25:  # stop a while (chatting, looking around)
            t += float(rng.uniform(1.0, 8.0))
            ts.append(t)
            xs.append(p)
        q = _waypoint(rng, layout, activity_r)
    pts = np.asarray(xs)
    return np.asarray(ts), pts[:, 0], pts[:, 1]


def make_walkers(
    seed: np.random.SeedSequence,
    layout: Layout,
    activity_r: float,
    frames: int,
    fps: float,
    count: int,
    group_fraction: float,
) -> Crowd:
    """``count`` people wandering inside ``activity_r`` of the plaza (some in groups), ids 1..count."""
    times = np.arange(-1, frames + 1) / fps  # one more frame at each end (Crowd.from_samples)
    duration = (frames + 1) / fps
    xy = np.full((frames + 2, count, 2), np.nan)
    looks: list[Appearance] = []
    i = 0
    for ss in seed.spawn(count):  # one generator per walker (or group): longer scenes start the same
        if i >= count:
            break
        rng = np.random.default_rng(ss)
        # everything but the walk first: the walk draws as long as the scene lasts
        looks.append(random_look(rng))
        followers = []
        if rng.random() < group_fraction:
            for _ in range(int(rng.integers(1, 3))):
                side = float(rng.choice([-1.0, 1.0])) * float(rng.uniform(0.55, 0.8))
                followers.append((side, float(rng.uniform(-0.2, 0.6)), random_look(rng)))
        followers = followers[: count - i - 1]
        kt, ke, kn = _walk(rng, layout, activity_r, duration)
        lead = np.stack([np.interp(times, kt, ke), np.interp(times, kt, kn)], axis=1)
        xy[:, i] = lead
        i += 1
        if followers:
            d = np.gradient(lead, axis=0)
            sp = np.hypot(d[:, 0], d[:, 1])
            fwd = np.where(sp[:, None] > 1e-6, d / np.maximum(sp, 1e-9)[:, None], np.array([0.0, 1.0]))
            fwd = _hold_direction(fwd, sp > 1e-6)
            right = np.stack([fwd[:, 1], -fwd[:, 0]], axis=1)
            for side, back, look in followers:
                xy[:, i] = lead + right * side - fwd * back
                looks.append(look)
                i += 1
    return Crowd.from_samples(np.arange(1, i + 1), looks, xy[:, :i])


def _hold_direction(fwd: np.ndarray, moving: np.ndarray) -> np.ndarray:
    """Keep the last moving direction while standing."""
    idx = np.where(moving, np.arange(len(fwd)), -1)
    last = np.maximum.accumulate(idx)
    first = int(np.argmax(moving)) if moving.any() else 0
    return fwd[np.where(last >= 0, last, first)]


# --- real tracks ------------------------------------------------------------------------------


def load_tracks(
    path: Path,
    seed: np.random.SeedSequence,
    frames: int,
    fps: float,
    scale_m_per_px: float = SDD_HYANG7_SCALE_M_PER_PX,
    tracks_fps: float = SDD_FPS,
) -> Crowd:
    """The MOT-form tracks in ``path`` as people on the ground (see the module docstring).

    Raises :class:`DataError` naming the file when it is missing, malformed or holds no tracks.
    """
    by_frame = parse_mot_gt(Path(path), frame_count=10**9)
    rows = [(f, t.id, *t.box.centre) for f, ts in by_frame.items() for t in ts]
    if not rows:
        raise DataError(f"{path}: no tracks in the file")
    a = np.asarray(rows, float)
    f0, f1 = int(a[:, 0].min()), int(a[:, 0].max())
    mid = (a[:, 2:4].min(axis=0) + a[:, 2:4].max(axis=0)) / 2.0
    clip_s = (f1 - f0 + 1) / tracks_fps
    times = np.arange(-1, frames + 1) / fps  # one more frame at each end (Crowd.from_samples)
    replay = np.maximum(np.floor(times / clip_s).astype(int), 0)  # before 0 s: replay 0, nobody there yet
    f_at = f0 + (times - replay * clip_s) * tracks_fps  # the clip's frame (0-based) at each scene frame
    track_ids = np.unique(a[:, 1]).astype(int)
    ids, looks, cols = [], [], []
    replays = int(replay.max()) + 1
    gens = iter(seed.spawn(replays * len(track_ids)))
    for n in range(replays):
        for tid in track_ids:
            rng = np.random.default_rng(next(gens))
            tr = a[a[:, 1] == tid]
            tr = tr[np.argsort(tr[:, 0])]
            tf = tr[:, 0]
            east = (tr[:, 2] - mid[0]) * scale_m_per_px
            north = (mid[1] - tr[:, 3]) * scale_m_per_px
            ok = (replay == n) & (f_at >= tf[0]) & (f_at <= tf[-1])
            # not across long gaps (lost frames are not in the file)
            if len(tf) > 1:
                k = np.clip(np.searchsorted(tf, f_at, side="right"), 1, len(tf) - 1)
                ok &= (tf[k] - tf[k - 1]) <= TRACK_MAX_GAP_FRAMES
            if not ok[1:-1].any():  # present in no frame of the scene (only in the padding)
                continue
            col = np.full((frames + 2, 2), np.nan)
            col[ok, 0] = np.interp(f_at[ok], tf, east)
            col[ok, 1] = np.interp(f_at[ok], tf, north)
            ids.append(TRACK_ID_BASE * (n + 1) + int(tid))
            looks.append(random_look(rng))
            cols.append(col)
    if not ids:
        return Crowd(np.zeros(0, int), [], np.zeros((frames, 0, 2)), np.zeros((frames, 0)))
    return Crowd.from_samples(np.asarray(ids), looks, np.stack(cols, axis=1))


__all__ = [
    "BODY_DEPTH_M",
    "SDD_FPS",
    "SDD_HYANG7_SCALE_M_PER_PX",
    "SHOULDER_M",
    "Crowd",
    "PeopleFrame",
    "load_tracks",
    "make_walkers",
]
