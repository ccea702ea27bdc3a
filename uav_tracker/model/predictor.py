"""Predictors: one interface, an onnxruntime backend (default, no torch) and a torch backend.

Both share the preprocessing of :mod:`uav_tracker.model.preprocess` (one frame at a time through a
:class:`~uav_tracker.model.preprocess.Preprocessor`'s buffers, batches through ``preprocess``). A NaN/inf output raises
:class:`ModelError`; a missing or unreadable model file raises :class:`ModelError` naming the path.
"""

from __future__ import annotations

import hashlib
import logging
import time
from abc import ABC, abstractmethod
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from uav_tracker.errors import ConfigError, FrameError, ModelError
from uav_tracker.model.preprocess import INPUT_SIZE, Preprocessor, as_stills, preprocess
from uav_tracker.resources import models_dir, packaged_models_dir
from uav_tracker.types import Displacement

log = logging.getLogger(__name__)

MODELS_DIR = models_dir()
"""The shipped models: the installed package's data, or the checkout's ``models/`` (:mod:`uav_tracker.resources`)."""
DEFAULT_MODEL_PATH = MODELS_DIR / "c3net.onnx"
"""The shipped network (ONNX)."""
DEFAULT_TORCH_MODEL_PATH = MODELS_DIR / "c3net.pt"
"""The shipped network's torch weights + config (a source checkout only: the wheel carries the ONNX model)."""


def file_hash(path: Path) -> str:
    """First 16 hex digits of the file's SHA-256."""
    return hashlib.sha256(path.read_bytes()).hexdigest()[:16]


class Predictor(ABC):
    """A C3Net backend: BGR uint8 frame -> normalised displacement in [-1, 1].

    A backend implements :meth:`_run` (the network on a preprocessed batch); everything public --
    :meth:`predict`, :meth:`predict_timed`, :meth:`predict_batch`, :meth:`forward` -- is built on it
    here, once, with the same preprocessing and the same output checks.
    """

    name: str = "predictor"
    model_hash: str = ""
    path: Path | None = None
    _preprocessor: Preprocessor | None = None
    _pair: np.ndarray | None = None
    """Two-frame models: the ``1x6xHxW`` input, the previous frame's channels kept from the last call
    (None: no previous frame yet)."""

    def _prepared(self, image_bgr: np.ndarray) -> np.ndarray:
        """The network input for one frame, in this predictor's reused buffers (the same tensor as ``preprocess``).

        A two-frame model gets this frame and the one before it (the last frame this predictor was given;
        the first frame, and the first after :meth:`reset`, is its own previous frame).
        """
        pre = self._preprocessor
        if pre is None or pre.size != self.input_size:
            pre = self._preprocessor = Preprocessor(self.input_size)
            self._pair = None
        x = pre(image_bgr)
        if self.frames == 1:
            return x
        pair = self._pair
        if pair is None:
            pair = self._pair = np.empty((1, 6, *x.shape[2:]), np.float32)
            pair[:, 3:] = x
        else:
            pair[:, 3:] = pair[:, :3]
        pair[:, :3] = x
        return pair

    def reset(self) -> None:
        """Forget the previous frame (a two-frame model's next frame is its own previous one)."""
        self._pair = None

    @property
    def frames(self) -> int:
        """Frames the network takes: 1, or 2 (the current frame and the previous one)."""
        return 1

    @abstractmethod
    def _run(self, batch: np.ndarray) -> np.ndarray:
        """Network output ``Nx2`` for a preprocessed ``Nx3xHxW`` batch."""

    def predict(self, image_bgr: np.ndarray) -> Displacement:
        """The displacement for one BGR uint8 frame of any size."""
        return _displacement(self._checked(self._run(self._prepared(image_bgr))))

    def predict_timed(self, image_bgr: np.ndarray) -> tuple[Displacement, dict[str, float]]:
        """:meth:`predict`, with the time of each stage in ms.

        ``resize``: preprocessing to the network input (resize, BGR -> RGB, scaling); ``infer``: the
        network and the output check. These are the stages ``bench controller`` prints.
        """
        t0 = time.perf_counter_ns()
        batch = self._prepared(image_bgr)
        t1 = time.perf_counter_ns()
        out = self._checked(self._run(batch))
        t2 = time.perf_counter_ns()
        return _displacement(out), {"resize": (t1 - t0) / 1e6, "infer": (t2 - t1) / 1e6}

    def predict_batch(self, images: Sequence[np.ndarray] | np.ndarray) -> np.ndarray:
        """Displacements ``Nx2`` (float32) for a sequence (or ``NxHxWx3`` array) of BGR uint8 frames.

        A model with a presence output gives ``Nx3`` (the third column: P(a target is visible)).
        """
        if len(images) == 0:
            raise FrameError("predict_batch needs at least one image")
        batch = np.concatenate([preprocess(im, size=self.input_size) for im in images])
        return self._checked(self._run(as_stills(batch, self.frames)))  # unrelated stills: each its own previous

    def forward(self, batch: np.ndarray) -> np.ndarray:
        """Network output ``Nx2`` (float32, checked) for a preprocessed ``Nx3xHxW`` (``Nx6xHxW``) float32 batch."""
        return self._checked(self._run(batch))

    @property
    def input_size(self) -> tuple[int, int]:
        return INPUT_SIZE

    @property
    def has_presence(self) -> bool:
        """True when the model also outputs the probability that a target is visible."""
        return False

    def _checked(self, out: np.ndarray) -> np.ndarray:
        """``out`` as float32, or ModelError naming the model when it is not finite ``Nx2`` (``Nx3`` with presence)."""
        out = np.asarray(out, dtype=np.float32)
        cols = 3 if self.has_presence else 2
        if out.ndim != 2 or out.shape[1] != cols:
            raise ModelError(f"{self.path}: model output has shape {out.shape}, expected Nx{cols}")
        if not np.isfinite(out).all():
            raise ModelError(f"{self.path}: model produced a non-finite output {out.tolist()[:4]}")
        return out


