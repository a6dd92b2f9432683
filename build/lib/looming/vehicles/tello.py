"""DJI Tello / Tello EDU over the Tello SDK text protocol (UDP), our own implementation.

Why not djitellopy: it binds its command and state sockets at import-global level to
``("", 8889)`` and ``("", 8890)`` (every interface, fixed ports, once per process), uses the
same number as local and remote command port, files replies by sender IP in a module-global
dict, and pulls ``opencv-python`` (which breaks the contrib ``cv2``). It cannot be pointed at a
loopback peer on a port of our choosing, nor run twice in one process. The SDK is a small text
protocol, so the adapter speaks it itself:

* commands to ``host:8889`` (``command``, ``streamon``, ``takeoff``, ``land``, ``emergency``,
  ``rc a b c d``); the drone answers ``ok`` / ``error ...`` to the sender's address;
* state lines (``pitch:0;roll:0;...;bat:87;h:0;...``) arrive at local UDP ``state_port``;
* raw H.264 arrives at local UDP ``video_port`` after ``streamon``, decoded with PyAV to BGR.

Non-default local ports are announced with the SDK 3.0 ``port <state> <video>`` command.

``rc a b c d``: a = right (roll), b = forward (pitch), c = up, d = yaw clockwise, each
-100..100. From FLU m/s: ``a = -vy``, ``b = vx``, ``c = vz`` scaled by ``100 /
tello.rc_full_scale_mps``, ``d = -yaw_rate * 100 / tello.rc_full_scale_radps``, rounded and
clamped. The link thread re-sends the held rc at ``tello.rc_rate_hz`` while flying: that is the
keep-alive (the Tello lands by itself after 15 s without a command).
"""

from __future__ import annotations

import logging
import math
import select
import socket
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

DEFAULT_HOST = "192.168.10.1"
DEFAULT_STATE_PORT = 8890
DEFAULT_VIDEO_PORT = 11111
#: the Tello's video datagrams are at most this long; reads use a larger buffer.
VIDEO_DATAGRAM_BYTES = 2048


@dataclass
class TelloConfig:
    """DJI Tello / Tello EDU over the Tello SDK text protocol (``looming fly --vehicle tello``)."""

    command_port: int = param(8889, "the drone's UDP command port (Tello SDK)", lo=1, hi=65535)
    state_port: int = param(8890, "local UDP port for state; not 8890 sends 'port' (SDK 3.0)",
                            lo=1, hi=65535)
    video_port: int = param(11111, "local UDP port for H.264 video; not 11111 sends 'port' (SDK 3.0)",
                            lo=1, hi=65535)
    rc_full_scale_mps: float = param(
        1.0, "speed that an rc stick of 100 stands for; m/s above it are clamped (measure yours)",
        unit="m/s", lo=0.05, hi=10.0,
    )
    rc_full_scale_radps: float = param(1.75, "yaw rate that an rc yaw of 100 stands for",
                                       unit="rad/s", lo=0.05, hi=10.0)
    rc_rate_hz: float = param(20.0, "rc set-points re-sent at this rate (keep-alive: the Tello "
                              "lands after 15 s without a command)", unit="Hz", lo=1.0, hi=50.0)
    response_timeout_s: float = param(7.0, "wait this long for 'ok' to a command (takeoff)",
                                      unit="s", lo=0.1, hi=60.0)
    link_timeout_s: float = param(1.0, "link lost when no state packet arrived for this long",
                                  unit="s", lo=0.1, hi=30.0)


def parse_address(address: str, default_port: int) -> tuple[str, int]:
    """``HOST[:PORT]`` -> ``(host, port)``; raise :class:`LoomingError` on a bad port."""
    host, _, port = address.strip().rpartition(":") if ":" in address else (address, "", "")
    host = host or address.strip()
    if not port:
        return host, default_port
    if not port.isdigit() or not 0 < int(port) < 65536:
        raise LoomingError(f"bad address '{address}': expected HOST or HOST:PORT")
    return host, int(port)


def rc_values(v: Velocity, cfg: TelloConfig) -> tuple[int, int, int, int]:
    """``(a, b, c, d)`` of ``rc a b c d`` for a FLU velocity, each clamped to -100..100."""

    def stick(x: float) -> int:
        return int(max(-100, min(100, round(x))))

    k = 100.0 / cfg.rc_full_scale_mps
    return (stick(-v.vy_mps * k), stick(v.vx_mps * k), stick(v.vz_mps * k),
            stick(-v.yaw_rate_radps * 100.0 / cfg.rc_full_scale_radps))


def parse_state(line: str) -> dict[str, float]:
    """A state line ``key:value;key:value;...`` -> numbers (fields that are not numbers are
    dropped; ``mpry:0,0,0`` is)."""
    out: dict[str, float] = {}
    for item in line.strip().split(";"):
        key, sep, value = item.partition(":")
        if not sep:
            continue
        try:
            out[key.strip()] = float(value)
        except ValueError:
            continue
    return out


