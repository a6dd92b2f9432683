"""Parrot AR.Drone 2.0, the thesis's drone, over its own protocols (AR.Drone SDK 2.0).

* **AT commands**, UDP ``at_port`` (5556): ``AT*NAME=<seq>,<args>\\r`` with a sequence number
  that grows by one per command (the drone ignores older ones; 1 restarts the count). Floats
  travel as the signed 32-bit integer with the same IEEE-754 bits (``-0.8`` -> ``-1085485875``).
  The link thread sends, ``ardrone.pcmd_rate_hz`` (30) times a second, one datagram holding
  ``AT*REF`` (take-off bit 9 set = be flying, clear = land; emergency bit 8), ``AT*PCMD``
  (flag 1 = progressive command, 0 = hover; roll, pitch, gaz, yaw as fractions of the drone's
  limits) and, twice a second or when navdata reports a communication problem, ``AT*COMWDG``.
* **navdata**, UDP ``navdata_port`` (5554): we send ``01 00 00 00`` to start (and every second
  as a keep-alive), then ask for demo navdata (``AT*CONFIG=..,"general:navdata_demo","TRUE"``).
  Packets start with ``0x55667788`` (or ``0x55667789``), the state word (bit 0 flying, bit 30 communication
  watchdog, bit 31 emergency), then options (tag 0: demo: control state, battery %, angles,
  altitude mm, speeds); the checksum option (tag 0xFFFF) is verified.
* **video**, TCP ``video_port`` (5555): H.264 frames, each behind a 64-byte PaVE header
  (``PaVE``, version, codec, header size, payload size, sizes, frame number, timestamp, frame
  type, ...), decoded with PyAV to BGR.

PCMD from FLU m/s: ``roll = -vy / full_tilt`` (negative roll flies left), ``pitch = -vx /
full_tilt`` (negative pitch, nose down, flies forward), ``gaz = vz / full_vz``, ``yaw =
-yaw_rate / full_yaw`` (positive yaw turns right), each in [-1, 1]; beyond a full tilt the
horizontal pair is scaled together, keeping the direction (:func:`tilt_fractions`).
"""

from __future__ import annotations

import logging
import math
import select
import socket
import struct
import threading
import time
from dataclasses import dataclass

from looming.bounds import param
from looming.errors import LoomingError, require
from looming.sources.base import Source
from looming.types import Velocity
from looming.vehicles._link import LinkedVehicle, VehicleError, bind_address, next_due
from looming.vehicles._video import H264Decoder, LiveVideo
from looming.vehicles.base import VehicleState

log = logging.getLogger(__name__)

DEFAULT_HOST = "192.168.1.1"
REF_BASE = (1 << 18) | (1 << 20) | (1 << 22) | (1 << 24) | (1 << 28)  # 290717696: always set
REF_TAKEOFF = 1 << 9
REF_EMERGENCY = 1 << 8
NAVDATA_HEADERS = (0x55667788, 0x55667789)  # the second from later firmware
STATE_FLYING = 1 << 0
STATE_COM_WATCHDOG = 1 << 30
STATE_EMERGENCY = 1 << 31
NAVDATA_START = b"\x01\x00\x00\x00"
PAVE_HEADER = struct.Struct("<4sBBHIHHHHIIBBBBIIHBBBB2sI12s")  # 64 bytes
#: COMWDG at least this often, s.
COMWDG_PERIOD_S = 0.5
#: navdata keep-alive (the start packet) this often, s.
NAVDATA_KEEPALIVE_S = 1.0