def _displacement(out: np.ndarray) -> Displacement:
    """Row 0 of a checked output: ``(x, y)`` or ``(x, y, presence)``."""
    row = out[0]
    return Displacement(float(row[0]), float(row[1]), float(row[2]) if len(row) > 2 else None)


def open_onnx_session(path: Path, threads: int, what: str = "ONNX model") -> Any:
    """An onnxruntime CPU session of ``path`` (``threads`` intra-op threads, full graph optimisation).

    ModelError naming ``path`` (and ``what`` it should be) when it cannot be loaded; imports no torch.
    """
    try:
        import onnxruntime as ort
    except ImportError as e:  # pragma: no cover - onnxruntime is a core dependency
        from uav_tracker.errors import MissingDependencyError

        raise MissingDependencyError("onnxruntime is not installed: pip install onnxruntime") from e
    if threads < 1:
        raise ConfigError(f"threads must be >= 1, got {threads}")
    so = ort.SessionOptions()
    so.intra_op_num_threads = threads
    so.inter_op_num_threads = 1
    so.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    so.log_severity_level = 3
    try:
        return ort.InferenceSession(str(path), so, providers=["CPUExecutionProvider"])
    except Exception as e:
        raise ModelError(f"{path}: cannot load {what} ({type(e).__name__}: {e})") from e


class OnnxPredictor(Predictor):
    """onnxruntime backend (CPU). Imports onnxruntime only, never torch."""

    def __init__(self, path: str | Path, threads: int = 1) -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise ModelError(f"{self.path}: model file not found")
        self._session = open_onnx_session(self.path, threads)
        inputs = self._session.get_inputs()
        if len(inputs) != 1:
            raise ModelError(f"{self.path}: expected one input, the model has {len(inputs)}")
        self._input = inputs[0].name
        outputs = [o.name for o in self._session.get_outputs()]
        if outputs not in (["displacement"], ["displacement", "presence"]):
            raise ModelError(f"{self.path}: not a C3Net model (outputs {outputs}, expected displacement [+ presence])")
        self._presence = len(outputs) == 2
        shape = inputs[0].shape
        h, w = shape[2], shape[3]
        self._size = (w, h) if isinstance(w, int) and isinstance(h, int) else INPUT_SIZE
        c = shape[1]
        if isinstance(c, int) and c not in (3, 6):
            raise ModelError(f"{self.path}: not a C3Net model (input has {c} channels, expected 3 or 6)")
        self._frames = 2 if c == 6 else 1
        self.threads = threads
        self.name = f"onnxruntime-{threads}t"
        self.model_hash = file_hash(self.path)

    @property
    def input_size(self) -> tuple[int, int]:
        return self._size

    @property
    def has_presence(self) -> bool:
        return self._presence

    @property
    def frames(self) -> int:
        return self._frames

    def _run(self, batch: np.ndarray) -> np.ndarray:
        outs = self._session.run(None, {self._input: batch})
        return outs[0] if len(outs) == 1 else np.concatenate(outs, axis=1)


class TorchPredictor(Predictor):
    """torch backend, from a checkpoint written by :func:`uav_tracker.model.checkpoint.save_checkpoint`."""

    def __init__(self, checkpoint: str | Path, device: str = "cpu", threads: int | None = None) -> None:
        import torch

        from uav_tracker.model.checkpoint import load_checkpoint

        self.path = Path(checkpoint)
        ck = load_checkpoint(self.path, map_location=device)
        self._torch = torch
        self._device = torch.device(device)
        self.model = ck.model.to(self._device).eval()
        self.config = ck.config
        self.metadata = ck.metadata
        if threads is not None:
            torch.set_num_threads(threads)
        self.name = f"torch-{device}"
        self.model_hash = file_hash(self.path)

    @property
    def input_size(self) -> tuple[int, int]:
        return self.config.input_size

    @property
    def has_presence(self) -> bool:
        return self.config.presence

    @property
    def frames(self) -> int:
        return self.config.frames

    def _run(self, batch: np.ndarray) -> np.ndarray:
        with self._torch.inference_mode():
            return self.model(self._torch.from_numpy(batch).to(self._device)).float().cpu().numpy()


def load_predictor(path: str | Path | None = None, backend: str = "onnx", threads: int = 1) -> Predictor:
    """Open a model. ``path=None``: the shipped model (``models/c3net.onnx`` or ``models/c3net.pt``)."""
    if backend == "onnx":
        return OnnxPredictor(DEFAULT_MODEL_PATH if path is None else path, threads=threads)
    if backend == "torch":
        if path is None and packaged_models_dir() is not None:  # an installed package: no checkpoint in it
            raise ConfigError("the torch backend's checkpoint models/c3net.pt ships only in a source checkout "
                              "(the installed package carries the ONNX model): give --model FILE.pt")
        return TorchPredictor(DEFAULT_TORCH_MODEL_PATH if path is None else path, threads=threads)
    raise ConfigError(f"backend must be 'onnx' or 'torch', got {backend!r}")
