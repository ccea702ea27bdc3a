"""Vegetation distractors: drawn beside the labelled people, never over them, labels unchanged."""

from __future__ import annotations

import numpy as np
import pytest

from sitl.scene import Box, Target
from uav_lab.training.augment import PhotometricConfig
from uav_lab.training.data import SamplerConfig, SceneFrames, WindowSampler
from uav_lab.training.vegetation import KINDS, paste_vegetation, paste_vegetation_pair
from uav_tracker.errors import ConfigError

NO_PHOTO = PhotometricConfig(blur_p=0, sharpen_p=0, colour_p=0, illumination_p=0, noise_p=0, jpeg_p=0)


def test_vegetation_is_drawn_around_the_people_and_never_over_them():
    ground = np.full((240, 320, 3), 128, np.uint8)
    boxes = np.array([[40, 30, 30, 80], [200, 120, 25, 70]], np.float32)
    kinds = set()
    changed_any = 0
    for seed in range(60):
        out, patches = paste_vegetation(ground, boxes, np.random.default_rng(seed), count=3)
        assert out.shape == ground.shape and out.dtype == np.uint8
        assert np.array_equal(ground, np.full((240, 320, 3), 128, np.uint8)), "the input image must not change"
        for x, y, w, h in boxes.astype(int):  # every labelled person's pixels, with a margin, stay as they were
            around = (slice(y - 4, y + h + 4), slice(x - 4, x + w + 4))
            assert np.array_equal(out[around], ground[around])
        changed = np.any(out != ground, axis=2)
        for p in patches:
            x, y, w, h = p.box
            assert changed[y : y + h, x : x + w].any()
        if patches:
            changed_any += 1
            # what is drawn is not grey: green foliage, coloured flowers, brown soil, or darker shadow
            px = out[changed].astype(int)
            assert np.mean(np.abs(px - 128)) > 10
        kinds |= {p.kind for p in patches}
    assert changed_any > 50
    assert kinds == set(KINDS)


def test_a_window_full_of_people_gets_no_vegetation():
    ground = np.full((240, 320, 3), 90, np.uint8)
    out, patches = paste_vegetation(ground, np.array([[0, 0, 320, 240]], np.float32), np.random.default_rng(0))
    assert patches == [] and np.array_equal(out, ground)


def _scene() -> SceneFrames:
    images, targets = [], []
    rng = np.random.default_rng(4)
    for _ in range(6):
        img = np.full((576, 768, 3), 30, np.uint8)
        left, top = int(rng.integers(100, 600)), int(rng.integers(100, 400))
        img[top : top + 60, left : left + 24] = 250
        images.append(img)
        targets.append((Target(1, Box(left, top, 24, 60)),))
    return SceneFrames(name="toy", images=images, targets=targets)


def test_the_sampler_adds_vegetation_only_when_asked_and_keeps_labels_exact():
    def draw(fraction: float) -> list:
        cfg = SamplerConfig(photometric=NO_PHOTO, hflip=0.0, paste_fraction=0.0, vegetation_fraction=fraction)
        sampler = WindowSampler([_scene()], config=cfg)
        return [sampler(np.random.default_rng([7, i])) for i in range(80)]

    plain, green = draw(0.0), draw(1.0)
    touched = 0
    for a, b in zip(plain, green, strict=True):
        # the same window (the draw of the window comes before the vegetation) and the same label
        assert a.category == b.category and np.array_equal(a.label, b.label)
        assert np.array_equal(a.boxes, b.boxes)
        touched += int(not np.array_equal(a.image, b.image))
        for x, y, w, h in np.floor(b.boxes).astype(int):  # the person is still there, uncovered
            assert np.array_equal(a.image[y : y + h, x : x + w], b.image[y : y + h, x : x + w])
    assert touched > 60


def test_vegetation_fraction_is_checked():
    with pytest.raises(ConfigError, match="vegetation_fraction"):
        SamplerConfig(vegetation_fraction=1.5)


def test_a_pair_keeps_plants_that_the_camera_move_takes_out_of_the_previous_view():
    ground = np.full((240, 320, 3), 128, np.uint8)
    for seed in range(30):
        for motion in ((400.0, 0.0), (0.0, -300.0), (-350.0, 260.0), None):
            now, before = paste_vegetation_pair(ground, ground, motion, np.zeros((0, 4)), np.random.default_rng(seed))
            assert now.shape == before.shape == ground.shape
            if motion is None:
                assert np.array_equal(now, before)
            else:  # every plant is more than a view away in the previous frame: the previous frame is bare ground
                assert np.array_equal(before, ground) and not np.array_equal(now, ground)
