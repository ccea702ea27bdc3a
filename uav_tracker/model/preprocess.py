"""The one preprocessing shared by every backend (numpy + OpenCV only).

:func:`preprocess` is the reference: OpenCV's ``INTER_AREA`` when the frame is larger than the network
input (``INTER_LINEAR`` when it is not), BGR -> RGB, NCHW float32 in [0, 1]. :class:`Preprocessor` gives
the same tensor, bit for bit, into buffers it allocates once per frame size (the controller's step calls
it on every frame): no per-frame allocation, and for frames exactly four network widths wide and an
integer number (2..64) of network heights high (1280x720 or 1280x960 into 320x240) a faster exact route than
OpenCV's scalar area kernel for those factors (:meth:`Preprocessor._area_4x`).
"""

from __future__ import annotations

import cv2
import numpy as np

from uav_tracker.errors import FrameError

INPUT_SIZE = (320, 240)
"""``(width, height)`` of the network input."""

_SCALE = np.float32(1.0 / 255.0)
_LANES_4X16 = np.uint64(0x0001_0001_0001_0001)
"""Times a uint64 of four 16-bit lanes: the top lane becomes their sum (no lane carries: sums < 2**16)."""


def _check(image: np.ndarray, color: str) -> None:
    if not isinstance(image, np.ndarray):
        raise FrameError(f"frame must be a numpy array, got {type(image).__name__}")
    if image.dtype != np.uint8:
        raise FrameError(f"frame dtype must be uint8, got {image.dtype}")
    if image.ndim != 3:
        raise FrameError(f"frame must be HxWx3 colour, got shape {image.shape} (grayscale is not supported)")
    if image.shape[0] == 0 or image.shape[1] == 0:
        raise FrameError(f"frame has size 0: shape {image.shape}")
    if image.shape[2] != 3:
        raise FrameError(f"frame must have 3 channels, got {image.shape[2]} (shape {image.shape})")
    if color not in ("bgr", "rgb"):
        raise FrameError(f"color must be 'bgr' or 'rgb', got {color!r}")


def _interpolation(image: np.ndarray, size: tuple[int, int]) -> int:
    w, h = size
    shrink = image.shape[1] > w or image.shape[0] > h
    return cv2.INTER_AREA if shrink else cv2.INTER_LINEAR


def preprocess(image: np.ndarray, *, color: str = "bgr", size: tuple[int, int] = INPUT_SIZE) -> np.ndarray:
    """A uint8 ``HxWx3`` image -> float32 NCHW ``1x3xHxW`` **RGB** in [0, 1], resized to ``size``.

    ``color`` names the channel order of ``image`` (``"bgr"``, the project's convention, or ``"rgb"``).
    Raises :class:`FrameError` for a wrong dtype, a 2-D (grayscale) image, a size of 0 or a channel
    count other than 3. A new array every call (:class:`Preprocessor` reuses its buffers).
    """
    _check(image, color)
    w, h = size
    if (image.shape[1], image.shape[0]) != (w, h):
        image = cv2.resize(image, (w, h), interpolation=_interpolation(image, size))
    if color == "bgr":
        image = image[:, :, ::-1]
    x = np.ascontiguousarray(image.transpose(2, 0, 1), dtype=np.float32)
    x *= 1.0 / 255.0
    return x[None]


def as_stills(batch: np.ndarray, frames: int) -> np.ndarray:
    """A preprocessed ``Nx3xHxW`` batch as the input of a ``frames``-frame network, each frame a still.

    A two-frame network takes ``Nx6xHxW`` (the current frame, then the previous one); a still is its
    own previous frame. ``frames == 1``: ``batch`` itself.
    """
    return batch if frames == 1 else np.concatenate([batch] * frames, axis=1)


