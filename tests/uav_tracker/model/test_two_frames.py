"""Two-frame C3Net: the network sees the current frame and the one before it, in the loop and in training."""

from __future__ import annotations

import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

from uav_tracker.errors import ConfigError
from uav_tracker.model.checkpoint import load_checkpoint, save_checkpoint
from uav_tracker.model.config import C3NetConfig
from uav_tracker.model.export import export_onnx, parity_check
from uav_tracker.model.network import C3Net, count_macs
from uav_tracker.model.predictor import OnnxPredictor, TorchPredictor
from uav_tracker.model.preprocess import preprocess

TINY2 = C3NetConfig(channels=(4, 4, 6, 6, 8, 8), dense=(16, 8, 4), presence=True, frames=2)


@pytest.fixture()
def two_frame_onnx(tmp_path: Path) -> Path:
    torch.manual_seed(1)
    model = C3Net(TINY2)
    with torch.no_grad():  # make the previous frame's weights count
        model.blocks[0][0].weight[:, 3:].normal_(0, 0.5)
    save_checkpoint(tmp_path / "two.pt", model)
    return export_onnx(model, tmp_path / "two.onnx")


def _frames(n: int) -> list[np.ndarray]:
    rng = np.random.default_rng(2)
    return [rng.integers(0, 256, (240, 320, 3), dtype=np.uint8) for _ in range(n)]


class _Probe(torch.nn.Module):
    """A stand-in network that shows what it was fed: x = the previous frame's mean, y = the current one's."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.stack([x[:, 3:].mean(dim=(1, 2, 3)), x[:, :3].mean(dim=(1, 2, 3))], dim=1)


@pytest.fixture()
def probe_onnx(tmp_path: Path) -> Path:
    path = tmp_path / "probe.onnx"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        torch.onnx.export(_Probe(), (torch.zeros(1, 6, 240, 320),), str(path), input_names=["image"],
                          output_names=["displacement"],
                          dynamic_axes={"image": {0: "batch"}, "displacement": {0: "batch"}}, dynamo=False)
    return path


def _grey(v: int) -> np.ndarray:
    return np.full((240, 320, 3), v, np.uint8)


def test_frames_is_checked_and_sets_the_input_channels():
    with pytest.raises(ConfigError, match="frames must be 1 or 2"):
        C3NetConfig(frames=3)
    assert C3NetConfig().in_channels == 3 and TINY2.in_channels == 6
    assert C3Net(TINY2).blocks[0][0].weight.shape[1] == 6
    assert count_macs(C3Net(TINY2)) > count_macs(C3Net(replace(TINY2, frames=1)))
    # a checkpoint written before the field existed reads as one frame
    legacy = {k: v for k, v in TINY2.to_dict().items() if k != "frames"}
    assert C3NetConfig.from_dict(legacy).frames == 1


def test_the_predictor_feeds_each_frame_with_the_one_before(probe_onnx: Path):
    pred = OnnxPredictor(probe_onnx)
    assert pred.frames == 2

    def fed(d: object) -> tuple[int, int]:  # (previous, current) grey levels the network saw
        return round(d.x * 255), round(d.y * 255)  # type: ignore[attr-defined]

    assert fed(pred.predict(_grey(10))) == (10, 10)  # the first frame is its own previous one
    assert fed(pred.predict(_grey(20))) == (10, 20)
    assert fed(pred.predict_timed(_grey(30))[0]) == (20, 30)
    assert fed(pred.predict(np.full((720, 1280, 3), 40, np.uint8))) == (30, 40)  # any frame size, resized alike
    pred.reset()
    assert fed(pred.predict(_grey(50))) == (50, 50)
    # stills in a batch are each their own previous frame
    batch = pred.predict_batch([_grey(60), _grey(70)])
    assert np.round(batch * 255).tolist() == [[60, 60], [70, 70]]


def test_torch_and_onnx_agree_on_a_two_frame_model(two_frame_onnx: Path):
    ck = load_checkpoint(two_frame_onnx.with_suffix(".pt"))
    assert ck.model.config.frames == 2
    report = parity_check(ck.model, two_frame_onnx, real_frames=_frames(2))
    assert report.ok, report.as_dict()
    torch_pred = TorchPredictor(two_frame_onnx.with_suffix(".pt"))
    onnx_pred = OnnxPredictor(two_frame_onnx)
    for f in _frames(3):
        t, o = torch_pred.predict(f), onnx_pred.predict(f)
        assert (t.x, t.y) == pytest.approx((o.x, o.y), abs=1e-4)


def test_a_one_frame_model_stays_one_frame(tmp_path: Path):
    model = C3Net(replace(TINY2, frames=1))
    pred = OnnxPredictor(export_onnx(model, tmp_path / "one.onnx"))
    assert pred.frames == 1
    a, b = _frames(2)
    pred.predict(a)
    got = pred.predict(b)
    ref = pred.forward(preprocess(b))[0]
    assert (got.x, got.y) == pytest.approx(tuple(ref[:2]), abs=1e-6)
