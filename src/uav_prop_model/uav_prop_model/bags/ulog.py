"""PX4 ULog -> uav_prop bag: ``python -m uav_prop_model.bags.ulog LOG.ulg --out BAG``.

Read with pyulog. Topics used (PX4 uORB names and units):

* ``battery_status`` (instance ``--battery-instance``) -> ``/battery``: ``voltage_v`` (0 or
  not finite = not measured -> NaN), ``current_a`` (positive discharging; PX4 writes -1 when
  the current is not measured -> NaN; a sample with neither is no battery data: not
  written, counted in a note), ``remaining`` [0..1] (-1 -> NaN), ``temperature``,
  ``voltage_cell_v[]`` of ``cell_count`` cells, ``capacity`` [mAh] -> Ah.
* ``airspeed_validated.true_airspeed_m_s`` (negative = unknown: NaN, counted,
  :func:`~.log_import.unknown_negative_airspeed`) -> ``/uav_prop/flight_condition`` at its
  rate, with the latest climb rate (-``vehicle_local_position.vz``), ground speed
  (hypot(vx, vy)), altitude AMSL (``vehicle_global_position.alt``, else
  ``vehicle_air_data.baro_alt_meter``) and density (``vehicle_air_data.rho``). No
  ``airspeed_validated`` (a multicopter) -> no flight condition (the bag is battery-only and
  a note says so).
* ``vehicle_global_position`` -> ``/uav_prop/navigation``, with ``home_position`` (if
  ``valid_hpos``), ``wind`` (``windspeed_north``/``east``, variances), ``vehicle_land_detected``
  (landed -> ON_GROUND, else IN_AIR) and ``mission_result.seq_current``.

The vehicle type: the PX4 parameter ``MAV_TYPE``; the pack the autopilot was set up for:
``BAT{N}_CAPACITY`` [mAh] and ``BAT{N}_N_CELLS`` (N = instance + 1), in the bag's metadata
(:mod:`.log_import`).

Times: ULog stamps are microseconds (since boot on hardware, since the Unix epoch in SITL);
they are kept as they are, as log time and header stamps (``--time-offset`` adds seconds).
PX4 does not log the mission items, so no mission plan is written; ``vehicle_status``
(``nav_state``, ``arming_state``) gives the plan of a return or a landing, and an empty plan in
the other modes (:mod:`~uav_prop_model.autopilot.flight_mode`), with the cruise speed of
``MPC_XY_CRUISE`` (multicopter) or ``FW_AIRSPD_TRIM``.
"""
from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from ..autopilot import decode as D
from ..autopilot.flight_mode import ModePlans, px4_nav_state
from ..autopilot.vehicle_type import from_px4_params
from ..autopilot.bridge_core import BatteryOut, FlightOut, NavOut
from .command_line import cli_main
from .io import BagError
from .log_import import (ImportResult, add_aircraft_argument, run_import, check_input,
                         unknown_negative_airspeed, write_bag)

NAN = math.nan


class _Topic:
    """One ULog dataset: time [us] and fields; ``at(t)`` = index of the latest row <= t."""

    def __init__(self, ds):
        self.data = ds.data
        self.t = ds.data["timestamp"].astype(np.int64)

    def field(self, name: str, default: float = NAN) -> np.ndarray:
        v = self.data.get(name)
        return v.astype(float) if v is not None else np.full(len(self.t), default)

    def latest(self, t_us: np.ndarray) -> np.ndarray:
        """Row index of the latest sample at or before each time (-1 = none yet)."""
        return np.searchsorted(self.t, t_us, side="right") - 1


def _pick(values: np.ndarray, idx: np.ndarray) -> np.ndarray:
    out = np.full(len(idx), NAN)
    ok = idx >= 0
    out[ok] = values[idx[ok]]
    return out


def _dataset(ulog, name: str, instance: int = 0):
    for ds in ulog.data_list:
        if ds.name == name and ds.multi_id == instance:
            return _Topic(ds)
    return None


def log_pack_text(params: dict, instance: int = 0) -> str:
    """The pack PX4 was set up for (``BAT{N}_CAPACITY``, ``BAT{N}_N_CELLS``), '' if unset."""
    n = instance + 1
    cap, cells = params.get(f"BAT{n}_CAPACITY", -1), params.get(f"BAT{n}_N_CELLS", 0)
    parts = ([f"BAT{n}_N_CELLS {int(cells)}"] if cells and cells > 0 else []) + \
        ([f"BAT{n}_CAPACITY {cap:g} mAh"] if cap and cap > 0 else [f"BAT{n}_CAPACITY not set"])
    return ", ".join(parts)


def log_capacity_ah(params: dict, instance: int = 0) -> float:
    """``BAT{N}_CAPACITY`` [Ah] (NaN if unset: PX4's -1)."""
    cap = params.get(f"BAT{instance + 1}_CAPACITY", -1)
    return cap / 1000.0 if cap and cap > 0 else float("nan")


