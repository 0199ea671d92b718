"""Generate ``bags/<mission>``: a simulated flight as an autopilot would have logged it.

``python -m uav_prop_model.bags.make_bags --out bags [--seed 7] [--missions docile dynamic]``

The flight is the suite's own simulation chain, run in-process on the same processors as the
live graph (no second implementation): :class:`MissionPlayerProcessor` (mission ticks) ->
:class:`~..estimation.propulsion_processor.PropulsionProcessor` (the powertrain, ESC seeing the
measured battery; through the node's message conversions) ->
:class:`BatterySimProcessor` (the "true" pack and its noisy, quantised power-module samples,
fed back to the propulsion processor as in the live demo graph), each with its parameters
from ``config/<node>.yaml`` as the demo graph loads them, overridden only where noted.

What goes into the bag is what a flight log holds, with the autopilot's conventions:

* ``/uav_prop/flight_condition`` (uav_prop_msgs/msg/FlightCondition, ``--flight-rate-hz``,
  default 20 Hz): airspeed, climb rate, altitude as an autopilot reports them: Gaussian noise
  (``--airspeed-noise-mps`` 0.2, ``--climb-noise-mps`` 0.1, ``--altitude-noise-m`` 0.5) and
  float32 values (MAVLink VFR_HUD fields are float32); density and ground speed NaN (unknown).
* ``/mavros/battery`` (sensor_msgs/msg/BatteryState, ``--battery-rate-hz``, default 10 Hz) as
  MAVROS publishes ArduPilot's BATTERY_STATUS: voltage with 10 mV sigma noise quantised to 1 mV,
  current NEGATIVE while discharging with 0.1 A sigma noise quantised to 10 mA, ``percentage``
  the autopilot's own coulomb count (consumed mAh against the nameplate BATT_CAPACITY, whole
  per cent, as ArduPilot's battery_remaining), three cell voltages (1 mV), temperature NaN.
* ``/sim/battery_truth`` (sensor_msgs/msg/BatteryState, every battery_rate/truth_rate-th battery
  sample, ``--truth-rate-hz`` default 1 Hz): the
  noiseless truth of the simulated pack, ``percentage`` = true SOC [0..1], for evaluating
  estimators offline. Not something a real flight has.

Header stamps are sample times from ``--start-epoch-s`` (a fixed date: bags are reproducible);
log (receive) times add a seeded 1-5 ms transport latency. Same seed and same code -> the same
messages at the same log times and the same metadata.yaml (tested; the MCAP bytes can differ
only in CDR alignment padding, which rclpy's Fast-CDR leaves uninitialised). Each bag is MCAP with zstd chunk compression, rosbag2 metadata version 9.
"""
from __future__ import annotations

import argparse
import copy
import math
import sys
import time
from pathlib import Path

import numpy as np

from . import io as bag_io
from .command_line import cli_main
from .io import BagError, BagWriter, node_params
from .qos import qos_profile

FLIGHT_TOPIC = "/uav_prop/flight_condition"
BATTERY_TOPIC = "/mavros/battery"
TRUTH_TOPIC = "/sim/battery_truth"
FLIGHT_TYPE = "uav_prop_msgs/msg/FlightCondition"
BATTERY_TYPE = "sensor_msgs/msg/BatteryState"
MISSIONS = ("docile", "dynamic")
DEFAULT_SEED = 7
DEFAULT_START_EPOCH_S = 1_717_236_000          # 2024-06-01T10:00:00Z
CELL_OFFSETS_V = (0.004, -0.002, -0.002)       # fixed cell imbalance of the simulated pack
CELL_NOISE_V = 0.003


def _f32(v: float) -> float:
    return float(np.float32(v))


def _q(v: float, quantum: float) -> float:
    return round(v / quantum) * quantum


