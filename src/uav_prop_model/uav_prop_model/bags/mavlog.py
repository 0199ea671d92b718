"""ArduPilot DataFlash ``.bin`` or MAVLink ``.tlog`` -> uav_prop bag:
``python -m uav_prop_model.bags.mavlog LOG.bin|LOG.tlog --out BAG``. Read with pymavlink.

``.tlog`` (a ground station's telemetry log, PX4 or ArduPilot): every message goes through
the SAME :class:`~uav_prop_model.autopilot.bridge_core.BridgeCore` as the live bridge, with
the log time as receive time, so the bag is what ``mavlink_bridge`` would have published:
VFR_HUD -> flight condition, BATTERY_STATUS/SYS_STATUS -> battery (``--battery-id``,
``--battery-source``), GLOBAL_POSITION_INT/HOME_POSITION/WIND(_COV)/EXTENDED_SYS_STATE ->
navigation, and the mission if the ground station downloaded it during the log
(MISSION_COUNT / MISSION_ITEM_INT from the autopilot) or uploaded one (items from the ground
station, accepted by the autopilot's MISSION_ACK) -> mission plan, built as the bridge
builds it (:mod:`~uav_prop_model.autopilot.bridge_plan`: a multirotor HEARTBEAT hovers, the
plan starts at MISSION_CURRENT's item and again past a landing that ended it, MIS_OPTIONS
from a PARAM_VALUE in the log). The cruise parameter is taken from a PARAM_VALUE in the log
(or ``--cruise-airspeed``).

``.bin`` (ArduPilot's onboard log), messages and units:

* ``BAT`` (instance ``Inst``/``Instance`` = ``--battery-id``): ``Volt`` [V], ``Curr`` [A,
  positive discharging; ArduPilot logs 0 when there is no current sensor, which cannot be
  told from a real 0], ``Temp`` [degC], ``RemPct`` [%] -> ``/battery``.
* ``ARSP`` (instance 0; ``Airspeed`` is equivalent airspeed) -> flight condition: true
  airspeed with the density of the latest ``BARO`` (``Press`` [Pa], ``Temp`` [degC]),
  climb rate ``BARO.CRt`` [m/s], altitude ``POS.Alt`` [m AMSL], ground speed ``GPS.Spd``.
* ``POS`` (``Lat``, ``Lng``, ``Alt``) -> navigation, with home from ``ORGN`` (Type 1),
  wind from ``XKF2``/``NKF2`` (``VWN``, ``VWE``: towards north/east).
* Logs before ArduPilot 3.5/3.6 (no ``BAT``, no ``POS``): ``CURR`` (``Volt``, ``Curr``,
  ``CurrTot`` [mAh]; an int16 field (format ``h``, ArduPilot 3.2-3.3) is in 1/100 V or A,
  a float one in V or A) -> ``/battery`` of battery 0; ``GPS`` with a 3D fix (``Status`` >= 3;
  ``Lat``, ``Lng``, ``Alt`` [m AMSL], ``VZ`` [m/s down]) -> navigation and the altitude and
  climb rate (-``VZ``, if ``BARO`` has no ``CRt``). Used only when the log has no ``BAT`` /
  ``POS`` record, and said in the summary. 0 V (no battery monitor) -> NaN; a record with
  neither voltage nor current is not published (counted).
* ``CMD`` (``CNum``, ``CId``, ``Prm1..4``, ``Lat``, ``Lng``, ``Alt``, ``Frame``; item 0 = home)
  -> mission plan, with the cruise speed of a ``PARM`` AIRSPEED_CRUISE / TRIM_ARSPD_CM /
  WPNAV_SPEED in the log; a CMD record after the mission's is a command started in AUTO: the
  navigation's mission current item and the plan's active leg; ``MODE`` / ``ARM``: the plan
  of a mode that does not fly the mission (:mod:`.dataflash_mission`).

The vehicle type: ``.bin`` the firmware of the ``VER``/``MSG`` records (ArduCopter,
ArduPlane; ``Q_ENABLE``, ``FRAME_CLASS`` from ``PARM``), ``.tlog`` the autopilot's
HEARTBEAT type; the pack the autopilot was set up for: ``BATT_CAPACITY`` (``BATT2_`` for
battery 1) [mAh]; both in the bag's metadata (:mod:`.log_import`).

Times: the log's own (pymavlink ``_timestamp``: GPS time if the log has it, else time since
boot), as log time and header stamps.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
from dataclasses import dataclass, field

os.environ.setdefault("MAVLINK20", "1")

from ..autopilot import decode as D  # noqa: E402
from ..autopilot.bridge_core import (BatteryOut, BridgeConfig, BridgeCore, FlightOut,  # noqa: E402
                                     NavOut)
from ..autopilot.flavour import CRUISE_PARAMS  # noqa: E402
from ..autopilot.mission_sync import MissionItem, item_from_msg  # noqa: E402
from ..autopilot.vehicle_type import from_ardupilot, from_mav_type  # noqa: E402
from .command_line import cli_main  # noqa: E402
from .dataflash_mission import DataflashMission, dataflash_plan_builder  # noqa: E402
from .io import BagError  # noqa: E402
from .log_import import (ImportResult, add_aircraft_argument, check_input,  # noqa: E402
                         run_import, write_bag)

NAN = math.nan
BIN_TYPES = ["BAT", "ARSP", "BARO", "POS", "GPS", "ORGN", "XKF2", "NKF2", "CMD", "PARM",
             "MSG", "VER", "CURR", "MODE", "ARM"]
GPS_FIX_3D = 3


def _open(path):
    from pymavlink import mavutil
    try:
        return mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    except Exception as exc:
        raise BagError(f"log '{path}' cannot be read by pymavlink: {exc}") from None


def convert(path, out, *, battery_id: int = 0, battery_source: str = "auto",
            cruise_airspeed_mps: float = NAN, overwrite: bool = False,
            aircraft: str = "") -> ImportResult:
    from ..ros.mavlink_bridge_node import output_to_msg

    p = check_input(path, (".bin", ".tlog"))
    items: list = []

    def add(o) -> None:
        topic, msg = output_to_msg(o)
        items.append((int(round(o.t_s * 1e9)), "/" + topic, msg))

    # the autopilot's vehicle type, its battery settings (text), its pack capacity [Ah]
    vehicle: list = [None, "", float("nan")]
    if p.suffix.lower() == ".tlog":
        notes = _tlog(p, add, BridgeConfig(battery_id=battery_id, battery_source=battery_source,
                                           cruise_airspeed_mps=cruise_airspeed_mps,
                                           request_rates=False), vehicle)
    else:
        notes = _dataflash(p, add, battery_id, cruise_airspeed_mps, vehicle)
    return write_bag(out, items, overwrite=overwrite, source=str(p.resolve()), notes=notes,
                     vehicle=vehicle[0], log_pack=vehicle[1], log_capacity_ah=vehicle[2],
                     aircraft=aircraft)


class _Upload:
    """A mission upload by a ground station in the log: MISSION_COUNT and the items from it,
    accepted by the autopilot's MISSION_ACK (MAV_MISSION_ACCEPTED) -> the new mission."""

    def __init__(self):
        self.count: int | None = None
        self.gcs = -1
        self.items: dict[int, MissionItem] = {}

    def on(self, m, ap_sys: int) -> list[MissionItem] | None:
        kind, src = m.get_type(), m.get_srcSystem()
        if getattr(m, "mission_type", 0) != 0:
            return None
        if kind == "MISSION_COUNT" and src != ap_sys and m.target_system == ap_sys:
            self.count, self.gcs, self.items = int(m.count), src, {}
        elif kind in ("MISSION_ITEM_INT", "MISSION_ITEM") and src == self.gcs and \
                self.count is not None:
            it = item_from_msg(m)
            self.items[it.seq] = it
        elif kind == "MISSION_ACK" and src == ap_sys and self.count is not None and \
                m.target_system == self.gcs:
            ok = m.type == 0 and sorted(self.items) == list(range(self.count))
            self.count = None
            return [self.items[k] for k in sorted(self.items)] if ok else None
        return None


