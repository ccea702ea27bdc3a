"""Training data for C3Net: random camera windows over a scene, labelled by THE label function.

Layout of a dataset folder (read by the trainer; keep it exactly)::

    DIR/images/000000.jpg ...   the rendered window (output_size, BGR, JPEG q95)
    DIR/labels.csv              file,split,scene,frame,pitch_deg,yaw_deg,label_x,label_y,visible
    DIR/manifest.json           scene, seed, camera, split ranges, counts, label histogram, created_by

The split is by time: the timeline is cut into ``blocks`` equal pieces, the last ``val_fraction`` of
each piece is validation, and the ``gap_frames`` frames
after every train/val boundary are not used, so neighbouring frames never land on both sides.

Views come from the scene's :meth:`~sitl.scene.Scene.camera_view` at random gimbal angles within its
limits: a window over the frames for recorded and pole-camera scenes, the projection of the world for
the aerial one (``pitch_deg`` then is against the horizon, ``yaw_deg`` against the vehicle's nose).

:class:`BalancedSampler` is the paper's "selective sampling": inverse-frequency weights over bins of
``|label|`` (and an own bin for "nobody visible", label (0, 0)), so batches mix large and small
displacements. It returns numpy indices/weights and does not import torch.
"""

from __future__ import annotations

import csv
import itertools
import json
import logging
import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import cv2
import numpy as np

from sitl.scene import Scene
from uav_tracker import __version__
from uav_tracker.errors import ConfigError, DataError
from uav_tracker.geometry.camera import CameraConfig
from uav_tracker.geometry.truth import view_truth

logger = logging.getLogger(__name__)

LABEL_COLUMNS = ("file", "split", "scene", "frame", "pitch_deg", "yaw_deg", "label_x", "label_y", "visible")
SPLITS = ("train", "val")
HIST_EDGES = (-1.0, -0.6, -0.2, 0.2, 0.6, 1.0)
"""Edges of the per-axis label histogram recorded in the manifest."""
MAGNITUDE_EDGES = (0.0, 0.2, 0.4, 0.6, 0.8, 1.0 + 1e-9)
"""Edges of the ``max(|x|, |y|)`` bins used by the manifest and the balanced sampler."""


@dataclass(frozen=True, kw_only=True)
class DatasetConfig:
    """How to draw a dataset.

    ``empty_fraction``: share of samples with nobody visible (``None`` keeps what random windows give).
    ``gap_frames``: frames left out at each train/val boundary (default: 2 s of the scene).
    """

    samples: int
    seed: int = 0
    val_fraction: float = 0.2
    blocks: int = 4
    gap_frames: int | None = None
    empty_fraction: float | None = None
    camera: CameraConfig = field(default_factory=CameraConfig)
    jpeg_quality: int = 95
    max_tries: int = 60

    def __post_init__(self) -> None:
        if self.samples < 1:
            raise ConfigError(f"dataset samples={self.samples} must be >= 1")
        if not 0.0 <= self.val_fraction < 1.0:
            raise ConfigError(f"dataset val_fraction={self.val_fraction} must be in [0, 1)")
        if self.blocks < 1:
            raise ConfigError(f"dataset blocks={self.blocks} must be >= 1")
        if self.gap_frames is not None and self.gap_frames < 0:
            raise ConfigError(f"dataset gap_frames={self.gap_frames} must be >= 0")
        if self.empty_fraction is not None and not 0.0 <= self.empty_fraction <= 1.0:
            raise ConfigError(f"dataset empty_fraction={self.empty_fraction} must be in [0, 1]")
        if not 1 <= self.jpeg_quality <= 100:
            raise ConfigError(f"dataset jpeg_quality={self.jpeg_quality} must be in [1, 100]")


@dataclass(frozen=True, slots=True)
class DatasetRow:
    """One labelled sample (a row of labels.csv). ``file`` is relative to the dataset folder."""

    file: str
    split: str
    scene: str
    frame: int
    pitch_deg: float
    yaw_deg: float
    label_x: float
    label_y: float
    visible: int


@dataclass(frozen=True, slots=True)
class TimeSplit:
    """Frames usable for each split, as half-open ``(start, stop)`` ranges."""

    train: tuple[tuple[int, int], ...]
    val: tuple[tuple[int, int], ...]
    gap_frames: int

    def frames(self, split: str) -> np.ndarray:
        ranges = self.train if split == "train" else self.val
        if not ranges:
            return np.zeros(0, np.int64)
        return np.concatenate([np.arange(a, b) for a, b in ranges])


