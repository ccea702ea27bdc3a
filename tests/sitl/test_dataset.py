"""Dataset generation: files in the trainer's format, labels from THE label function, a time split
that does not leak, the label histogram, and the balanced sampler."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from sitl.dataset import (
    BalancedSampler,
    DatasetConfig,
    generate_dataset,
    load_dataset,
    load_manifest,
    magnitude_bins,
    time_split,
)
from sitl.scenes.synthetic import SyntheticConfig, SyntheticScene
from uav_tracker.errors import ConfigError, DataError
from uav_tracker.geometry.camera import VirtualCamera
from uav_tracker.geometry.truth import view_truth


@pytest.fixture(scope="module")
def scene() -> SyntheticScene:
    return SyntheticScene(SyntheticConfig(seed=2, frames=240))


@pytest.fixture(scope="module")
def dataset(scene: SyntheticScene, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("ds")
    generate_dataset(scene, out, DatasetConfig(samples=120, seed=3, empty_fraction=0.25))
    return out


def test_writes_images_labels_and_manifest(dataset: Path) -> None:
    header = (dataset / "labels.csv").read_text().splitlines()[0]
    assert header == "file,split,scene,frame,pitch_deg,yaw_deg,label_x,label_y,visible"
    rows = load_dataset(dataset)
    assert len(rows) == 120
    img = cv2.imread(str(dataset / rows[0].file))
    assert img is not None and img.shape == (240, 320, 3)
    assert sorted(p.name for p in (dataset / "images").iterdir())[:2] == ["000000.jpg", "000001.jpg"]
    m = load_manifest(dataset)
    assert m["scene"] == "synthetic-2" and m["seed"] == 3
    assert m["camera"]["window_size"] == [320, 240] and m["camera"]["fov_h_deg"] == 60.0
    assert m["counts"]["train"] + m["counts"]["val"] == 120
    assert m["counts"]["val"] == 24  # val_fraction 0.2
    assert m["created_by"].startswith("uav-tracker ")
    hist = m["label_histogram"]
    assert sum(hist["train"]["magnitude"]) == m["counts"]["train"]
    assert hist["train"]["empty"] + hist["val"]["empty"] == m["counts"]["empty"]
    assert sum(map(sum, hist["train"]["xy_rows_y_cols_x"])) == m["counts"]["train"] - hist["train"]["empty"]


def test_labels_are_the_label_function_of_the_view(dataset: Path, scene: SyntheticScene) -> None:
    cam = VirtualCamera(scene.frame_size)
    for r in load_dataset(dataset):
        truth = view_truth(scene.targets(r.frame), cam.window(r.pitch_deg, r.yaw_deg))
        assert truth.count == r.visible
        assert truth.label.x == pytest.approx(r.label_x, abs=1e-5)
        assert truth.label.y == pytest.approx(r.label_y, abs=1e-5)


def test_image_is_the_rendered_view(dataset: Path, scene: SyntheticScene) -> None:
    cam = VirtualCamera(scene.frame_size)
    r = load_dataset(dataset)[5]
    expected = cam.render(scene.frame(r.frame), r.pitch_deg, r.yaw_deg)
    got = cv2.imread(str(dataset / r.file))
    assert float(np.abs(got.astype(int) - expected.astype(int)).mean()) < 3.0  # JPEG q95


def test_train_and_val_frames_are_separated_by_the_gap(dataset: Path) -> None:
    rows = load_dataset(dataset)
    m = load_manifest(dataset)
    gap = m["split"]["gap_frames"]
    assert gap >= 1
    train = np.array([r.frame for r in rows if r.split == "train"])
    val = np.array([r.frame for r in rows if r.split == "val"])
    assert len(val) and len(train)
    assert np.abs(train[:, None] - val[None, :]).min() > gap


def test_empty_fraction_is_honoured(dataset: Path) -> None:
    rows = load_dataset(dataset)
    empty = sum(r.visible == 0 for r in rows) / len(rows)
    assert 0.12 < empty < 0.4  # asked 0.25 of 120
    assert all((r.label_x, r.label_y) == (0.0, 0.0) for r in rows if r.visible == 0)


def test_same_seed_same_dataset(scene: SyntheticScene, dataset: Path, tmp_path: Path) -> None:
    generate_dataset(scene, tmp_path, DatasetConfig(samples=120, seed=3, empty_fraction=0.25))
    assert (tmp_path / "labels.csv").read_text() == (dataset / "labels.csv").read_text()
    assert json.loads((tmp_path / "manifest.json").read_text()) == load_manifest(dataset)


def test_time_split_pieces() -> None:
    s = time_split(1000, 0.2, 4, 10)
    assert s.train == ((0, 200), (260, 450), (510, 700), (760, 950))
    assert s.val == ((210, 250), (460, 500), (710, 750), (960, 1000))
    train, val = set(s.frames("train")), set(s.frames("val"))
    assert not train & val
    assert all(min(abs(t - v) for v in val) > 10 for t in train)
    assert time_split(100, 0.0, 4, 10).val == ()
    short = time_split(12, 0.3, 4, 20)  # too short for the gap: it shrinks
    assert short.train and short.val and short.gap_frames < 20


def test_config_validation() -> None:
    for bad in ({"samples": 0}, {"samples": 5, "val_fraction": 1.0}, {"samples": 5, "empty_fraction": 2.0}):
        with pytest.raises(ConfigError):
            DatasetConfig(**bad)  # type: ignore[arg-type]


# --- load_dataset validation -------------------------------------------------------------


def _copy(dataset: Path, tmp_path: Path, text: str) -> Path:
    (tmp_path / "images").symlink_to(dataset / "images")
    (tmp_path / "labels.csv").write_text(text)
    return tmp_path


def test_wrong_columns_name_file_and_line(dataset: Path, tmp_path: Path) -> None:
    lines = (dataset / "labels.csv").read_text().splitlines()
    d = _copy(dataset, tmp_path, "\n".join(["file,split,frame,label_x,label_y", *lines[1:3]]) + "\n")
    with pytest.raises(DataError, match=r"labels.csv:1: wrong columns"):
        load_dataset(d)


@pytest.mark.parametrize(
    ("row", "needle"),
    [
        ("images/000000.jpg,train,s,1,0,0,abc,0,1", "labels.csv:3: not a number"),
        ("images/000000.jpg,test,s,1,0,0,0,0,1", "labels.csv:3: split 'test'"),
        ("images/000000.jpg,train,s,1,0,0,1.5,0,1", "labels.csv:3: label (1.5, 0.0) outside"),
        ("images/000000.jpg,train,s,1,0,0,0.5,0,0", "labels.csv:3: nobody visible but label"),
        ("images/999999.jpg,train,s,1,0,0,0,0,1", "labels.csv:3: image"),
        ("images/000000.jpg,train,s,1,0,0,0,0", "labels.csv:3: 8 fields"),
    ],
)
def test_bad_rows_name_file_and_line(dataset: Path, tmp_path: Path, row: str, needle: str) -> None:
    lines = (dataset / "labels.csv").read_text().splitlines()
    d = _copy(dataset, tmp_path, "\n".join([lines[0], lines[1], row]) + "\n")
    with pytest.raises(DataError) as e:
        load_dataset(d)
    assert needle in str(e.value)


def test_missing_dataset(tmp_path: Path) -> None:
    with pytest.raises(DataError, match="labels file not found"):
        load_dataset(tmp_path)
    with pytest.raises(DataError, match="manifest not found"):
        load_manifest(tmp_path)


# --- balanced sampler --------------------------------------------------------------------


def test_magnitude_bins() -> None:
    labels = np.array([[0.0, 0.0], [0.1, -0.05], [0.3, 0.0], [0.0, -0.5], [0.7, 0.2], [-1.0, 0.9], [0.0, 0.0]])
    visible = np.array([0, 1, 1, 1, 1, 1, 2])
    assert magnitude_bins(labels, visible).tolist() == [0, 1, 2, 3, 4, 5, 1]


def test_balanced_sampler_mixes_large_and_small_displacements() -> None:
    rng = np.random.default_rng(0)
    small = rng.uniform(-0.15, 0.15, (900, 2))  # skewed: mostly near the centre
    large = rng.uniform(0.85, 1.0, (30, 2)) * rng.choice([-1, 1], (30, 2))
    labels = np.vstack([small, large, np.zeros((70, 2))])
    visible = np.array([1] * 930 + [0] * 70)
    sampler = BalancedSampler(labels, visible)
    w = sampler.weights()
    assert w.shape == (1000,) and w.sum() == pytest.approx(1.0)
    idx = sampler.sample(30000, np.random.default_rng(1))
    share = np.bincount(magnitude_bins(labels[idx], visible[idx]), minlength=6) / len(idx)
    present = sampler.bin_counts > 0
    assert np.allclose(share[present], 1.0 / present.sum(), atol=0.02)
    batches = list(sampler.batches(64, 5, seed=2))
    assert len(batches) == 5 and all(len(b) == 64 for b in batches)
    assert all(((np.abs(labels[b]).max(axis=1) > 0.8) & (visible[b] > 0)).any() for b in batches)


def test_balanced_sampler_fixed_empty_share() -> None:
    labels = np.vstack([np.full((100, 2), 0.1), np.zeros((100, 2))])
    visible = np.array([1] * 100 + [0] * 100)
    s = BalancedSampler(labels, visible, empty_share=0.1)
    idx = s.sample(20000, np.random.default_rng(0))
    assert (visible[idx] == 0).mean() == pytest.approx(0.1, abs=0.01)


def test_an_aerial_dataset_points_the_gimbal_and_labels_the_projection(tmp_path: Path) -> None:
    """The aerial world has no fixed frame to crop: each row is the projection at its own gimbal angles."""
    from sitl.scenes import SceneSpec, open_scene

    scene = open_scene(SceneSpec(source="aerial-orbit:1:60:15"))
    generate_dataset(scene, tmp_path, DatasetConfig(samples=24, seed=1, empty_fraction=0.25))
    rows = load_dataset(tmp_path)
    assert len({(r.pitch_deg, r.yaw_deg) for r in rows}) == len(rows)  # not the home view over and over
    assert sum(r.visible > 0 for r in rows) >= 12 and any(abs(r.label_x) > 0.2 for r in rows)
    view = scene.camera_view(scene.config.camera)
    for r in rows[:6]:
        truth = view_truth(view.targets(r.frame, r.pitch_deg, r.yaw_deg), view.window(r.frame, r.pitch_deg, r.yaw_deg))
        assert (truth.count, truth.label.x) == (r.visible, pytest.approx(r.label_x, abs=1e-5))
        got = cv2.imread(str(tmp_path / r.file)).astype(int)
        assert float(np.abs(got - view.render(r.frame, r.pitch_deg, r.yaw_deg).astype(int)).mean()) < 3.0
