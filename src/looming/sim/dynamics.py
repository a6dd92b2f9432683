"""Velocity-tracking vehicle model: the body velocity follows the commanded one with a
first-order lag (time constant ``tau_s``), with acceleration, speed and yaw-rate limits, and the
air's drag toward the wind (a mean wind plus gusts) as a disturbance the loop rejects.

It takes the same :class:`~looming.types.Velocity` (body FLU) that real vehicles take, and
:class:`SimVehicle` is it behind the :class:`~looming.vehicles.base.Vehicle` interface. The physics
rate is separate from the camera and control rates; :func:`check_rates` makes sure it divides.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from looming.errors import LoomingError
from looming.sim.faults import Faults
from looming.sim.scenario import DroneSpec
from looming.types import Attitude, Velocity
from looming.vehicles.base import Vehicle, VehicleState


def check_rates(physics_hz: float, *rates_hz: float) -> list[int]:
    """Physics steps per period of each rate; raises when a rate does not divide the physics rate."""
    steps = []
    for rate in rates_hz:
        n = physics_hz / rate
        if rate <= 0 or n < 1 or abs(n - round(n)) > 1e-9:
            raise LoomingError(
                f"the physics rate {physics_hz:g} Hz must be a whole multiple of {rate:g} Hz "
                "(camera fps and control rate); change drone.physics_hz or camera.fps")
        steps.append(int(round(n)))
    return steps


@dataclass
class DroneState:
    """Position ``(x, y, z)`` m, yaw rad (from x toward y), world velocity m/s, yaw rate rad/s."""

    x: float
    y: float
    z: float
    yaw: float = 0.0
    vx: float = 0.0
    vy: float = 0.0
    vz: float = 0.0
    yaw_rate: float = 0.0
    pitch: float = 0.0  # rad, nose up positive (tilt from acceleration plus wobble)
    roll: float = 0.0  # rad, left side up positive


class Dynamics:
    """First-order velocity tracking, integrated at ``spec.physics_hz``."""

    GRAVITY_MPS2 = 9.81

    def __init__(self, spec: DroneSpec, start: tuple[float, float, float],
                 rng: np.random.Generator | None = None) -> None:
        self.spec = spec
        self.dt_s = 1.0 / spec.physics_hz
        self.state = DroneState(*start, yaw=math.radians(spec.yaw_deg))
        self.command = Velocity()
        self.rng = rng or np.random.default_rng(0)
        self._wobble = [0.0, 0.0]  # pitch, roll, rad (Ornstein-Uhlenbeck)
        self._tilt = [0.0, 0.0]  # pitch, roll from the acceleration, rad
        self._gust = [0.0, 0.0]  # world x, y, m/s (Ornstein-Uhlenbeck)

    def wind(self) -> tuple[float, float]:
        """The wind now (world x, y), m/s: ``wind_mps`` plus the gusts; advances the gusts."""
        s = self.spec
        if s.gust_mps > 0:
            theta = self.dt_s / s.gust_tau_s
            sigma = s.gust_mps * math.sqrt(2 * theta)
            self._gust = [g * (1 - theta) + sigma * float(self.rng.standard_normal())
                          for g in self._gust]
        return (s.wind_mps[0] + self._gust[0], s.wind_mps[1] + self._gust[1])

    def set_command(self, velocity: Velocity) -> None:
        s = self.spec
        self.command = velocity.clamped(s.max_speed_mps, s.max_speed_mps, s.max_yaw_rate_radps)

    def step(self) -> DroneState:
        """Advance one physics step."""
        s, st, cmd, dt = self.spec, self.state, self.command, self.dt_s
        c, sn = math.cos(st.yaw), math.sin(st.yaw)
        # commanded body velocity in the world frame
        tx = c * cmd.vx_mps - sn * cmd.vy_mps
        ty = sn * cmd.vx_mps + c * cmd.vy_mps
        tz = cmd.vz_mps
        k = 1.0 - math.exp(-dt / s.tau_s)
        ax, ay, az = ((tx - st.vx) * k / dt, (ty - st.vy) * k / dt, (tz - st.vz) * k / dt)
        a = math.sqrt(ax * ax + ay * ay + az * az)
        if a > s.max_accel_mps2:
            f = s.max_accel_mps2 / a
            ax, ay, az = ax * f, ay * f, az * f
        if s.drag_per_s > 0 and (s.gust_mps > 0 or s.wind_mps != (0.0, 0.0)):
            wx, wy = self.wind()  # the air drags the body toward its own velocity
            st.vx += s.drag_per_s * (wx - st.vx) * dt
            st.vy += s.drag_per_s * (wy - st.vy) * dt
        st.vx += ax * dt
        st.vy += ay * dt
        st.vz += az * dt
        speed = math.hypot(st.vx, st.vy)
        if speed > s.max_speed_mps:
            st.vx *= s.max_speed_mps / speed
            st.vy *= s.max_speed_mps / speed
        st.yaw_rate += (cmd.yaw_rate_radps - st.yaw_rate) * k
        st.x += st.vx * dt
        st.y += st.vy * dt
        st.z = max(0.0, st.z + st.vz * dt)
        st.yaw += st.yaw_rate * dt
        # attitude: a quadrotor tilts to accelerate (nose down to speed up), and wobbles
        a_fwd = c * ax + sn * ay
        a_left = -sn * ax + c * ay
        if s.wobble_deg > 0:
            theta = dt / s.wobble_tau_s
            sigma = math.radians(s.wobble_deg) * math.sqrt(2 * theta)
            self._wobble = [w * (1 - theta) + sigma * float(self.rng.standard_normal())
                            for w in self._wobble]
        # the attitude loop follows the tilt the acceleration needs with its own lag
        ka = 1.0 - math.exp(-dt / s.attitude_tau_s)
        self._tilt[0] += (-math.atan2(a_fwd, self.GRAVITY_MPS2) - self._tilt[0]) * ka
        self._tilt[1] += (-math.atan2(a_left, self.GRAVITY_MPS2) - self._tilt[1]) * ka
        st.pitch = self._tilt[0] + self._wobble[0]
        st.roll = self._tilt[1] + self._wobble[1]
        return st


class SimVehicle(Vehicle):
    """The simulated drone as a :class:`~looming.vehicles.base.Vehicle`: its :class:`Dynamics`,
    stepped by the simulation (:meth:`step`), with the pose history the camera renders from.

    It is already in the air (``takeoff`` does nothing). ``land`` descends at
    :attr:`LAND_MPS` from where it is. While a ``link`` fault lasts it reports the link lost and
    receives nothing; like a real flight controller it then holds its last set-point for
    :attr:`HOLD_S` and hovers after that (PX4's offboard loss, the AR.Drone's watchdog). A landing
    requested while the link is down reaches it when the link is back (the loop's land command is
    repeated like a ROS node's).
    """

    name = "sim"
    #: descent rate when landing, m/s.
    LAND_MPS = 0.5
    #: without a command for this long the vehicle hovers by itself, s.
    HOLD_S = 0.5
    #: pose rows kept for the camera's blur renders and latency.
    HISTORY = 32

    def __init__(self, dynamics: Dynamics, faults: Faults | None = None,
                 history: int = HISTORY) -> None:
        self.dyn = dynamics
        self.faults = faults
        self.t_s = 0.0
        self.link_ok = True
        self.landing = False
        self._land_pending = False
        self._last_command_s = 0.0
        #: ``(t_s, velocity)`` each time the set-point the vehicle received changed
        self.received: list[tuple[float, Velocity]] = []
        st = dynamics.state
        self.history: deque[tuple[float, ...]] = deque(
            [(0.0, st.x, st.y, st.z, st.yaw, st.pitch, st.roll)], maxlen=max(2, history))

    def connect(self) -> None:
        pass

    def takeoff(self) -> None:
        pass

    def land(self) -> None:
        if not self.link_ok:
            self._land_pending = True
            return
        self._start_landing()

    def _start_landing(self) -> None:
        self.landing, self._land_pending = True, False
        self.dyn.set_command(Velocity(0.0, 0.0, -self.LAND_MPS, 0.0))

    def emergency_stop(self) -> None:
        self._start_landing()

    def send_velocity(self, velocity: Velocity) -> None:
        if not self.link_ok or self.landing:
            return
        self.dyn.set_command(velocity)
        self._last_command_s = self.t_s
        if not self.received or self.received[-1][1] != velocity:
            self.received.append((round(self.t_s, 4), velocity))

    def state(self) -> VehicleState:
        return VehicleState(link_ok=self.link_ok, flying=self.dyn.state.z > 0.0, mode="sim")

    def attitude_at(self, t_s: float) -> Attitude | None:
        """The body's attitude at ``t_s`` (the pose kept nearest before it), as a flight
        controller's estimate would give it: the camera mount's vibration is not in it;
        ``None`` while the link is down (no telemetry)."""
        if not self.link_ok:
            return None
        _, _, _, yaw, pitch, roll = self.pose_at(t_s)
        return Attitude(yaw, pitch, roll)

    def step(self, t_s: float) -> DroneState:
        """Advance the physics one step, to ``t_s``."""
        st = self.dyn.step()
        self.t_s = t_s
        self.history.append((t_s, st.x, st.y, st.z, st.yaw, st.pitch, st.roll))
        if self.faults is not None and self.faults.has("link"):
            self.link_ok = self.faults.active("link", t_s) is None
            if self.link_ok and self._land_pending:
                self._start_landing()
            elif (not self.link_ok and not self.landing
                  and t_s - self._last_command_s >= self.HOLD_S):
                self.dyn.set_command(Velocity())
        return st

    def pose_at(self, t_s: float) -> tuple[float, ...]:
        """The pose ``(x, y, z, yaw, pitch, roll)`` at ``t_s`` (the nearest earlier step kept)."""
        for row in reversed(self.history):
            if row[0] <= t_s + 1e-9:
                return row[1:]
        return self.history[0][1:]
