"""A scripted autopilot on pymavlink: a PX4-like or ArduPilot-like MAVLink peer for tests and
the bridge benchmark (``python -m uav_prop_model.bench.scripted_autopilot --help``).

:class:`ScriptedAutopilot` (no sockets) encodes what an autopilot streams at time ``t``
(:meth:`~ScriptedAutopilot.stream`: HEARTBEAT 1 Hz, VFR_HUD, BATTERY_STATUS, SYS_STATUS,
GLOBAL_POSITION_INT, HOME_POSITION, WIND_COV (PX4) or WIND (ArduPilot), SCALED_PRESSURE,
EXTENDED_SYS_STATE, MISSION_CURRENT) and answers requests (:meth:`~ScriptedAutopilot.answer`:
the mission download handshake item by item, PARAM_REQUEST_READ of its parameters,
COMMAND_LONG SET_MESSAGE_INTERVAL with a COMMAND_ACK). The flight comes from a
:class:`Profile` (times and values, interpolated). Differences by flavour: PX4 has
FW_AIRSPD_TRIM and a mission without home; ArduPilot has AIRSPEED_CRUISE, mission item 0 =
home, WIND instead of WIND_COV, MISSION_CURRENT.total without the home item.

:class:`UdpAutopilot` runs one in a thread over a real pymavlink UDP connection, in real time,
with fault injection: :meth:`~UdpAutopilot.drop` (silent for a while, as a radio dropout),
:meth:`~UdpAutopilot.inject_garbage` (random bytes and a packet with a broken CRC).
"""
from __future__ import annotations

import argparse
import math
import os
import random
import threading
import time
from dataclasses import dataclass
from functools import lru_cache

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import ardupilotmega as mav  # noqa: E402

from ..propulsion.atmosphere import RHO0_KGPM3, density_kgpm3, pressure_pa, temperature_k  # noqa: E402

HOME = (47.397742, 8.545594, 488.0)          # lat, lon, AMSL (PX4 SITL's default home)
M_PER_DEG_LAT = 111_194.9


@dataclass
class Profile:
    """Flight as arrays: t_s, airspeed (true), climb, altitude AMSL, voltage, current
    (positive discharging), north/east from home [m]."""

    t_s: list
    tas_mps: list
    climb_mps: list
    alt_m: list
    voltage_v: list
    current_a: list
    north_m: list
    east_m: list

    def at(self, t: float) -> dict:
        import bisect
        i = min(max(bisect.bisect_right(self.t_s, t) - 1, 0), len(self.t_s) - 2)
        t0, t1 = self.t_s[i], self.t_s[i + 1]
        w = min(max((t - t0) / (t1 - t0), 0.0), 1.0) if t1 > t0 else 0.0
        out = {}
        for k in ("tas_mps", "climb_mps", "alt_m", "voltage_v", "current_a", "north_m",
                  "east_m"):
            a = getattr(self, k)
            out[k] = a[i] + w * (a[i + 1] - a[i])
        return out

    @property
    def duration_s(self) -> float:
        return self.t_s[-1]

    @classmethod
    def from_mission(cls, name: str = "docile", duration_s: float | None = None,
                     dt_s: float = 1.0) -> "Profile":
        """The project's simulated flight of a built-in mission (battery V/I from the model)."""
        m, r = _simulated(name, dt_s)
        n = len(r["t_s"]) if duration_s is None else int(duration_s / dt_s) + 1
        pos = [m.position_m(float(t)) for t in r["t_s"][:n]]
        alt0 = HOME[2] - float(r["altitude_m"][0])
        return cls([float(v) for v in r["t_s"][:n]], [float(v) for v in r["airspeed_mps"][:n]],
                   [float(v) for v in r["climb_rate_mps"][:n]],
                   [float(v) + alt0 for v in r["altitude_m"][:n]],
                   [float(v) for v in r["battery_voltage_v"][:n]],
                   [float(v) for v in r["battery_current_a"][:n]],
                   [p[0] for p in pos], [p[1] for p in pos])


@lru_cache(maxsize=4)
def _simulated(name: str, dt_s: float):
    from ..forecast.mission import Mission
    from .simulation import simulate
    m = Mission.builtin(name)
    return m, simulate(m, dt_s=dt_s)


