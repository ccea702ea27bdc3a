"""The control loop switched from the ground station: idle, a one-shot slew to the requested point, then steering.

:class:`TrackingController` is the :class:`~uav_tracker.controller.Controller` with a
:class:`~uav_tracker.tracking.session.TrackingSession` in front of its step. Per frame:

* **idle** (``run --start idle``, or after MAV_CMD_CAMERA_STOP_TRACKING): the frame is read and
  recorded, nothing is steered and nothing is sent (outcome ``idle``); neither are the holds of a
  video stall;
* **slew** (tracking started at a point or rectangle): the setpoint that brings that point to the
  image centre is computed once, from the attitude of the first frame, with the control law's own
  Eq. 1 geometry (:meth:`uav_tracker.control.ControlLaw.target`: the FoV, ``exact_angles``, the
  limits), and sent as an angle (in either control mode) on every frame -- one setpoint per frame,
  as the lock-step SITL expects -- until the reported attitude is within ``settle_tol_deg`` of it,
  or ``timeout_s`` of frame time has passed (outcome ``slewed``);
* **tracking**: the controller's own step (steering -> smoothing -> control law), started with
  fresh smoothing and steering state after every mode change and after the slew.

After each step the status that CAMERA_TRACKING_IMAGE_STATUS streams is published to the session:
the steering target as a normalised image point (the smoothed displacement; during the slew,
where the requested point is now), and the group's rectangle where the method knows one.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass

import numpy as np

from uav_tracker.controller import Controller, ControllerConfig, validate_frame
from uav_tracker.errors import ConfigError, FrameError
from uav_tracker.geometry import angles_to_displacement, displacement_to_angles_deg
from uav_tracker.geometry.angles import angle_diff_deg
from uav_tracker.link.base import GimbalLink
from uav_tracker.recording import Level, Recorder, StepOutcome, StepRecord
from uav_tracker.sources.base import FrameSource
from uav_tracker.steering import SteeringMethod
from uav_tracker.tracking.session import ModeChange, TrackingMode, TrackingSession
from uav_tracker.tracking.target import TrackingState, TrackingStatus, TrackKind, TrackTarget, to_image_point
from uav_tracker.types import AngleCommand, Command, Displacement, Frame, GimbalAttitude, Sent

log = logging.getLogger(__name__)

_NAN = float("nan")


@dataclass(frozen=True, kw_only=True)
class SlewConfig:
    """When the one-shot slew to the requested point hands over to steering."""

    settle_tol_deg: float = 1.0
    """Reached when the reported pitch and yaw are both this close to the slew setpoint."""
    timeout_s: float = 2.0
    """Hand over anyway after this long (frame time: simulated in the SITL), e.g. when the gimbal lags."""

    def __post_init__(self) -> None:
        for name in ("settle_tol_deg", "timeout_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ConfigError(f"slew {name} must be a positive number, got {v}")


@dataclass
class TrackingStats:
    """Counters of the mode switching (:class:`~uav_tracker.controller.ControllerStats` counts the frames)."""

    idle_steps: int = 0
    slew_steps: int = 0
    slews: int = 0
    slews_timed_out: int = 0


@dataclass
class _Slew:
    target: TrackTarget
    angles: AngleCommand | None = None
    """The (clamped) setpoint, computed at the first frame."""
    aim: AngleCommand | None = None
    """Where the requested point is, unclamped (for the status: where it appears now)."""
    started_s: float = 0.0


def _is_int(v: object) -> bool:
    return isinstance(v, int | np.integer) and not isinstance(v, bool)


def _clock_s(frame: Frame) -> float:
    """The frame's time (simulated where it has one), else the monotonic clock, in seconds."""
    if _is_int(frame.sim_time_ms):
        return int(frame.sim_time_ms) / 1000.0  # type: ignore[arg-type]
    if _is_int(frame.t_ns):
        return int(frame.t_ns) / 1e9
    return time.monotonic()


