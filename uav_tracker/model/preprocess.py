"""The one preprocessing function shared by every backend (numpy + OpenCV only)."""

from __future__ import annotations

import cv2
import numpy as np

from uav_tracker.errors import FrameError

INPUT_SIZE = (320, 240)
"""``(width, height)`` of the network input."""


def preprocess(image: np.ndarray, *, color: str = "bgr", size: tuple[int, int] = INPUT_SIZE) -> np.ndarray:
    """A uint8 ``HxWx3`` image -> float32 NCHW ``1x3xHxW`` **RGB** in [0, 1], resized to ``size``.

    ``color`` names the channel order of ``image`` (``"bgr"``, the project's convention, or ``"rgb"``).
    Raises :class:`FrameError` for a wrong dtype, a 2-D (grayscale) image, a size of 0 or a channel
    count other than 3.
    """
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
    w, h = size
    if (image.shape[1], image.shape[0]) != (w, h):
        shrink = image.shape[1] > w or image.shape[0] > h
        image = cv2.resize(image, (w, h), interpolation=cv2.INTER_AREA if shrink else cv2.INTER_LINEAR)
    if color == "bgr":
        image = image[:, :, ::-1]
    x = np.ascontiguousarray(image.transpose(2, 0, 1), dtype=np.float32)
    x *= 1.0 / 255.0
    return x[None]