class Preprocessor:
    """:func:`preprocess` into buffers allocated once per input frame size (BGR frames in).

    ``__call__`` returns the same ``1x3xHxW`` array every time, overwritten by the next call: the caller
    runs the network on it before preprocessing the next frame (the predictors do). Not thread-safe.
    """

    def __init__(self, size: tuple[int, int] = INPUT_SIZE) -> None:
        w, h = size
        if w < 1 or h < 1:
            raise FrameError(f"network input size must be positive, got {size}")
        self.size = (int(w), int(h))
        self._out = np.empty((1, 3, h, w), np.float32)
        self._planes = np.empty((3, h, w), np.uint8)
        """The resized frame, RGB planes (OpenCV route)."""
        self._resized = np.empty((h, w, 3), np.uint8)
        self._shape: tuple[int, ...] | None = None
        self._rows: np.ndarray | None = None
        """Fast route: each output row's sum over the frame rows it covers (uint16, BGR interleaved)."""
        self._sums: np.ndarray | None = None
        """Fast route: the vertical sums as RGB planes (uint16; viewed as uint64, four pixels a word)."""
        self._block: np.ndarray | None = None

    def __call__(self, image: np.ndarray) -> np.ndarray:
        """The network input for one BGR uint8 frame (FrameError for a frame :func:`preprocess` refuses)."""
        _check(image, "bgr")
        if image.shape != self._shape:
            self._prepare(image.shape)
        if self._block is not None:
            self._area_4x(image)
            return self._out
        w, h = self.size
        src = image
        if (image.shape[1], image.shape[0]) != (w, h):
            cv2.resize(image, (w, h), dst=self._resized, interpolation=_interpolation(image, self.size))
            src = self._resized
        p = self._planes
        cv2.split(src, [p[2], p[1], p[0]])  # BGR -> RGB planes, in place
        np.multiply(p, _SCALE, out=self._out[0])  # float32(v) * float32(1/255), as preprocess's x *= 1/255
        return self._out

    def _prepare(self, shape: tuple[int, ...]) -> None:
        """Buffers for frames of ``shape``; the fast area route where its factors allow it."""
        w, h = self.size
        fh, fw = shape[0], shape[1]
        self._shape = shape
        self._rows = self._sums = self._block = None
        if fw == 4 * w and fh % h == 0 and 2 <= fh // h <= 64:  # OpenCV's area kernel, integer factors: block means
            self._rows = np.empty((h, fw * 3), np.uint16)
            self._sums = np.empty((3, h, fw), np.uint16)
            self._block = np.empty((3, h, w), np.uint64)

    def _area_4x(self, image: np.ndarray) -> None:
        """``INTER_AREA`` for 4 x k blocks, exactly as OpenCV rounds it: ``rint(float32(sum) * float32(1/area))``.

        OpenCV's integer-factor area kernel (``resizeAreaFast_``) sums each block in an int, multiplies
        by ``1.f / area`` in float32 and rounds half to even (``saturate_cast``); the tests hold this
        equal to ``cv2.resize`` over every possible block sum. Here: the block's rows summed into
        uint16 (numpy), split into RGB planes (OpenCV), four neighbouring sums added by one multiply
        on a 64-bit word of four 16-bit lanes, then float32 scaling into the output.
        """
        assert self._rows is not None and self._sums is not None and self._block is not None
        h = self.size[1]
        k = image.shape[0] // h
        rows = image.reshape(h, k, image.shape[1] * 3)
        np.add(rows[:, 0], rows[:, 1], out=self._rows, dtype=np.uint16)
        for r in range(2, k):
            np.add(self._rows, rows[:, r], out=self._rows)
        s = self._sums
        cv2.split(self._rows.reshape(h, image.shape[1], 3), [s[2], s[1], s[0]])
        block = self._block
        np.multiply(s.view(np.uint64), _LANES_4X16, out=block)
        np.right_shift(block, np.uint64(48), out=block)
        out = self._out[0]
        # float32(sum) * float32(1/area): the sums (< 2**16) are exact in float32
        np.multiply(block, np.float32(1.0 / (4 * k)), out=out, dtype=np.float32, casting="unsafe")
        np.rint(out, out=out)
        np.multiply(out, _SCALE, out=out)
