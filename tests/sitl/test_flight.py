"""The simulated vehicle's kinematic model: where it is and how it is turned at each instant (pure, no sockets)."""

from __future__ import annotations

import math
import threading

import pytest

from sitl.flight import FlightConfig, FlightModel
from uav_tracker.errors import ConfigError
from uav_tracker.geometry.angles import wrap_deg


def _model(heading: float = 0.0, **kw) -> FlightModel:
    return FlightModel(FlightConfig(**kw), heading_deg=heading)


def test_the_still_vehicle_never_moves_and_keeps_its_heading_bit_for_bit():
    m = _model(heading=37.5)
    assert not m.moves
    for t in (0.0, 1.0, 123.4):
        p = m.pose(t)
        assert (p.north_m, p.east_m, p.altitude_m) == (0.0, 0.0, 30.0)
        assert (p.roll_deg, p.pitch_deg, p.yaw_deg, p.yaw_rate_deg_s) == (0.0, 0.0, 37.5, 0.0)
    assert m.start_yaw_deg == 37.5


def test_a_yaw_rate_turns_90_degrees_at_30_deg_s_then_holds():
    m = _model(yaw_rate_deg_s=30.0, yaw_turn_deg=90.0, yaw_start_s=1.0)
    assert m.moves
    assert m.yaw_deg(0.5) == 0.0 and m.pose(0.5).yaw_rate_deg_s == 0.0
    assert m.yaw_deg(2.0) == pytest.approx(30.0) and m.pose(2.0).yaw_rate_deg_s == 30.0
    assert m.yaw_deg(4.0) == pytest.approx(90.0)
    assert m.yaw_deg(60.0) == pytest.approx(90.0) and m.pose(60.0).yaw_rate_deg_s == 0.0
    left = _model(heading=-170.0, yaw_rate_deg_s=-30.0, yaw_turn_deg=90.0)
    assert left.yaw_deg(3.0) == pytest.approx(100.0)  # -260 wrapped into [-180, 180)


def test_orbit_keeps_its_radius_and_speed_with_the_nose_on_the_centre():
    m = _model(heading=20.0, mode="orbit", radius_m=25.0, speed_m_s=5.0, altitude_m=40.0)
    h = math.radians(20.0)
    centre = (25.0 * math.cos(h), 25.0 * math.sin(h))  # ahead: the camera starts looking at it
    assert m.start_yaw_deg == pytest.approx(20.0)
    for t in (0.0, 3.0, 17.0):
        p = m.pose(t)
        dn, de = centre[0] - p.north_m, centre[1] - p.east_m
        assert math.hypot(dn, de) == pytest.approx(25.0)
        assert math.hypot(p.vn_m_s, p.ve_m_s) == pytest.approx(5.0)
        assert wrap_deg(math.degrees(math.atan2(de, dn)) - p.yaw_deg) == pytest.approx(0.0, abs=1e-9)
        assert p.altitude_m == 40.0 and p.yaw_rate_deg_s == pytest.approx(math.degrees(5.0 / 25.0))
    assert m.pose(3.0).pitch_deg < 0  # leaning towards the centre (ahead) to turn


def test_orbit_along_the_course_starts_flying_along_the_heading_banked_into_the_turn():
    m = _model(heading=0.0, mode="orbit", yaw="course", radius_m=20.0, clockwise=False)
    p = m.pose(0.0)
    assert (p.vn_m_s, p.ve_m_s) == (pytest.approx(5.0), pytest.approx(0.0, abs=1e-9))
    assert p.yaw_deg == pytest.approx(0.0, abs=1e-9)
    assert p.roll_deg < 0  # anticlockwise: the centre on the left, rolled left
    assert m.pose(10.0).yaw_deg == pytest.approx(wrap_deg(-math.degrees(10 * 5.0 / 20.0)))


