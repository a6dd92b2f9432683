"""One thread owns a vehicle's link: the base of the Tello, MAVLink and AR.Drone adapters.

The link thread alone touches the sockets. It calls :meth:`LinkedVehicle._service` over and
over (receive for a short while, send what is due: the held set-point, keep-alives) and runs the
actions other threads submit (take-off, land, ...) through :meth:`LinkedVehicle._call`, which
waits for their result. An action that must wait for the vehicle (an ``ok``, a COMMAND_ACK,
navdata saying "flying") uses :meth:`LinkedVehicle._wait_for`, which keeps servicing the link
meanwhile, so set-points and keep-alives never stop.

:meth:`Vehicle.send_velocity` only stores the set-point with its time. A set-point older than
:attr:`LinkedVehicle.SETPOINT_TIMEOUT_S` is replaced by hover: if the flight loop stops
renewing it (hung, crashed), the vehicle stops instead of flying on.
"""

from __future__ import annotations

import abc
import ipaddress
import logging
import queue
import threading
import time
from collections.abc import Callable
from typing import Any

from looming.errors import LoomingError
from looming.types import Velocity
from looming.vehicles.base import Vehicle

log = logging.getLogger(__name__)


def bind_address(host: str) -> str:
    """Where our sockets listen: loopback for a vehicle on this machine (a simulator, a test peer),
    every interface otherwise (it answers from its own network)."""
    try:
        return "127.0.0.1" if ipaddress.ip_address(host).is_loopback else "0.0.0.0"
    except ValueError:
        return "0.0.0.0"


def next_due(due_s: float, period_s: float, now_s: float) -> float:
    """The next time a periodic message is due: on a fixed grid (no drift from the polling
    granularity), skipping ahead when more than a period was missed."""
    due_s += period_s
    return now_s + period_s if due_s < now_s - period_s else due_s


class VehicleError(LoomingError):
    """The vehicle did not answer or refused a command."""


class _Action:
    def __init__(self, fn: Callable[[], Any]) -> None:
        self.fn = fn
        self.done = threading.Event()
        self.result: Any = None
        self.error: BaseException | None = None


class LinkedVehicle(Vehicle):
    """A vehicle whose link is owned by one thread (see the module docstring)."""

    #: a set-point not renewed within this long is replaced by hover, s.
    SETPOINT_TIMEOUT_S = 0.5
    #: longest a single :meth:`_service` call may block, s.
    SERVICE_PERIOD_S = 0.01

    def __init__(self) -> None:
        self._actions: queue.Queue[_Action] = queue.Queue()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()
        self._setpoint = Velocity()
        self._setpoint_t: float | None = None
        self.sent_setpoints = 0

    # -- the set-point -------------------------------------------------------------------------
    def send_velocity(self, velocity: Velocity) -> None:
        with self._lock:
            self._setpoint = velocity
            self._setpoint_t = time.monotonic()

    def current_setpoint(self, now: float | None = None) -> Velocity:
        """The held set-point, or hover when it has not been renewed in time."""
        now = time.monotonic() if now is None else now
        with self._lock:
            if self._setpoint_t is None or now - self._setpoint_t > self.SETPOINT_TIMEOUT_S:
                return Velocity()
            return self._setpoint

    def _clear_setpoint(self) -> None:
        with self._lock:
            self._setpoint, self._setpoint_t = Velocity(), None

    # -- the thread ----------------------------------------------------------------------------
    def _start_link(self, name: str) -> None:
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name=f"link-{name}", daemon=True)
        self._thread.start()

    def _stop_link(self, timeout_s: float = 2.0) -> None:
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=timeout_s)
        self._thread = None

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                action = self._actions.get_nowait()
            except queue.Empty:
                action = None
            if action is not None:
                try:
                    action.result = action.fn()
                except BaseException as exc:  # handed to the caller
                    action.error = exc
                finally:
                    action.done.set()
                continue
            try:
                self._service(self.SERVICE_PERIOD_S)
            except OSError as exc:  # a socket error must not kill the link thread
                log.warning("%s link: %s", self.name, exc)
                time.sleep(self.SERVICE_PERIOD_S)

    def _call(self, fn: Callable[[], Any], timeout_s: float) -> Any:
        """Run ``fn`` in the link thread and return its result (or raise its exception)."""
        if self._thread is None or not self._thread.is_alive():
            raise VehicleError(f"the {self.name} link is not open (call connect first)")
        action = _Action(fn)
        self._actions.put(action)
        if not action.done.wait(timeout_s):
            raise VehicleError(f"the {self.name} link thread did not finish a command in "
                               f"{timeout_s:.1f} s")
        if action.error is not None:
            raise action.error
        return action.result

    def _wait_for(self, predicate: Callable[[], bool], timeout_s: float) -> bool:
        """In the link thread: service the link until ``predicate()`` or ``timeout_s``."""
        end = time.monotonic() + timeout_s
        while not predicate():
            if time.monotonic() >= end or self._stop.is_set():
                return predicate()
            self._service(self.SERVICE_PERIOD_S)
        return True

    @abc.abstractmethod
    def _service(self, timeout_s: float) -> None:
        """In the link thread: receive for up to ``timeout_s``, then send what is due."""
