"""The MAVLink bridge's state, ROS-free: pymavlink messages in, outputs and requests out.

:meth:`BridgeCore.on_message` takes a received pymavlink message and its receive time and
returns its outputs (:class:`FlightOut` on ``VFR_HUD``, :class:`BatteryOut` on the selected
battery, :class:`NavOut` on ``GLOBAL_POSITION_INT``, :class:`PlanOut` when a mission download
completes, the active leg changes or the HEARTBEAT's mode does not fly it: :mod:`.flight_mode`);
requests to the autopilot (mission handshake, PARAM_REQUEST_READ, SET_MESSAGE_INTERVAL)
collect in :attr:`outbox`.
:meth:`tick` drives timeouts and the link state. The ROS node converts the outputs to
messages; nothing here knows about rclpy.

Link state: ``waiting`` (no autopilot heartbeat yet) -> ``connected`` -> ``lost`` (no
heartbeat for ``link_timeout_s``) -> ``connected`` again (a reconnect: the mission and the
message rates are requested again). The autopilot is the first system whose heartbeat is an
autopilot's (or ``target_system`` if not 0); other systems' messages are ignored and
counted. ``BAD_DATA`` (CRC/framing errors) and unknown message ids are counted and ignored.

Flight condition: VFR_HUD (indicated airspeed -> true with the SCALED_PRESSURE density,
groundspeed, climb) with the altitude of ALTITUDE.altitude_amsl while it is fresh, else
VFR_HUD.alt (AMSL on PX4 and ArduPilot), for any vehicle type; the ``vehicle`` diagnostic
(:func:`.vehicle_type.vehicle_diag`) says the HEARTBEAT's type, WARN when the configured
aircraft's (``vehicle_type``) differs, and marks a multirotor's airspeed as the ground speed.

Battery selection (``battery_source``): ``battery_status`` = BATTERY_STATUS with id
``battery_id`` only; ``sys_status`` = SYS_STATUS only; ``auto`` = that BATTERY_STATUS, and
SYS_STATUS while no such BATTERY_STATUS came for ``battery_timeout_s``. BATTERY_STATUS with
the bridge's own ``send_battery_id`` (its estimate echoed back) is never a measurement.
Neither voltage nor current (SYS_STATUS voltage 0/UINT16_MAX, current -1: no battery monitor)
= no battery data: not published, counted, said in ``mavlink link`` (WARN if nothing else).
"""
from __future__ import annotations

import collections
import math
from dataclasses import dataclass

from ..estimation.input_checks import LEVEL_OK, LEVEL_STALE, LEVEL_WARN, DiagEntry
from . import decode as D
from .flavour import CruiseSpeedFetch, cruise_params, rate_requests
from .bridge_plan import (MissionPlanner, PlanOut, mission_diag, mission_options_read,
                          with_active_leg)
from .flight_mode import ModePlans
from .mission_sync import MissionDownload, MissionItem, Request, item_from_msg
from .vehicle_type import vehicle_diag

NAN = math.nan


@dataclass(frozen=True)
class BridgeConfig:
    target_system: int = 0              # 0 = the first autopilot heard
    battery_source: str = "auto"        # auto | battery_status | sys_status
    battery_id: int = 0
    battery_timeout_s: float = 2.0
    send_battery_id: int = 9
    airspeed_is_true: bool = False      # VFR_HUD.airspeed already true airspeed
    link_timeout_s: float = 3.0
    density_timeout_s: float = 2.0
    request_rates: bool = True
    flight_rate_hz: float = 20.0
    battery_rate_hz: float = 10.0
    position_rate_hz: float = 5.0
    mission_timeout_s: float = 1.5
    mission_retries: int = 5
    param_timeout_s: float = 1.0
    cruise_airspeed_mps: float = NAN    # fallback / override when the parameter is unknown
    aircraft: str = ""                  # the configured aircraft and its vehicle type
    vehicle_type: str = ""


@dataclass(frozen=True)
class FlightOut:
    t_s: float
    airspeed_mps: float                 # true airspeed
    climb_rate_mps: float
    altitude_m: float
    air_density_kgpm3: float
    ground_speed_mps: float


@dataclass(frozen=True)
class BatteryOut:
    t_s: float
    sample: D.BatterySample


@dataclass(frozen=True)
class NavOut:
    t_s: float
    position: D.GlobalPosition | None
    home: D.Home | None
    wind: D.Wind | None
    landed_state: int
    mission_current_item: int


