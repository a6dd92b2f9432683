"""Analytic collisions and the velocity-tracking model."""

from __future__ import annotations

import math

import pytest

from looming.errors import LoomingError
from looming.sim.dynamics import Dynamics, check_rates
from looming.sim.scenario import DroneSpec, ObstacleSpec
from looming.sim.world import Body, World
from looming.types import Velocity


def test_tree_and_rotated_box_distances() -> None:
    tree = Body.of(ObstacleSpec("tree", (5.0, 0.0), radius_m=0.3, height_m=4.0, name="t"))
    assert tree.distance(5.0, 1.3) == pytest.approx(1.0)
    car = Body.of(ObstacleSpec("car", (5.0, 0.0), size_m=(4.0, 2.0, 1.5), yaw_deg=90.0, name="c"))
    # yaw 90: the length lies along y, so the car is 2 m deep in x and 4 m wide in y
    assert car.distance(3.0, 0.0) == pytest.approx(1.0)
    assert car.distance(5.0, 3.0) == pytest.approx(1.0)
    assert car.distance(5.0, 0.0) < 0
    assert car.max_x_m == pytest.approx(6.0)


def test_world_hits_and_passes() -> None:
    w = World((ObstacleSpec("tree", (5.0, 0.0), radius_m=0.3, height_m=4.0, name="t"),), 0.3)
    assert w.step(4.0, 0.0, 1.0) is None
    assert w.min_clearance_m == pytest.approx(0.4)
    assert w.step(4.5, 0.0, 1.0) == "t"
    w2 = World((ObstacleSpec("tree", (5.0, 0.0), radius_m=0.3, height_m=4.0, name="t"),), 0.3)
    assert w2.step(5.0, 1.0, 1.0) is None and not w2.passed[0]
    assert w2.step(5.7, 1.0, 1.0) is None and w2.passed[0]
    assert w2.step(5.0, 0.0, 5.0) is None  # above the tree's top


def test_first_order_lag_and_limits() -> None:
    spec = DroneSpec(tau_s=0.25, max_accel_mps2=100.0, physics_hz=100.0, wobble_deg=0.0)
    dyn = Dynamics(spec, (0.0, 0.0, 1.0))
    dyn.set_command(Velocity(1.0, 0.0, 0.0, 0.0))
    for _ in range(25):  # one time constant
        st = dyn.step()
    assert st.vx == pytest.approx(1 - math.exp(-1), abs=0.01)
    for _ in range(300):
        st = dyn.step()
    assert st.vx == pytest.approx(1.0, abs=1e-3) and st.x > 2.0
    dyn.set_command(Velocity(10.0, 0.0, 0.0, 0.0))
    for _ in range(500):
        st = dyn.step()
    assert math.hypot(st.vx, st.vy) <= spec.max_speed_mps + 1e-9


def test_body_velocity_follows_yaw() -> None:
    spec = DroneSpec(yaw_deg=90.0, wobble_deg=0.0)
    dyn = Dynamics(spec, (0.0, 0.0, 1.0))
    dyn.set_command(Velocity(1.0, 0.0, 0.0, 0.0))
    for _ in range(600):
        st = dyn.step()
    assert st.vy == pytest.approx(1.0, abs=1e-3) and abs(st.vx) < 1e-6


def test_rates_must_divide() -> None:
    assert check_rates(60.0, 15.0, 20.0) == [4, 3]
    with pytest.raises(LoomingError, match="physics rate"):
        check_rates(50.0, 15.0)
