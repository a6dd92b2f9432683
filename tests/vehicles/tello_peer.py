"""A Tello on 127.0.0.1: the Tello SDK text protocol over UDP, state lines and an H.264 stream.

It behaves as the SDK describes: ``command`` enters SDK mode and starts state lines (10 Hz) to
the sender's IP at the state port; ``port S V`` (SDK 3.0) moves the state and video ports;
``streamon`` streams H.264 to the sender's IP at the video port in 1460-byte datagrams;
``takeoff``/``land``/``emergency`` answer ``ok``; ``rc a b c d`` has no answer; the drone lands
by itself 15 s after the last command. It records every command with its arrival time.
"""

from __future__ import annotations

import socket
import threading
import time

from peerkit import free_port

AUTO_LAND_S = 15.0
CHUNK = 1460


class TelloPeer:
    def __init__(self, video_units: list[bytes] | None = None, fps: float = 30.0,
                 loop_video: bool = False) -> None:
        self.port = free_port()
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", self.port))
        self.sock.settimeout(0.02)
        self.video_units = video_units or []
        self.fps, self.loop_video = fps, loop_video
        self.commands: list[tuple[float, str]] = []
        self.flying = False
        self.sdk_mode = False
        self.silent = False
        self.client_ip: str | None = None
        self.state_port, self.video_port = 8890, 11111
        self.video_sent = 0
        self.video_done = threading.Event()
        self._last_command = time.monotonic()
        self._stop = threading.Event()
        self._threads = [threading.Thread(target=self._serve, daemon=True),
                         threading.Thread(target=self._state, daemon=True)]
        self._video_thread: threading.Thread | None = None
        for t in self._threads:
            t.start()

    @property
    def address(self) -> str:
        return f"127.0.0.1:{self.port}"

    def rc(self) -> list[tuple[float, tuple[int, int, int, int]]]:
        """Every rc received: (time, (a, b, c, d))."""
        out = []
        for t, text in self.commands:
            if text.startswith("rc "):
                a, b, c, d = (int(x) for x in text.split()[1:5])
                out.append((t, (a, b, c, d)))
        return out

    def names(self) -> list[str]:
        return [text.split()[0] for _, text in self.commands]

    def silence(self) -> None:
        """Stop answering and stop the state lines (a lost Wi-Fi link); still records."""
        self.silent = True

    def _reply(self, text: str, addr: tuple[str, int]) -> None:
        if not self.silent:
            self.sock.sendto(text.encode(), addr)

    def _serve(self) -> None:
        while not self._stop.is_set():
            if self.flying and time.monotonic() - self._last_command > AUTO_LAND_S:
                self.flying = False
                self.commands.append((time.monotonic(), "auto-land"))
            try:
                data, addr = self.sock.recvfrom(1024)
            except OSError:
                continue
            text = data.decode().strip()
            now = time.monotonic()
            self.commands.append((now, text))
            self._last_command = now
            self.client_ip = addr[0]
            word = text.split()[0] if text else ""
            if word == "command":
                self.sdk_mode = True
                self._reply("ok", addr)
            elif not self.sdk_mode:
                continue
            elif word == "port":
                _, s, v = text.split()
                self.state_port, self.video_port = int(s), int(v)
                self._reply("ok", addr)
            elif word == "streamon":
                self._reply("ok", addr)
                if self._video_thread is None:
                    self._video_thread = threading.Thread(target=self._video, daemon=True)
                    self._video_thread.start()
            elif word == "takeoff":
                time.sleep(0.05)
                self.flying = True
                self._reply("ok", addr)
            elif word in ("land", "emergency"):
                self.flying = False
                self._reply("ok", addr)
            elif word == "rc":
                pass  # SDK: no answer to rc
            else:
                self._reply("error", addr)

    def _state(self) -> None:
        out = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        while not self._stop.wait(0.1):
            if self.sdk_mode and not self.silent and self.client_ip:
                h = 80 if self.flying else 0
                line = (f"mid:-1;x:0;y:0;z:0;mpry:0,0,0;pitch:0;roll:0;yaw:0;vgx:0;vgy:0;vgz:0;"
                        f"templ:60;temph:62;tof:{h + 10};h:{h};bat:87;baro:12.3;time:0;"
                        "agx:0.00;agy:0.00;agz:-1000.00;\r\n")
                out.sendto(line.encode(), (self.client_ip, self.state_port))
        out.close()

    def _video(self) -> None:
        out = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        period = 1.0 / self.fps
        next_t = time.monotonic()
        try:
            while not self._stop.is_set():
                for unit in self.video_units:
                    if self._stop.is_set():
                        return
                    for i in range(0, len(unit), CHUNK):
                        out.sendto(unit[i:i + CHUNK], (self.client_ip, self.video_port))
                    self.video_sent += 1
                    next_t += period
                    time.sleep(max(0.0, next_t - time.monotonic()))
                if not self.loop_video:
                    return
        finally:
            self.video_done.set()
            out.close()

    def close(self) -> None:
        self._stop.set()
        for t in self._threads:
            t.join(timeout=1.0)
        if self._video_thread is not None:
            self._video_thread.join(timeout=1.0)
        self.sock.close()