class TrackingController(Controller):
    """A :class:`Controller` that steers only while its :class:`TrackingSession` says so (see the module docstring)."""

    def __init__(
        self,
        source: FrameSource,
        steering: SteeringMethod,
        link: GimbalLink,
        config: ControllerConfig | None = None,
        recorder: Recorder | None = None,
        *,
        session: TrackingSession,
        slew: SlewConfig | None = None,
    ) -> None:
        super().__init__(source, steering, link, config, recorder)
        self.session = session
        self.slew_config = slew or SlewConfig()
        self.tracking_stats = TrackingStats()
        self._mode = session.mode
        self._slew: _Slew | None = None
        self._kind: TrackKind | None = None
        self._point: tuple[float, float] | None = None
        self._image_wh: tuple[int, int] | None = None

    @property
    def phase(self) -> str:
        """``idle``, ``slewing`` or ``tracking`` (for the status line), as of the last step."""
        if self._mode is TrackingMode.IDLE:
            return "idle"
        return "slewing" if self._slew is not None else "tracking"

    # --- one frame ----------------------------------------------------------------------
    def step(self, frame: Frame) -> StepRecord:
        mode, change = self.session.poll()
        self._mode = mode
        if change is not None:
            self._apply(change)
        img = getattr(frame, "image", None)
        if isinstance(img, np.ndarray) and img.ndim == 3:
            self._image_wh = (int(img.shape[1]), int(img.shape[0]))
        if mode is TrackingMode.IDLE:
            self.tracking_stats.idle_steps += 1
            self.stats.last_state = self.link.state
            return self._record(frame, self.link.attitude(), None, StepOutcome.IDLE, time.perf_counter_ns())
        if self._slew is not None:
            record = self._slew_step(frame)
            if record is not None:
                return record
        record = super().step(frame)
        self.session.publish(self._steering_status(record))
        return record

    def _apply(self, change: ModeChange) -> None:
        """A mode change from the ground station: forget the smoothing; set up the slew to a new target."""
        self.reset()
        self._last_frame_s = None  # rate mode: dt is not the time spent idle or slewing
        self._slew = None
        self._point = None
        if change.mode is TrackingMode.TRACKING and change.target is not None:
            self._slew = _Slew(change.target)
            self._kind = change.target.kind

    def _hold_command(self, att: GimbalAttitude | None) -> Command | None:
        """No hold while idle (a video stall sends nothing then); otherwise the controller's hold."""
        if self.session.mode is TrackingMode.IDLE:
            return None
        return super()._hold_command(att)

    # --- the slew -----------------------------------------------------------------------
    def _slew_step(self, frame: Frame) -> StepRecord | None:
        """Send the slew setpoint for this frame; None when the slew is over (steer this frame)."""
        t0 = time.perf_counter_ns()
        slew = self._slew
        assert slew is not None
        att = self._attitude_at(frame)
        now_s = _clock_s(frame)
        if slew.angles is None:
            base = AngleCommand(pitch_deg=att.pitch_deg, yaw_deg=att.yaw_deg) if att is not None else self._last_target
            if base is None:  # nothing known about where the gimbal points yet: try again next frame
                return self._record(frame, att, None, StepOutcome.NOT_SENT, t0)
            d = slew.target.displacement()
            slew.angles = self.law.target(d, base, self.link.limits())
            d_pitch, d_yaw = displacement_to_angles_deg(d, self.config.fov, exact=self.config.exact_angles)
            slew.aim = AngleCommand(pitch_deg=base.pitch_deg + d_pitch, yaw_deg=base.yaw_deg + d_yaw)
            slew.started_s = now_s
            self.tracking_stats.slews += 1
            self._event(
                "info",
                f"slewing to {slew.target.describe()}: pitch {base.pitch_deg:+.1f} -> {slew.angles.pitch_deg:+.1f}, "
                f"yaw {base.yaw_deg:+.1f} -> {slew.angles.yaw_deg:+.1f} deg",
            )
        elif att is not None and self._settled(att, slew.angles):
            self._end_slew("info", f"slew reached pitch {att.pitch_deg:+.1f} yaw {att.yaw_deg:+.1f} deg; steering")
            return None
        elif now_s - slew.started_s > self.slew_config.timeout_s:
            self.tracking_stats.slews_timed_out += 1
            where = f"pitch {att.pitch_deg:+.1f} yaw {att.yaw_deg:+.1f} deg" if att is not None else "no attitude"
            self._end_slew("warning", f"slew not reached within {self.slew_config.timeout_s:g} s ({where}); steering")
            return None
        sent = self.link.send(slew.angles)
        if sent is not None and sent.angles is not None:
            self._last_target = sent.angles
        self.tracking_stats.slew_steps += 1
        record = self._record(frame, att, sent, StepOutcome.SLEWED if sent is not None else StepOutcome.NOT_SENT, t0)
        self.session.publish(self._slew_status(slew, att))
        return record

    def _settled(self, att: GimbalAttitude, target: AngleCommand) -> bool:
        """Both axes within the tolerance; yaw the short way round (-179.8 is 0.5 from +179.7, not 359.5)."""
        tol = self.slew_config.settle_tol_deg
        return abs(att.pitch_deg - target.pitch_deg) <= tol and abs(angle_diff_deg(att.yaw_deg, target.yaw_deg)) <= tol

    def _end_slew(self, level: Level, message: str) -> None:
        self._slew = None
        self.reset()  # steering starts from the view the slew brought, not from the one before
        self._last_frame_s = None
        self._event(level, message)

    def _attitude_at(self, frame: Frame) -> GimbalAttitude | None:
        """The attitude when the frame was taken (the SITL's frames carry that time), else the latest."""
        if _is_int(frame.sim_time_ms):
            wait = self.link.wait_attitude(int(frame.sim_time_ms), self.config.attitude_sync_timeout_s)  # type: ignore[arg-type]
            return wait or self.link.attitude()
        return self.link.attitude()

    # --- records and status ---------------------------------------------------------------
    def _record(
        self, frame: Frame, att: GimbalAttitude | None, sent: Sent | None, outcome: StepOutcome, t0_ns: int
    ) -> StepRecord:
        """Count and record a step the controller's own step did not take (idle, slew)."""
        if not self.stats.started_ns:
            self.stats.started_ns = time.monotonic_ns()
        self.stats.frames += 1
        if sent is not None:
            self.stats.setpoints_sent += 1
        elif outcome is StepOutcome.NOT_SENT:
            self.stats.not_sent += 1
        angles = sent.angles if sent is not None else None
        record = StepRecord(
            frame_index=int(frame.index) if _is_int(frame.index) else -1,
            raw_x=_NAN,
            raw_y=_NAN,
            smoothed_x=_NAN,
            smoothed_y=_NAN,
            commanded_pitch_deg=angles.pitch_deg if angles is not None else None,
            commanded_yaw_deg=angles.yaw_deg if angles is not None else None,
            reported_pitch_deg=att.pitch_deg if att is not None else None,
            reported_yaw_deg=att.yaw_deg if att is not None else None,
            latency_ms={"total": (time.perf_counter_ns() - t0_ns) / 1e6},
            command_msg_id=sent.msg_id if sent is not None else None,
            outcome=outcome,
        )
        self.stats.last_step = record
        self.recorder.record_step(time.monotonic_ns(), record)
        if self.config.record_frames:
            try:
                validate_frame(frame)
            except FrameError:
                return record  # an unusable frame is no image to encode
            self.recorder.record_frame(frame.t_ns, frame.index, frame.image)
        return record

    def _steering_status(self, record: StepRecord) -> TrackingStatus:
        """After a steering step: ACTIVE with the smoothed target, COASTING on a hold, ERROR when not sent."""
        rect = None
        smoothed = Displacement(record.smoothed_x, record.smoothed_y)
        if record.outcome is StepOutcome.STEERED and smoothed.is_finite():
            self._point = to_image_point(smoothed)
            state = TrackingState.ACTIVE
            rect = self.steering.last_group_box()
        elif record.outcome in (StepOutcome.HELD, StepOutcome.SKIPPED):
            state = TrackingState.COASTING
        else:
            state = TrackingState.ERROR
        return TrackingStatus(state=state, kind=self._kind, point=self._point, rect=rect, image_size_wh=self._image_wh)

    def _slew_status(self, slew: _Slew, att: GimbalAttitude | None) -> TrackingStatus:
        """During the slew: where the requested point (and rectangle) appears now, from the attitude."""
        target = slew.target
        point, rect = (target.x, target.y), target.rect
        if att is not None and slew.aim is not None:
            d = angles_to_displacement(
                slew.aim.pitch_deg - att.pitch_deg,
                slew.aim.yaw_deg - att.yaw_deg,
                self.config.fov,
                exact=self.config.exact_angles,
            )
            point = to_image_point(d)
            if rect is not None:
                dx, dy = point[0] - target.x, point[1] - target.y
                moved = (rect[0] + dx, rect[1] + dy, rect[2] + dx, rect[3] + dy)
                x0, y0, x1, y1 = (min(max(v, 0.0), 1.0) for v in moved)
                rect = (x0, y0, x1, y1)
        self._point = point
        return TrackingStatus(
            state=TrackingState.ACTIVE, kind=target.kind, point=point, rect=rect, image_size_wh=self._image_wh
        )

    def _event(self, level: Level, message: str) -> None:
        getattr(log, level)(message)
        self.recorder.record_event(time.monotonic_ns(), level, message)


__all__ = ["SlewConfig", "TrackingController", "TrackingStats"]