def time_split(frame_count: int, val_fraction: float, blocks: int, gap_frames: int) -> TimeSplit:
    """Cut ``0..frame_count`` into ``blocks`` pieces; the tail ``val_fraction`` of each is validation.

    The ``gap_frames`` frames right after every train/val boundary belong to neither split. Blocks and
    gap shrink for short scenes so that both splits keep frames.
    """
    if frame_count < 1:
        raise ConfigError("a scene without frames cannot be split")
    if val_fraction <= 0:
        return TimeSplit(train=((0, frame_count),), val=(), gap_frames=0)
    # keep every validation piece at least ~3 gaps long
    blocks = max(1, min(blocks, int(frame_count * val_fraction // max(3 * gap_frames, 8))))
    edges = np.linspace(0, frame_count, blocks + 1).round().astype(int)
    for gap in range(gap_frames, -1, -1):
        train: list[tuple[int, int]] = []
        val: list[tuple[int, int]] = []
        for a, b in itertools.pairwise(edges):
            cut = round(b - (b - a) * val_fraction)
            ta, tb = (a + gap if a > 0 else a), cut
            va, vb = cut + gap, b
            if tb > ta:
                train.append((int(ta), int(tb)))
            if vb > va:
                val.append((int(va), int(vb)))
        if train and val:
            return TimeSplit(train=tuple(train), val=tuple(val), gap_frames=gap)
    raise ConfigError(f"a scene of {frame_count} frames is too short to split with val_fraction={val_fraction}")


def magnitude_bins(labels: np.ndarray, visible: np.ndarray) -> np.ndarray:
    """Bin of each sample: 0 = nobody visible, ``1..5`` = ``max(|x|, |y|)`` in MAGNITUDE_EDGES."""
    labels = np.asarray(labels, float).reshape(-1, 2)
    mag = np.abs(labels).max(axis=1)
    b = np.digitize(mag, MAGNITUDE_EDGES[1:-1]) + 1
    return np.where(np.asarray(visible) > 0, b, 0)


def label_histogram(labels: np.ndarray, visible: np.ndarray) -> dict[str, object]:
    """Histogram of the labels of the samples with someone visible, plus the empty count."""
    labels = np.asarray(labels, float).reshape(-1, 2)
    vis = np.asarray(visible) > 0
    h2, _, _ = np.histogram2d(labels[vis, 1], labels[vis, 0], bins=[HIST_EDGES, HIST_EDGES])
    mb = np.bincount(magnitude_bins(labels, visible), minlength=len(MAGNITUDE_EDGES))
    return {
        "n": len(labels),
        "empty": int((~vis).sum()),
        "xy_rows_y_cols_x": h2.astype(int).tolist(),
        "x": np.histogram(labels[vis, 0], bins=HIST_EDGES)[0].astype(int).tolist(),
        "y": np.histogram(labels[vis, 1], bins=HIST_EDGES)[0].astype(int).tolist(),
        "magnitude": [int(v) for v in mb],  # [empty, 0-0.2, 0.2-0.4, ...]
    }


class BalancedSampler:
    """Selective sampling: inverse-frequency weights over ``|label|`` bins (empty views get their own bin).

    ``empty_share`` fixes the expected share of "nobody visible" samples in a batch (``None``: the
    empty bin counts like any other bin). Bins with no samples are ignored.
    """

    def __init__(self, labels: np.ndarray, visible: np.ndarray, *, empty_share: float | None = None) -> None:
        self.bins = magnitude_bins(labels, visible)
        n_bins = len(MAGNITUDE_EDGES)
        counts = np.bincount(self.bins, minlength=n_bins).astype(float)
        present = counts > 0
        if not present.any():
            raise DataError("balanced sampler: no samples")
        share = np.zeros(n_bins)
        if empty_share is None or not present[0]:
            share[present] = 1.0 / present.sum()
        else:
            nonempty = present.copy()
            nonempty[0] = False
            share[0] = empty_share if nonempty.any() else 1.0
            if nonempty.any():
                share[nonempty] = (1.0 - empty_share) / nonempty.sum()
        per_sample = np.divide(share, counts, out=np.zeros(n_bins), where=counts > 0)
        w = per_sample[self.bins]
        self._weights = w / w.sum()
        self.bin_counts = counts.astype(int)

    def weights(self) -> np.ndarray:
        """Per-sample probabilities (sum 1), e.g. for ``torch.utils.data.WeightedRandomSampler``."""
        return self._weights.copy()

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` sample indices drawn with replacement by the weights."""
        return rng.choice(len(self._weights), size=n, replace=True, p=self._weights)

    def batches(self, batch_size: int, num_batches: int, seed: int = 0) -> Iterator[np.ndarray]:
        """``num_batches`` index arrays of ``batch_size``, each drawn by the weights."""
        rng = np.random.default_rng(seed)
        for _ in range(num_batches):
            yield self.sample(batch_size, rng)


@dataclass(frozen=True, slots=True)
class DatasetSummary:
    """What :func:`generate_dataset` wrote."""

    out_dir: Path
    counts: dict[str, int]
    manifest: dict[str, object]


def _camera_dict(cfg: CameraConfig) -> dict[str, object]:
    return {
        "window_size": list(cfg.window_size),
        "output_size": list(cfg.output_size),
        "fov_h_deg": cfg.fov_h_deg,
        "fov_v_deg": cfg.fov.v_deg,
    }


def generate_dataset(
    scene: Scene,
    out_dir: Path,
    config: DatasetConfig,
    *,
    scene_info: dict[str, object] | None = None,
    progress: Callable[[int], None] | None = None,
) -> DatasetSummary:
    """Draw ``config.samples`` random views of ``scene`` and write images, labels.csv and manifest.json.

    ``progress`` is called with the number of samples finished since the last call.
    """
    out_dir = Path(out_dir)
    img_dir = out_dir / "images"
    img_dir.mkdir(parents=True, exist_ok=True)
    view = scene.camera_view(config.camera)  # a window over the frames, or the aerial world's projection
    lim = view.limits()
    gap = config.gap_frames if config.gap_frames is not None else max(1, math.ceil(2.0 * scene.fps))
    split = time_split(scene.frame_count, config.val_fraction, config.blocks, gap)
    rng = np.random.default_rng(config.seed)
    n_val = round(config.samples * config.val_fraction) if split.val else 0
    order = np.array(["val"] * n_val + ["train"] * (config.samples - n_val))
    rng.shuffle(order)
    frames_of = {s: split.frames(s) for s in SPLITS}

    # 1) draw every view (targets only: cheap), 2) render frame by frame.
    specs: list[tuple[str, int, float, float, float, float, int]] = []
    for sp in order:
        want_empty = None if config.empty_fraction is None else bool(rng.random() < config.empty_fraction)
        frames = frames_of[str(sp)]
        for _ in range(config.max_tries):
            f = int(frames[rng.integers(len(frames))])
            pitch = float(rng.uniform(lim.pitch_min_deg, lim.pitch_max_deg))
            yaw = float(rng.uniform(lim.yaw_min_deg, lim.yaw_max_deg))
            truth = view_truth(view.targets(f, pitch, yaw), view.window(f, pitch, yaw))
            if want_empty is None or (truth.count == 0) == want_empty:
                break
        specs.append((str(sp), f, pitch, yaw, truth.label.x, truth.label.y, truth.count))

    by_frame = sorted(range(len(specs)), key=lambda k: specs[k][1])
    params = [cv2.IMWRITE_JPEG_QUALITY, config.jpeg_quality]
    for k in by_frame:
        sp, f, pitch, yaw, *_ = specs[k]
        image = view.render(f, pitch, yaw)
        path = img_dir / f"{k:06d}.jpg"
        if not cv2.imwrite(str(path), image, params):
            raise DataError(f"{path}: cannot write image")
        if progress is not None:
            progress(1)

    rows = [
        DatasetRow(
            file=f"images/{k:06d}.jpg",
            split=sp,
            scene=scene.name,
            frame=f,
            pitch_deg=round(pitch, 4),
            yaw_deg=round(yaw, 4),
            label_x=round(lx, 6),
            label_y=round(ly, 6),
            visible=n,
        )
        for k, (sp, f, pitch, yaw, lx, ly, n) in enumerate(specs)
    ]
    write_labels(out_dir / "labels.csv", rows)
    counts = {s: sum(r.split == s for r in rows) for s in SPLITS}
    counts["empty"] = sum(r.visible == 0 for r in rows)
    hist = {}
    for s in SPLITS:
        sel = [r for r in rows if r.split == s]
        hist[s] = label_histogram(
            np.array([(r.label_x, r.label_y) for r in sel], float).reshape(-1, 2), np.array([r.visible for r in sel])
        )
    manifest: dict[str, object] = {
        "format": "uav-tracker-dataset/1",
        "scene": scene.name,
        "scene_spec": scene_info or {},
        "scene_frames": scene.frame_count,
        "scene_size": list(scene.frame_size),
        "scene_fps": scene.fps,
        "seed": config.seed,
        "camera": _camera_dict(config.camera),
        "angle_limits_deg": asdict(lim),
        "split": {
            "val_fraction": config.val_fraction,
            "blocks": max(len(split.val), 1),
            "gap_frames": split.gap_frames,
            "train_frames": [list(r) for r in split.train],
            "val_frames": [list(r) for r in split.val],
        },
        "empty_fraction": config.empty_fraction,
        "counts": counts,
        "label_histogram": {"x_edges": list(HIST_EDGES), "magnitude_edges": [0.0, 0.2, 0.4, 0.6, 0.8, 1.0], **hist},
        "columns": list(LABEL_COLUMNS),
        "created_by": f"uav-tracker {__version__}",
    }
    (out_dir / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n")
    logger.info("dataset %s: %s", out_dir, counts)
    return DatasetSummary(out_dir=out_dir, counts=counts, manifest=manifest)


def write_labels(path: Path, rows: Sequence[DatasetRow]) -> None:
    """Write labels.csv with the fixed header."""
    with Path(path).open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(LABEL_COLUMNS)
        for r in rows:
            w.writerow([r.file, r.split, r.scene, r.frame, r.pitch_deg, r.yaw_deg, r.label_x, r.label_y, r.visible])


def load_dataset(directory: Path, *, check_files: bool = True) -> list[DatasetRow]:
    """Read and validate ``DIR/labels.csv``; DataError names the file and line of the first problem."""
    directory = Path(directory)
    path = directory / "labels.csv"
    if not path.is_file():
        raise DataError(f"{path}: labels file not found (is {directory} a dataset folder?)")
    rows: list[DatasetRow] = []
    with path.open(newline="") as f:
        reader = csv.reader(f)
        header = next(reader, None)
        if header is None:
            raise DataError(f"{path}:1: empty file, expected the header {','.join(LABEL_COLUMNS)}")
        if tuple(h.strip() for h in header) != LABEL_COLUMNS:
            raise DataError(f"{path}:1: wrong columns {','.join(header)}; expected {','.join(LABEL_COLUMNS)}")
        for lineno, rec in enumerate(reader, start=2):
            if not rec or not "".join(rec).strip():
                continue
            if len(rec) != len(LABEL_COLUMNS):
                raise DataError(f"{path}:{lineno}: {len(rec)} fields, expected {len(LABEL_COLUMNS)}")
            try:
                row = DatasetRow(
                    file=rec[0],
                    split=rec[1],
                    scene=rec[2],
                    frame=int(rec[3]),
                    pitch_deg=float(rec[4]),
                    yaw_deg=float(rec[5]),
                    label_x=float(rec[6]),
                    label_y=float(rec[7]),
                    visible=int(rec[8]),
                )
            except ValueError as e:
                raise DataError(f"{path}:{lineno}: not a number in {rec}") from e
            if row.split not in SPLITS:
                raise DataError(f"{path}:{lineno}: split {row.split!r} is not one of {', '.join(SPLITS)}")
            if not (-1.0 <= row.label_x <= 1.0 and -1.0 <= row.label_y <= 1.0):
                raise DataError(f"{path}:{lineno}: label ({row.label_x}, {row.label_y}) outside [-1, 1]")
            if row.visible < 0 or row.frame < 0:
                raise DataError(f"{path}:{lineno}: negative frame or visible count")
            if row.visible == 0 and (row.label_x, row.label_y) != (0.0, 0.0):
                raise DataError(
                    f"{path}:{lineno}: nobody visible but label ({row.label_x}, {row.label_y}) is not (0, 0)"
                )
            if check_files and not (directory / row.file).is_file():
                raise DataError(f"{path}:{lineno}: image {directory / row.file} not found")
            rows.append(row)
    if not rows:
        raise DataError(f"{path}: no samples")
    return rows


def load_manifest(directory: Path) -> dict[str, object]:
    """Read ``DIR/manifest.json``."""
    path = Path(directory) / "manifest.json"
    if not path.is_file():
        raise DataError(f"{path}: manifest not found")
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise DataError(f"{path}:{e.lineno}: invalid JSON ({e.msg})") from e
