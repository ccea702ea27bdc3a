"""Camera frames -> ``/camera/image``: JPEG in ``foxglove.CompressedImage`` (on the writer thread)."""

from __future__ import annotations

import cv2
import numpy as np

from uav_tracker.log import topics
from uav_tracker.log.channels import Channels
from uav_tracker.log.encode.timestamp import foxglove_timestamp


def encode_jpeg(image: np.ndarray, quality: int, frame_index: int) -> bytes:
    """The JPEG bytes of a BGR (or grey) frame; ValueError when OpenCV cannot encode it."""
    ok, jpeg = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        raise ValueError(f"JPEG encoding failed for frame {frame_index} (shape {image.shape})")
    return jpeg.tobytes()


def write_image(channels: Channels, t_ns: int, jpeg: bytes) -> None:
    """One ``/camera/image`` message; its ``timestamp`` is the frame's time (the overlay's too)."""
    from foxglove.channels import CompressedImageChannel
    from foxglove.messages import CompressedImage

    msg = CompressedImage(timestamp=foxglove_timestamp(t_ns), frame_id=topics.CAMERA_FRAME_ID, data=jpeg,
                          format="jpeg")
    channels.log(topics.CAMERA_IMAGE, CompressedImageChannel, msg, t_ns)
