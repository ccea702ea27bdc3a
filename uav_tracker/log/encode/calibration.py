"""``/camera/calibration`` (pinhole from the FoV) and ``/camera/mount`` (gimbal -> camera optical frame)."""

from __future__ import annotations

import math

from uav_tracker.geometry import vertical_fov_deg
from uav_tracker.log import topics
from uav_tracker.log.channels import Channels
from uav_tracker.log.encode.timestamp import foxglove_timestamp


class Calibration:
    """Writes the calibration once per image size and file (:meth:`reset` when a new file starts)."""

    def __init__(self) -> None:
        self._written_size: tuple[int, int] | None = None

    def reset(self) -> None:
        """A new file: the next :meth:`write` writes again."""
        self._written_size = None

    def write(self, channels: Channels, t_ns: int, fov: tuple[float, float | None] | None, width: int,
              height: int) -> None:
        """The calibration of a ``width`` x ``height`` image, unless unknown (no FoV) or already written."""
        if fov is None or self._written_size == (width, height):
            return
        from foxglove.channels import CameraCalibrationChannel, FrameTransformChannel
        from foxglove.messages import CameraCalibration, FrameTransform, Quaternion, Vector3

        fov_h, fov_v = fov
        if fov_v is None:
            fov_v = vertical_fov_deg(fov_h, (width, height))
        fx = (width / 2.0) / math.tan(math.radians(fov_h) / 2.0)
        fy = (height / 2.0) / math.tan(math.radians(fov_v) / 2.0)
        cx, cy = width / 2.0, height / 2.0
        msg = CameraCalibration(
            timestamp=foxglove_timestamp(t_ns),
            frame_id=topics.CAMERA_FRAME_ID,
            width=width,
            height=height,
            distortion_model="plumb_bob",
            D=[0.0] * 5,
            K=[fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0],
            R=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            P=[fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
        )
        channels.log(topics.CAMERA_CALIBRATION, CameraCalibrationChannel, msg, t_ns)
        self._written_size = (width, height)
        # gimbal (FRD) -> camera optical frame (x right, y down, z forward), so Foxglove's 3D panel
        # draws the camera frustum turning with /gimbal/attitude.
        mount = FrameTransform(timestamp=foxglove_timestamp(t_ns), parent_frame_id=topics.GIMBAL_FRAME_ID,
                               child_frame_id=topics.CAMERA_FRAME_ID, translation=Vector3(x=0.0, y=0.0, z=0.0),
                               rotation=Quaternion(x=0.5, y=0.5, z=0.5, w=0.5))
        channels.log(topics.CAMERA_MOUNT, FrameTransformChannel, mount, t_ns)
