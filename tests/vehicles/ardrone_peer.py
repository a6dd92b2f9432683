"""An AR.Drone 2.0 on 127.0.0.1: AT commands on UDP, navdata on UDP, PaVE-framed H.264 on TCP.

It checks AT sequence numbers as the drone does (older ones are ignored, 1 restarts), decodes
the float-as-int arguments of AT*PCMD, follows AT*REF (take-off bit: fly; clear: land;
emergency bit: motors off), sets the communication-watchdog bit when no AT command came for
0.25 s, and streams demo navdata (with checksum) at 30 Hz to whoever sent ``01 00 00 00``.
Video clients get each H.264 access unit behind a 64-byte PaVE header at the clip's rate.
It records every AT command with its arrival time.
"""

from __future__ import annotations

import socket
import struct
import threading
import time

from peerkit import free_port

REF_TAKEOFF, REF_EMERGENCY = 1 << 9, 1 << 8
PAVE = struct.Struct("<4sBBHIHHHHIIBBBBIIHBBBB2sI12s")


def int_float(i: int) -> float:
    return struct.unpack("<f", struct.pack("<i", i))[0]


def pave(unit: bytes, number: int, width: int, height: int, fps: float) -> bytes:
    nal_types = {b & 0x1F for b in (unit[i + 3] for i in range(len(unit) - 4)
                                     if unit[i:i + 3] == b"\x00\x00\x01")}
    frame_type = 1 if 5 in nal_types or 7 in nal_types else 3  # IDR / P
    header = PAVE.pack(b"PaVE", 2, 4, 64, len(unit), width, height, width, height, number,
                       int(number * 1000 / fps), 1, 0, frame_type, 0, 0, 0, 0, 1, 0, 0, 0,
                       b"\0\0", len(unit), b"\0" * 12)
    return header + unit


class ArdronePeer:
    def __init__(self, video_units: list[bytes] | None = None, size: tuple[int, int] = (320, 240),
                 fps: float = 30.0) -> None:
        self.at_port, self.navdata_port = free_port(), free_port()
        self.video_port = free_port(socket.SOCK_STREAM)
        self.at = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.at.bind(("127.0.0.1", self.at_port))
        self.at.settimeout(0.02)
        self.nav = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.nav.bind(("127.0.0.1", self.navdata_port))
        self.nav.settimeout(0.02)
        self.tcp = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.tcp.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.tcp.bind(("127.0.0.1", self.video_port))
        self.tcp.listen(1)
        self.tcp.settimeout(0.1)
        self.video_units, self.size, self.fps = video_units or [], size, fps
        self.commands: list[tuple[float, str, int, list[str]]] = []
        self.pcmd: list[tuple[float, int, tuple[float, float, float, float]]] = []
        self.ignored = 0
        self.flying = False
        self.emergency = False
        self.navdata_demo = False
        self.client: tuple[str, int] | None = None
        self.video_done = threading.Event()
        self._last_seq = 0
        self._last_at = 0.0
        self._stop = threading.Event()
        self._threads = [threading.Thread(target=f, daemon=True)
                         for f in (self._serve_at, self._serve_nav, self._serve_video)]
        for t in self._threads:
            t.start()

    def names(self) -> list[str]:
        return [name for _, name, _, _ in self.commands]

    def refs(self) -> list[int]:
        return [int(args[0]) for _, name, _, args in self.commands if name == "REF"]

    def _serve_at(self) -> None:
        while not self._stop.is_set():
            try:
                data, _ = self.at.recvfrom(2048)
            except OSError:
                continue
            now = time.monotonic()
            self._last_at = now
            for text in data.decode("ascii").split("\r"):
                if not text.startswith("AT*"):
                    continue
                name, _, rest = text[3:].partition("=")
                fields = rest.split(",")
                seq, args = int(fields[0]), fields[1:]
                if seq <= self._last_seq and seq != 1:
                    self.ignored += 1
                    continue
                self._last_seq = seq
                self.commands.append((now, name, seq, args))
                if name == "REF":
                    value = int(args[0])
                    if value & REF_EMERGENCY:
                        self.emergency, self.flying = True, False
                    elif not self.emergency:
                        self.flying = bool(value & REF_TAKEOFF)
                elif name == "PCMD":
                    flag = int(args[0])
                    self.pcmd.append((now, flag, tuple(int_float(int(a)) for a in args[1:5])))
                elif name == "CONFIG" and args[0] == '"general:navdata_demo"':
                    self.navdata_demo = args[1] == '"TRUE"'

    def _navdata(self, sequence: int) -> bytes:
        state = (1 if self.flying else 0) | (1 << 10 if self.navdata_demo else 0)
        if time.monotonic() - self._last_at > 0.25:
            state |= 1 << 30
        if self.emergency:
            state |= 1 << 31
        ctrl = (3 if self.flying else 2) << 16
        demo = struct.pack("<IIfffifffI", ctrl, 76, 0.0, 0.0, 0.0, 800 if self.flying else 0,
                           0.0, 0.0, 0.0, 0)
        body = struct.pack("<IIII", 0x55667788, state, sequence, 0)
        body += struct.pack("<HH", 0, 4 + len(demo)) + demo
        return body + struct.pack("<HHI", 0xFFFF, 8, sum(body) & 0xFFFFFFFF)

    def _serve_nav(self) -> None:
        sequence, next_t = 0, 0.0
        while not self._stop.is_set():
            try:
                data, addr = self.nav.recvfrom(64)
                if data == b"\x01\x00\x00\x00":
                    self.client = addr
            except OSError:
                pass
            now = time.monotonic()
            if self.client is not None and now >= next_t:
                sequence += 1
                self.nav.sendto(self._navdata(sequence), self.client)
                next_t = now + 1.0 / 30.0

    def _serve_video(self) -> None:
        while not self._stop.is_set():
            try:
                conn, _ = self.tcp.accept()
            except OSError:
                continue
            next_t = time.monotonic()
            try:
                for number, unit in enumerate(self.video_units):
                    if self._stop.is_set():
                        break
                    conn.sendall(pave(unit, number, *self.size, self.fps))
                    next_t += 1.0 / self.fps
                    time.sleep(max(0.0, next_t - time.monotonic()))
            except OSError:
                pass
            finally:
                self.video_done.set()
                self._stop.wait(5.0)  # keep the connection open, as the drone does
                conn.close()
            return

    def config_args(self) -> list[str]:
        return ["--set", f"ardrone.at_port={self.at_port}",
                "--set", f"ardrone.navdata_port={self.navdata_port}",
                "--set", f"ardrone.video_port={self.video_port}"]

    def close(self) -> None:
        self._stop.set()
        for t in self._threads:
            t.join(timeout=1.0)
        for s in (self.at, self.nav, self.tcp):
            s.close()
