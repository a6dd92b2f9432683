"""PX4 and ArduPilot over MAVLink 2 (pymavlink), from a companion computer.

ADDRESS is a pymavlink connection string: ``udpin:0.0.0.0:14540`` (PX4 SITL / a companion
link), ``udpin:0.0.0.0:14550``, ``tcp:127.0.0.1:5760``, ``/dev/ttyAMA0,921600``. One link
thread owns the connection; it sends our HEARTBEAT (1 Hz), streams the held velocity set-point
at ``mavlink.setpoint_rate_hz`` (>= 10 Hz: ArduPilot drops a guided velocity after 3 s, PX4
leaves OFFBOARD when set-points stop) and forwards OBSTACLE_DISTANCE messages.

Set-points are SET_POSITION_TARGET_LOCAL_NED in a body frame (BODY_OFFSET_NED for ArduPilot,
BODY_NED for PX4 by default), velocity and yaw rate only. MAVLink's body frame is FRD, looming's
FLU: ``vx = vx``, ``vy = -vy`` (left -> right), ``vz = -vz`` (up -> down), ``yaw_rate =
-yaw_rate`` (counter-clockwise -> clockwise).

Take-off: ArduPilot: GUIDED, arm, MAV_CMD_NAV_TAKEOFF (relative altitude), wait for the height,
stream. PX4: arm, MAV_CMD_NAV_TAKEOFF (AMSL altitude from GLOBAL_POSITION_INT), wait for the
height, stream set-points, then OFFBOARD (PX4 refuses OFFBOARD without a set-point stream).
Land: MAV_CMD_NAV_LAND (ArduPilot falls back to LAND mode), then the stream stops.

Attitude (``mavlink.attitude``, off by default): the autopilot is asked for ATTITUDE at
:data:`ATTITUDE_RATE_HZ` (MAV_CMD_SET_MESSAGE_INTERVAL), each sample is placed on the
monotonic clock by its ``time_boot_ms`` (the offset from the least delayed sample kept: samples
read in one batch arrive together), and :meth:`MavlinkVehicle.attitude_at` gives the attitude at a
frame's time less ``mavlink.camera_latency_s``, interpolated, in FLU (``yaw = -yaw``; pitch
nose up and roll left side up are the same in FRD), or ``None`` without a sample within
:data:`looming.sources.attitude.MAX_GAP_S` of it. The pipeline then takes the camera's rotation
from it instead of the image (docs/pipeline.md, "The vehicle's attitude").
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import time
from collections import deque
from dataclasses import dataclass
from typing import Any

from looming.bounds import param
from looming.errors import LoomingError, require
from looming.sources.attitude import SAMPLES, AttitudeHistory
from looming.types import Attitude, Obstacle
from looming.vehicles._link import LinkedVehicle, VehicleError, next_due
from looming.vehicles.base import VehicleState
from looming.vehicles.obstacle_distance import SECTORS, obstacle_distances_cm

log = logging.getLogger(__name__)

#: velocity and yaw rate only: ignore position (1|2|4), acceleration (64|128|256) and yaw (1024).
TYPE_MASK_VELOCITY_YAW_RATE = 1 | 2 | 4 | 64 | 128 | 256 | 1024
MAV_FRAME_BODY_NED = 8
MAV_FRAME_BODY_OFFSET_NED = 9
MAV_FRAME_BODY_FRD = 12
AUTOPILOT_PX4 = 12
AUTOPILOT_ARDUPILOT = 3
AUTOPILOT_INVALID = 8
ARMED_FLAG = 128          # MAV_MODE_FLAG_SAFETY_ARMED
CUSTOM_MODE_FLAG = 1      # MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
CMD_NAV_LAND, CMD_NAV_TAKEOFF, CMD_DO_SET_MODE, CMD_ARM = 21, 22, 176, 400
CMD_SET_MESSAGE_INTERVAL, MSG_ATTITUDE = 511, 30
RESULT_ACCEPTED, RESULT_IN_PROGRESS = 0, 5
PX4_MAIN_OFFBOARD = 6
ARDUPILOT_GUIDED, ARDUPILOT_LAND = 4, 9
PX4_MODES = {1: "MANUAL", 2: "ALTCTL", 3: "POSCTL", 5: "ACRO", 6: "OFFBOARD", 7: "STABILIZED"}
PX4_AUTO = {1: "AUTO.READY", 2: "AUTO.TAKEOFF", 3: "AUTO.LOITER", 4: "AUTO.MISSION",
            5: "AUTO.RTL", 6: "AUTO.LAND"}
ARDUCOPTER_MODES = {0: "STABILIZE", 2: "ALT_HOLD", 3: "AUTO", 4: "GUIDED", 5: "LOITER",
                    6: "RTL", 9: "LAND", 16: "POSHOLD"}
#: wait this long for the first heartbeat on connect, s.
CONNECT_TIMEOUT_S = 10.0
#: PX4 wants a set-point stream before it accepts OFFBOARD; stream this long first, s.
PX4_PRESTREAM_S = 0.5
#: with ``mavlink.attitude``, ATTITUDE is asked for at this rate, Hz.
ATTITUDE_RATE_HZ = 50.0


@dataclass
class MavlinkConfig:
    """PX4 / ArduPilot over MAVLink 2 (``looming fly --vehicle mavlink``)."""

    autopilot: str = param("auto", "autopilot dialect of modes; auto = from the heartbeat",
                           choices=("auto", "px4", "ardupilot"))
    frame: str = param(
        "auto", "frame of the velocity set-points; auto = body_offset_ned (ArduPilot) or "
        "body_ned (PX4)", choices=("auto", "body_ned", "body_offset_ned"),
    )
    setpoint_rate_hz: float = param(
        20.0, "velocity set-points streamed at this rate (ArduPilot drops a guided velocity "
        "after 3 s, PX4 leaves offboard below 2 Hz)", unit="Hz", lo=10.0, hi=100.0,
    )
    takeoff_alt_m: float = param(1.5, "take-off height above home", unit="m", lo=0.3, hi=50.0)
    takeoff_timeout_s: float = param(20.0, "give up the take-off after this long", unit="s",
                                     lo=0.5, hi=120.0)
    heartbeat_timeout_s: float = param(2.0, "link lost when no heartbeat arrived for this long",
                                       unit="s", lo=0.2, hi=30.0)
    ack_timeout_s: float = param(3.0, "wait this long for a COMMAND_ACK", unit="s",
                                 lo=0.1, hi=30.0)
    camera_hfov_deg: float = param(
        80.0, "horizontal field of view of the camera, spread over the 72 OBSTACLE_DISTANCE "
        "sectors", unit="deg", lo=10.0, hi=180.0,
    )
    obstacle_max_cm: int = param(1000, "OBSTACLE_DISTANCE max_distance; free sectors send "
                                 "max + 1", unit="cm", lo=10, hi=60000)
    obstacle_min_cm: int = param(20, "OBSTACLE_DISTANCE min_distance", unit="cm", lo=1,
                                 hi=60000)
    attitude: bool = param(False, "take the camera's rotation from the autopilot's ATTITUDE "
                           "(asked for at 50 Hz) instead of the image")
    camera_latency_s: float = param(
        0.0, "attitude: a frame arrives this long after it was taken (the attitude is looked "
        "up that much earlier)", unit="s", lo=0.0, hi=1.0)


def mode_name(autopilot: int, custom_mode: int) -> str:
    """The flight mode's name from a HEARTBEAT's ``custom_mode``."""
    if autopilot == AUTOPILOT_PX4:
        main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
        if main == 4:
            return PX4_AUTO.get(sub, f"AUTO.{sub}")
        return PX4_MODES.get(main, str(main))
    return ARDUCOPTER_MODES.get(custom_mode, str(custom_mode))


def mavutil_v2() -> Any:
    """pymavlink's ``mavutil`` speaking MAVLink 2 (``MAVLINK20=1`` before the import)."""
    os.environ["MAVLINK20"] = "1"
    mavutil = require("pymavlink.mavutil", "pymavlink", "mavlink", "The MAVLink vehicle")
    if mavutil.mavlink.WIRE_PROTOCOL_VERSION != "2.0":  # imported earlier as MAVLink 1
        mavutil.set_dialect("ardupilotmega")
    return mavutil