class TelloVehicle(LinkedVehicle):
    """A Tello at ``address`` (``HOST[:PORT]``, default ``192.168.10.1:8889``)."""

    name = "tello"
    CONFIG = TelloConfig
    has_camera = True
    #: tries of the first ``command`` (UDP may drop it), and the wait for each, s.
    CONNECT_RETRIES = 3
    CONNECT_TIMEOUT_S = 2.0

    def __init__(self, address: str = DEFAULT_HOST, config: TelloConfig | None = None) -> None:
        super().__init__()
        self.cfg = config or TelloConfig()
        self.host, self.port = parse_address(address or DEFAULT_HOST, self.cfg.command_port)
        self._cmd: socket.socket | None = None
        self._state_sock: socket.socket | None = None
        self._video_sock: socket.socket | None = None
        self._video: LiveVideo | None = None
        self._video_thread: threading.Thread | None = None
        self._replies: list[str] = []
        self._awaiting = False
        self._flying = False
        self._last_state: dict[str, float] = {}
        self._last_heard: float | None = None
        self._next_rc = 0.0
        self.rc_sent = 0

    # -- link ------------------------------------------------------------------------------------
    def connect(self) -> None:
        require("av", "av", "tello", "Tello video")
        cfg = self.cfg
        bind_ip = bind_address(self.host)
        try:
            self._cmd = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self._cmd.bind((bind_ip, 0))
            self._state_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self._state_sock.bind((bind_ip, cfg.state_port))
            self._video_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self._video_sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 21)
            self._video_sock.bind((bind_ip, cfg.video_port))
        except OSError as exc:
            self.close()
            raise LoomingError(f"cannot open the Tello sockets on {bind_ip} (state port "
                               f"{cfg.state_port}, video port {cfg.video_port}): {exc.strerror}; "
                               "set tello.state_port / tello.video_port") from None
        self._start_link("tello")
        try:
            for _ in range(self.CONNECT_RETRIES):
                reply = self._call(lambda: self._command("command", self.CONNECT_TIMEOUT_S),
                                   self.CONNECT_TIMEOUT_S + 3.0)
                if reply == "ok":
                    break
            else:
                raise VehicleError(f"no Tello answered at {self.host}:{self.port} (is this "
                                   "computer on the Tello's Wi-Fi?)")
            if (cfg.state_port, cfg.video_port) != (DEFAULT_STATE_PORT, DEFAULT_VIDEO_PORT):
                self._expect_ok(f"port {cfg.state_port} {cfg.video_port}")
            self._expect_ok("streamon")
        except BaseException:
            self.close()
            raise
        self._video = LiveVideo(f"tello:{self.host}")
        self._video_thread = threading.Thread(target=self._read_video, name="tello-video",
                                              daemon=True)
        self._video_thread.start()
        log.info("Tello at %s:%d connected", self.host, self.port)

    def _expect_ok(self, text: str, timeout_s: float | None = None) -> None:
        t = self.cfg.response_timeout_s if timeout_s is None else timeout_s
        reply = self._call(lambda: self._command(text, t), t + 2.0)
        if reply != "ok":
            raise VehicleError(f"the Tello answered '{reply or 'nothing'}' to '{text}'")

    def _command(self, text: str, timeout_s: float) -> str:
        """In the link thread: send ``text`` and wait for its reply ('' on time-out)."""
        assert self._cmd is not None
        self._replies.clear()
        self._awaiting = True
        try:
            self._cmd.sendto(text.encode("ascii"), (self.host, self.port))
            log.debug("tello <- %s", text)
            self._wait_for(lambda: bool(self._replies), timeout_s)
        finally:
            self._awaiting = False
        return self._replies.pop(0) if self._replies else ""

    def _service(self, timeout_s: float) -> None:
        socks = [s for s in (self._cmd, self._state_sock) if s is not None]
        ready, _, _ = select.select(socks, [], [], timeout_s)
        now = time.monotonic()
        for sock in ready:
            data, _ = sock.recvfrom(2048)
            text = data.decode("ascii", errors="replace").strip()
            self._last_heard = now
            if sock is self._cmd:
                self._replies.append(text)
                log.debug("tello -> %s", text)
            else:
                self._last_state = parse_state(text)
        if self._flying and not self._awaiting and now >= self._next_rc and self._cmd:
            a, b, c, d = rc_values(self.current_setpoint(now), self.cfg)
            self._cmd.sendto(f"rc {a} {b} {c} {d}".encode("ascii"), (self.host, self.port))
            self.rc_sent += 1
            self._next_rc = next_due(self._next_rc, 1.0 / self.cfg.rc_rate_hz, now)

    def _read_video(self) -> None:
        decoder = H264Decoder("tello", "Tello video")
        sock, video = self._video_sock, self._video
        assert sock is not None and video is not None
        sock.settimeout(0.2)
        while not self._stop.is_set():
            try:
                data = sock.recv(VIDEO_DATAGRAM_BYTES)
            except OSError:  # time-out or closed
                continue
            for image in decoder.feed(data):
                video.put(image)

    # -- commands --------------------------------------------------------------------------------
    def takeoff(self) -> None:
        self._clear_setpoint()
        self._expect_ok("takeoff")
        self._flying = True

    def land(self) -> None:
        self._clear_setpoint()
        self._flying = False  # stop the rc stream first: rc during landing is refused
        self._expect_ok("land")

    def emergency_stop(self) -> None:
        """Motors off at once: sent from the calling thread, not queued behind a command."""
        self._flying = False
        if self._cmd is not None:
            self._cmd.sendto(b"emergency", (self.host, self.port))

    def state(self) -> VehicleState:
        now = time.monotonic()
        heard = self._last_heard
        st = self._last_state
        return VehicleState(
            link_ok=heard is not None and now - heard <= self.cfg.link_timeout_s,
            flying=self._flying,
            armed=self._flying,
            battery_pct=st.get("bat"),
            last_heard_s=heard,
            mode="",
        )

    def video_source(self) -> Source | None:
        return self._video

    def close(self) -> None:
        self._stop_link()
        if self._video is not None:
            self._video.close()
        if self._video_thread is not None:
            self._video_thread.join(timeout=1.0)
            self._video_thread = None
        for sock in (self._cmd, self._state_sock, self._video_sock):
            if sock is not None:
                sock.close()
        self._cmd = self._state_sock = self._video_sock = None

    @property
    def height_m(self) -> float:
        """Height from the state (``h``, cm), ``nan`` if unknown."""
        return self._last_state.get("h", math.nan) / 100.0
