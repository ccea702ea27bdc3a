"""ONNX export of a C3Net checkpoint and the torch-vs-onnxruntime parity check."""

from __future__ import annotations

import io
import logging
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from uav_tracker.errors import ModelError
from uav_tracker.model.checkpoint import load_checkpoint
from uav_tracker.model.network import C3Net
from uav_tracker.model.preprocess import as_stills, preprocess

log = logging.getLogger(__name__)

OPSET = 17
INPUT_NAME = "image"
OUTPUT_NAME = "displacement"
PRESENCE_NAME = "presence"
"""Second output of a model with a presence head: ``Nx1`` P(at least one target visible)."""


class _SplitPresence(torch.nn.Module):
    """A presence C3Net's ``Nx3`` output as two named ONNX outputs (``displacement`` ``Nx2``, ``presence`` ``Nx1``)."""

    def __init__(self, model: C3Net) -> None:
        super().__init__()
        self.model = model

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        out = self.model(x)
        return out[:, :2], out[:, 2:]


@dataclass(frozen=True, slots=True)
class ParityReport:
    """Max abs difference torch vs onnxruntime on random and real frames."""

    random_frames: int
    random_max_abs_diff: float
    real_frames: int
    real_max_abs_diff: float | None
    tolerance: float

    @property
    def ok(self) -> bool:
        worst = max(self.random_max_abs_diff, self.real_max_abs_diff or 0.0)
        return worst <= self.tolerance

    def as_dict(self) -> dict[str, float | int | bool | None]:
        return {
            "random_frames": self.random_frames, "random_max_abs_diff": self.random_max_abs_diff,
            "real_frames": self.real_frames, "real_max_abs_diff": self.real_max_abs_diff,
            "tolerance": self.tolerance, "ok": self.ok,
        }


def export_onnx(model: C3Net, out: str | Path, *, metadata: dict[str, str] | None = None) -> Path:
    """Write ``model`` as fp32 ONNX (opset 17, dynamic batch), graph-optimised (portable basic level)."""
    import onnx
    import onnxruntime as ort

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    model = model.eval().float().cpu()
    w, h = model.config.input_size
    c = model.config.in_channels
    buf = io.BytesIO()
    names = [OUTPUT_NAME, PRESENCE_NAME] if model.config.presence else [OUTPUT_NAME]
    graph: torch.nn.Module = _SplitPresence(model) if model.config.presence else model
    # The TorchScript exporter: the torch.export-based one needs onnxscript, not a dependency here.
    with torch.no_grad(), warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        torch.onnx.export(
            graph, (torch.zeros(1, c, h, w),), buf, input_names=[INPUT_NAME], output_names=names,
            opset_version=OPSET, dynamic_axes={INPUT_NAME: {0: "batch"}} | {n: {0: "batch"} for n in names},
            do_constant_folding=True, dynamo=False,
        )
    # Graph optimisation at the portable level (constant folding, redundant node elimination);
    # hardware-specific fusions are applied again by onnxruntime at load time (ORT_ENABLE_ALL).
    so = ort.SessionOptions()
    so.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_BASIC
    tmp = out.with_suffix(".opt.onnx")
    so.optimized_model_filepath = str(tmp)
    so.log_severity_level = 3
    ort.InferenceSession(buf.getvalue(), so, providers=["CPUExecutionProvider"])
    proto = onnx.load(str(tmp))
    tmp.unlink()
    proto.producer_name = "uav-tracker"
    what = ("RGB float32 1x3x240x320 in [0,1] (uav_tracker.model.preprocess)" if c == 3 else
            f"RGB float32 1x{c}x{h}x{w} in [0,1]: the current frame's 3 channels, then the previous frame's "
            "(uav_tracker.model.preprocess)")
    for k, v in {"input": what,
                 "output": "normalised displacement (x right, y down) in [-1,1]"
                 + ("; presence: P(at least one target visible)" if model.config.presence else ""),
                 "config": str(model.config.to_dict()), **(metadata or {})}.items():
        entry = proto.metadata_props.add()
        entry.key, entry.value = k, str(v)
    onnx.checker.check_model(proto)
    onnx.save(proto, str(out))
    log.info("wrote %s (%d bytes)", out, out.stat().st_size)
    return out


def parity_check(
    model: C3Net, onnx_path: str | Path, *, real_frames: Sequence[np.ndarray] = (), random_frames: int = 8,
    seed: int = 0, tolerance: float = 1e-4,
) -> ParityReport:
    """Compare torch (fp32) and onnxruntime outputs on random inputs and on real BGR frames."""
    from uav_tracker.model.predictor import OnnxPredictor

    model = model.eval().float().cpu()
    pred = OnnxPredictor(onnx_path, threads=1)
    w, h = model.config.input_size
    rng = np.random.default_rng(seed)
    x = rng.random((random_frames, model.config.in_channels, h, w), dtype=np.float32)
    with torch.no_grad():
        t = model(torch.from_numpy(x)).numpy()
    o = pred.forward(x)
    rnd = float(np.abs(t - o).max())
    real = None
    if len(real_frames):
        xr = as_stills(np.concatenate([preprocess(f, size=(w, h)) for f in real_frames]), model.config.frames)
        with torch.no_grad():
            tr = model(torch.from_numpy(xr)).numpy()
        real = float(np.abs(tr - pred.forward(xr)).max())
    return ParityReport(random_frames, rnd, len(real_frames), real, tolerance)


def export_checkpoint(
    checkpoint: str | Path, out: str | Path, *, real_frames: Sequence[np.ndarray] = (), tolerance: float = 1e-4,
) -> ParityReport:
    """Export a checkpoint to ONNX and check parity; ModelError when parity fails."""
    ck = load_checkpoint(checkpoint)
    meta = {"checkpoint": Path(checkpoint).name, "epoch": str(ck.metadata.get("epoch", ""))}
    path = export_onnx(ck.model, out, metadata=meta)
    report = parity_check(ck.model, path, real_frames=real_frames, tolerance=tolerance)
    if not report.ok:
        raise ModelError(f"{path}: torch/onnxruntime parity failed: {report.as_dict()}")
    return report
