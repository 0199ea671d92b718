"""The MAVLink mission download (mission microservice) as a state machine, no I/O inside.

    idle --start()--> MISSION_REQUEST_LIST --MISSION_COUNT(n)--> MISSION_REQUEST_INT(0)
      --MISSION_ITEM_INT(0)--> MISSION_REQUEST_INT(1) ... --MISSION_ITEM_INT(n-1)-->
      MISSION_ACK(ACCEPTED) --> done (items available)

Each call takes the time ``now_s`` and returns the requests to send as :class:`Request`
(a pymavlink ``<name>_send`` method name and its keyword arguments); the link layer sends
them. An unanswered request is resent after ``timeout_s``, at most ``retries`` times, then the
download fails (state ``failed``, ``error`` says where) and is retried on the next
:meth:`start`. Items that arrive out of turn (a duplicate, a legacy ``MISSION_ITEM`` float
item) are handled: the expected sequence number is taken, others are ignored and counted.
``MISSION_COUNT`` 0 is an empty mission (done, no items).

:meth:`needs_refresh` says when to download again: the autopilot's ``MISSION_CURRENT.total``
no longer matches the items we have, or an unsolicited ``MISSION_ACK``/``MISSION_COUNT``
shows that someone (a ground station) uploaded a new mission.
"""
from __future__ import annotations

from dataclasses import dataclass, field

MAV_MISSION_TYPE_MISSION = 0
MAV_MISSION_ACCEPTED = 0

IDLE, WAIT_COUNT, WAIT_ITEM, DONE, FAILED = "idle", "wait_count", "wait_item", "done", "failed"


@dataclass(frozen=True)
class Request:
    method: str                      # pymavlink MAVLink.<method>(**kwargs)
    kwargs: dict = field(default_factory=dict)


@dataclass(frozen=True)
class MissionItem:
    """One MISSION_ITEM_INT (x/y as degrees; MISSION_ITEM floats converted the same way)."""

    seq: int
    frame: int
    command: int
    current: int
    autocontinue: int
    param1: float
    param2: float
    param3: float
    param4: float
    latitude_deg: float
    longitude_deg: float
    z: float


def item_from_msg(m) -> MissionItem:
    """A pymavlink MISSION_ITEM_INT (degE7) or MISSION_ITEM (float degrees) message."""
    scale = 1e-7 if m.get_type() == "MISSION_ITEM_INT" else 1.0
    return MissionItem(int(m.seq), int(m.frame), int(m.command), int(m.current),
                       int(m.autocontinue), float(m.param1), float(m.param2), float(m.param3),
                       float(m.param4), m.x * scale, m.y * scale, float(m.z))


class MissionDownload:
    """Download of the autopilot's mission; see the module docstring."""

    def __init__(self, target_system: int = 1, target_component: int = 1,
                 timeout_s: float = 1.5, retries: int = 5):
        self.target_system = int(target_system)
        self.target_component = int(target_component)
        self.timeout_s = float(timeout_s)
        self.retries = int(retries)
        self.state = IDLE
        self.items: list[MissionItem] = []      # the last complete download
        self._partial: list[MissionItem] = []
        self._count = 0
        self._deadline = 0.0
        self._tries = 0
        self._last: Request | None = None
        self.error = ""
        self.downloads = 0          # completed
        self.failures = 0
        self.resends = 0
        self.ignored_items = 0
        self.version = 0            # increments with every completed download
        self._dirty = False

    # ------------------------------------------------------------------ driving
    @property
    def busy(self) -> bool:
        return self.state in (WAIT_COUNT, WAIT_ITEM)

    def start(self, now_s: float) -> list[Request]:
        """Begin a download (restarts one in progress)."""
        self.state = WAIT_COUNT
        self._partial, self._count, self.error = [], 0, ""
        self._dirty = False
        return self._send(Request("mission_request_list_send", {
            "target_system": self.target_system, "target_component": self.target_component,
            "mission_type": MAV_MISSION_TYPE_MISSION}), now_s)

    def tick(self, now_s: float) -> list[Request]:
        """Resend the pending request after a timeout; give up after ``retries``."""
        if not self.busy or now_s < self._deadline:
            return []
        if self._tries > self.retries:
            self.state = FAILED
            self.failures += 1
            self.error = (f"no answer to {self._last.method.replace('_send', '').upper()} "
                          f"after {self.retries + 1} tries"
                          + (f" (item {len(self._partial)} of {self._count})"
                             if self._count else ""))
            return []
        self.resends += 1
        return self._send(self._last, now_s, resend=True)

    def on_count(self, count: int, now_s: float, mission_type: int = 0) -> list[Request]:
        if mission_type != MAV_MISSION_TYPE_MISSION:
            return []
        if self.state != WAIT_COUNT:
            self._dirty = True      # an upload by someone else (or a late duplicate)
            return []
        self._count = int(count)
        if self._count <= 0:
            return self._finish(now_s)
        self.state = WAIT_ITEM
        return self._request_item(0, now_s)

    def on_item(self, item: MissionItem, now_s: float, mission_type: int = 0) -> list[Request]:
        if mission_type != MAV_MISSION_TYPE_MISSION:
            return []
        if self.state != WAIT_ITEM or item.seq != len(self._partial):
            self.ignored_items += 1
            return []
        self._partial.append(item)
        if len(self._partial) == self._count:
            return self._finish(now_s)
        return self._request_item(len(self._partial), now_s)

    def on_ack(self, result: int, mission_type: int = 0) -> None:
        """An ACK outside a download: a ground station has uploaded (or cleared) a mission."""
        if mission_type == MAV_MISSION_TYPE_MISSION and not self.busy:
            self._dirty = True

    def needs_refresh(self, autopilot_total: int, home_item: bool = False) -> bool:
        """True if the mission should be downloaded (again); never while one is running.
        ``autopilot_total``: MISSION_CURRENT.total (-1 unknown), which does not count a home
        item 0 (``home_item``, ArduPilot)."""
        if self.busy:
            return False
        if self.state in (IDLE, FAILED) or self._dirty:
            return True
        have = max(len(self.items) - (1 if home_item else 0), 0)
        return autopilot_total >= 0 and autopilot_total != have

    # ------------------------------------------------------------------ internals
    def _request_item(self, seq: int, now_s: float) -> list[Request]:
        return self._send(Request("mission_request_int_send", {
            "target_system": self.target_system, "target_component": self.target_component,
            "seq": int(seq), "mission_type": MAV_MISSION_TYPE_MISSION}), now_s)

    def _finish(self, now_s: float) -> list[Request]:
        self.items = list(self._partial)
        self.state = DONE
        self.downloads += 1
        self.version += 1
        ack = Request("mission_ack_send", {
            "target_system": self.target_system, "target_component": self.target_component,
            "type": MAV_MISSION_ACCEPTED, "mission_type": MAV_MISSION_TYPE_MISSION})
        self._last = None
        return [ack]

    def _send(self, req: Request, now_s: float, resend: bool = False) -> list[Request]:
        self._tries = self._tries + 1 if resend else 1
        self._last = req
        self._deadline = now_s + self.timeout_s
        return [req]