def _tlog(path, add, cfg: BridgeConfig, vehicle: list) -> list[str]:
    log = _open(path)
    core = BridgeCore(cfg, own_system=-1, own_component=-1)
    upload = _Upload()
    n = 0
    while True:
        try:
            m = log.recv_match()
        except Exception as exc:      # a truncated last record
            raise BagError(f"log '{path}': unreadable after {n} messages: {exc}") from None
        if m is None:
            break
        n += 1
        t = float(m._timestamp)
        try:
            outs = core.on_message(m, t)
        except Exception:             # a record the decoder cannot read: skipped, counted
            core.bad_packets += 1
            continue
        for o in outs:
            add(o)
        core.drain()                  # a log cannot be asked anything
        items = upload.on(m, core.autopilot.system_id) if core.autopilot else None
        for o in core.on_uploaded(items, t) if items is not None else []:
            add(o)
    notes = []
    if core.autopilot is None:
        notes.append("no autopilot HEARTBEAT in the log: nothing decoded")
    else:
        vehicle[0] = from_mav_type(core.autopilot.vehicle_type)
    if core.bad_packets:
        notes.append(f"{core.bad_packets} bad packets skipped")
    if core.no_battery_data:
        notes.append(core.no_battery_text() + ("" if core.batteries_published else
                                               ": no battery data in the log, no /battery"))
    if core.plan is None:
        notes.append("the mission was neither downloaded nor uploaded during this log: no "
                     "mission plan")
    return notes


