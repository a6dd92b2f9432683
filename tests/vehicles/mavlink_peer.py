"""A PX4 or ArduPilot vehicle on 127.0.0.1, played by pymavlink (MAVLink 2).

It sends HEARTBEAT (10 Hz, with armed flag and custom mode) and GLOBAL_POSITION_INT, and
answers COMMAND_LONG with COMMAND_ACK as the autopilot would: DO_SET_MODE, ARM_DISARM,
NAV_TAKEOFF (climbs at 5 m/s), NAV_LAND, SET_MESSAGE_INTERVAL (for ATTITUDE: then streamed at
that rate, ``attitude`` as (roll, pitch, yaw) in FRD radians, until ``attitude_on`` is
cleared). Like PX4 it refuses OFFBOARD without a set-point
stream and leaves OFFBOARD when set-points stop for 0.5 s; like ArduPilot it refuses a take-off
outside GUIDED or disarmed and drops a guided velocity 3 s after the last one. It records every
SET_POSITION_TARGET_LOCAL_NED, OBSTACLE_DISTANCE, COMMAND_LONG and GCS HEARTBEAT with its
arrival time.
"""

from __future__ import annotations

import math
import os
import threading
import time
from dataclasses import dataclass

os.environ["MAVLINK20"] = "1"
from peerkit import free_port  # noqa: E402
from pymavlink import mavutil  # noqa: E402

m = mavutil.mavlink
PX4_OFFBOARD = 6 << 16
PX4_LOITER = (4 << 16) | (3 << 24)
PX4_LAND = (4 << 16) | (6 << 24)
AP_GUIDED, AP_LAND, AP_STABILIZE = 4, 9, 0


@dataclass
class Setpoint:
    t: float
    frame: int
    type_mask: int
    vx: float
    vy: float
    vz: float
    yaw_rate: float


