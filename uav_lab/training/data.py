"""Training windows: the balanced sampler that draws them on the fly from scene frames, with exact labels.

Every sample is produced the same way the SITL produces a camera image: a
:class:`uav_tracker.geometry.camera.VirtualCamera` window inside a full scene frame, rendered at 320x240, labelled by
:func:`uav_tracker.geometry.truth.view_truth`. Translations therefore change the label exactly (the window is
sampled from the full frame), and so do scale changes (window sizes other than 320x240, resized).

Sources (``--data`` specs, :func:`~uav_lab.training.specs.parse_data_spec`):

* a MOT folder, optionally with a frame range: ``PATH@START:END`` (0-based, END exclusive);
* ``synthetic`` / ``synthetic:SEED`` / ``synthetic:SEED:FRAMES``: the procedural generator;
* ``synthetic-dr[:SEED[:FRAMES[:VERSION]]]``: its domain-randomised worlds (street-level to elevated
  cameras, scale, density, blur; :mod:`sitl.scenes.synth.randomise`), VERSION default the latest;
* ``aerial[-PATH][:SEED[:FRAMES[:ALT]]]``: the procedural aerial world, a gimbal camera on a flying
  vehicle (:mod:`uav_lab.training.aerial`: the sampler points the gimbal, each window is a projection);
* a dataset folder written by ``uav-tracker dataset`` (``images/*.jpg`` + ``labels.csv``), optionally
  ``DIR@train`` to pick a split (fixed windows: only flips and photometric augmentation apply).

Against the "empty window" trap, the sampler also builds clean plates (per-pixel temporal median of a
scene's frames: the background with the people removed, :mod:`uav_lab.training.frames`) and copy-pastes
annotated people cut from the training frames onto them (:mod:`uav_lab.training.paste`; labels from the
pasted boxes). The names of those modules are re-exported here, where they used to live.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np

from sitl.scene import Target
from uav_lab.training.aerial import AerialSource
from uav_lab.training.augment import PhotometricConfig, photometric
from uav_lab.training.frames import FixedWindows, SceneFrames, clean_plate, load_dataset_dir, load_scene_frames
from uav_lab.training.labels import CATEGORIES, NO_BOXES, OUTPUT_SIZE, category_of, target_offset, window_boxes
from uav_lab.training.paste import Cutout, cut_people, feather_mask, paste_people, silhouette
from uav_lab.training.specs import DataSpec, parse_data_spec
from uav_lab.training.vegetation import paste_vegetation, paste_vegetation_pair
from uav_tracker.errors import ConfigError
from uav_tracker.geometry.camera import CameraConfig, VirtualCamera
from uav_tracker.geometry.truth import view_truth

log = logging.getLogger(__name__)


# --------------------------------------------------------------------------------------------
# the sampler
@dataclass(frozen=True, kw_only=True)
class SamplerConfig:
    """Mix of the balanced batches and the augmentations."""

    category_weights: tuple[float, float, float] = (0.3, 0.3, 0.4)
    """Probability of an empty window, a small displacement and a large one."""
    small_max: float = 0.35
    """A window is 'small' when max(|x|, |y|) of its label is below this."""
    paste_fraction: float = 0.3
    """Fraction of non-empty samples built by copy-paste onto a clean plate."""
    close_paste_fraction: float = 0.25
    """Fraction of pasted samples whose people are 1.4-2.6x their source size (much closer to the camera than
    in the source scene, e.g. street-level views where people are taller than the window); the rest 0.6-1.5x."""
    plate_empty_fraction: float = 0.6
    """Fraction of empty samples taken from clean plates (the rest: empty windows of real frames)."""
    window_scale_range: tuple[float, float] = (0.5, 1.6)
    """Window width relative to 320 px (log-uniform): zoom in/out, labels stay exact."""
    synthetic_share: float = 0.4
    """Share of samples drawn from synthetic scenes when real scenes are present too."""
    aerial_share: float = 0.3
    """Share of samples drawn from aerial sources when other sources are present too."""
    fixed_share: float | None = None
    """Share of samples drawn from dataset folders (e.g. mined hard negatives) when scenes are present too;
    None: a dataset folder counts as one more real source."""
    vegetation_fraction: float = 0.0
    """Fraction of windows given 1-3 procedural shrubs, flowering bushes, hedges or flower beds
    (:mod:`uav_lab.training.vegetation`) where they cover no labelled person; the label is unchanged."""
    pairs: bool = False
    """Draw each window with the frame before it (:attr:`Sample.previous`), for two-frame networks: the
    source's previous frame seen before the camera moved (:attr:`motion`); off, nothing else changes."""
    motion: MotionConfig = field(default_factory=lambda: MotionConfig())
    hflip: float = 0.5
    photometric: PhotometricConfig = field(default_factory=PhotometricConfig)
    augment: bool = True

    def __post_init__(self) -> None:
        if any(w < 0 for w in self.category_weights) or sum(self.category_weights) <= 0:
            raise ConfigError(f"category_weights must be non-negative and not all 0: {self.category_weights}")
        if self.fixed_share is not None and not 0.0 <= self.fixed_share < 1.0:
            raise ConfigError(f"fixed_share={self.fixed_share} must be in [0, 1)")
        for name in ("paste_fraction", "close_paste_fraction", "plate_empty_fraction", "hflip", "synthetic_share",
                     "aerial_share", "vegetation_fraction"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ConfigError(f"{name}={v} must be in [0, 1]")
        lo, hi = self.window_scale_range
        if not 0 < lo <= hi:
            raise ConfigError(f"window_scale_range must be 0 < lo <= hi, got {self.window_scale_range}")


@dataclass(frozen=True, kw_only=True)
class MotionConfig:
    """How far the camera moves between a window's previous frame and its own (320x240 pixels)."""

    still: float = 0.15
    """Share of pairs whose previous frame is the frame itself (a held frame, a hovering camera at rest)."""
    sigma_px: float = 8.0
    """Per-axis normal spread of the move (a tracking camera's usual step)."""
    jump: float = 0.2
    """Share of moves drawn uniform in +-``jump_px`` instead (a slew toward a new target)."""
    jump_px: float = 48.0

    def __post_init__(self) -> None:
        for name in ("still", "jump"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ConfigError(f"motion {name}={getattr(self, name)} must be in [0, 1]")
        if self.sigma_px < 0 or self.jump_px < 0:
            raise ConfigError(f"motion sigma_px / jump_px must be >= 0, got {self.sigma_px} / {self.jump_px}")

    def draw(self, rng: np.random.Generator) -> tuple[float, float] | None:
        """A move ``(dx, dy)`` of the view's centre from the previous frame to this one; None: the same frame."""
        if rng.random() < self.still:
            return None
        if rng.random() < self.jump:
            return float(rng.uniform(-self.jump_px, self.jump_px)), float(rng.uniform(-self.jump_px, self.jump_px))
        return float(rng.normal(0.0, self.sigma_px)), float(rng.normal(0.0, self.sigma_px))


def shifted(img: np.ndarray, motion_px: tuple[float, float] | None) -> np.ndarray:
    """``img`` as the frame before it, the view's centre since moved by ``motion_px``; None: ``img`` itself.

    For what holds still (a clean plate, a fixed window): nothing but the camera moved.
    """
    if motion_px is None:
        return img
    dx, dy = motion_px
    m = np.float32([[1, 0, dx], [0, 1, dy]])  # a point at u now was at u + motion before
    return cv2.warpAffine(img, m, (img.shape[1], img.shape[0]), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)


VAL_CATEGORY_WEIGHTS = (0.25, 0.35, 0.4)
"""Empty / small / large windows of the validation and evaluation sets."""

@dataclass(frozen=True, slots=True)
class Sample:
    """One training window (BGR 320x240), its label and what it is."""

    image: np.ndarray
    label: np.ndarray
    category: str
    source: str
    boxes: np.ndarray = field(default_factory=lambda: np.zeros((0, 4), np.float32))
    """Visible people (>50 % inside) as ``(N, 4)`` xywh in the window's output pixels, clipped to it;
    empty for fixed dataset windows, which carry no boxes (a detector trains on scene windows only)."""
    previous: np.ndarray | None = None
    """With :attr:`SamplerConfig.pairs`: the frame before, as the camera saw it then (same size, same augmentation)."""


class WindowSampler:
    """Draws balanced, augmented windows with exact labels from scene frames and fixed windows."""

    def __init__(
        self,
        scenes: Sequence[SceneFrames],
        fixed: Sequence[FixedWindows] = (),
        *,
        config: SamplerConfig | None = None,
        cutouts: Sequence[Cutout] = (),
        plates: Sequence[np.ndarray | tuple[np.ndarray, np.ndarray | None]] = (),
        aerial: Sequence[AerialSource] = (),
    ) -> None:
        self.config = config or SamplerConfig()
        self.scenes = list(scenes)
        self.fixed = list(fixed)
        self.aerial = list(aerial)
        self.cutouts = list(cutouts)
        given = [p if isinstance(p, tuple) else (p, None) for p in plates]
        self.plates = given + [(s.plate, s.plate_busy) for s in self.scenes if s.plate is not None]
        if not self.scenes and not self.fixed and not self.aerial:
            raise ConfigError("no training data: give at least one scene or dataset")
        w = np.asarray(self.config.category_weights, np.float64)
        self._cat_p = w / w.sum()
        self._source_p = self._source_weights()

    def _source_weights(self) -> np.ndarray:
        """Real and synthetic groups get ``1 - synthetic_share`` and ``synthetic_share`` (when both exist).

        With ``fixed_share`` the dataset folders first get that share together, the scenes the rest.
        Aerial sources (indices after the scenes and the folders) first get ``aerial_share`` together.
        """
        if not self.aerial:
            return self._ground_weights()
        aerial = np.full(len(self.aerial), 1.0 / len(self.aerial))
        if not self.scenes and not self.fixed:
            return aerial
        share = self.config.aerial_share
        return np.concatenate([self._ground_weights() * (1.0 - share), aerial * share])

    def _ground_weights(self) -> np.ndarray:
        """Weights of the scenes and the dataset folders (see :meth:`_source_weights`)."""
        fixed_share = self.config.fixed_share
        if fixed_share is not None and self.fixed and self.scenes:
            scenes = self._group_weights([s.name.startswith("synthetic") for s in self.scenes])
            fixed = np.full(len(self.fixed), fixed_share / len(self.fixed))
            return np.concatenate([scenes * (1.0 - fixed_share), fixed])
        return self._group_weights([s.name.startswith("synthetic") for s in self.scenes] + [False] * len(self.fixed))

    def _group_weights(self, synth: list[bool]) -> np.ndarray:
        n_syn, n_real = sum(synth), len(synth) - sum(synth)
        if n_syn == 0 or n_real == 0:
            return np.full(len(synth), 1.0 / len(synth))
        share = self.config.synthetic_share
        return np.array([share / n_syn if s else (1.0 - share) / n_real for s in synth])

    def __call__(self, rng: np.random.Generator) -> Sample:
        cfg = self.config
        k = int(rng.choice(len(self._source_p), p=self._source_p))
        if k >= len(self.scenes) + len(self.fixed):
            src_a = self.aerial[k - len(self.scenes) - len(self.fixed)]
            cat = CATEGORIES[int(rng.choice(3, p=self._cat_p))]
            img, truth, got = src_a.window(cat, rng, cfg.small_max)
            label = np.array([truth.label.x, truth.label.y], np.float32)
            pair = None
            if cfg.pairs:
                motion = cfg.motion.draw(rng)
                pair = (src_a.previous(motion), motion)
            return self._finish(img, label, got, src_a.name, rng, window_boxes(truth, OUTPUT_SIZE), pair)
        if k >= len(self.scenes):
            return self._fixed_sample(self.fixed[k - len(self.scenes)], rng)
        scene = self.scenes[k]
        cat = CATEGORIES[int(rng.choice(3, p=self._cat_p))]
        previous: np.ndarray | None = None
        if cat == "empty" and self.plates and rng.random() < cfg.plate_empty_fraction:
            plate, busy = self.plates[int(rng.integers(len(self.plates)))]
            got = self._plate_window(plate, busy, rng)
            if got is not None:
                pair = self._still_scene_pair(got, rng)
                return self._finish(got, np.zeros(2, np.float32), "empty", "plate", rng, NO_BOXES, pair)
            i = int(rng.integers(len(scene.images)))
            image, targets, src = scene.images[i], scene.targets[i], scene.name
            previous = scene.images[max(i - 1, 0)]
        elif cat != "empty" and self.cutouts and self.plates and rng.random() < cfg.paste_fraction:
            plate, _busy = self.plates[int(rng.integers(len(self.plates)))]
            n = int(rng.geometric(0.4))
            big = rng.random() < cfg.close_paste_fraction  # some people much closer than in the source scene
            image, targets = paste_people(plate, self.cutouts, rng, min(n, 8),
                                          scale_range=(1.4, 2.6) if big else (0.6, 1.5))
            src = "paste"
            previous = image  # pasted people stand still
        else:
            i = int(rng.integers(len(scene.images)))
            image, targets, src = scene.images[i], scene.targets[i], scene.name
            previous = scene.images[max(i - 1, 0)]
        if not cfg.pairs:
            win_img, label, got, boxes = self._window(image, targets, cat, rng)
            return self._finish(win_img, label, got, src, rng, boxes)
        win_img, label, got, boxes, pair = self._window_pair(image, previous, targets, cat, rng)
        return self._finish(win_img, label, got, src, rng, boxes, pair)

    # --- windows --------------------------------------------------------------------------
    def _window_size(self, frame_wh: tuple[int, int], rng: np.random.Generator) -> tuple[int, int]:
        lo, hi = self.config.window_scale_range if self.config.augment else (1.0, 1.0)
        s = math.exp(rng.uniform(math.log(lo), math.log(hi))) if hi > lo else lo
        ww = round(OUTPUT_SIZE[0] * s)
        ww = min(ww, frame_wh[0], int(frame_wh[1] * 4 / 3))
        wh = round(ww * 3 / 4)
        return max(ww, 16), max(wh, 12)

    def _window(
        self, image: np.ndarray, targets: tuple[Target, ...], cat: str, rng: np.random.Generator, tries: int = 12
    ) -> tuple[np.ndarray, np.ndarray, str, np.ndarray]:
        cam, (pitch, yaw, truth, got) = self._choose_window(image, targets, cat, rng, tries)
        img = cam.render(image, pitch, yaw)
        return img, np.array([truth.label.x, truth.label.y], np.float32), got, window_boxes(truth, OUTPUT_SIZE)

    def _window_pair(
        self, image: np.ndarray, previous: np.ndarray, targets: tuple[Target, ...], cat: str, rng: np.random.Generator,
    ) -> tuple[np.ndarray, np.ndarray, str, np.ndarray, tuple[np.ndarray, tuple[float, float] | None]]:
        """:meth:`_window`, and the ``previous`` frame seen before the camera moved (the same frame when still)."""
        cam, (pitch, yaw, truth, got) = self._choose_window(image, targets, cat, rng)
        img = cam.render(image, pitch, yaw)
        motion = self.config.motion.draw(rng)
        if motion is None:
            before = img
        else:
            win = cam.window(pitch, yaw)
            cx, cy = (win.left + win.right) / 2.0, (win.top + win.bottom) / 2.0
            sx, sy = (win.right - win.left) / OUTPUT_SIZE[0], (win.bottom - win.top) / OUTPUT_SIZE[1]
            before = cam.render(previous, *cam.angles_for_centre(cx - motion[0] * sx, cy - motion[1] * sy))
        label = np.array([truth.label.x, truth.label.y], np.float32)
        return img, label, got, window_boxes(truth, OUTPUT_SIZE), (before, motion)

    def _choose_window(
        self, image: np.ndarray, targets: tuple[Target, ...], cat: str, rng: np.random.Generator, tries: int = 12
    ) -> tuple[VirtualCamera, tuple[float, float, Any, str]]:
        """A camera over ``image`` and the window's ``(pitch, yaw, truth, category)``, ``cat`` where one is found."""
        fw, fh = image.shape[1], image.shape[0]
        ww, wh = self._window_size((fw, fh), rng)
        cam = VirtualCamera((fw, fh), CameraConfig(window_size=(ww, wh), output_size=OUTPUT_SIZE))
        best = None
        for _ in range(tries):
            cx, cy = self._propose_centre(targets, cat, (fw, fh), (ww, wh), rng)
            pitch, yaw = cam.angles_for_centre(cx, cy)
            win = cam.window(pitch, yaw)
            truth = view_truth(targets, win)
            got = category_of(truth.count, truth.label.x, truth.label.y, self.config.small_max)
            best = (pitch, yaw, truth, got)
            if got == cat:
                break
        assert best is not None
        return cam, best

    def plate_window(self, rng: np.random.Generator) -> tuple[np.ndarray, int] | None:
        """An empty window (no augmentation) of a random clean plate and the plate's index; None if none fits."""
        if not self.plates:
            return None
        k = int(rng.integers(len(self.plates)))
        plate, busy = self.plates[k]
        img = self._plate_window(plate, busy, rng)
        return None if img is None else (img, k)

    def _plate_window(self, plate: np.ndarray, busy: np.ndarray | None, rng: np.random.Generator,
                      tries: int = 12) -> np.ndarray | None:
        """A window of the clean plate that avoids its busy pixels (None when none is found)."""
        fw, fh = plate.shape[1], plate.shape[0]
        ww, wh = self._window_size((fw, fh), rng)
        cam = VirtualCamera((fw, fh), CameraConfig(window_size=(ww, wh), output_size=OUTPUT_SIZE))
        for _ in range(tries):
            cx, cy = self._propose_centre((), "empty", (fw, fh), (ww, wh), rng)
            pitch, yaw = cam.angles_for_centre(cx, cy)
            win = cam.window(pitch, yaw)
            if busy is None or not busy[int(win.top) : int(win.bottom), int(win.left) : int(win.right)].any():
                return cam.render(plate, pitch, yaw)
        return None

    def _propose_centre(
        self, targets: tuple[Target, ...], cat: str, frame_wh: tuple[int, int], win_wh: tuple[int, int],
        rng: np.random.Generator,
    ) -> tuple[float, float]:
        fw, fh = frame_wh
        ww, wh = win_wh
        if cat == "empty" or not targets:
            return float(rng.uniform(ww / 2, fw - ww / 2)), float(rng.uniform(wh / 2, fh - wh / 2))
        t = targets[int(rng.integers(len(targets)))]
        tx, ty = t.box.centre
        dx, dy = target_offset(cat, rng)
        # the target at offset (dx, dy) from the window centre -> the window centre is target - offset
        return tx - dx * ww / 2, ty - dy * wh / 2

    def _fixed_sample(self, fw: FixedWindows, rng: np.random.Generator) -> Sample:
        i = int(rng.integers(len(fw.images)))
        label = fw.labels[i].copy()
        cat = category_of(int(fw.visible[i]), float(label[0]), float(label[1]), self.config.small_max)
        return self._finish(fw.images[i], label, cat, fw.name, rng, pair=self._still_scene_pair(fw.images[i], rng))

    def _still_scene_pair(
        self, img: np.ndarray, rng: np.random.Generator
    ) -> tuple[np.ndarray, tuple[float, float] | None] | None:
        """With pairs: ``img``'s previous frame where nothing but the camera moved (a plate, a fixed window)."""
        if not self.config.pairs:
            return None
        motion = self.config.motion.draw(rng)
        return shifted(img, motion), motion

    def _finish(self, img: np.ndarray, label: np.ndarray, cat: str, src: str, rng: np.random.Generator,
                boxes: np.ndarray = NO_BOXES,
                pair: tuple[np.ndarray, tuple[float, float] | None] | None = None) -> Sample:
        """Augment the window (and, with ``pair`` = ``(previous, motion)``, its previous frame alike)."""
        cfg = self.config
        previous = None if pair is None else pair[0]
        if cfg.augment:
            # a fixed window without boxes may hold people anywhere: vegetation only where it is empty
            if cfg.vegetation_fraction and (len(boxes) or cat == "empty") and rng.random() < cfg.vegetation_fraction:
                if pair is None:
                    img, _ = paste_vegetation(img, boxes, rng)
                else:  # the same plants, where they were before the camera moved
                    img, previous = paste_vegetation_pair(img, previous, pair[1], boxes, rng)
            if rng.random() < cfg.hflip:
                img = np.ascontiguousarray(img[:, ::-1])
                if previous is not None:
                    previous = np.ascontiguousarray(previous[:, ::-1])
                label = label * np.array([-1.0, 1.0], np.float32)
                if len(boxes):
                    boxes = boxes.copy()
                    boxes[:, 0] = img.shape[1] - boxes[:, 0] - boxes[:, 2]
            if previous is None:
                img = photometric(img, rng, cfg.photometric)
            else:  # one draw of the augmentation for both frames: the same camera, the same light
                state = rng.bit_generator.state
                img = photometric(img, rng, cfg.photometric)
                after = rng.bit_generator.state
                rng.bit_generator.state = state
                previous = photometric(previous, rng, cfg.photometric)
                rng.bit_generator.state = after
        return Sample(image=img, label=label.astype(np.float32), category=cat, source=src, boxes=boxes,
                      previous=previous)


# --------------------------------------------------------------------------------------------
# building it from specs
@dataclass
class DataBundle:
    """What :func:`build_sampler` loaded (for logging and the model card)."""

    sampler: WindowSampler
    scenes: list[SceneFrames]
    fixed: list[FixedWindows]
    cutouts: int
    plates: int
    aerial: list[AerialSource] = field(default_factory=list)


def build_sampler(
    specs: Sequence[DataSpec],
    *,
    config: SamplerConfig | None = None,
    copy_paste: bool = True,
    extra_plates: Sequence[DataSpec] = (),
) -> DataBundle:
    """Load every spec; cut people from the real scenes for copy-paste; collect clean plates.

    ``extra_plates`` are scenes used only for their clean plate (their people are never shown).
    """
    scenes, fixed, aerial = [], [], []
    for s in specs:
        if s.kind == "dataset":
            fixed.append(load_dataset_dir(s))
        elif s.kind == "aerial":
            aerial.append(AerialSource(s.path))
            log.info("%s: aerial world, windows rendered on demand", s.path)
        else:
            scenes.append(load_scene_frames(s))
    plates = []
    for s in extra_plates:
        sf = load_scene_frames(s)
        if sf.plate is not None:
            plates.append((sf.plate, sf.plate_busy))
    cutouts: list[Cutout] = []
    if copy_paste:
        for sf in scenes:
            if sf.name.startswith("synthetic"):
                continue
            cutouts += cut_people(sf)
    log.info("copy-paste: %d people cut out; %d clean plates", len(cutouts), len(plates) + len(scenes))
    sampler = WindowSampler(scenes, fixed, config=config, cutouts=cutouts, plates=plates, aerial=aerial)
    return DataBundle(sampler=sampler, scenes=scenes, fixed=fixed, cutouts=len(cutouts), plates=len(sampler.plates),
                      aerial=aerial)


__all__ = [
    "CATEGORIES",
    "NO_BOXES",
    "OUTPUT_SIZE",
    "VAL_CATEGORY_WEIGHTS",
    "Cutout",
    "DataBundle",
    "DataSpec",
    "FixedWindows",
    "Sample",
    "SamplerConfig",
    "SceneFrames",
    "WindowSampler",
    "build_sampler",
    "clean_plate",
    "cut_people",
    "feather_mask",
    "load_dataset_dir",
    "load_scene_frames",
    "parse_data_spec",
    "paste_people",
    "silhouette",
    "target_offset",
    "window_boxes",
]