def convert(path, out, *, battery_instance: int = 0, time_offset_s: float = 0.0,
            overwrite: bool = False, aircraft: str = "") -> ImportResult:
    from pyulog import ULog
    from ..ros.mavlink_bridge_node import output_to_msg

    p = check_input(path, (".ulg",))
    try:
        ulog = ULog(str(p))
    except Exception as exc:   # pyulog raises plain Exceptions on a corrupt file
        raise BagError(f"log '{p}' is not a readable ULog: {exc}") from None
    off_ns = int(round(time_offset_s * 1e9))
    notes: list[str] = []
    items: list = []

    def add(t_us: int, o):
        topic, msg = output_to_msg(o)
        items.append((int(t_us) * 1000 + off_ns, "/" + topic, msg))
        return msg

    def t_s(t_us) -> float:
        return int(t_us) * 1e-6 + time_offset_s

    bat = _dataset(ulog, "battery_status", battery_instance)
    if bat is None:
        notes.append(f"no battery_status instance {battery_instance}: no /battery")
    else:
        _battery(bat, battery_instance, add, t_s, notes)

    lpos = _dataset(ulog, "vehicle_local_position")
    gpos = _dataset(ulog, "vehicle_global_position")
    air = _dataset(ulog, "vehicle_air_data")
    arsp = _dataset(ulog, "airspeed_validated")
    if arsp is None:
        notes.append("no airspeed_validated (multicopter?): no flight condition; the bag is "
                     "battery-only")
    else:
        t = arsp.t
        tas = unknown_negative_airspeed(arsp.field("true_airspeed_m_s"), notes)
        climb = -_pick(lpos.field("vz"), lpos.latest(t)) if lpos else np.full(len(t), NAN)
        gs = (np.hypot(_pick(lpos.field("vx"), lpos.latest(t)),
                       _pick(lpos.field("vy"), lpos.latest(t))) if lpos
              else np.full(len(t), NAN))
        alt = _pick(gpos.field("alt"), gpos.latest(t)) if gpos else np.full(len(t), NAN)
        if air is not None:
            ia = air.latest(t)
            alt = np.where(np.isfinite(alt), alt, _pick(air.field("baro_alt_meter"), ia))
            rho = _pick(air.field("rho"), ia)
        else:
            rho = np.full(len(t), NAN)
        for i in range(len(t)):
            add(t[i], FlightOut(t_s(t[i]), float(tas[i]), float(climb[i]), float(alt[i]),
                                float(rho[i]) if rho[i] > 0 else NAN, float(gs[i])))

    if gpos is None:
        notes.append("no vehicle_global_position: no /uav_prop/navigation")
    else:
        _navigation(ulog, gpos, add, t_s)
    params = dict(ulog.initial_parameters)
    _mode_plans(ulog, gpos, params, add, t_s, notes)
    return write_bag(out, items, overwrite=overwrite, source=str(p.resolve()), notes=notes,
                     vehicle=from_px4_params(params),
                     log_pack=log_pack_text(params, battery_instance),
                     log_capacity_ah=log_capacity_ah(params, battery_instance), aircraft=aircraft)


def _battery(bat: _Topic, instance: int, add, t_s, notes: list[str]) -> None:
    """battery_status -> /battery samples (PX4 -1 current = not measured: NaN, noted)."""
    volt = bat.field("voltage_v")
    cur = bat.field("current_a")
    rem = bat.field("remaining")
    temp = bat.field("temperature")
    ncell = bat.field("cell_count", 0.0)
    cap = bat.field("capacity", -1.0)
    cells = [bat.field(f"voltage_cell_v[{i}]", 0.0) for i in range(14)]
    no_current = no_data = 0
    for i, t in enumerate(bat.t):
        v = volt[i] if volt[i] > 0 else NAN
        c = cur[i]
        if c == -1.0 or not math.isfinite(c):
            c, no_current = NAN, no_current + 1
        n = int(ncell[i]) if math.isfinite(ncell[i]) else 0
        cv_ = tuple(float(cells[k][i]) for k in range(min(n, 14)))
        if not all(0.5 < x < 5.0 for x in cv_):
            cv_ = ()
        s = D.BatterySample(instance, v, c,
                            rem[i] if 0.0 <= rem[i] <= 1.0 else NAN,
                            NAN, temp[i] if math.isfinite(temp[i]) else NAN, cv_)
        if not s.has_data:
            no_data += 1
            continue
        msg = add(t, BatteryOut(t_s(t), s))
        if cap[i] > 0:
            msg.capacity = msg.design_capacity = cap[i] / 1000.0
    if no_current:
        notes.append(f"battery current not measured (PX4 -1) in {no_current} of "
                     f"{len(bat.t)} samples: NaN")
    if no_data:
        notes.append(f"no battery data (0 V and no current) in {no_data} of {len(bat.t)} "
                     "battery_status samples: not written" +
                     (": no /battery" if no_data == len(bat.t) else ""))


