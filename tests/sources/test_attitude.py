"""The attitude a vehicle reports, at a frame's time: interpolation, holes, a restarted clock,
and a ROS orientation (REP 103) in looming's FLU angles."""

from __future__ import annotations

import math

import pytest

from looming.sources.attitude import AttitudeHistory, flu_from_quaternion


def quaternion(yaw: float, nose_down: float, roll: float) -> tuple[float, float, float, float]:
    """``R = Rz(yaw) Ry(nose_down) Rx(roll)`` as (x, y, z, w), composed from unit rotations."""
    def mul(a, b):  # type: ignore[no-untyped-def]
        ax, ay, az, aw = a
        bx, by, bz, bw = b
        return (aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
                aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz)

    qz = (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))
    qy = (0.0, math.sin(nose_down / 2), 0.0, math.cos(nose_down / 2))
    qx = (math.sin(roll / 2), 0.0, 0.0, math.cos(roll / 2))
    return mul(mul(qz, qy), qx)


def test_a_ros_orientation_in_flu_angles():
    # turned 30 degrees left, nose 10 degrees up (a rotation of -10 about the left axis),
    # left side 5 degrees up
    yaw, pitch, roll = flu_from_quaternion(*quaternion(math.radians(30), math.radians(-10),
                                                       math.radians(5)))
    assert (math.degrees(yaw), math.degrees(pitch), math.degrees(roll)) == pytest.approx(
        (30.0, 10.0, 5.0))
    # a quaternion not of unit length is the same rotation; (0, 0, 0, 0) is none
    x, y, z, w = quaternion(-2.5, 0.2, -0.1)
    assert flu_from_quaternion(2 * x, 2 * y, 2 * z, 2 * w) == pytest.approx((-2.5, -0.2, -0.1))
    with pytest.raises(ValueError, match="not a rotation"):
        flu_from_quaternion(0.0, 0.0, 0.0, 0.0)


def test_interpolated_the_short_way_round_and_none_away_from_the_samples():
    h = AttitudeHistory(max_gap_s=0.1)
    assert h.at(1.0) is None
    assert h.add(1.0, math.pi - 0.1, 0.0, 0.2)
    assert h.add(1.02, -math.pi + 0.1, 0.02, 0.0)  # across +-pi: 0.2 rad to the left
    att = h.at(1.01)
    assert att is not None
    assert abs(math.remainder(att.yaw_rad - math.pi, 2 * math.pi)) == pytest.approx(0.0, abs=1e-9)
    assert (att.pitch_rad, att.roll_rad) == pytest.approx((0.01, 0.1))
    assert h.at(1.02 + 0.09) is not None and h.at(1.02 + 0.11) is None  # past the newest
    assert h.at(1.0 - 0.11) is None
    assert not h.add(1.01, 0.0, 0.0, 0.0)  # older than the newest
    assert not h.add(1.03, math.nan, 0.0, 0.0)
    assert h.add(1.5, 0.0, 0.0, 0.0)  # a hole of 0.48 s
    assert h.at(1.25) is None
    assert h.add(0.2, 0.0, 0.0, 0.0)  # a clock that began again: the history starts over
    assert h.times() == [0.2]
