"""The control loop: frame -> steering (C3Net) -> smoothing (WMA) -> angles (Eq. 1) -> gimbal link.

One :meth:`Controller.step` per frame, in lock-step with the source:

1. when the frame carries the autopilot's capture time (``sim_time_ms``, the SITL), wait for the
   gimbal attitude of that instant so the setpoint is relative to where the camera looked;
2. steering gives a normalised displacement; NaN/ModelError -> *hold*; a bad frame -> skipped;
3. the smoothing pipeline (WMA, gain, dead-band) and paper Eq. 1 give the angle deltas;
4. setpoint = current attitude + delta, clamped to the manager's limits (or a rate in rate mode);
5. ``link.send`` -- exactly one setpoint per frame (a hold re-sends the last setpoint), so a
   lock-step simulator always advances;
6. the step and its per-stage latencies go to the recorder.

No ``if sim:`` here: the SITL and real hardware sit behind the same two seams.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from uav_tracker.errors import ConfigError, FrameError, ModelError, SourceError
from uav_tracker.geometry import FieldOfView, displacement_to_angles_deg
from uav_tracker.link.base import GimbalLink, LinkState
from uav_tracker.recording import NullRecorder, Recorder, StepRecord
from uav_tracker.smoothing import DeadBand, Gain, Pipeline, Stage, WeightedMovingAverage
from uav_tracker.sources.base import FrameSource
from uav_tracker.steering import SteeringMethod
from uav_tracker.types import Displacement, Frame, GimbalAttitude, MotionCommand

log = logging.getLogger(__name__)

ControlMode = Literal["angle", "rate"]
_NAN = float("nan")


@dataclass(frozen=True, kw_only=True)
class ControllerConfig:
    """Controller settings. The defaults are the paper's behaviour (gain 1, no dead-band, WMA K=3)."""

    fov: FieldOfView = field(default_factory=FieldOfView)
    exact_angles: bool = False
    """Use ``atan(label * tan(FoV/2))`` instead of ``label * FoV/2``."""
    mode: ControlMode = "angle"
    max_rate_deg_s: float = 90.0
    """Rate mode: the largest commanded rate per axis."""
    gain: float = 1.0
    dead_band: float = 0.0
    wma_k: int = 3
    attitude_sync_timeout_s: float = 0.2
    read_timeout_s: float = 1.0
    nominal_frame_period_s: float = 1.0 / 30.0
    """Rate mode: dt for the first frame (later frames use the measured interval)."""
    error_log_interval_s: float = 2.0
    record_frames: bool = True

    def __post_init__(self) -> None:
        if self.mode not in ("angle", "rate"):
            raise ConfigError(f"controller mode must be 'angle' or 'rate', got {self.mode!r}")
        if self.wma_k < 1:
            raise ConfigError(f"wma_k must be >= 1, got {self.wma_k}")
        for name in ("max_rate_deg_s", "attitude_sync_timeout_s", "read_timeout_s", "nominal_frame_period_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ConfigError(f"{name} must be a positive number, got {v}")
        Gain(self.gain)
        DeadBand(self.dead_band)

    def pipeline(self) -> Pipeline:
        """The smoothing stages this config describes."""
        stages: list[Stage] = [WeightedMovingAverage(self.wma_k)]
        if self.gain != 1.0:
            stages.append(Gain(self.gain))
        if self.dead_band > 0.0:
            stages.append(DeadBand(self.dead_band))
        return Pipeline(stages)


@dataclass
class ControllerStats:
    """Counters for the status line, the log and the tests."""

    frames: int = 0
    setpoints_sent: int = 0
    frames_skipped: int = 0
    """Frames that could not be used (FrameError): counted, a hold was sent."""
    holds: int = 0
    """Steps where the model gave no usable output (NaN/ModelError) and the last setpoint was held."""
    not_sent: int = 0
    """Steps where the link refused to send (lost, no control) or nothing was known to hold."""
    started_ns: int = 0
    last_step: StepRecord | None = None
    last_state: LinkState | None = None

    @property
    def fps(self) -> float:
        if not self.frames or not self.started_ns:
            return 0.0
        return self.frames / max((time.monotonic_ns() - self.started_ns) / 1e9, 1e-9)


def validate_frame(frame: Frame) -> None:
    """Raise FrameError unless the image is a non-empty BGR uint8 ``HxWx3`` array."""
    img = frame.image
    if not isinstance(img, np.ndarray):
        raise FrameError(f"frame {frame.index}: image is {type(img).__name__}, not a numpy array")
    if img.dtype != np.uint8:
        raise FrameError(f"frame {frame.index}: dtype {img.dtype}, expected uint8")
    if img.ndim != 3 or img.shape[2] != 3:
        raise FrameError(f"frame {frame.index}: shape {img.shape}, expected HxWx3 (BGR)")
    if img.shape[0] < 2 or img.shape[1] < 2:
        raise FrameError(f"frame {frame.index}: image {img.shape[1]}x{img.shape[0]} is too small")


class _RateLimitedLog:
    def __init__(self, interval_s: float) -> None:
        self.interval_ns = int(interval_s * 1e9)
        self.last_ns: dict[str, int] = {}
        self.suppressed: dict[str, int] = {}

    def __call__(self, key: str, message: str, recorder: Recorder) -> None:
        now = time.monotonic_ns()
        if now - self.last_ns.get(key, -self.interval_ns - 1) > self.interval_ns:
            n = self.suppressed.pop(key, 0)
            text = message + (f" ({n} more since last report)" if n else "")
            log.warning(text)
            recorder.record_event(now, "warning", text)
            self.last_ns[key] = now
        else:
            self.suppressed[key] = self.suppressed.get(key, 0) + 1


class Controller:
    """Runs the loop over a :class:`FrameSource`, a :class:`SteeringMethod` and a :class:`GimbalLink`."""

    def __init__(
        self,
        source: FrameSource,
        steering: SteeringMethod,
        link: GimbalLink,
        config: ControllerConfig | None = None,
        recorder: Recorder | None = None,
    ) -> None:
        self.source = source
        self.steering = steering
        self.link = link
        self.config = config or ControllerConfig()
        self.recorder: Recorder = recorder or NullRecorder()
        self.pipeline = self.config.pipeline()
        self.stats = ControllerStats()
        self._last_sent: MotionCommand | None = None
        self._last_target: tuple[float, float] | None = None
        self._last_frame_s: float | None = None
        self._warn = _RateLimitedLog(self.config.error_log_interval_s)

    # --- one frame ----------------------------------------------------------------------
    def step(self, frame: Frame) -> StepRecord:
        """Process one frame and send exactly one setpoint (or a hold); return what happened."""
        cfg = self.config
        t0 = time.perf_counter_ns()
        if not self.stats.started_ns:
            self.stats.started_ns = time.monotonic_ns()
        latency: dict[str, float] = {}
        self._track_state()

        if frame.sim_time_ms is not None:
            att = self.link.wait_attitude(frame.sim_time_ms, cfg.attitude_sync_timeout_s) or self.link.attitude()
        else:
            att = self.link.attitude()
        t1 = time.perf_counter_ns()
        latency["sync"] = (t1 - t0) / 1e6

        raw: Displacement | None = None
        try:
            validate_frame(frame)
            raw = self.steering.predict(frame)
            if not raw.is_finite():
                raise ModelError(f"steering {self.steering.name} gave a non-finite output ({raw.x}, {raw.y})")
        except FrameError as e:
            self.stats.frames_skipped += 1
            self._warn("frame", f"frame skipped: {e}", self.recorder)
            raw = None
        except ModelError as e:
            self.stats.holds += 1
            self._warn("model", f"holding the gimbal: {e}", self.recorder)
            raw = None
        t2 = time.perf_counter_ns()
        stage_ms = dict(self.steering.last_latency_ms)
        if stage_ms:
            latency.update(stage_ms)
        else:
            latency["infer"] = (t2 - t1) / 1e6

        frame_s = frame.sim_time_ms / 1000.0 if frame.sim_time_ms is not None else frame.t_ns / 1e9
        dt_s = cfg.nominal_frame_period_s
        if self._last_frame_s is not None and frame_s > self._last_frame_s:
            dt_s = frame_s - self._last_frame_s
        self._last_frame_s = frame_s

        smoothed: Displacement | None = None
        command: MotionCommand | None
        if raw is not None:
            smoothed = self.pipeline.apply(raw)
            t3 = time.perf_counter_ns()
            latency["wma"] = (t3 - t2) / 1e6
            command = self._command_for(smoothed, att, dt_s)
        else:
            t3 = time.perf_counter_ns()
            latency["wma"] = 0.0
            command = self._hold_command(att)

        sent = self.link.send(command) if command is not None else None
        t4 = time.perf_counter_ns()
        latency["send"] = (t4 - t3) / 1e6
        latency["total"] = (t4 - t0) / 1e6

        self.stats.frames += 1
        if sent is not None:
            self.stats.setpoints_sent += 1
            self._last_sent = sent
            if math.isfinite(sent.pitch_deg) and math.isfinite(sent.yaw_deg):
                self._last_target = (sent.pitch_deg, sent.yaw_deg)
        else:
            self.stats.not_sent += 1
        record = StepRecord(
            frame_index=frame.index,
            raw_x=raw.x if raw is not None else _NAN,
            raw_y=raw.y if raw is not None else _NAN,
            smoothed_x=smoothed.x if smoothed is not None else _NAN,
            smoothed_y=smoothed.y if smoothed is not None else _NAN,
            commanded_pitch_deg=sent.pitch_deg if sent is not None else None,
            commanded_yaw_deg=sent.yaw_deg if sent is not None else None,
            reported_pitch_deg=att.pitch_deg if att is not None else None,
            reported_yaw_deg=att.yaw_deg if att is not None else None,
            latency_ms=latency,
        )
        self.stats.last_step = record
        now_ns = time.monotonic_ns()
        self.recorder.record_step(now_ns, record)
        if cfg.record_frames and isinstance(frame.image, np.ndarray):
            self.recorder.record_frame(frame.t_ns, frame.index, frame.image)
        return record

    def _command_for(self, d: Displacement, att: GimbalAttitude | None, dt_s: float) -> MotionCommand | None:
        cfg = self.config
        d_pitch, d_yaw = displacement_to_angles_deg(d, cfg.fov, exact=cfg.exact_angles)
        if att is not None:
            base = (att.pitch_deg, att.yaw_deg)
        elif self._last_target is not None:
            base = self._last_target
        else:
            return None  # nothing known about where the gimbal points yet
        pitch, yaw = self.link.limits().clamp(base[0] + d_pitch, base[1] + d_yaw)
        if cfg.mode == "angle":
            return MotionCommand(pitch_deg=pitch, yaw_deg=yaw)
        lim = cfg.max_rate_deg_s
        pitch_rate = min(max((pitch - base[0]) / dt_s, -lim), lim)
        yaw_rate = min(max((yaw - base[1]) / dt_s, -lim), lim)
        return MotionCommand(pitch_deg=pitch, yaw_deg=yaw, pitch_rate_deg_s=pitch_rate, yaw_rate_deg_s=yaw_rate)

    def _hold_command(self, att: GimbalAttitude | None) -> MotionCommand | None:
        """Keep the gimbal where it is going: the last angle setpoint, else the current attitude."""
        target = self._last_target
        if target is None and att is not None:
            target = (att.pitch_deg, att.yaw_deg)
        if target is None:
            return None
        if self.config.mode == "rate":
            return MotionCommand(pitch_deg=target[0], yaw_deg=target[1], pitch_rate_deg_s=0.0, yaw_rate_deg_s=0.0)
        return MotionCommand(pitch_deg=target[0], yaw_deg=target[1])

    def _track_state(self) -> None:
        """Reset the smoothing and the steering whenever the link leaves or re-enters READY."""
        state = self.link.state
        last = self.stats.last_state
        if last is not None and state is not last and LinkState.READY in (state, last):
            self.reset()
            log.info("link %s -> %s: smoothing reset", last.value, state.value)
        self.stats.last_state = state

    def reset(self) -> None:
        """Forget the smoothing history and the steering state (mode change, link loss)."""
        self.pipeline.reset()
        self.steering.reset()

    # --- the loop -----------------------------------------------------------------------
    def run(
        self,
        max_frames: int | None = None,
        stop_event: threading.Event | None = None,
        on_step: Callable[[StepRecord, ControllerStats], None] | None = None,
    ) -> ControllerStats:
        """Step over frames until the source ends, ``max_frames`` were processed or ``stop_event`` is set."""
        processed = 0
        while not (stop_event is not None and stop_event.is_set()):
            if max_frames is not None and processed >= max_frames:
                break
            try:
                frame = self.source.read(self.config.read_timeout_s)
            except SourceError:
                if self.source.ended:
                    break
                raise
            if frame is None:
                if self.source.ended:
                    break
                continue
            record = self.step(frame)
            processed += 1
            if on_step is not None:
                on_step(record, self.stats)
        return self.stats