class MavlinkVehicle(LinkedVehicle):
    """A PX4 or ArduPilot vehicle at a pymavlink connection string."""

    name = "mavlink"
    CONFIG = MavlinkConfig

    def __init__(self, address: str = "udpin:0.0.0.0:14540",
                 config: MavlinkConfig | None = None) -> None:
        super().__init__()
        self.address = address
        self.cfg = config or MavlinkConfig()
        self._conn: Any = None
        self._t0 = time.monotonic()
        self.target_system = 1
        self.target_component = 1
        self.autopilot = AUTOPILOT_INVALID
        self._armed = False
        self._custom_mode = 0
        self._last_heard: float | None = None
        self._relative_alt_m = math.nan
        self._alt_amsl_m = math.nan
        self._acks: dict[int, int] = {}
        self._streaming = False
        self._flying = False
        self._next_setpoint = 0.0
        self._next_heartbeat = 0.0
        self._pending_obstacles: list[int] | None = None
        self.obstacle_messages = 0
        # ATTITUDE samples in FLU on the autopilot's clock (its time since boot), and when each
        # kept one was read (monotonic): the clocks' offset
        self.attitudes = AttitudeHistory()
        self._attitude_reads: deque[float] = deque(maxlen=SAMPLES)

    # -- link ------------------------------------------------------------------------------------
    def connect(self) -> None:
        mavutil = mavutil_v2()
        self._mavlink = mavutil.mavlink
        try:
            self._conn = mavutil.mavlink_connection(
                self.address, source_system=255, source_component=191, autoreconnect=True)
        except Exception as exc:  # pymavlink raises many types for a bad string or port
            raise LoomingError(f"cannot open the MAVLink connection '{self.address}': {exc}") \
                from None
        self._start_link("mavlink")
        heard = self._call(lambda: self._wait_for(lambda: self._last_heard is not None,
                                                  CONNECT_TIMEOUT_S), CONNECT_TIMEOUT_S + 2.0)
        if not heard:
            self.close()
            raise VehicleError(f"no autopilot heartbeat on '{self.address}' within "
                               f"{CONNECT_TIMEOUT_S:.0f} s")
        if self.cfg.attitude:
            self._call(self._ask_attitude, 2.0)
        if self.cfg.autopilot == "px4":
            self.autopilot = AUTOPILOT_PX4
        elif self.cfg.autopilot == "ardupilot":
            self.autopilot = AUTOPILOT_ARDUPILOT
        log.info("MAVLink autopilot %d (system %d) on %s, mode %s", self.autopilot,
                 self.target_system, self.address, self.state().mode)

    @property
    def is_px4(self) -> bool:
        return self.autopilot == AUTOPILOT_PX4

    @property
    def frame(self) -> int:
        if self.cfg.frame == "body_ned":
            return MAV_FRAME_BODY_NED
        if self.cfg.frame == "body_offset_ned":
            return MAV_FRAME_BODY_OFFSET_NED
        return MAV_FRAME_BODY_NED if self.is_px4 else MAV_FRAME_BODY_OFFSET_NED

    def _handle(self, msg: Any, now: float) -> None:
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            if msg.autopilot == AUTOPILOT_INVALID:
                return  # a GCS or another companion, not the autopilot
            if self._last_heard is None:
                self.target_system, self.target_component = msg.get_srcSystem(), msg.get_srcComponent()
                if self.cfg.autopilot == "auto":
                    self.autopilot = msg.autopilot
                self._next_heartbeat = 0.0  # answer at once: a udpin link knows its peer now
            if msg.get_srcSystem() != self.target_system:
                return
            self._last_heard = now
            self._armed = bool(msg.base_mode & ARMED_FLAG)
            self._custom_mode = msg.custom_mode
        elif kind == "COMMAND_ACK":
            self._acks[msg.command] = msg.result
        elif kind == "GLOBAL_POSITION_INT":
            self._relative_alt_m = msg.relative_alt / 1000.0
            self._alt_amsl_m = msg.alt / 1000.0
        elif kind == "ATTITUDE" and self.cfg.attitude:
            if msg.get_srcSystem() != self.target_system:
                return
            self._add_attitude(msg.time_boot_ms / 1000.0, msg.yaw, msg.pitch, msg.roll, now)

    def _add_attitude(self, boot_s: float, yaw: float, pitch: float, roll: float,
                      now: float) -> None:
        """Keep one ATTITUDE sample (FRD) taken at ``boot_s`` on the autopilot's clock and read
        at ``now`` (monotonic)."""
        if self.attitudes.add(boot_s, -yaw, pitch, roll):  # FRD -> FLU: the yaw turns
            if len(self.attitudes) == 1:  # the first, or the autopilot's clock began again
                self._attitude_reads.clear()
            self._attitude_reads.append(now - boot_s)  # the newest samples' delays

    def _ask_attitude(self) -> None:
        """Ask for ATTITUDE at ATTITUDE_RATE_HZ (the answer is not waited for: an autopilot
        that refuses may still stream it at its own rate)."""
        self._conn.mav.command_long_send(self.target_system, self.target_component,
                                         CMD_SET_MESSAGE_INTERVAL, 0, MSG_ATTITUDE,
                                         1e6 / ATTITUDE_RATE_HZ, 0, 0, 0, 0, 0)

    def _service(self, timeout_s: float) -> None:
        conn = self._conn
        msg = conn.recv_match(blocking=True, timeout=timeout_s)
        now = time.monotonic()
        for _ in range(200):
            if msg is None:
                break
            self._handle(msg, now)
            msg = conn.recv_match(blocking=False)
        mav = conn.mav
        if now >= self._next_heartbeat:
            mav.heartbeat_send(18, AUTOPILOT_INVALID, 0, 0, 4)  # ONBOARD_CONTROLLER, ACTIVE
            self._next_heartbeat = now + 1.0
        if self._streaming and now >= self._next_setpoint:
            v = self.current_setpoint(now)
            mav.set_position_target_local_ned_send(
                self._boot_ms(now), self.target_system, self.target_component, self.frame,
                TYPE_MASK_VELOCITY_YAW_RATE, 0.0, 0.0, 0.0,
                v.vx_mps, -v.vy_mps, -v.vz_mps,  # FLU -> FRD
                0.0, 0.0, 0.0, 0.0, -v.yaw_rate_radps)
            self.sent_setpoints += 1
            self._next_setpoint = next_due(self._next_setpoint, 1.0 / self.cfg.setpoint_rate_hz,
                                           now)
        if self._pending_obstacles is not None:
            self._send_obstacles(self._pending_obstacles, now)
            self._pending_obstacles = None

    def _boot_ms(self, now: float) -> int:
        return int((now - self._t0) * 1000.0) & 0xFFFFFFFF

    # -- commands (run in the link thread) ------------------------------------------------------
    def _command(self, command: int, *params: float, what: str) -> None:
        """COMMAND_LONG and wait for its COMMAND_ACK (one retransmission); raise if refused."""
        p = [float(x) for x in params] + [0.0] * (7 - len(params))
        for confirmation in (0, 1):
            self._acks.pop(command, None)
            self._conn.mav.command_long_send(self.target_system, self.target_component, command,
                                             confirmation, *p)
            self._wait_for(lambda: self._acks.get(command, RESULT_IN_PROGRESS)
                           != RESULT_IN_PROGRESS, self.cfg.ack_timeout_s)
            result = self._acks.get(command)
            if result is not None and result != RESULT_IN_PROGRESS:
                if result != RESULT_ACCEPTED:
                    raise VehicleError(f"the autopilot refused to {what} (MAV_RESULT {result})")
                return
        raise VehicleError(f"the autopilot did not acknowledge the command to {what} within "
                           f"{self.cfg.ack_timeout_s:.1f} s")

    def _set_mode(self, main: int, sub: int = 0, what: str = "") -> None:
        self._command(CMD_DO_SET_MODE, CUSTOM_MODE_FLAG, main, sub, what=f"switch to {what}")
        wanted = (main << 16) | (sub << 24) if self.is_px4 else main
        if not self._wait_for(lambda: self._custom_mode == wanted, self.cfg.ack_timeout_s):
            log.warning("the autopilot accepted %s but its heartbeat does not show it yet", what)

    def _takeoff(self) -> None:
        alt = self.cfg.takeoff_alt_m
        self._clear_setpoint()
        if self.is_px4:
            self._command(CMD_ARM, 1, what="arm")
            amsl = self._alt_amsl_m - self._relative_alt_m + alt
            self._command(CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan,
                          amsl if math.isfinite(amsl) else math.nan, what="take off")
        else:
            self._set_mode(ARDUPILOT_GUIDED, what="GUIDED")
            self._command(CMD_ARM, 1, what="arm")
            self._command(CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, alt, what="take off")
        if not self._wait_for(lambda: self._relative_alt_m >= 0.9 * alt,
                              self.cfg.takeoff_timeout_s):
            raise VehicleError(f"the vehicle did not reach {alt:g} m within "
                               f"{self.cfg.takeoff_timeout_s:g} s of the take-off command")
        self._streaming = True
        if self.is_px4:
            self._wait_for(lambda: False, PX4_PRESTREAM_S)
            self._set_mode(PX4_MAIN_OFFBOARD, what="OFFBOARD")
        self._flying = True

    def _land(self) -> None:
        self._clear_setpoint()
        try:
            self._command(CMD_NAV_LAND, 0, 0, 0, math.nan, math.nan, math.nan, math.nan,
                          what="land")
        except VehicleError:
            if self.is_px4:
                raise
            self._set_mode(ARDUPILOT_LAND, what="LAND")
        finally:
            self._streaming = False
            self._flying = False

    def _send_obstacles(self, distances: list[int], now: float) -> None:
        cfg = self.cfg
        increment = cfg.camera_hfov_deg / SECTORS
        self._conn.mav.obstacle_distance_send(
            int((now - self._t0) * 1e6), 4, distances,  # MAV_DISTANCE_SENSOR_UNKNOWN
            max(1, int(round(increment))), cfg.obstacle_min_cm, cfg.obstacle_max_cm,
            increment, -cfg.camera_hfov_deg / 2.0 + increment / 2.0, MAV_FRAME_BODY_FRD)
        self.obstacle_messages += 1

    # -- the Vehicle interface -------------------------------------------------------------------
    def takeoff(self) -> None:
        self._call(self._takeoff, self.cfg.takeoff_timeout_s + 6 * self.cfg.ack_timeout_s + 5)

    def land(self) -> None:
        self._call(self._land, 4 * self.cfg.ack_timeout_s + 2)

    def emergency_stop(self) -> None:
        """Force-disarm (MAV_CMD_COMPONENT_ARM_DISARM, param2 21196): the motors stop at once,
        the vehicle falls."""
        self._streaming = False

        def kill() -> None:
            self._conn.mav.command_long_send(self.target_system, self.target_component,
                                             CMD_ARM, 0, 0, 21196, 0, 0, 0, 0, 0)

        self._call(kill, 2.0)

    def report_obstacles(self, obstacles: tuple[Obstacle, ...], width_px: int,
                         speed_mps: float) -> None:
        cfg = self.cfg
        d = obstacle_distances_cm(obstacles, width_px, cfg.camera_hfov_deg, speed_mps,
                                  cfg.obstacle_min_cm, cfg.obstacle_max_cm)
        self._pending_obstacles = [int(x) for x in d]

    def attitude_at(self, t_s: float) -> Attitude | None:
        """The autopilot's attitude at ``t_s`` (monotonic) less ``mavlink.camera_latency_s``,
        interpolated between the samples around it, in FLU; ``None`` with ``mavlink.attitude``
        off or no sample near it (:class:`~looming.sources.attitude.AttitudeHistory`)."""
        if not self.cfg.attitude:
            return None
        offsets = list(self._attitude_reads)
        if not offsets:
            return None
        # the autopilot's clock on the monotonic one: the least delayed sample kept (read in
        # one batch, samples arrive together; over the few seconds kept, the clocks' drift is
        # nothing)
        return self.attitudes.at(t_s - self.cfg.camera_latency_s - min(offsets))

    def state(self) -> VehicleState:
        now = time.monotonic()
        heard = self._last_heard
        return VehicleState(
            link_ok=heard is not None and now - heard <= self.cfg.heartbeat_timeout_s,
            flying=self._flying, armed=self._armed, battery_pct=None, last_heard_s=heard,
            mode=mode_name(self.autopilot, self._custom_mode) if heard is not None else "",
        )

    def close(self) -> None:
        self._stop_link()
        if self._conn is not None:
            with contextlib.suppress(OSError):
                self._conn.close()
            self._conn = None