@dataclass
class ArdroneConfig:
    """Parrot AR.Drone 2.0 over AT commands, navdata and PaVE video (``--vehicle ardrone``); its
    m/s-to-tilt scale serves ardrone_autonomy (``ros1``) too."""

    at_port: int = param(5556, "the drone's UDP port for AT commands", lo=1, hi=65535)
    navdata_port: int = param(5554, "the drone's UDP navdata port", lo=1, hi=65535)
    video_port: int = param(5555, "the drone's TCP video port (PaVE-framed H.264)", lo=1,
                            hi=65535)
    pcmd_rate_hz: float = param(30.0, "AT*PCMD re-sent at this rate (the SDK's 30 Hz)",
                                unit="Hz", lo=5.0, hi=100.0)
    full_tilt_mps: float = param(
        2.0, "speed that a full tilt (PCMD or cmd_vel 1.0, euler_angle_max) stands for; chosen, "
        "measure your drone", unit="m/s", lo=0.1, hi=10.0,
    )
    full_vz_mps: float = param(0.7, "climb rate of PCMD gaz 1.0 (control_vz_max 700 mm/s)",
                               unit="m/s", lo=0.1, hi=2.0)
    full_yaw_radps: float = param(1.75, "yaw rate of PCMD yaw 1.0 (control_yaw 100 deg/s)",
                                  unit="rad/s", lo=0.1, hi=6.0)
    navdata_timeout_s: float = param(1.0, "link lost when no navdata arrived for this long",
                                     unit="s", lo=0.1, hi=30.0)
    takeoff_timeout_s: float = param(8.0, "give up the take-off when navdata does not say "
                                     "flying within this long", unit="s", lo=0.5, hi=60.0)


def float_bits(x: float) -> int:
    """The AT-command encoding of a float: the int32 with the same IEEE-754 bits."""
    return int(struct.unpack("<i", struct.pack("<f", x))[0])


def tilt_fractions(v: Velocity, cfg: ArdroneConfig) -> tuple[float, float, float, float]:
    """A FLU body velocity as AR.Drone command fractions in [-1, 1]: ``(forward, left, up,
    yaw left)``, each a share of the drone's limit (``cfg.full_tilt_mps``, ``full_vz_mps``,
    ``full_yaw_radps``). The one m/s-to-tilt conversion of the AR.Drone (AT*PCMD here, and
    ardrone_autonomy's ``cmd_vel`` in :mod:`looming.vehicles.ros.ros1_link`).

    Beyond a full tilt the horizontal pair is scaled down together, so the drone still flies in
    the commanded direction (clamping each axis would turn a sidestep of an obstacle toward it).
    """
    fx = v.vx_mps / cfg.full_tilt_mps
    fy = v.vy_mps / cfg.full_tilt_mps
    norm = math.hypot(fx, fy)
    if norm > 1.0:
        fx, fy = fx / norm, fy / norm
    return (_unit(fx), _unit(fy), _unit(v.vz_mps / cfg.full_vz_mps),
            _unit(v.yaw_rate_radps / cfg.full_yaw_radps))


def _unit(x: float) -> float:
    return max(-1.0, min(1.0, x))


def pcmd_args(v: Velocity, cfg: ArdroneConfig) -> tuple[int, float, float, float, float]:
    """``(flag, roll, pitch, gaz, yaw)`` of AT*PCMD for a FLU velocity (flag 0 = hover)."""
    fx, fy, fz, fyaw = tilt_fractions(v, cfg)
    roll, pitch, gaz, yaw = -fy, -fx, fz, -fyaw
    flag = 1 if any((roll, pitch, gaz, yaw)) else 0
    return flag, roll, pitch, gaz, yaw


@dataclass(frozen=True)
class Navdata:
    """The parts of a navdata packet we use."""

    state: int
    sequence: int
    ctrl_state: int = 0
    battery_pct: float | None = None
    altitude_m: float | None = None

    @property
    def flying(self) -> bool:
        return bool(self.state & STATE_FLYING)

    @property
    def emergency(self) -> bool:
        return bool(self.state & STATE_EMERGENCY)


def parse_navdata(data: bytes) -> Navdata | None:
    """A navdata packet, or ``None`` if it is not one (bad header or checksum)."""
    if len(data) < 16:
        return None
    header, state, sequence, _vision = struct.unpack_from("<IIII", data, 0)
    if header not in NAVDATA_HEADERS:
        return None
    offset, nav = 16, Navdata(state, sequence)
    while offset + 4 <= len(data):
        tag, size = struct.unpack_from("<HH", data, offset)
        if size < 4 or offset + size > len(data):
            return None
        if tag == 0xFFFF:
            (checksum,) = struct.unpack_from("<I", data, offset + 4)
            if checksum != sum(data[:offset]) & 0xFFFFFFFF:
                return None
            break
        if tag == 0 and size >= 4 + 24:
            ctrl, bat, _theta, _phi, _psi, alt_mm = struct.unpack_from("<IIfffi", data, offset + 4)
            nav = Navdata(state, sequence, ctrl, float(bat), alt_mm / 1000.0)
        offset += size
    return nav


