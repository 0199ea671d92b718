"""A real PX4 log streamed as MAVLink through the bridge into the nodes (issue 23).

    python -m uav_prop_model.bench.real_bridge [--log ULG] [-p NAME:=VALUE ...] [--json OUT]

The ULog's own samples become the MAVLink messages PX4 sends (PX4's ``mavlink`` module
streams): HEARTBEAT (``MAV_TYPE`` of the log's parameters, autopilot PX4), VFR_HUD at the
position rate (PX4 sends the ground speed as airspeed for a multicopter without an airspeed
sensor: ``airspeed_validated`` when the log has it, else hypot(vx, vy); climb -vz; altitude
the baro altitude) and BATTERY_STATUS at the battery rate (total voltage in mV, current in cA).
Each message is packed to bytes, parsed by pymavlink, decoded by the bridge's core
(:class:`~uav_prop_model.autopilot.bridge_core.BridgeCore`) and its ROS messages go into the
propulsion and estimator processors exactly as the nodes would run them, on the log's clock.

Scored by the real-flight metrics (:mod:`.realdata_metrics`): the SOC against the coulomb
count of the measured current at the configured capacity, within 2 sigma, valid airborne,
and the one-step voltage RMSE; the same log battery-only (no FlightCondition) beside it.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

import numpy as np

os.environ.setdefault("MAVLINK20", "1")

from pymavlink.dialects.v20 import ardupilotmega as mav  # noqa: E402

from ..config import shared_data  # noqa: E402
from ..report.metrics import json_safe  # noqa: E402
from . import realdata_metrics as rm  # noqa: E402

UINT16_MAX = 65535
MAV_AUTOPILOT_PX4 = 12


def default_log() -> Path:
    return shared_data("autopilot", "px4_quadrotor_local.ulg")


def _topic(ulog, name: str):
    for d in ulog.data_list:
        if d.name == name and d.multi_id == 0:
            return d.data
    return None


def mavlink_stream(path: str | Path) -> tuple[list[tuple[float, object]], dict]:
    """The log's samples as (time [s], MAVLink message) in time order, and what was read."""
    from pyulog import ULog
    u = ULog(str(path))
    bat, pos = _topic(u, "battery_status"), _topic(u, "vehicle_local_position")
    air, spd = _topic(u, "vehicle_air_data"), _topic(u, "airspeed_validated")
    if bat is None or pos is None:
        raise ValueError(f"{path}: needs battery_status and vehicle_local_position")
    mav_type = int(u.initial_parameters.get("MAV_TYPE", 0))
    out: list[tuple[float, object]] = []
    t_pos = pos["timestamp"] * 1e-6
    alt_t = air["timestamp"] * 1e-6 if air is not None else None
    for k, t in enumerate(t_pos):
        gs = math.hypot(float(pos["vx"][k]), float(pos["vy"][k]))
        v = gs
        if spd is not None:
            j = int(np.searchsorted(spd["timestamp"] * 1e-6, t))
            v = float(spd["true_airspeed_m_s"][min(j, len(spd["timestamp"]) - 1)])
        alt = -float(pos["z"][k])
        if alt_t is not None:
            j = min(int(np.searchsorted(alt_t, t)), len(alt_t) - 1)
            alt = float(air["baro_alt_meter"][j])
        out.append((t, mav.MAVLink_vfr_hud_message(v, gs, 0, 0, alt, -float(pos["vz"][k]))))
    for k, t in enumerate(bat["timestamp"] * 1e-6):
        mv = int(round(float(bat["voltage_v"][k]) * 1000.0))
        cells = [min(mv, UINT16_MAX - 1)] + [UINT16_MAX] * 9
        ca = int(round(float(bat["current_a"][k]) * 100.0))
        out.append((t, mav.MAVLink_battery_status_message(0, 0, 0, 32767, cells, ca, -1, -1,
                                                           -1)))
    t0 = min(t for t, _ in out)
    for s in range(int(t0), int(max(t for t, _ in out)) + 1):
        out.append((float(s), mav.MAVLink_heartbeat_message(mav_type, MAV_AUTOPILOT_PX4,
                                                            0x80, 0, 4, 3)))
    out.sort(key=lambda x: x[0])
    info = {"mav_type": mav_type, "battery_samples": len(bat["timestamp"]),
            "position_samples": len(t_pos),
            "airspeed_source": "airspeed_validated" if spd is not None else
            "ground speed (as PX4 sends VFR_HUD for a multicopter)"}
    return out, info