class MavlinkPeer:
    def __init__(self, autopilot: str = "px4") -> None:
        self.port = free_port()
        self.px4 = autopilot == "px4"
        self.conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{self.port}",
                                               source_system=1, source_component=1)
        self.armed = False
        self.custom_mode = PX4_LOITER if self.px4 else AP_STABILIZE
        self.alt_m = 0.0
        self.target_alt_m = 0.0
        self.setpoints: list[Setpoint] = []
        self.obstacles: list[tuple[float, object]] = []
        self.commands: list[tuple[float, int, tuple[float, ...]]] = []
        self.events: list[tuple[float, str]] = []
        self.gcs_heartbeats = 0
        self.attitude = (0.0, 0.0, 0.0)  # roll, pitch, yaw (FRD, rad)
        self.attitude_on = True
        self.attitude_period_s = 0.0  # 0: not asked for
        self.boot = time.monotonic() - 100.0  # the autopilot booted 100 s ago
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    @property
    def address(self) -> str:
        return f"udpin:127.0.0.1:{self.port}"

    @property
    def mode(self) -> int:
        return self.custom_mode

    def _ack(self, command: int, result: int) -> None:
        self.conn.mav.command_ack_send(command, result)

    def _on_command(self, msg) -> None:  # type: ignore[no-untyped-def]
        now = time.monotonic()
        params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6,
                  msg.param7)
        self.commands.append((now, msg.command, params))
        ok, denied = m.MAV_RESULT_ACCEPTED, m.MAV_RESULT_DENIED
        if msg.command == m.MAV_CMD_DO_SET_MODE:
            if self.px4:
                mode = (int(msg.param2) << 16) | (int(msg.param3) << 24)
                recent = self.setpoints and now - self.setpoints[-1].t < 0.5
                if mode == PX4_OFFBOARD and not recent:
                    return self._ack(msg.command, denied)
            else:
                mode = int(msg.param2)
            self.custom_mode = mode
            self.events.append((now, f"mode {mode}"))
            return self._ack(msg.command, ok)
        if msg.command == m.MAV_CMD_COMPONENT_ARM_DISARM:
            self.armed = msg.param1 == 1
            return self._ack(msg.command, ok)
        if msg.command == m.MAV_CMD_NAV_TAKEOFF:
            if not self.armed or (not self.px4 and self.custom_mode != AP_GUIDED):
                return self._ack(msg.command, denied)
            # PX4: param7 is AMSL (home at 100 m here), NaN = default 2.5 m; ArduPilot: relative
            if self.px4:
                self.target_alt_m = 2.5 if math.isnan(msg.param7) else msg.param7 - 100.0
            else:
                self.target_alt_m = msg.param7
            self.events.append((now, f"takeoff {self.target_alt_m:.2f}"))
            return self._ack(msg.command, ok)
        if msg.command == m.MAV_CMD_NAV_LAND:
            self.custom_mode = PX4_LAND if self.px4 else AP_LAND
            self.target_alt_m = 0.0
            self.events.append((now, "land"))
            return self._ack(msg.command, ok)
        if msg.command == m.MAV_CMD_SET_MESSAGE_INTERVAL and int(msg.param1) == 30:
            self.attitude_period_s = msg.param2 / 1e6 if msg.param2 > 0 else 0.0
            return self._ack(msg.command, ok)
        return self._ack(msg.command, m.MAV_RESULT_UNSUPPORTED)

    def _run(self) -> None:
        next_hb = next_att = 0.0
        last = time.monotonic()
        while not self._stop.is_set():
            msg = self.conn.recv_match(blocking=True, timeout=0.01)
            while msg is not None:
                kind = msg.get_type()
                now = time.monotonic()
                if kind == "SET_POSITION_TARGET_LOCAL_NED":
                    self.setpoints.append(Setpoint(now, msg.coordinate_frame, msg.type_mask,
                                                   msg.vx, msg.vy, msg.vz, msg.yaw_rate))
                elif kind == "OBSTACLE_DISTANCE":
                    self.obstacles.append((now, msg))
                elif kind == "COMMAND_LONG":
                    self._on_command(msg)
                elif kind == "HEARTBEAT":
                    self.gcs_heartbeats += 1
                msg = self.conn.recv_match(blocking=False)
            now = time.monotonic()
            dt, last = now - last, now
            # climb / descend towards the target at 5 m/s
            step = 5.0 * dt
            self.alt_m += max(-step, min(step, self.target_alt_m - self.alt_m))
            if self.custom_mode in (PX4_LAND, AP_LAND) and self.alt_m <= 0.01:
                self.armed = False
            if self.setpoints:
                silent = now - self.setpoints[-1].t
                if self.px4 and self.custom_mode == PX4_OFFBOARD and silent > 0.5:
                    self.custom_mode = PX4_LOITER
                    self.events.append((now, "offboard lost"))
                if not self.px4 and self.custom_mode == AP_GUIDED and silent > 3.0 \
                        and not any(e == "velocity timeout" for _, e in self.events[-1:]):
                    self.events.append((now, "velocity timeout"))
            if now >= next_hb:
                base = m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (m.MAV_MODE_FLAG_SAFETY_ARMED
                                                             if self.armed else 0)
                self.conn.mav.heartbeat_send(
                    m.MAV_TYPE_QUADROTOR,
                    m.MAV_AUTOPILOT_PX4 if self.px4 else m.MAV_AUTOPILOT_ARDUPILOTMEGA,
                    base, self.custom_mode, m.MAV_STATE_ACTIVE)
                self.conn.mav.global_position_int_send(
                    int(now * 1000) & 0xFFFFFFFF, 473977420, 85455940,
                    int((100.0 + self.alt_m) * 1000), int(self.alt_m * 1000), 0, 0, 0, 0)
                next_hb = now + 0.1
            if self.attitude_period_s > 0 and self.attitude_on and now >= next_att:
                roll, pitch, yaw = self.attitude
                self.conn.mav.attitude_send(int((now - self.boot) * 1000) & 0xFFFFFFFF,
                                            roll, pitch, yaw, 0.0, 0.0, 0.0)
                next_att = now + self.attitude_period_s

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1.0)
        self.conn.close()