def default_mission(flavour: str) -> list[dict]:
    """A multi-item mission: takeoff, waypoints, a speed change, a loiter, return/land."""
    lat, lon, _ = HOME
    d = 1.0 / M_PER_DEG_LAT
    items = [dict(command=22, frame=3, z=120.0),                           # takeoff to 120 m
             dict(command=16, frame=3, x=lat + 1000 * d, y=lon, z=150.0),
             dict(command=178, frame=2, param1=0, param2=16.0),            # airspeed 16 m/s
             dict(command=16, frame=3, x=lat + 2000 * d, y=lon, z=150.0),
             dict(command=19, frame=3, param1=60.0, x=lat + 2000 * d, y=lon, z=150.0),
             dict(command=20, frame=2)]                                    # RTL
    if flavour == "ardupilot":
        items.insert(0, dict(command=16, frame=0, x=lat, y=lon, z=HOME[2]))  # item 0 = home
    return items


class ScriptedAutopilot:
    """See the module docstring. ``rates_hz`` per streamed message name."""

    def __init__(self, flavour: str = "px4", profile: Profile | None = None,
                 mission: list[dict] | None = None, system_id: int = 1,
                 component_id: int = 1, battery_id: int = 0, fixed_wing: bool = True,
                 rates_hz: dict | None = None, current_measured: bool = True):
        if flavour not in ("px4", "ardupilot"):
            raise ValueError(f"flavour {flavour!r}: px4 or ardupilot")
        self.flavour = flavour
        self.profile = profile or Profile.from_mission("docile", 600.0)
        self.mission = list(default_mission(flavour) if mission is None else mission)
        self.mav = mav.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
        self.battery_id = battery_id
        self.fixed_wing = fixed_wing
        self.current_measured = current_measured
        self.params = ({"FW_AIRSPD_TRIM": 14.0, "MPC_XY_CRUISE": 5.0} if flavour == "px4"
                       else {"AIRSPEED_CRUISE": 14.0, "WPNAV_SPEED": 500.0})
        self.rates_hz = {"HEARTBEAT": 1.0, "VFR_HUD": 20.0, "BATTERY_STATUS": 10.0,
                         "SYS_STATUS": 1.0, "GLOBAL_POSITION_INT": 5.0, "HOME_POSITION": 0.5,
                         "WIND": 1.0, "SCALED_PRESSURE": 2.0, "EXTENDED_SYS_STATE": 1.0,
                         "MISSION_CURRENT": 1.0}
        self.rates_hz.update(rates_hz or {})
        self._next: dict[str, float] = {k: 0.0 for k in self.rates_hz}
        self.requests: list[str] = []          # what the peer asked for (for tests)
        self.mission_current = 0
        self.custom_mode = None         # HEARTBEAT custom_mode (autopilot.flight_mode)
        self.consumed_mah = 0.0
        self._t_last = 0.0

    # ------------------------------------------------------------------ streaming
    def stream(self, t: float) -> list:
        """Messages due at time ``t`` [s] (each at its rate)."""
        out = []
        for name, hz in self.rates_hz.items():
            if hz > 0 and t >= self._next[name]:
                self._next[name] = max(self._next[name] + 1.0 / hz, t)
                out.append(self.message(name, t))
        return out

    def message(self, name: str, t: float):
        p = self.profile.at(min(t, self.profile.duration_s))
        m = self.mav
        cur = p["current_a"]
        if t > self._t_last:
            self.consumed_mah += cur * (t - self._t_last) / 3.6
            self._t_last = t
        rho = density_kgpm3(p["alt_m"])
        if name == "HEARTBEAT":
            ap = mav.MAV_AUTOPILOT_PX4 if self.flavour == "px4" else mav.MAV_AUTOPILOT_ARDUPILOTMEGA
            typ = mav.MAV_TYPE_FIXED_WING if self.fixed_wing else mav.MAV_TYPE_QUADROTOR
            mode = self.custom_mode     # None: no custom mode (the flag unset)
            base = mav.MAV_MODE_FLAG_SAFETY_ARMED | (
                mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED if mode is not None else 0)
            return m.heartbeat_encode(typ, ap, base, mode or 0, mav.MAV_STATE_ACTIVE)
        if name == "VFR_HUD":     # indicated airspeed = TAS sqrt(rho / rho0)
            gs = p["tas_mps"]
            return m.vfr_hud_encode(p["tas_mps"] * math.sqrt(rho / RHO0_KGPM3), gs, 0,
                                    50, p["alt_m"], p["climb_mps"])
        if name == "BATTERY_STATUS":
            volts = [int(round(p["voltage_v"] * 1000))] + [65535] * 9
            ca = int(round(cur * 100)) if self.current_measured else -1
            return m.battery_status_encode(self.battery_id, 1, 1, 2500, volts, ca,
                                           int(self.consumed_mah), -1, -1, 0, 1,
                                           [0, 0, 0, 0], 0, 0)
        if name == "SYS_STATUS":
            ca = int(round(cur * 100)) if self.current_measured else -1
            return m.sys_status_encode(0, 0, 0, 500, int(round(p["voltage_v"] * 1000)), ca,
                                       -1, 0, 0, 0, 0, 0, 0)
        if name == "GLOBAL_POSITION_INT":
            lat = HOME[0] + p["north_m"] / M_PER_DEG_LAT
            lon = HOME[1] + p["east_m"] / (M_PER_DEG_LAT * math.cos(math.radians(HOME[0])))
            return m.global_position_int_encode(int(t * 1000) & 0xFFFFFFFF, int(lat * 1e7),
                                                int(lon * 1e7), int(p["alt_m"] * 1000),
                                                int((p["alt_m"] - HOME[2]) * 1000),
                                                int(p["tas_mps"] * 100), 0,
                                                int(-p["climb_mps"] * 100), 0)
        if name == "HOME_POSITION":
            return m.home_position_encode(int(HOME[0] * 1e7), int(HOME[1] * 1e7),
                                          int(HOME[2] * 1000), 0, 0, 0, [1, 0, 0, 0], 0, 0, 0)
        if name == "WIND":
            if self.flavour == "px4":
                return m.wind_cov_encode(int(t * 1e6), 1.0, -2.0, 0.0, 0.5, 0.1, p["alt_m"],
                                         1.0, 1.0)
            return m.wind_encode(116.565, math.sqrt(5.0), 0.0)   # from the SE: towards N 1, E -2
        if name == "SCALED_PRESSURE":
            return m.scaled_pressure_encode(int(t * 1000) & 0xFFFFFFFF,
                                            pressure_pa(p["alt_m"]) / 100.0, 0.0,
                                            int(round((temperature_k(p["alt_m"]) - 273.15) * 100)),
                                            0)
        if name == "EXTENDED_SYS_STATE":
            return m.extended_sys_state_encode(0, 2)
        if name == "MISSION_CURRENT":
            total = len(self.mission) - (1 if self.flavour == "ardupilot" else 0)
            return m.mission_current_encode(self.mission_current, total, 0, 0)
        raise ValueError(f"cannot stream {name}")

    # ------------------------------------------------------------------ answering
    def answer(self, msg) -> list:
        """Replies to one received request (mission, parameter, command)."""
        kind = msg.get_type()
        m = self.mav
        self.requests.append(kind)
        if kind == "MISSION_REQUEST_LIST":
            return [m.mission_count_encode(msg.get_srcSystem(), msg.get_srcComponent(),
                                           len(self.mission), 0)]
        if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            if not 0 <= msg.seq < len(self.mission):
                return [m.mission_ack_encode(msg.get_srcSystem(), msg.get_srcComponent(),
                                             mav.MAV_MISSION_INVALID_SEQUENCE, 0)]
            it = self.mission[msg.seq]
            return [m.mission_item_int_encode(
                msg.get_srcSystem(), msg.get_srcComponent(), msg.seq, it.get("frame", 3),
                it["command"], 1 if msg.seq == 0 else 0, 1, it.get("param1", 0.0),
                it.get("param2", 0.0), it.get("param3", 0.0), it.get("param4", 0.0),
                int(round(it.get("x", 0.0) * 1e7)), int(round(it.get("y", 0.0) * 1e7)),
                it.get("z", 0.0), 0)]
        if kind == "PARAM_REQUEST_READ":
            name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode()
            name = name.rstrip("\x00")
            if name in self.params:
                return [m.param_value_encode(name.encode(), float(self.params[name]),
                                             mav.MAV_PARAM_TYPE_REAL32, len(self.params), 0)]
            return []                 # an unknown parameter: autopilots stay silent
        if kind == "COMMAND_LONG":
            return [m.command_ack_encode(msg.command, mav.MAV_RESULT_ACCEPTED)]
        return []

    def set_mission(self, items: list[dict]) -> None:
        """A new mission (as a ground-station upload would): MISSION_CURRENT.total changes."""
        self.mission = list(items)


