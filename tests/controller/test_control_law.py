"""The control laws on their own: Eq. 1 from the base attitude, the limits, the rate limit, holds."""

import math

import pytest

from uav_tracker.control import AngleLaw, RateLaw
from uav_tracker.controller import ControllerConfig
from uav_tracker.errors import ConfigError
from uav_tracker.geometry import FieldOfView
from uav_tracker.types import AngleCommand, AngleLimits, Displacement, RateCommand

FOV = FieldOfView(h_deg=60.0, v_deg=40.0)
WIDE = AngleLimits(pitch_min_deg=-90, pitch_max_deg=30, yaw_min_deg=-180, yaw_max_deg=180)
BASE = AngleCommand(pitch_deg=-5.0, yaw_deg=10.0)


def test_the_config_chooses_the_law_once():
    assert isinstance(ControllerConfig(fov=FOV).control_law(), AngleLaw)
    law = ControllerConfig(fov=FOV, mode="rate", max_rate_deg_s=45.0, exact_angles=True).control_law()
    assert isinstance(law, RateLaw) and law.max_rate_deg_s == 45.0 and law.exact_angles and law.fov == FOV


def test_angle_law_adds_eq1_to_the_base_attitude():
    cmd = AngleLaw(fov=FOV).command(Displacement(0.5, 0.5), BASE, WIDE, dt_s=0.1)
    assert cmd == AngleCommand(pitch_deg=-5.0 - 0.5 * 40 / 2, yaw_deg=10.0 + 0.5 * 60 / 2)


def test_exact_angles_use_the_atan_form():
    cmd = AngleLaw(fov=FOV, exact_angles=True).command(Displacement(0.5, 0.0), BASE, WIDE, dt_s=0.1)
    assert cmd.yaw_deg == pytest.approx(10.0 + math.degrees(math.atan(0.5 * math.tan(math.radians(30)))))


def test_angle_law_clamps_to_the_limits():
    lim = AngleLimits(pitch_min_deg=-10, pitch_max_deg=5, yaw_min_deg=-20, yaw_max_deg=20)
    cmd = AngleLaw(fov=FOV).command(Displacement(1.0, -1.0), BASE, lim, dt_s=0.1)
    assert cmd == AngleCommand(pitch_deg=5.0, yaw_deg=20.0)


def test_rate_law_reaches_the_clamped_setpoint_in_one_frame_and_carries_it():
    lim = AngleLimits(pitch_min_deg=-90, pitch_max_deg=30, yaw_min_deg=-180, yaw_max_deg=12.0)
    cmd = RateLaw(fov=FOV, max_rate_deg_s=1000.0).command(Displacement(0.5, 0.1), BASE, lim, dt_s=0.1)
    assert isinstance(cmd, RateCommand)
    assert cmd.target == AngleCommand(pitch_deg=-5.0 - 0.1 * 20, yaw_deg=12.0)  # yaw clamped: 25 -> 12
    assert cmd.yaw_rate_deg_s == pytest.approx((12.0 - 10.0) / 0.1)  # towards the clamped setpoint
    assert cmd.pitch_rate_deg_s == pytest.approx(-2.0 / 0.1)


def test_rate_law_limits_each_axis_to_max_rate():
    cmd = RateLaw(fov=FOV, max_rate_deg_s=50.0).command(Displacement(-1.0, 1.0), BASE, WIDE, dt_s=0.033)
    assert cmd.yaw_rate_deg_s == -50.0 and cmd.pitch_rate_deg_s == -50.0
    assert cmd.target == AngleCommand(pitch_deg=-25.0, yaw_deg=-20.0)  # the setpoint itself is not rate-limited


def test_holds_keep_the_target():
    target = AngleCommand(pitch_deg=3.0, yaw_deg=-7.0)
    assert AngleLaw(fov=FOV).hold(target) == target
    assert RateLaw(fov=FOV).hold(target) == RateCommand(0.0, 0.0, target=target)


@pytest.mark.parametrize("rate", [0.0, -1.0, math.nan, math.inf])
def test_rate_law_rejects_a_bad_max_rate(rate):
    with pytest.raises(ConfigError, match="max_rate_deg_s"):
        RateLaw(fov=FOV, max_rate_deg_s=rate)


EDGE = AngleLimits(pitch_min_deg=-90, pitch_max_deg=30, yaw_min_deg=-45, yaw_max_deg=45)


@pytest.mark.parametrize(
    ("base", "d", "axis"),
    [
        (AngleCommand(pitch_deg=0.0, yaw_deg=45.0), Displacement(1.0, 0.0), "yaw"),  # at yaw max, target further right
        (AngleCommand(pitch_deg=0.0, yaw_deg=-45.0), Displacement(-1.0, 0.0), "yaw"),  # at yaw min, further left
        (AngleCommand(pitch_deg=30.0, yaw_deg=0.0), Displacement(0.0, -1.0), "pitch"),  # at pitch max, further up
        (AngleCommand(pitch_deg=-90.0, yaw_deg=0.0), Displacement(0.0, 1.0), "pitch"),  # at pitch min, further down
    ],
)
def test_rate_law_at_a_limit_commands_no_rate_into_it(base, d, axis):
    # the rate is towards the *clamped* setpoint: at a limit, pushing further means 0, not max rate
    # (nothing downstream clamps a rate: the link and the gimbal manager clamp angles only)
    cmd = RateLaw(fov=FOV, max_rate_deg_s=90.0).command(d, base, EDGE, dt_s=1 / 30)
    assert isinstance(cmd, RateCommand)
    assert cmd.yaw_rate_deg_s == 0.0 and cmd.pitch_rate_deg_s == 0.0, axis
    assert cmd.target == base
