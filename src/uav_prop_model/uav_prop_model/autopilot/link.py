"""The pymavlink connection of the bridge: open, receive, send, reopen after an error.

Connection strings are pymavlink's (``mavutil.mavlink_connection``): ``udpin:0.0.0.0:14550``
(listen; replies go to the last sender), ``udpout:10.0.0.2:14550``, ``tcp:127.0.0.1:5760``
(reconnects by itself), ``tcpin:0.0.0.0:5760``, a serial device ``/dev/ttyACM0`` (with
``baud``). MAVLink 2 framing is used (``MAVLINK20=1`` is set before pymavlink is imported;
BATTERY_STATUS and the mission messages need the version-2 extension fields); the dialect is
``ardupilotmega`` (a superset of common, so ArduPilot's WIND decodes as well).

Bad packets: pymavlink's robust parser returns ``BAD_DATA`` for a CRC or framing error; the
bridge core counts and drops them. An ``OSError``/``serial`` error while reading or writing
closes the connection; :meth:`MavlinkLink.recv` reopens it after ``reopen_period_s``
(counted in ``reopens``).
"""
from __future__ import annotations

import os
import threading
import time

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402  (after MAVLINK20)

from .mission_sync import Request  # noqa: E402

DIALECT = "ardupilotmega"


class LinkError(Exception):
    """The connection string cannot be opened (bad device, port in use, ...)."""


class MavlinkLink:
    def __init__(self, url: str, source_system: int = 1, source_component: int = 191,
                 baud: int = 57600, reopen_period_s: float = 1.0):
        self.url = url
        self.source_system = int(source_system)
        self.source_component = int(source_component)
        self.baud = int(baud)
        self.reopen_period_s = float(reopen_period_s)
        self.conn = None
        self.reopens = 0
        self.io_errors = 0
        self.last_error = ""
        self.sent = 0
        self._reopen_at = 0.0
        self._send_lock = threading.Lock()

    def open(self) -> None:
        """Open the connection; LinkError with the reason if it cannot be."""
        try:
            self.conn = mavutil.mavlink_connection(
                self.url, baud=self.baud, source_system=self.source_system,
                source_component=self.source_component, dialect=DIALECT, autoreconnect=True,
                robust_parsing=True)
        except Exception as exc:   # pymavlink raises anything from socket/serial layers
            self.conn = None
            raise LinkError(f"cannot open MAVLink connection {self.url!r}: {exc}") from None

    def set_source_system(self, system_id: int) -> None:
        self.source_system = int(system_id)
        if self.conn is not None:
            self.conn.mav.srcSystem = self.source_system

    def recv(self, timeout_s: float):
        """One message (BAD_DATA included) or None after ``timeout_s``; never raises."""
        if self.conn is None:
            if time.monotonic() < self._reopen_at:
                time.sleep(min(timeout_s, max(self._reopen_at - time.monotonic(), 0.0)))
                return None
            try:
                self.open()
                self.reopens += 1
            except LinkError as exc:
                self._failed(str(exc))
                return None
        try:
            return self.conn.recv_match(blocking=True, timeout=timeout_s)
        except Exception as exc:   # device gone, socket error, parser bug: reopen later
            self._failed(f"{type(exc).__name__}: {exc}")
            return None

    def send(self, req: Request) -> bool:
        """Encode and write one request (thread-safe: the reader and a timer both send)."""
        with self._send_lock:
            conn = self.conn
            if conn is None:
                return False
            try:
                getattr(conn.mav, req.method)(**req.kwargs)
                self.sent += 1
                return True
            except Exception as exc:
                self._failed(f"send {req.method}: {type(exc).__name__}: {exc}")
                return False

    def heartbeat(self) -> bool:
        """Our own HEARTBEAT (onboard controller), so autopilots route messages to us."""
        return self.send(Request("heartbeat_send", {
            "type": mavutil.mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
            "autopilot": mavutil.mavlink.MAV_AUTOPILOT_INVALID, "base_mode": 0,
            "custom_mode": 0, "system_status": mavutil.mavlink.MAV_STATE_ACTIVE}))

    def _failed(self, reason: str) -> None:
        self.io_errors += 1
        self.last_error = reason
        self.close()
        self._reopen_at = time.monotonic() + self.reopen_period_s

    def close(self) -> None:
        if self.conn is not None:
            try:
                self.conn.close()
            except Exception:
                pass
        self.conn = None