def test_transit_flies_the_course_pitched_forward():
    m = _model(heading=10.0, mode="transit", speed_m_s=4.0, course_deg=90.0)
    p = m.pose(10.0)
    assert (p.north_m, p.east_m) == (pytest.approx(0.0, abs=1e-9), pytest.approx(40.0))
    assert p.yaw_deg == 90.0 and p.pitch_deg < 0 and p.roll_deg == pytest.approx(0.0, abs=1e-9)


def test_hover_drifts_by_a_seeded_random_walk_whatever_the_order_of_the_questions():
    times = [0.0, 0.01, 0.37, 2.5, 11.11, 59.99, 120.0]
    a = _model(mode="hover", seed=3)
    b = _model(mode="hover", seed=3)
    forward = [a.pose(t) for t in times]
    backward = [b.pose(t) for t in reversed(times)][::-1]
    assert forward == backward  # a pure function of time and seed
    other = _model(mode="hover", seed=4).pose(11.11)
    assert (other.north_m, other.east_m) != (forward[4].north_m, forward[4].east_m)
    p0 = forward[0]
    assert (p0.north_m, p0.east_m, p0.yaw_deg) == (0.0, 0.0, 0.0)  # frame 0: exactly the still vehicle
    drift = [math.hypot(p.north_m, p.east_m) for p in (a.pose(t / 4) for t in range(1, 2400))]
    assert 0.05 < max(drift) < 5.0  # metres of wind, not a fly-away
    wobble = [abs(a.pose(t / 4).roll_deg) for t in range(1, 2400)]
    assert 0.1 < max(wobble) < 6.0


def test_hover_from_many_threads_gives_the_same_poses():
    m = _model(mode="hover", seed=9)
    times = [i * 0.731 for i in range(200)]
    results: dict[int, list] = {}

    def ask(k: int) -> None:
        results[k] = [m.pose(t) for t in (times if k % 2 else list(reversed(times)))]

    threads = [threading.Thread(target=ask, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    reference = [_model(mode="hover", seed=9).pose(t) for t in times]
    assert results[1] == reference and results[0][::-1] == reference


def test_lat_lon_of_a_pose_north_and_east_of_home():
    m = _model(mode="transit", speed_m_s=10.0, course_deg=45.0)
    p = m.pose(100.0)  # ~707 m north and east
    lat, lon = m.lat_lon_deg(p)
    c = m.config
    assert (lat - c.home_lat_deg) * 111_319.5 == pytest.approx(p.north_m, rel=1e-3)
    assert (lon - c.home_lon_deg) * 111_319.5 * math.cos(math.radians(c.home_lat_deg)) == pytest.approx(
        p.east_m, rel=1e-3
    )


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"mode": "fly"}, "flight mode"),
        ({"altitude_m": 5.0}, "altitude_m"),
        ({"altitude_m": 80.0}, "altitude_m"),
        ({"mode": "orbit", "radius_m": 0.0}, "radius_m"),
        ({"yaw": "centre"}, "centre"),
        ({"yaw": "course", "mode": "hover"}, "course"),
        ({"yaw": "rate"}, "yaw_rate_deg_s"),
        ({"yaw": "hold", "yaw_rate_deg_s": 5.0}, "yaw_rate_deg_s"),
        ({"yaw_rate_deg_s": 5.0, "yaw_turn_deg": -90.0}, "yaw_turn_deg"),
        ({"mode": "hover", "wind_m": float("nan")}, "wind_m"),
        ({"speed_m_s": float("inf")}, "speed_m_s"),
    ],
)
def test_bad_flight_configs_fail_at_construction_naming_the_value(kw, match):
    with pytest.raises(ConfigError, match=match):
        FlightConfig(**kw)


def test_wrap_deg_leaves_angles_in_range_untouched():
    assert wrap_deg(0.1) == 0.1 and wrap_deg(-180.0) == -180.0
    assert wrap_deg(180.0) == -180.0 and wrap_deg(540.5) == pytest.approx(-179.5)