def _dataflash(path, add, battery_id: int, cruise_mps: float, vehicle: list) -> list[str]:
    log = _open(path)
    st = _DfState()
    bad: dict[str, int] = {}
    why: dict[str, str] = {}
    while True:
        try:
            m = log.recv_match(type=BIN_TYPES)
        except Exception as exc:
            raise BagError(f"log '{path}': unreadable DataFlash record: {exc}") from None
        if m is None:
            break
        kind = m.get_type()
        try:
            if kind == "CURR":
                _df_curr(float(m._timestamp), m, st, battery_id)
                continue
            _df_record(kind, float(m._timestamp), m.to_dict(), st, add, battery_id,
                       cruise_mps)
        except (KeyError, TypeError, ValueError) as exc:   # a record without a needed field
            bad[kind] = bad.get(kind, 0) + 1
            why[kind] = f"{type(exc).__name__}: {exc}"
    notes = [f"{n} {k} records skipped ({why[k]})" for k, n in bad.items()]
    notes += _df_legacy_outputs(st, add, battery_id)
    vehicle[0] = from_ardupilot(st.firmware, st.params)
    if vehicle[0] is None:
        notes.append("no ArduPilot firmware (VER/MSG records) in the log: vehicle type unknown")
    cap = st.params.get("BATT_CAPACITY" if battery_id == 0 else f"BATT{battery_id + 1}_CAPACITY")
    if cap is not None:
        vehicle[1] = (f"BATT{'' if battery_id == 0 else battery_id + 1}_CAPACITY {cap:g} mAh"
                      if cap > 0 else "BATT_CAPACITY not set")
        vehicle[2] = cap / 1000.0 if cap > 0 else float("nan")
    if not st.n_bat and not st.curr:
        notes.append(f"no BAT records of instance {battery_id}: no /battery")
    if not st.n_arsp:
        notes.append("no ARSP records (no airspeed sensor?): no flight condition")
    if not st.mission.items:
        notes.append("no CMD records: no mission plan")
    elif not st.mission.started:
        notes.append("no mission command started in this log (no CMD record after the "
                     "mission's): the autopilot was not seen in AUTO")
    if st.mission.modes_seen:
        notes.append("flight modes: " + ", ".join(st.mission.modes_seen) + " (the mission is "
                     "the plan only in AUTO: autopilot.flight_mode)")
    return notes