def simulate_flight_log(mission: str, seed: int = DEFAULT_SEED, *, flight_rate_hz: float = 20.0,
                        battery_rate_hz: float = 10.0, truth_rate_hz: float = 1.0,
                        start_epoch_s: float = DEFAULT_START_EPOCH_S,
                        airspeed_noise_mps: float = 0.2, climb_noise_mps: float = 0.1,
                        altitude_noise_m: float = 0.5, capacity_mah: float = 6600.0,
                        end_time_s: float = math.nan) -> list[tuple[int, str, object]]:
    """The flight log of ``mission`` as ``[(log_time_ns, topic, rclpy message), ...]`` sorted."""
    from ..ros.battery_sim_node import BatterySimProcessor
    from ..ros.conversions import s_to_stamp, stamp_to_s
    from ..ros.mission_player_node import MissionPlayerProcessor
    from ..ros.propulsion_node import PropulsionMsgProcessor

    index = MISSIONS.index(mission) if mission in MISSIONS else 9
    rng = np.random.default_rng([seed, index, 1])
    player = MissionPlayerProcessor(node_params("mission_player", {
        "mission": mission, "rate_hz": flight_rate_hz, "end_time_s": end_time_s,
        "start_time_s": 0.0}))
    prop = PropulsionMsgProcessor(node_params("propulsion_node", {"use_measured_battery": True}))
    # the demo's "true" pack (config/battery_sim.yaml), sampled like ArduPilot's
    # BATTERY_STATUS: voltage in mV, current in cA
    sim = BatterySimProcessor(node_params("battery_sim", {
        "rate_hz": battery_rate_hz, "seed": (seed * 16 + index) % 2**31,
        "voltage_noise_std_v": 0.01, "current_noise_std_a": 0.1,
        "voltage_quantum_v": 0.001, "current_quantum_a": 0.01, "publish_current": True,
        "frame_id": "battery"}))
    truth_every = max(1, int(round(battery_rate_hz / truth_rate_hz)))   # battery samples
    n_samples = 0
    consumed_mah = 0.0
    last_meas_t: float | None = None
    log: list[tuple[int, int, str, object]] = []
    seq = 0

    def add(t_ns: int, topic: str, msg) -> None:
        nonlocal seq
        log.append((t_ns, seq, topic, msg))
        seq += 1

    def latency_ns() -> int:
        return int(rng.integers(1_000_000, 5_000_001))

    while True:
        fc = player.next_tick(0.0)
        if fc is None:
            break
        t_mission = stamp_to_s(fc.header.stamp)
        t = start_epoch_s + t_mission
        fc.header.stamp = s_to_stamp(t)
        ps = prop.on_flight_condition(fc, t)          # the "real" aircraft flies the clean one
        for meas, truth in sim.on_propulsion(ps, t):
            prop.on_battery(meas, stamp_to_s(meas.header.stamp))
            t_meas = stamp_to_s(meas.header.stamp)
            bat = copy.deepcopy(meas)
            i_dis = -bat.current if math.isfinite(bat.current) else 0.0
            if last_meas_t is not None:
                consumed_mah += i_dis * (t_meas - last_meas_t) / 3.6
            last_meas_t = t_meas
            remaining = max(0.0, min(100.0, round(100.0 * (1.0 - consumed_mah / capacity_mah))))
            bat.percentage = _f32(remaining / 100.0)
            bat.voltage = _f32(bat.voltage)
            bat.current = _f32(bat.current)
            bat.cell_voltage = [_f32(_q(bat.voltage / 3.0 + off + rng.normal(0.0, CELL_NOISE_V),
                                        0.001)) for off in CELL_OFFSETS_V]
            bat.cell_temperature = []
            bat.location = "id0"
            add(int(round(t_meas * 1e9)) + latency_ns(), BATTERY_TOPIC, bat)
            if n_samples % truth_every == 0:
                add(int(round(t_meas * 1e9)), TRUTH_TOPIC, truth)
            n_samples += 1
        noisy = copy.deepcopy(fc)
        noisy.airspeed_mps = _f32(fc.airspeed_mps + rng.normal(0.0, airspeed_noise_mps))
        noisy.climb_rate_mps = _f32(fc.climb_rate_mps + rng.normal(0.0, climb_noise_mps))
        noisy.altitude_m = _f32(fc.altitude_m + rng.normal(0.0, altitude_noise_m))
        add(int(round(t * 1e9)) + latency_ns(), FLIGHT_TOPIC, noisy)
    log.sort(key=lambda e: (e[0], e[1]))
    return [(t_ns, topic, msg) for t_ns, _, topic, msg in log]


def write_flight_bag(out: Path, mission: str, seed: int = DEFAULT_SEED, overwrite: bool = True,
                     **kwargs) -> dict[str, int]:
    """Simulate ``mission`` and write it as a rosbag2/MCAP bag at ``out``; returns counts."""
    log = simulate_flight_log(mission, seed, **kwargs)
    sensor = [qos_profile(reliable=True, depth=10)]
    with BagWriter(out, overwrite=overwrite,
                   custom_data={"uav_prop.mission": mission, "uav_prop.seed": str(seed),
                                "uav_prop.generator": "uav_prop_model.bags.make_bags"}) as w:
        w.add_topic(FLIGHT_TOPIC, FLIGHT_TYPE, sensor)
        w.add_topic(BATTERY_TOPIC, BATTERY_TYPE, sensor)
        w.add_topic(TRUTH_TOPIC, BATTERY_TYPE, sensor)
        for t_ns, topic, msg in log:
            w.write(topic, t_ns, bag_io.serialize(msg))
        counts = dict(w.counts)
    return counts


def _run(argv: list[str] | None) -> int:
    ap = argparse.ArgumentParser(prog="python -m uav_prop_model.bags.make_bags",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="bags", help="directory for the bags (default bags/)")
    ap.add_argument("--seed", type=int, default=DEFAULT_SEED, help="noise seed (default 7)")
    ap.add_argument("--missions", nargs="+", default=list(MISSIONS),
                    help="missions to generate (names in config/missions)")
    ap.add_argument("--flight-rate-hz", type=float, default=20.0)
    ap.add_argument("--battery-rate-hz", type=float, default=10.0)
    ap.add_argument("--truth-rate-hz", type=float, default=1.0)
    ap.add_argument("--end-time-s", type=float, default=math.nan,
                    help="cut the mission at this time (default: whole mission)")
    a = ap.parse_args(argv)
    for name, v, lo, hi in (("--flight-rate-hz", a.flight_rate_hz, 10.0, 50.0),
                            ("--battery-rate-hz", a.battery_rate_hz, 1.0, 10.0),
                            ("--truth-rate-hz", a.truth_rate_hz, 0.1, 10.0)):
        if not lo <= v <= hi:
            raise BagError(f"{name} {v:g} outside the autopilot-like range [{lo:g}, {hi:g}] Hz")
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    for m in a.missions:
        t0 = time.perf_counter()
        counts = write_flight_bag(out / m, m, a.seed, flight_rate_hz=a.flight_rate_hz,
                                  battery_rate_hz=a.battery_rate_hz,
                                  truth_rate_hz=a.truth_rate_hz, end_time_s=a.end_time_s)
        size = sum(f.stat().st_size for f in (out / m).iterdir())
        print(f"{out / m}: " + ", ".join(f"{t} {n}" for t, n in counts.items())
              + f"; {size / 1e6:.2f} MB; {time.perf_counter() - t0:.1f} s")
    return 0


def main(argv: list[str] | None = None) -> int:
    return cli_main(_run, argv)


if __name__ == "__main__":
    sys.exit(main())