class BridgeCore:
    """See the module docstring."""

    def __init__(self, cfg: BridgeConfig | None = None, own_system: int = 0,
                 own_component: int = 191):
        self.cfg = cfg or BridgeConfig()
        self.own = (int(own_system), int(own_component))
        self.outbox: list[Request] = []
        self.autopilot: D.Heartbeat | None = None
        self.link_state = "waiting"
        self.last_heartbeat_s = -math.inf
        self.reconnects = self.bad_packets = self.unknown_messages = 0
        self.other_system_messages = 0
        self.counts: collections.Counter = collections.Counter()
        self._rate_ref: tuple[float, dict] | None = None
        self.rates_hz: dict[str, float] = {}
        self.home: D.Home | None = None
        self.wind: D.Wind | None = None
        self.landed_state = 0
        self.mission_current = -1
        self._air: tuple[float, float] = (NAN, -math.inf)     # density, time
        self._amsl: tuple[float, float] = (NAN, -math.inf)    # ALTITUDE.altitude_amsl, time
        self._batt_status_t = -math.inf
        self.mission: MissionDownload | None = None
        self.cruise: CruiseSpeedFetch | None = None
        self.plan: PlanOut | None = None
        self.planner = MissionPlanner()
        self.modes, self.position = ModePlans(), (NAN, NAN, NAN)    # .flight_mode; lat, lon, alt
        self.plan_version = (-1, NAN, None)
        self.last_battery: D.BatterySample | None = None
        self.no_battery_data = self.batteries_published = 0

    # ------------------------------------------------------------------ input
    def on_message(self, m, now_s: float) -> list:
        """Outputs for one received message (never raises on a well-formed message)."""
        kind = m.get_type()
        if kind == "BAD_DATA":
            self.bad_packets += 1
            return []
        if kind.startswith("UNKNOWN_"):
            self.unknown_messages += 1
            return []
        src = (m.get_srcSystem(), m.get_srcComponent())
        if src == self.own:
            return []
        if kind == "HEARTBEAT":
            return self._on_heartbeat(D.heartbeat(m), now_s)
        if self.autopilot is None or src[0] != self.autopilot.system_id:
            self.other_system_messages += 1
            return []
        self.counts[kind] += 1
        handler = _HANDLERS.get(kind)
        return handler(self, m, now_s) if handler is not None else []

    def tick(self, now_s: float) -> None:
        """Timeouts: link loss, mission and parameter resends (into the outbox)."""
        if self.link_state == "connected" and \
                now_s - self.last_heartbeat_s > self.cfg.link_timeout_s:
            self.link_state = "lost"
        if self.link_state != "connected":
            return
        if self.mission is not None:
            self.outbox += self.mission.tick(now_s)
        self.outbox += [q for r in (self.cruise, self.planner.options) if r for q in r.tick(now_s)]

    def drain(self) -> list[Request]:
        out, self.outbox = self.outbox, []
        return out

    # ------------------------------------------------------------------ handlers
    def _on_heartbeat(self, hb: D.Heartbeat, now_s: float) -> list:
        want = self.cfg.target_system
        if not hb.is_autopilot or (want and hb.system_id != want) or (
                self.autopilot is not None and hb.system_id != self.autopilot.system_id):
            self.other_system_messages += 1
            return []
        self.counts["HEARTBEAT"] += 1
        first = self.autopilot is None
        self.autopilot = hb
        self.last_heartbeat_s = now_s
        outs = self.modes.on_heartbeat(hb, now_s, self.position, self.home,
                                       self.cruise_airspeed_mps())
        if self.link_state == "connected":
            return outs
        if self.link_state == "lost":
            self.reconnects += 1
        self.link_state = "connected"
        if first:
            self.mission = MissionDownload(hb.system_id, hb.component_id,
                                           self.cfg.mission_timeout_s, self.cfg.mission_retries)
            self.cruise = CruiseSpeedFetch(cruise_params(hb.flavour, hb.fixed_wing),
                                           hb.system_id, hb.component_id,
                                           self.cfg.param_timeout_s)
            self.planner.options = mission_options_read(hb, self.cfg.param_timeout_s)
            self.outbox += self.cruise.start(now_s) + self.planner.options.start(now_s)
        else:
            for read in (self.cruise, self.planner.options):
                if read is not None and read.failed:
                    self.outbox += read.start(now_s)
        self.outbox += self.mission.start(now_s)       # (again after a reconnect)
        if self.cfg.request_rates:
            self.outbox += rate_requests(self.cfg, hb)
        return outs

    def _on_battery_status(self, m, now_s: float) -> list:
        if m.id == self.cfg.send_battery_id or m.id != self.cfg.battery_id or \
                self.cfg.battery_source == "sys_status":
            return []
        self._batt_status_t = now_s
        return self._battery(D.battery_status(m), now_s)

    def _on_sys_status(self, m, now_s: float) -> list:
        src = self.cfg.battery_source
        if src == "battery_status" or (
                src == "auto" and now_s - self._batt_status_t <= self.cfg.battery_timeout_s):
            return []
        return self._battery(D.sys_status(m), now_s)

    def _battery(self, s: D.BatterySample, now_s: float) -> list:
        if not s.has_data:
            self.no_battery_data += 1
            return []
        self.last_battery = s
        self.batteries_published += 1
        return [BatteryOut(now_s, s)]

    def no_battery_text(self) -> str:
        return (f"no battery data in {self.no_battery_data} {self._battery_message()} messages "
                "(voltage 0 or 65535, no current: no battery monitor?), not published")

    def _on_vfr_hud(self, m, now_s: float) -> list:
        h = D.vfr_hud(m)
        rho, t_rho = self._air
        if now_s - t_rho > self.cfg.density_timeout_s:
            rho = NAN
        alt, t_alt = self._amsl
        if now_s - t_alt > self.cfg.density_timeout_s:
            alt = h.altitude_m
        tas = h.airspeed_mps if self.cfg.airspeed_is_true else \
            D.true_airspeed_mps(h.airspeed_mps, rho, alt)
        return [FlightOut(now_s, tas, h.climb_rate_mps, alt, rho, h.ground_speed_mps)]

    def _on_altitude(self, m, now_s: float) -> list:
        a = D.altitude(m).altitude_m
        if math.isfinite(a):
            self._amsl = (a, now_s)
        return []

    def _on_global_position(self, m, now_s: float) -> list:
        p = D.global_position_int(m)
        self.position = (p.latitude_deg, p.longitude_deg, p.altitude_m)
        return [NavOut(now_s, p, self.home, self.wind, self.landed_state, self.mission_current)]

    def _on_home(self, m, now_s: float) -> list:
        h = D.home_position(m)
        old, self.home = self.home, h
        moved = old is None or abs(old.altitude_m - h.altitude_m) > 1.0 or \
            abs(old.latitude_deg - h.latitude_deg) + abs(old.longitude_deg - h.longitude_deg) > 1e-5
        return self._rebuild_plan(now_s) if moved else []

    def _on_wind(self, m, now_s: float) -> list:
        self.wind = D.wind_cov(m) if m.get_type() == "WIND_COV" else D.wind_ardupilot(m)
        return []

    def _on_pressure(self, m, now_s: float) -> list:
        rho = D.scaled_pressure(m).density_kgpm3
        if math.isfinite(rho):
            self._air = (rho, now_s)
        return []

    def _on_ext_state(self, m, now_s: float) -> list:
        self.landed_state = D.extended_sys_state(m).state
        return []

    def _on_mission_current(self, m, now_s: float) -> list:
        mc = D.mission_current(m)
        changed = mc.seq != self.mission_current
        self.mission_current = mc.seq
        if self.mission is not None and self.mission.needs_refresh(
                mc.total, home_item=self.autopilot.flavour == "ardupilot"):
            self.outbox += self.mission.start(now_s)
        if changed and self.planner.outside(self.plan, self.mission.items, mc.seq):
            return self._rebuild_plan(now_s, start=mc.seq)
        moved = with_active_leg(self.plan, mc.seq, now_s) \
            if changed and self.plan is not None else None
        if moved is not None:
            self.plan = moved
            return self.modes.mission(moved)
        return []

    def _on_mission_count(self, m, now_s: float) -> list:
        if self.mission is None:
            return []
        self.outbox += self.mission.on_count(m.count, now_s, getattr(m, "mission_type", 0))
        return self._rebuild_plan(now_s) if self.mission.state == "done" else []

    def _on_mission_item(self, m, now_s: float) -> list:
        if self.mission is None:
            return []
        before = self.mission.version
        self.outbox += self.mission.on_item(item_from_msg(m), now_s,
                                            getattr(m, "mission_type", 0))
        return self._rebuild_plan(now_s) if self.mission.version != before else []

    def _on_mission_ack(self, m, now_s: float) -> list:
        if self.mission is not None:
            self.mission.on_ack(m.type, getattr(m, "mission_type", 0))
        return []

    def _on_param(self, m, now_s: float) -> list:
        p = D.param_value(m)
        reads = [r for r in (self.cruise, self.planner.options) if r is not None]
        return self._rebuild_plan(now_s) if any(r.on_param(p.name, p.value) for r in reads) \
            else []

    def on_uploaded(self, items: list[MissionItem], now_s: float) -> list:
        """A mission a ground station uploaded and the autopilot accepted (seen in a log)."""
        self.mission.items, self.mission.version = list(items), self.mission.version + 1
        return self._rebuild_plan(now_s)

    # ------------------------------------------------------------------ plan
    def cruise_airspeed_mps(self) -> float:
        if math.isfinite(self.cfg.cruise_airspeed_mps):
            return self.cfg.cruise_airspeed_mps
        return self.cruise.value_mps if self.cruise is not None else NAN

    def _rebuild_plan(self, now_s: float, start: int | None = None) -> list:
        """The plan again if what it is built from changed (:mod:`.bridge_plan`); a new
        download starts at the current item, as does ``start``."""
        if self.mission is None or self.mission.version == 0 or self.autopilot is None:
            return []
        pl, cruise = self.planner, self.cruise_airspeed_mps()
        if start is not None or self.plan_version[0] != self.mission.version:
            pl.start_item = self.mission_current if start is None else start
        key = (self.mission.version, cruise, self.home, pl.start_item,
               pl.continue_after_land, self.autopilot.vehicle_type)
        if key == self.plan_version:
            return []
        self.plan_version = key
        self.plan, home = pl.build(self.mission.items, self.autopilot, self.home, cruise,
                                   pl.start_item, self.mission_current, now_s)
        if home is not None and self.home is None:
            self.home = home
        return self.modes.mission(self.plan)

    # ------------------------------------------------------------------ diagnostics
    def update_rates(self, now_s: float) -> None:
        counts = dict(self.counts)
        if self._rate_ref is not None and now_s > self._rate_ref[0]:
            dt = now_s - self._rate_ref[0]
            self.rates_hz = {k: (v - self._rate_ref[1].get(k, 0)) / dt for k, v in counts.items()}
        self._rate_ref = (now_s, counts)

    def _battery_message(self) -> str:
        src = self.cfg.battery_source
        return "SYS_STATUS" if src == "sys_status" or (
            src == "auto" and not self.counts["BATTERY_STATUS"]) else "BATTERY_STATUS"

    def diagnostics(self, now_s: float) -> list[DiagEntry]:
        self.update_rates(now_s)
        ap = self.autopilot
        lvl = {"connected": LEVEL_OK, "waiting": LEVEL_WARN, "lost": LEVEL_STALE}[self.link_state]
        silent = now_s - self.last_heartbeat_s
        link = {"state": self.link_state, "autopilot": ap.flavour if ap else "none",
                "system_id": ap.system_id if ap else -1, "armed": bool(ap and ap.armed),
                "heartbeat_age_s": silent if math.isfinite(silent) else NAN,
                "reconnects": self.reconnects, "bad_packets": self.bad_packets,
                "unknown_messages": self.unknown_messages,
                "other_system_messages": self.other_system_messages,
                "no_battery_data": self.no_battery_data}
        if (self.bad_packets or (self.no_battery_data and not self.batteries_published)) \
                and lvl == LEVEL_OK:
            lvl = LEVEL_WARN
        msg = f"{self.link_state}" + (f", {ap.flavour} sysid {ap.system_id}" if ap else "") + \
            (f"; {self.no_battery_text()}" if self.no_battery_data else "")
        slow = [f"{name} {self.rates_hz.get(name, 0.0):.1f} Hz (want {want:g})"
                for name, want in (("VFR_HUD", self.cfg.flight_rate_hz),
                                   (self._battery_message(), self.cfg.battery_rate_hz))
                if self.link_state == "connected" and self.rates_hz and
                self.rates_hz.get(name, 0.0) < 0.5 * want]
        out = [DiagEntry("mavlink link", lvl, msg, link),
               DiagEntry("mavlink rates", LEVEL_WARN if slow else LEVEL_OK,
                         ("slow: " + ", ".join(slow)) if slow
                         else f"{len(self.rates_hz)} message types",
                         {f"{k}_hz": v for k, v in sorted(self.rates_hz.items())}),
               vehicle_diag(ap.vehicle_type if ap else None, self.cfg.aircraft,
                            self.cfg.vehicle_type)]
        if self.mission is not None:
            out.append(mission_diag(self.mission, self.plan, self.mission_current,
                                    self.cruise_airspeed_mps(), self.cruise, self.modes))
        return out


_HANDLERS = {
    "BATTERY_STATUS": BridgeCore._on_battery_status, "SYS_STATUS": BridgeCore._on_sys_status,
    "VFR_HUD": BridgeCore._on_vfr_hud, "GLOBAL_POSITION_INT": BridgeCore._on_global_position,
    "HOME_POSITION": BridgeCore._on_home, "WIND_COV": BridgeCore._on_wind,
    "WIND": BridgeCore._on_wind, "SCALED_PRESSURE": BridgeCore._on_pressure,
    "EXTENDED_SYS_STATE": BridgeCore._on_ext_state, "ALTITUDE": BridgeCore._on_altitude,
    "MISSION_CURRENT": BridgeCore._on_mission_current,
    "MISSION_COUNT": BridgeCore._on_mission_count,
    "MISSION_ITEM_INT": BridgeCore._on_mission_item, "MISSION_ITEM": BridgeCore._on_mission_item,
    "MISSION_ACK": BridgeCore._on_mission_ack, "PARAM_VALUE": BridgeCore._on_param,
}