@dataclass
class _DfState:
    """The latest values of a DataFlash log, as it is read in time order."""

    rho: float = NAN
    climb: float = NAN
    alt: float = NAN
    gs: float = NAN
    home: D.Home | None = None
    wind: D.Wind | None = None
    position: tuple = (NAN, NAN, NAN)     # POS: latitude, longitude [deg], altitude AMSL [m]
    mission: DataflashMission = field(default_factory=DataflashMission)
    params: dict = field(default_factory=dict)
    firmware: str = ""
    n_bat: int = 0
    n_arsp: int = 0
    n_pos: int = 0
    baro_crt: bool = False            # BARO has a climb rate (else GPS VZ)
    no_battery_data: int = 0          # BAT/CURR records without voltage and current
    gps_no_fix: int = 0
    curr: list = field(default_factory=list)      # CURR -> BatteryOut (if no BAT)
    gps_nav: list = field(default_factory=list)   # GPS -> NavOut (if no POS)


def _df_record(kind: str, t: float, g: dict, st: _DfState, add, battery_id: int,
               cruise_mps: float) -> None:
    """One DataFlash record into ``st`` (and outputs via ``add``); see the module docstring."""
    if kind == "BAT":
        inst = int(g.get("Inst", g.get("Instance", 0)))
        if inst != battery_id:
            return
        rem = g.get("RemPct", NAN)
        st.n_bat += 1
        s = D.BatterySample(
            inst, g["Volt"] if g.get("Volt", 0) > 0 else NAN, float(g.get("Curr", NAN)),
            rem / 100.0 if 0 <= rem <= 100 else NAN, g.get("CurrTot", NAN) / 1000.0,
            float(g.get("Temp", NAN)))
        if s.has_data:
            add(BatteryOut(t, s))
        else:
            st.no_battery_data += 1
    elif kind == "BARO" and int(g.get("I", 0)) == 0:
        p_pa, t_k = g.get("Press", NAN), g.get("Temp", NAN) + 273.15
        st.rho = D.baro_density_kgpm3(p_pa, t_k)
        st.baro_crt = "CRt" in g
        if st.baro_crt:
            st.climb = float(g["CRt"])
    elif kind == "GPS" and int(g.get("I", 0)) == 0:
        st.gs = float(g.get("Spd", NAN))
        _df_gps(t, g, st)
    elif kind == "POS":
        st.n_pos += 1
        st.alt = float(g["Alt"])
        st.position = (float(g["Lat"]), float(g["Lng"]), st.alt)
        add(NavOut(t, D.GlobalPosition(g["Lat"], g["Lng"], st.alt, NAN, NAN, NAN), st.home,
                   st.wind, 0, st.mission.current_item))
    elif kind == "ORGN" and int(g.get("Type", -1)) == 1:
        st.home = D.Home(g["Lat"], g["Lng"], g["Alt"])
    elif kind in ("XKF2", "NKF2") and int(g.get("C", 0)) == 0:
        st.wind = D.Wind(float(g.get("VWN", NAN)), float(g.get("VWE", NAN)), NAN)
    elif kind == "ARSP" and int(g.get("I", 0)) == 0:
        st.n_arsp += 1
        tas = D.true_airspeed_mps(float(g["Airspeed"]), st.rho, st.alt)
        add(FlightOut(t, tas, st.climb, st.alt, st.rho, st.gs))
    elif kind == "PARM":
        st.params[g["Name"]] = float(g["Value"])
    elif kind in ("VER", "MSG") and not st.firmware:
        text = str(g.get("FWS" if kind == "VER" else "Message", ""))
        st.firmware = text if text.startswith(("Ardu", "APM:")) else ""
    elif kind in ("CMD", "MODE", "ARM"):   # the mission, a command started in AUTO, the mode
        cruise = cruise_mps if math.isfinite(cruise_mps) else _cruise(st.params)
        plans = st.mission.on_mode(kind, t, g, st.firmware, st.position, st.home, cruise) \
            if kind != "CMD" else st.mission.on_cmd(t, g, dataflash_plan_builder(
                st.home, cruise, st.firmware.startswith("ArduCopter"),
                int(st.params.get("MIS_OPTIONS", 0)) & 4 != 0))     # (.dataflash_mission)
        for plan in plans:
            add(plan)


