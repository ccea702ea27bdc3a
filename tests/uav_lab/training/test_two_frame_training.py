"""Training a two-frame C3Net: windows come with their previous frame, as a moving camera saw it."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from sitl.scene import Box, Target
from uav_lab.training.augment import PhotometricConfig
from uav_lab.training.data import MotionConfig, SamplerConfig, SceneFrames, WindowSampler, shifted
from uav_lab.training.specs import parse_data_spec
from uav_lab.training.train import C3NetTask, TrainConfig, network_input
from uav_tracker.model.checkpoint import save_checkpoint
from uav_tracker.model.config import C3NetConfig
from uav_tracker.model.network import C3Net

NO_PHOTO = PhotometricConfig(blur_p=0, sharpen_p=0, colour_p=0, illumination_p=0, noise_p=0, jpeg_p=0)
STEP_PX = 12
"""How far the toy person walks right between frames."""


def _walking_scene() -> SceneFrames:
    """Static grey markers strewn at random (the world) and one bright person walking right ``STEP_PX`` a frame."""
    world = np.full((576, 768, 3), 30, np.uint8)
    rng = np.random.default_rng(11)
    for x, y in zip(rng.integers(0, 760, 500), rng.integers(0, 568, 500), strict=True):
        world[y : y + 8, x : x + 8] = 140
    images, targets = [], []
    for i in range(8):
        img = world.copy()
        left, top = 300 + STEP_PX * i, 260
        img[top : top + 60, left : left + 24] = 250
        images.append(img)
        targets.append((Target(1, Box(left, top, 24, 60)),))
    return SceneFrames(name="walk", images=images, targets=targets)


def _sampler(**motion: float) -> WindowSampler:
    cfg = SamplerConfig(photometric=NO_PHOTO, hflip=0.0, paste_fraction=0.0, window_scale_range=(1.0, 1.0),
                        category_weights=(0, 0.5, 0.5), pairs=True, motion=MotionConfig(**motion))
    return WindowSampler([_walking_scene()], config=cfg)


def _person_x(img: np.ndarray) -> float:
    xs = np.nonzero(img[..., 0] > 200)[1]
    return float(xs.mean())


def test_the_previous_frame_shows_the_camera_move_and_the_person_walk():
    sampler = _sampler(still=0.0, jump=1.0, jump_px=30.0)
    checked = walked = moved = 0
    for i in range(60):
        s = sampler(np.random.default_rng([3, i]))
        assert s.previous is not None and s.previous.shape == s.image.shape
        person_now, person_before = s.image[..., 0] > 200, s.previous[..., 0] > 200
        if not person_now.any() or not person_before.any() or person_now[:, [0, -1]].any():
            continue
        if person_before[:, [0, -1]].any() or person_before[[0, -1]].any() or person_now[[0, -1]].any():
            continue
        markers = [((im[..., 0] > 100) & (im[..., 0] < 200)).astype(np.float32) for im in (s.image, s.previous)]
        (mx, my), _ = cv2.phaseCorrelate(markers[0], markers[1])  # the world's move from now to before
        moved += max(abs(mx), abs(my)) > 2.0
        # the person moved with the world (the camera) and walked STEP_PX right since: before = now + move - step
        # (the scene's first frame is its own previous one: no walk there)
        walk = _person_x(s.image) - (_person_x(s.previous) - mx)
        assert walk == pytest.approx(STEP_PX, abs=1.5) or walk == pytest.approx(0.0, abs=1.5)
        walked += walk > STEP_PX / 2
        checked += 1
    assert checked > 15 and walked > 0.7 * checked and moved > 0.7 * checked


def test_a_still_pair_is_the_same_frame_twice():
    s = _sampler(still=1.0)(np.random.default_rng(0))
    assert s.previous is not None and np.array_equal(s.previous, s.image)


def test_pairs_only_add_the_previous_frame():
    base = _sampler()
    off = WindowSampler(base.scenes, config=replace(base.config, pairs=False))
    for i in range(40):
        a, b = off(np.random.default_rng([5, i])), base(np.random.default_rng([5, i]))
        assert a.previous is None and b.previous is not None
        assert np.array_equal(a.image, b.image) and np.array_equal(a.label, b.label) and a.category == b.category


def test_shifted_moves_a_still_view_by_the_camera_move():
    img = np.zeros((240, 320, 3), np.uint8)
    img[100:110, 150:160] = 255
    before = shifted(img, (7.0, -4.0))  # the view's centre moved by (7, -4): the spot was at +7, -4 before
    ys, xs = np.nonzero(before[..., 0] > 128)
    assert (xs.min(), ys.min()) == (157, 96)
    assert shifted(img, None) is img


def test_a_one_frame_init_starts_the_two_frame_network_where_it_was(tmp_path: Path):
    one = C3NetConfig(channels=(4, 4, 6, 6, 8, 8), dense=(16, 8, 4), presence=True)
    torch.manual_seed(0)
    start = C3Net(one).eval()
    ck = save_checkpoint(tmp_path / "one.pt", start)
    cfg = TrainConfig(data=(parse_data_spec("synthetic:0:4"),), model=replace(one, frames=2), init=ck,
                      out=tmp_path / "run")
    task = C3NetTask(cfg)
    model = task.build_model()
    task.initialise(model)
    model.eval()
    rng = np.random.default_rng(1)
    now, before = (rng.integers(0, 256, (240, 320, 3), dtype=np.uint8) for _ in range(2))
    with torch.no_grad():
        two = model(torch.from_numpy(network_input(now, before)))
        ref = start(torch.from_numpy(network_input(now)))
    assert torch.allclose(two, ref, atol=1e-6)
    assert model.blocks[0][0].weight.shape[1] == 6


def test_vegetation_stands_still_in_the_world_across_the_pair():
    base = _sampler(still=0.0, jump=1.0, jump_px=30.0)
    sampler = WindowSampler(base.scenes, config=replace(base.config, vegetation_fraction=1.0))
    checked = 0
    for i in range(40):
        s = sampler(np.random.default_rng([9, i]))
        assert s.previous is not None

        def plants(im: np.ndarray) -> np.ndarray:  # not the grey world, not the white person: what was pasted
            b, g, r = (im[..., k].astype(int) for k in range(3))
            return ((np.abs(g - b) > 12) | (np.abs(g - r) > 12)).astype(np.float32)

        def world(im: np.ndarray) -> np.ndarray:
            grey = (np.abs(im[..., 1].astype(int) - im[..., 0]) < 3) & (np.abs(im[..., 2].astype(int) - im[..., 0]) < 3)
            return (grey & (im[..., 0] > 100) & (im[..., 0] < 200)).astype(np.float32)

        if plants(s.image).sum() < 200 or plants(s.previous).sum() < 200:
            continue
        (wx, wy), _ = cv2.phaseCorrelate(world(s.image), world(s.previous))
        (px, py), _ = cv2.phaseCorrelate(plants(s.image), plants(s.previous))
        assert (px, py) == pytest.approx((wx, wy), abs=2.0)
        checked += 1
    assert checked > 10