class UdpAutopilot(threading.Thread):
    """A ScriptedAutopilot over a real pymavlink UDP connection, in real time.

    ``url`` e.g. ``udpout:127.0.0.1:14550`` (the bridge listens with ``udpin``).
    ``speed``: flight time per wall second (profile time = speed x wall time)."""

    def __init__(self, ap: ScriptedAutopilot, url: str, speed: float = 1.0,
                 start_t: float = 0.0):
        super().__init__(daemon=True)
        self.ap = ap
        self.conn = mavutil.mavlink_connection(url, source_system=ap.mav.srcSystem,
                                               source_component=ap.mav.srcComponent,
                                               dialect="ardupilotmega")
        self.ap.mav.file = self.conn
        self.speed = float(speed)
        self.start_t = float(start_t)
        self.sent = 0
        self._halt = threading.Event()
        self.received: list = []             # every well-formed message from the peer
        self._silent_until = 0.0
        self._lock = threading.Lock()

    def flight_time(self) -> float:
        return self.start_t + (time.monotonic() - self._t0) * self.speed

    def run(self) -> None:
        self._t0 = time.monotonic()
        while not self._halt.is_set():
            now = time.monotonic()
            silent = now < self._silent_until
            t = self.flight_time()
            if not silent:
                with self._lock:
                    for msg in self.ap.stream(t):
                        self._send(msg)
            while True:
                rx = self.conn.recv_match(blocking=False)
                if rx is None:
                    break
                if not silent and rx.get_type() != "BAD_DATA":
                    self.received.append(rx)
                    with self._lock:
                        for msg in self.ap.answer(rx):
                            self._send(msg)
            time.sleep(0.002)

    def _send(self, msg) -> None:
        self.conn.write(msg.pack(self.ap.mav))
        self.sent += 1

    def drop(self, seconds: float) -> None:
        """Send and answer nothing for ``seconds`` (a link dropout)."""
        self._silent_until = time.monotonic() + seconds

    def inject_garbage(self, seed: int = 1) -> None:
        """Random bytes, then a real packet with its CRC broken."""
        rnd = random.Random(seed)
        with self._lock:
            self.conn.write(bytes(rnd.randrange(256) for _ in range(64)))
            buf = bytearray(self.ap.message("VFR_HUD", self.flight_time()).pack(self.ap.mav))
            buf[-1] ^= 0xFF
            self.conn.write(bytes(buf))

    def stop(self) -> None:
        self._halt.set()
        self.join(timeout=2.0)
        self.conn.close()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m uav_prop_model.bench.scripted_autopilot",
                                 description="A scripted PX4-like or ArduPilot-like MAVLink "
                                             "autopilot streaming a simulated flight.")
    ap.add_argument("--url", default="udpout:127.0.0.1:14550",
                    help="pymavlink connection string (default udpout:127.0.0.1:14550)")
    ap.add_argument("--flavour", choices=("px4", "ardupilot"), default="px4")
    ap.add_argument("--mission", default="docile", help="built-in mission of the flight")
    ap.add_argument("--duration", type=float, default=None, help="seconds of flight")
    ap.add_argument("--speed", type=float, default=1.0, help="flight seconds per wall second")
    a = ap.parse_args(argv)
    prof = Profile.from_mission(a.mission, a.duration)
    th = UdpAutopilot(ScriptedAutopilot(a.flavour, prof), a.url, a.speed)
    th.start()
    try:
        while th.is_alive() and th.flight_time() < prof.duration_s:
            time.sleep(0.2)
    except KeyboardInterrupt:
        pass
    th.stop()
    print(f"sent {th.sent} messages")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