def _df_curr(t: float, m, st: _DfState, battery_id: int) -> None:
    """An old ``CURR`` record (module docstring) into ``st.curr``."""
    if battery_id != 0:
        return
    g, fmt = m.to_dict(), m.fmt

    def value(name: str) -> float:
        if name not in g:
            return NAN
        code = fmt.format[fmt.colhash[name]] if name in fmt.colhash else "f"
        return float(g[name]) / (100.0 if code in "hHiI" else 1.0)

    volt, cur = value("Volt"), value("Curr")
    s = D.BatterySample(0, volt if volt > 0 else NAN, cur, NAN,
                        value("CurrTot") / 1000.0, float(g.get("Temp", NAN)))
    if s.has_data:
        st.curr.append(BatteryOut(t, s))
    else:
        st.no_battery_data += 1


def _df_gps(t: float, g: dict, st: _DfState) -> None:
    """A GPS record's position (3D fix only) into ``st.gps_nav``; its altitude and climb
    rate while the log has no ``POS`` / ``BARO.CRt``."""
    if "Lat" not in g or "Lng" not in g or "Alt" not in g:
        return
    if int(g.get("Status", GPS_FIX_3D)) < GPS_FIX_3D:
        st.gps_no_fix += 1
        return
    vd = float(g.get("VZ", NAN))
    if not st.n_pos:
        st.alt = float(g["Alt"])
    if not st.baro_crt:
        st.climb = -vd
    st.gps_nav.append(NavOut(t, D.GlobalPosition(float(g["Lat"]), float(g["Lng"]),
                                                 float(g["Alt"]), NAN, NAN, vd),
                             st.home, st.wind, 0, -1))


def _df_legacy_outputs(st: _DfState, add, battery_id: int) -> list[str]:
    """CURR batteries if the log has no BAT, GPS positions if no POS; the notes."""
    notes = []
    if st.curr and not st.n_bat:
        for o in st.curr:
            add(o)
        notes.append(f"no BAT records: the battery is from {len(st.curr)} CURR records "
                     "(ArduPilot before 3.6)")
    if st.gps_nav and not st.n_pos:
        for o in st.gps_nav:
            add(o)
        notes.append(f"no POS records: the position is from {len(st.gps_nav)} GPS records "
                     "with a 3D fix (ArduPilot before 3.5)")
    if st.gps_no_fix and not st.n_pos:
        notes.append(f"{st.gps_no_fix} GPS records without a 3D fix: no position")
    if st.no_battery_data:
        notes.append(f"{st.no_battery_data} battery records of instance {battery_id} without "
                     "voltage or current (0 V: no battery monitor?): not published")
    return notes


def _cruise(params: dict[str, float]) -> float:
    for key in (("ardupilot", True), ("ardupilot", False)):
        for name, scale in CRUISE_PARAMS[key]:
            if params.get(name, 0) > 0:
                return params[name] * scale
    return NAN


def _run(argv) -> int:
    ap = argparse.ArgumentParser(prog="python -m uav_prop_model.bags.mavlog",
                                 description="ArduPilot DataFlash .bin or MAVLink .tlog -> "
                                             "uav_prop bag (rosbag2, MCAP).")
    ap.add_argument("log", help=".bin (ArduPilot onboard log) or .tlog (telemetry log)")
    ap.add_argument("--out", required=True, help="output bag directory")
    ap.add_argument("--battery-id", type=int, default=0, metavar="N",
                    help="battery: BAT instance (.bin) / BATTERY_STATUS id (.tlog); default 0")
    ap.add_argument("--battery-source", choices=("auto", "battery_status", "sys_status"),
                    default="auto", help=".tlog: as the bridge's battery_source")
    ap.add_argument("--cruise-airspeed", type=float, default=NAN, metavar="MPS",
                    help="cruise airspeed of mission legs without a speed item (default: "
                         "the autopilot parameter in the log)")
    add_aircraft_argument(ap)
    return run_import(ap, argv, lambda a: convert(
        a.log, a.out, battery_id=a.battery_id, battery_source=a.battery_source,
        cruise_airspeed_mps=a.cruise_airspeed, overwrite=a.overwrite, aircraft=a.aircraft))


def main(argv: list[str] | None = None) -> int:
    return cli_main(_run, argv)


if __name__ == "__main__":
    sys.exit(main())