class ArdroneVehicle(LinkedVehicle):
    """An AR.Drone 2.0 at ``address`` (its IP, default ``192.168.1.1``; ports from the config)."""

    name = "ardrone"
    CONFIG = ArdroneConfig
    has_camera = True
    #: wait this long for the first navdata on connect, s.
    CONNECT_TIMEOUT_S = 3.0

    def __init__(self, address: str = DEFAULT_HOST, config: ArdroneConfig | None = None) -> None:
        super().__init__()
        self.host = (address or DEFAULT_HOST).strip()
        self.cfg = config or ArdroneConfig()
        self._at: socket.socket | None = None
        self._nav: socket.socket | None = None
        self._seq = 0
        self._ref = REF_BASE
        self._emergency_requested = False
        self._navdata: Navdata | None = None
        self._last_heard: float | None = None
        self._next_pcmd = 0.0
        self._next_comwdg = 0.0
        self._next_keepalive = 0.0
        self._pending: list[str] = []
        self._video: LiveVideo | None = None
        self._video_thread: threading.Thread | None = None
        self._video_sock: socket.socket | None = None
        self.pcmd_sent = 0

    # -- AT commands -------------------------------------------------------------------------------
    def _at_command(self, name: str, *args: int | str) -> str:
        self._seq += 1
        tail = "".join(f",{a}" for a in args)
        return f"AT*{name}={self._seq}{tail}\r"

    def _send(self, commands: list[str]) -> None:
        if self._at is not None and commands:
            self._at.sendto("".join(commands).encode("ascii"), (self.host, self.cfg.at_port))

    # -- link ------------------------------------------------------------------------------------
    def connect(self) -> None:
        require("av", "av", "ardrone", "AR.Drone video")
        cfg = self.cfg
        try:
            self._at = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self._nav = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self._nav.bind((bind_address(self.host), 0))
        except OSError as exc:
            self.close()
            raise LoomingError(f"cannot open the AR.Drone sockets: {exc.strerror}") from None
        self._start_link("ardrone")
        heard = self._call(lambda: self._wait_for(lambda: self._navdata is not None,
                                                  self.CONNECT_TIMEOUT_S),
                           self.CONNECT_TIMEOUT_S + 2.0)
        if not heard:
            self.close()
            raise VehicleError(f"no AR.Drone navdata from {self.host}:{cfg.navdata_port} (is "
                               "this computer on the drone's Wi-Fi?)")
        self._call(lambda: self._pending.extend([
            self._at_command("CONFIG", '"general:navdata_demo"', '"TRUE"'),
            self._at_command("CTRL", 5, 0)]), 2.0)  # ACK_CONTROL_MODE: clear the ack bit
        try:
            self._video_sock = socket.create_connection((self.host, cfg.video_port), timeout=3.0)
        except OSError as exc:
            self.close()
            raise VehicleError(f"cannot open the AR.Drone video at {self.host}:"
                               f"{cfg.video_port}: {exc.strerror}") from None
        self._video = LiveVideo(f"ardrone:{self.host}")
        self._video_thread = threading.Thread(target=self._read_video, name="ardrone-video",
                                              daemon=True)
        self._video_thread.start()
        log.info("AR.Drone at %s connected", self.host)

    def _service(self, timeout_s: float) -> None:
        assert self._nav is not None
        now = time.monotonic()
        if now >= self._next_keepalive:
            self._nav.sendto(NAVDATA_START, (self.host, self.cfg.navdata_port))
            self._next_keepalive = now + NAVDATA_KEEPALIVE_S
        ready, _, _ = select.select([self._nav], [], [], timeout_s)
        now = time.monotonic()
        if ready:
            data, _ = self._nav.recvfrom(4096)
            nav = parse_navdata(data)
            if nav is not None:
                self._navdata, self._last_heard = nav, now
        if now < self._next_pcmd and not self._pending:
            return
        ref = self._ref
        if self._emergency_requested:
            if self._navdata is not None and self._navdata.emergency:
                self._emergency_requested = False
            else:
                ref |= REF_EMERGENCY
        commands = self._pending
        self._pending = []
        commands.append(self._at_command("REF", ref))
        flag, roll, pitch, gaz, yaw = pcmd_args(self.current_setpoint(now), self.cfg)
        if not self._ref & REF_TAKEOFF:
            flag, roll, pitch, gaz, yaw = 0, 0.0, 0.0, 0.0, 0.0
        commands.append(self._at_command("PCMD", flag, *(float_bits(x) for x in
                                                         (roll, pitch, gaz, yaw))))
        self.pcmd_sent += 1
        watchdog = self._navdata is not None and bool(self._navdata.state & STATE_COM_WATCHDOG)
        if watchdog or now >= self._next_comwdg:
            commands.append(self._at_command("COMWDG"))
            self._next_comwdg = now + COMWDG_PERIOD_S
        self._send(commands)
        self._next_pcmd = next_due(self._next_pcmd, 1.0 / self.cfg.pcmd_rate_hz, now)

    def _read_video(self) -> None:
        decoder = H264Decoder("ardrone", "AR.Drone video")
        sock, video = self._video_sock, self._video
        assert sock is not None and video is not None
        sock.settimeout(0.2)
        buffer = bytearray()
        while not self._stop.is_set():
            try:
                chunk = sock.recv(65536)
            except TimeoutError:
                continue
            except OSError:
                break
            if not chunk:
                break
            buffer += chunk
            for payload in split_pave(buffer):
                for image in decoder.decode_packet(payload):
                    video.put(image)

    # -- commands ----------------------------------------------------------------------------------
    def _flying(self) -> bool:
        return self._navdata is not None and self._navdata.flying

    def takeoff(self) -> None:
        def go() -> bool:
            self._clear_setpoint()
            if not self._flying():
                self._pending.append(self._at_command("FTRIM"))  # flat trim, on the ground
            self._ref = REF_BASE | REF_TAKEOFF
            return self._wait_for(self._flying, self.cfg.takeoff_timeout_s)

        if not self._call(go, self.cfg.takeoff_timeout_s + 2.0):
            self._ref = REF_BASE
            raise VehicleError(f"the AR.Drone did not report flying within "
                               f"{self.cfg.takeoff_timeout_s:g} s of the take-off command")

    def land(self) -> None:
        def go() -> bool:
            self._clear_setpoint()
            self._ref = REF_BASE
            return self._wait_for(lambda: not self._flying(), self.cfg.takeoff_timeout_s)

        if not self._call(go, self.cfg.takeoff_timeout_s + 2.0):
            raise VehicleError("the AR.Drone did not report landed after the land command")

    def emergency_stop(self) -> None:
        """Cut the motors: AT*REF with the emergency bit until navdata shows the emergency."""
        self._ref = REF_BASE
        self._emergency_requested = True

    def state(self) -> VehicleState:
        now = time.monotonic()
        nav, heard = self._navdata, self._last_heard
        return VehicleState(
            link_ok=heard is not None and now - heard <= self.cfg.navdata_timeout_s,
            flying=bool(nav and nav.flying), armed=bool(nav and nav.flying),
            battery_pct=nav.battery_pct if nav else None, last_heard_s=heard,
            mode=f"ctrl {nav.ctrl_state >> 16}" if nav else "",
        )

    def video_source(self) -> Source | None:
        return self._video

    def close(self) -> None:
        self._stop_link()
        if self._video is not None:
            self._video.close()
        for sock in (self._at, self._nav, self._video_sock):
            if sock is not None:
                sock.close()
        if self._video_thread is not None:
            self._video_thread.join(timeout=1.0)
            self._video_thread = None
        self._at = self._nav = self._video_sock = None


def split_pave(buffer: bytearray) -> list[bytes]:
    """Take the complete PaVE frames out of ``buffer`` (in place); their H.264 payloads.

    Bytes before a ``PaVE`` signature are dropped (resynchronisation after a broken frame).
    """
    out: list[bytes] = []
    while True:
        start = buffer.find(b"PaVE")
        if start < 0:
            del buffer[: max(0, len(buffer) - 3)]
            return out
        if start:
            del buffer[:start]
        if len(buffer) < PAVE_HEADER.size:
            return out
        fields = PAVE_HEADER.unpack_from(buffer, 0)
        header_size, payload_size = fields[3], fields[4]
        if header_size < PAVE_HEADER.size:
            del buffer[:4]
            continue
        end = header_size + payload_size
        if len(buffer) < end:
            return out
        out.append(bytes(buffer[header_size:end]))
        del buffer[:end]
