"""Training windows from the procedural aerial world: the sampler points the gimbal, labels are the projection's."""

from __future__ import annotations

import pickle

import cv2
import numpy as np
import pytest

from sitl.scene import Box, Target
from uav_lab.training.aerial import AerialSource
from uav_lab.training.data import SamplerConfig, SceneFrames, WindowSampler, parse_data_spec
from uav_lab.training.still_error import EvalConfig, evaluate
from uav_tracker.errors import ConfigError

SOURCE = "aerial-orbit:1:40:15"


@pytest.fixture(scope="module")
def source() -> AerialSource:
    return AerialSource(SOURCE)


def test_aerial_specs_parse_and_bad_ones_fail_clearly():
    spec = parse_data_spec("aerial-hover:3:100:40")
    assert (spec.kind, spec.name) == ("aerial", "aerial-hover:3:100:40")
    with pytest.raises(ConfigError, match="SEED must be a number"):
        parse_data_spec("aerial-orbit:x")
    with pytest.raises(ConfigError, match="aerial path"):
        parse_data_spec("aerial-loop:1")


def test_pointing_at_a_person_puts_them_near_the_centre_on_the_first_try(source: AerialSource):
    """The angles computed from the vehicle's pose and a person's position aim the camera's axis at them."""
    rng = np.random.default_rng(7)
    got = [source.window("small", rng, small_max=0.35, tries=1)[2] for _ in range(40)]
    assert got.count("small") >= 26, got  # >= 65 % with one proposal (random angles: about 25 %)


@pytest.mark.parametrize("cat", ["small", "large", "empty"])
def test_the_sampler_reaches_every_asked_category(source: AerialSource, cat: str):
    rng = np.random.default_rng(8)
    got = [source.window(cat, rng, small_max=0.35)[2] for _ in range(30)]
    assert got.count(cat) >= 25, got


def test_aerial_windows_are_labelled_with_the_centroid_of_the_people_in_them(source: AerialSource):
    sampler = WindowSampler([], aerial=[source], config=SamplerConfig(augment=False))
    seen = {"empty": 0, "small": 0, "large": 0}
    for i in range(45):
        s = sampler(np.random.default_rng([3, i]))
        assert s.image.shape == (240, 320, 3) and s.source == SOURCE
        seen[s.category] += 1
        if s.category == "empty":
            assert not s.boxes.size and np.all(s.label == 0)
            continue
        assert len(s.boxes) >= 1
        inside = [b for b in s.boxes if b[0] > 0 and b[1] > 0 and b[0] + b[2] < 320 and b[1] + b[3] < 240]
        if len(inside) == len(s.boxes):  # unclipped: the label is their mean centre exactly
            cx = np.mean([b[0] + b[2] / 2 for b in s.boxes])
            cy = np.mean([b[1] + b[3] / 2 for b in s.boxes])
            assert s.label == pytest.approx([(cx - 160) / 160, (cy - 120) / 120], abs=1e-4)
        big = float(np.abs(s.label).max())
        assert (big >= 0.35) == (s.category == "large")
        # a person is drawn in each box: the box differs from the view without anyone there (the plain ground)
        for b in s.boxes[:1]:
            x0, y0 = int(b[0]), int(b[1])
            patch = s.image[y0 : y0 + max(2, int(b[3])), x0 : x0 + max(2, int(b[2]))].astype(float)
            assert patch.std() > 3.0
    assert min(seen.values()) >= 8, seen


def test_aerial_sources_share_batches_with_the_other_sources(source: AerialSource):
    img = np.full((576, 768, 3), 30, np.uint8)
    img[200:280, 300:330] = 250
    pole = SceneFrames(name="pole", images=[img], targets=[(Target(1, Box(300, 200, 30, 80)),)])
    sampler = WindowSampler([pole], aerial=[source], config=SamplerConfig(aerial_share=0.25))
    names = [sampler(np.random.default_rng([5, i])).source for i in range(200)]
    share = sum(n == SOURCE for n in names) / len(names)
    assert 0.15 <= share <= 0.35


def test_a_source_goes_to_a_loader_worker_without_its_world(source: AerialSource):
    source.window("small", np.random.default_rng(0), 0.35)  # the world is built here
    copy = pickle.loads(pickle.dumps(source))
    assert copy._scene is None  # rebuilt in the worker, not shipped
    img, truth, got = copy.window("large", np.random.default_rng(1), 0.35)
    assert img.shape == (240, 320, 3) and truth.count >= 1 and got == "large"


def test_evaluate_scores_an_aerial_world():
    from uav_tracker.model.predictor import load_predictor

    res = evaluate(load_predictor(), parse_data_spec("aerial-hover:900:20:30"), EvalConfig(stride=4))
    assert res.n > 10 and res.empty_n > 0
    assert 0.0 < res.mean_x < 0.6 and 0.0 < res.mean_y < 0.6  # the shipped model steers towards the people
    assert res.direction_accuracy > 0.6


def test_the_previous_aerial_frame_is_seen_before_the_camera_moved():
    src = AerialSource("aerial-hover:3:20:40")
    rng = np.random.default_rng(4)
    img, _truth, _cat = src.window("empty", rng, 0.35)
    still = src.previous(None)
    assert np.array_equal(still, img)
    before = src.previous((14.0, -9.0))  # the view's centre moved 14 px right, 9 px up since the frame before
    grey = [cv2.cvtColor(x, cv2.COLOR_BGR2GRAY).astype(np.float32) for x in (img, before)]
    (dx, dy), response = cv2.phaseCorrelate(*grey)  # the ground, a point at u now, was at u + move before
    assert response > 0.1
    assert (dx, dy) == pytest.approx((14.0, -9.0), abs=2.5)