def run(path: str | Path, overrides: dict | None = None, with_flight: bool = True) -> dict:
    """Stream ``path`` through bridge + processors; the metrics and what was run."""
    from ..autopilot.bridge_core import BridgeConfig, BridgeCore
    from ..bags.io import node_params
    from ..ros import topics
    from ..ros.estimator_node import EstimatorMsgProcessor
    from ..ros.mavlink_bridge_node import output_to_msg
    from ..ros.propulsion_node import PropulsionMsgProcessor

    over = overrides or {}
    prop = PropulsionMsgProcessor(node_params("propulsion_node", over.get("propulsion_node")))
    est = EstimatorMsgProcessor(node_params("estimator_node", over.get("estimator_node")))
    core = BridgeCore(BridgeConfig(request_rates=False), own_system=1, own_component=191)
    sender, parser = mav.MAVLink(None, srcSystem=1, srcComponent=1), mav.MAVLink(None)
    parser.robust_parsing = True
    stream, info = mavlink_stream(path)
    meas, outs, states = [], [], []
    for t, m in stream:
        for rx in parser.parse_buffer(m.pack(sender)) or []:
            for o in core.on_message(rx, t):
                topic, ros = output_to_msg(o)
                if topic == topics.FLIGHT_CONDITION and with_flight:
                    est.on_propulsion(prop.on_flight_condition(ros, t), t)
                elif topic == topics.BATTERY:
                    prop.on_battery(ros, t)
                    meas.append((t, ros.voltage, -ros.current))
                    o_est = est.on_battery(ros, t)
                    states.append((t, o_est.estimator_state))
                    if o_est.endurance is not None:
                        outs.append((t, o_est.endurance))
        core.drain()
    m = np.array(meas, dtype=float)
    d = rm.FlightData(
        t_s=m[:, 0], voltage_v=m[:, 1], current_a=m[:, 2],
        est_t_s=np.array([t for t, _ in outs]), soc=np.array([e.soc for _, e in outs]),
        soc_std=np.array([e.soc_std for _, e in outs]),
        endurance_s=np.array([e.endurance_s for _, e in outs]),
        valid=np.array([bool(e.valid) for _, e in outs]),
        state_t_s=np.array([t for t, _ in states]),
        measured_voltage_v=np.array([s.measured_voltage_v for _, s in states]),
        predicted_voltage_v=np.array([s.predicted_voltage_v for _, s in states]))
    capacity_ah = est.core.filter.capacity_nominal_ah
    metrics, _ = rm.flight_metrics(d, capacity_ah, est.core.filter.circuit.soc_from_rest_voltage)
    socs = d.soc[np.isfinite(d.soc)]
    notes = sorted({e.status_text for _, e in outs if e.status_text})[:8]
    return {"log": str(path), **info, "with_flight_condition": with_flight,
            "capacity_ah_assumed": capacity_ah, "metrics": metrics,
            "soc_first": float(socs[0]) if len(socs) else math.nan,
            "soc_last": float(socs[-1]) if len(socs) else math.nan,
            "current_sources": sorted({s.current_source for _, s in states}),
            "status_texts": notes}


def main(argv: list[str] | None = None) -> int:
    from ..bags.offline import cli_nodes
    from ..ros.param_overrides import apply_overrides
    ap = argparse.ArgumentParser(prog="python -m uav_prop_model.bench.real_bridge",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--log", default=str(default_log()), help="PX4 ULog (default: the "
                    "shared real quadrotor log)")
    ap.add_argument("-p", dest="params", action="append", default=[], metavar="NAME:=VALUE")
    ap.add_argument("--json", default="", help="write the figures here too")
    a = ap.parse_args(argv)
    over = apply_overrides(a.params, cli_nodes())
    res = {"flight_condition": run(a.log, over, True), "battery_only": run(a.log, over, False)}
    for k, r in res.items():
        mt = r["metrics"]
        print(f"{k:17s} SOC {r['soc_first']:.3f} -> {r['soc_last']:.3f}; within 2 sigma of the "
              f"coulomb count {mt['soc_2sigma_coverage']:.3f}; SOC vs coulomb rmse "
              f"{mt['soc_rmse_vs_coulomb']:.4f}; valid airborne {mt['valid_frac_airborne']:.3f};"
              f" V rmse {mt['voltage_rmse_airborne_v']:.3f} V; current {r['current_sources']}")
    if a.json:
        Path(a.json).write_text(json.dumps(json_safe(res), indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