def _navigation(ulog, gpos: _Topic, add, t_s) -> None:
    t = gpos.t
    lat, lon, alt = gpos.field("lat"), gpos.field("lon"), gpos.field("alt")
    home = _dataset(ulog, "home_position")
    wind = _dataset(ulog, "wind")
    land = _dataset(ulog, "vehicle_land_detected")
    mres = _dataset(ulog, "mission_result")
    cols = {}
    if home is not None:
        ih = home.latest(t)
        valid = _pick(home.field("valid_hpos", 1.0), ih) > 0
        for k in ("lat", "lon", "alt"):
            cols["home_" + k] = np.where(valid, _pick(home.field(k), ih), NAN)
    if wind is not None:
        iw = wind.latest(t)
        cols["wn"] = _pick(wind.field("windspeed_north"), iw)
        cols["we"] = _pick(wind.field("windspeed_east"), iw)
        var = _pick(wind.field("variance_north"), iw) + _pick(wind.field("variance_east"), iw)
        cols["wstd"] = np.sqrt(np.where(var >= 0, var / 2.0, NAN))
    landed = _pick(land.field("landed"), land.latest(t)) if land else np.full(len(t), NAN)
    cur = _pick(mres.field("seq_current"), mres.latest(t)) if mres else np.full(len(t), NAN)
    for i in range(len(t)):
        h = (D.Home(cols["home_lat"][i], cols["home_lon"][i], cols["home_alt"][i])
             if home is not None else None)
        w = D.Wind(cols["wn"][i], cols["we"][i], cols["wstd"][i]) if wind is not None else None
        ls = 0 if not math.isfinite(landed[i]) else (1 if landed[i] > 0 else 2)
        add(t[i], NavOut(t_s(t[i]), D.GlobalPosition(lat[i], lon[i], alt[i], NAN, NAN, NAN),
                         h, w, ls, int(cur[i]) if math.isfinite(cur[i]) else -1))


def _mode_plans(ulog, gpos, params: dict, add, t_s, notes: list[str]) -> None:
    """The plan of each vehicle_status mode (module docstring), at its position then."""
    vs = _dataset(ulog, "vehicle_status")
    if vs is None:
        return
    vt = from_px4_params(params)
    hovers = vt is not None and vt.vehicle_type == "multirotor"
    cruise = float(params.get("MPC_XY_CRUISE" if hovers else "FW_AIRSPD_TRIM", NAN))
    nav, arm = vs.field("nav_state", -1.0), vs.field("arming_state", 0.0)
    rows = [i for i in range(len(vs.t)) if i == 0 or nav[i] != nav[i - 1] or
            arm[i] != arm[i - 1]]                       # the changes only
    t = vs.t[rows]
    ig = gpos.latest(t) if gpos is not None else np.full(len(t), -1)
    pos = [_pick(gpos.field(k), ig) if gpos is not None else np.full(len(t), NAN)
           for k in ("lat", "lon", "alt")]
    home = _dataset(ulog, "home_position")
    if home is not None:
        ih = home.latest(t)
        ok = _pick(home.field("valid_hpos", 1.0), ih) > 0
        hp = [_pick(home.field(k), ih) for k in ("lat", "lon", "alt")]
    modes, seen = ModePlans(), []
    for j, i in enumerate(rows):
        mode = px4_nav_state(int(nav[i]))
        seen += [] if mode.name in seen else [mode.name]
        h = D.Home(*(float(c[j]) for c in hp)) if home is not None and ok[j] else None
        here = tuple(float(c[j]) for c in pos)
        for plan in modes.on_mode(mode, arm[i] == 2, t_s(t[j]), here, h, cruise, hovers):
            add(t[j], plan)
    notes.append("flight modes: " + ", ".join(seen) + " (PX4 does not log the mission: plans "
                 "of a return or a landing only)")


def _run(argv) -> int:
    ap = argparse.ArgumentParser(prog="python -m uav_prop_model.bags.ulog",
                                 description="PX4 ULog (.ulg) -> uav_prop bag (rosbag2, MCAP): "
                                             "/battery, /uav_prop/flight_condition, "
                                             "/uav_prop/navigation.")
    ap.add_argument("log", help="PX4 .ulg file")
    ap.add_argument("--out", required=True, help="output bag directory")
    ap.add_argument("--battery-instance", type=int, default=0, metavar="N",
                    help="battery_status multi-instance to import (default 0)")
    ap.add_argument("--time-offset", type=float, default=0.0, metavar="S",
                    help="seconds added to every ULog timestamp")
    add_aircraft_argument(ap)
    return run_import(ap, argv, lambda a: convert(
        a.log, a.out, battery_instance=a.battery_instance, time_offset_s=a.time_offset,
        overwrite=a.overwrite, aircraft=a.aircraft))


def main(argv: list[str] | None = None) -> int:
    return cli_main(_run, argv)


if __name__ == "__main__":
    sys.exit(main())
