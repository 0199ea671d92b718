"""The faults of issue 27, each flown through the whole estimator and judged against the truth.

    python -m uav_prop_model.bench.fault_cases [--only NAME ...] [--json F]

Each case flies the docile mission through mission -> PropulsionProcessor -> BatterySim ->
EstimatorProcessor (the nodes' message processors, 10 Hz) with one fault injected into what the
estimator receives, or one event (a restart, a swap, a time jump) between the simulator and the
estimator. The truth is the simulated pack (its own capacity and resistance, not the
estimator's configuration). "Confident wrong" = valid, status OK and |SOC error| > 2 sigma.

Printed per case: outputs, valid share, share of valid outputs beyond 2 sigma (target <= 10 %),
valid outputs beyond 4 sigma with status OK (target 0), confident-wrong outputs, the largest
valid error, the first time after the fault's onset that the output stopped saying OK (target:
within 60 s where observable); from that flag on, the share of all outputs (each has a sigma)
beyond 2 sigma and the last one's error; which targets the case misses ("met"; cases that are
no fault -- nominal, the pad, input rates -- have no onset and are judged on the sigma only).
The simulator shares the estimator's circuit equations, so these figures are a sanity check of
the fault handling, not proof of the model; the real flights are `make realdata`'s.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace

from ..forecast.mission import Mission
from ..ros import conversions as cv
from ..ros.battery_sim_node import BatterySimProcessor
from ..ros.estimator_node import EstimatorMsgProcessor
from ..ros.propulsion_node import PropulsionMsgProcessor

RATE_HZ = 10.0      # flight condition rate
OK = 0              # EnduranceEstimate.STATUS_OK
START_UP = ("converging", "no load", "initialised from this voltage")   # the start-up, not a flag


@dataclass
class Row:
    t: float
    soc: float
    soc_std: float
    valid: bool
    status: int
    text: str
    truth: float


@dataclass
class Run:
    """One simulated flight with hooks: the estimator sees what the hook makes of each sample."""
    mission: str = "docile"
    est_params: dict | None = None
    sim_params: dict | None = None
    rows: list = field(default_factory=list)

    def __post_init__(self):
        self.m = Mission.builtin(self.mission)
        self.prop = PropulsionMsgProcessor()
        self.sim = BatterySimProcessor(self.sim_params)
        self.est = EstimatorMsgProcessor(self.est_params)
        self.t = 0.0            # stamps (sim time)
        self.t_mission = 0.0    # where in the mission
        self.hold: list = []    # (msg) held back for a burst

    def _keep(self, out, truth: float, t: float) -> None:
        e = out.endurance if out is not None else None
        if e is not None:
            self.rows.append(Row(t, e.soc, e.soc_std, bool(e.valid), int(e.status),
                                 e.status_text, truth))

    def fly(self, seconds: float, hook=None, arrival=None, until_soc: float = -1.0) -> "Run":
        """Fly the mission on (looping) for ``seconds``; ``hook(msg, t)`` edits or drops (None)
        a measured sample; ``arrival(t)`` -> None (deliver now) or the time it is received."""
        for _ in range(int(round(seconds * RATE_HZ))):
            t = self.t
            f = self.m.sample(self.t_mission % self.m.duration_s)
            fc = cv.make_flight_condition(t + 1e-3, f.airspeed_mps, f.climb_rate_mps,
                                          f.altitude_m)
            ps = self.prop.on_flight_condition(fc, t)
            self.est.on_propulsion(ps, t)
            for meas, truth in self.sim.on_propulsion(ps, t):
                if hook is not None:
                    meas = hook(meas, t)
                    if meas is None:
                        continue
                self.prop.on_battery(meas, t)
                self._deliver(meas, truth.percentage, t, arrival)
            self._keep(self.est.check_staleness(t), self.sim.soc, t)
            self.t += 1.0 / RATE_HZ
            self.t_mission += 1.0 / RATE_HZ
            if self.sim.soc <= until_soc:
                break
        return self

    def _deliver(self, meas, truth: float, t: float, arrival) -> None:
        if arrival is None:
            self._keep(self.est.on_battery(meas, t), truth, t)
            return
        self.hold.append((meas, truth))
        t_rx = arrival(t)
        if t_rx is not None:
            for m, tr in self.hold:
                self._keep(self.est.on_battery(m, t_rx), tr, t_rx)
            self.hold = []

    def rest(self, seconds: float, rate_hz: float = 10.0) -> "Run":
        """On the ground, motors off: the pack's rest voltage at 0 A (the simulator's OCV
        plus its noise-free relaxation is left out: a rested pack)."""
        v = self.sim.circuit.open_circuit_voltage_v(self.sim.x)
        for _ in range(int(round(seconds * rate_hz))):
            msg = cv.make_battery_state(self.t, v, 0.0)
            self._keep(self.est.on_battery(msg, self.t), self.sim.soc, self.t)
            self.t += 1.0 / rate_hz
        self.sim.t = self.sim.next_sample_s = None
        return self

    def new_pack(self, soc: float, **sim) -> "Run":
        self.sim = BatterySimProcessor({**(self.sim_params or {}), **sim, "initial_soc": soc})
        return self

    def restart(self, params: dict | None = None) -> "Run":
        """The estimator node restarts (kill -9 and start again)."""
        self.est = EstimatorMsgProcessor(params if params is not None else self.est_params)
        return self

    def relax(self, seconds: float) -> "Run":
        """Landed, motors off: the simulator's own pack at 0 A (its RC pairs relax, so the
        rest voltage rises, with the sensor's noise), unlike ``rest``'s constant OCV; the
        estimator gets no propulsion samples (the model is stale on the ground)."""
        from uav_prop_msgs.msg import PropulsionState
        for _ in range(int(round(seconds * RATE_HZ))):
            t, ps = self.t, PropulsionState()
            ps.header.stamp = cv.s_to_stamp(t)
            ps.predicted_discharge_current_a, ps.valid = 0.0, True
            for meas, truth in self.sim.on_propulsion(ps, t):
                self._deliver(meas, truth.percentage, t, None)
            self._keep(self.est.check_staleness(t), self.sim.soc, t)
            self.t += 1.0 / RATE_HZ
        return self


def judge(name: str, rows: list[Row], onset_s: float, wall_s: float) -> dict:
    """The case's figures (see the module docstring)."""
    valid = [r for r in rows if r.valid]
    z = [abs(r.soc - r.truth) / max(r.soc_std, 1e-9) for r in valid]
    beyond2 = sum(x > 2.0 for x in z)
    ok4 = sum(x > 4.0 and r.status == OK for x, r in zip(z, valid))
    wrong = sum(x > 2.0 and r.status == OK for x, r in zip(z, valid))
    after = [r for r in rows if r.t >= onset_s]
    flagged = next((r for r in after if r.status != OK and not r.text.startswith(START_UP)),
                   None)
    worst = max(valid, key=lambda r: abs(r.soc - r.truth), default=None)
    named = [r for r in after if flagged is not None and r.t >= flagged.t]   # valid or not
    z_named = [abs(r.soc - r.truth) / max(r.soc_std, 1e-9) for r in named]
    res = {
        "case": name, "outputs": len(rows),
        "valid_pct": 100.0 * len(valid) / max(len(rows), 1),
        "beyond_2sigma_pct": 100.0 * beyond2 / max(len(valid), 1),
        "ok_beyond_4sigma": ok4, "confident_wrong": wrong,
        "max_valid_error_pts": 100.0 * abs(worst.soc - worst.truth) if worst else math.nan,
        "flagged_after_s": (flagged.t - onset_s) if flagged else math.nan,
        "named_beyond_2sigma_pct": (100.0 * sum(x > 2.0 for x in z_named) / len(z_named))
        if z_named else math.nan,
        "named_end_error_pts": 100.0 * (named[-1].soc - named[-1].truth) if named else math.nan,
        "flag_text": flagged.text[:70] if flagged else "",
        "wall_s": wall_s,
    }
    res["met"] = targets_met(res, onset_s)
    return res


def targets_met(res: dict, onset_s: float) -> str:
    """'yes', or the issue 27 targets the case misses: <= 10 % of valid outputs beyond 2 sigma,
    none beyond 4 sigma with status OK, flagged within 60 s of the onset (a fault case)."""
    miss = []
    if res["beyond_2sigma_pct"] > 10.0:
        miss.append(">2sig")
    if res["ok_beyond_4sigma"]:
        miss.append("OK>4sig")
    if math.isfinite(onset_s) and not res["flagged_after_s"] <= 60.0:
        miss.append("flag")
    return "yes" if not miss else "no: " + ",".join(miss)


def _offset(dv):
    def hook(m, t):
        m.voltage += dv
        return m
    return hook


def _from(t0, hook):
    return lambda m, t: hook(m, t) if t >= t0 else m


def _drift(m, t):
    if 60.0 <= t:
        m.voltage += 1e-3 * min(t - 60.0, 600.0)
    return m


def _scale(m, t):
    m.current *= 1.25
    return m


def _flip(m, t):
    m.current = -m.current
    return m


def _regen(m, t):
    if 300.0 <= t < 330.0:
        m.current = 5.0        # ROS sign: charging is positive
    return m


def _future_once(m, t):
    if abs(t - 300.0) < 0.05:
        m.header.stamp = cv.s_to_stamp(t + 1e6)
    return m


def _landed_relaxing():
    """No fault: the landing after a deep discharge (no swap, no cell fault)."""
    return Run().fly(6000.0, until_soc=0.05).relax(120.0), math.inf


def _knee_file(tmp: Path, shift: float) -> str:
    # the true pack's OCV curve with its knee moved by ``shift`` of SOC (the configured
    # curve at s - shift (1 - s)), refitted as its own C_b polynomial: a truth whose
    # curve is not the estimator's
    import numpy as np
    import yaml
    from dataclasses import replace as _replace
    from ..battery.chemistry import BatteryParams, storage_polynomial_for_ocv
    from ..battery.circuit import BatteryCircuit
    base = BatteryParams.from_yaml()
    c, s = BatteryCircuit(base), np.linspace(0.0, 1.0, 51)
    ocv = [c.ocv_at_soc_v(x) / base.cells_series
           for x in np.clip(s - shift * (1.0 - s), 0.01, 1.0)]
    d = _replace(base, **storage_polynomial_for_ocv(base, ocv)).as_dict()
    f = tmp / f"battery_knee_{shift:+.2f}.yaml"
    f.write_text(yaml.safe_dump({"battery": {k: (float(v) if k != "cells_series" else
                                                 int(v)) for k, v in d.items()}}))
    return str(f)


def _weak(sim: dict):
    return lambda: (Run(sim_params=sim).fly(6000.0, until_soc=0.05), 0.0)


def _sag_beyond(extra_ohm: float, t0: float):
    """From ``t0`` a sag ``extra_ohm`` x the current the learnt resistance did not explain
    (a cell failing in flight)."""
    def hook(m, t):
        if t >= t0:
            m.voltage -= extra_ohm * max(-m.current, 0.0)   # ROS sign: discharging < 0
        return m
    return lambda: (Run().fly(600.0, hook=hook), t0)


def _near_empty_cases(tmp: Path) -> dict:
    """Weak and cold packs, and a truth whose OCV knee is not the configured curve's, each
    flown to 5 % (issue 27, item 3)."""
    return {
        "weak pack: resistance x2.5, capacity x0.8, flown to 5 %": _weak(
            {"resistance_scale": 2.5, "capacity_scale": 0.8}),
        "cold pack: resistance x3 from take-off": _weak({"resistance_scale": 3.0}),
        "weak pack: resistance x5, capacity x0.7, flown to 5 %": _weak(
            {"resistance_scale": 5.0, "capacity_scale": 0.7}),
        "cold pack: resistance x5 from take-off": _weak({"resistance_scale": 5.0}),
        "OCV knee 0.04 higher, flown to 5 %": lambda: _weak(
            {"battery_file": _knee_file(tmp, 0.04)})(),
        "OCV knee 0.04 lower, flown to 5 %": lambda: _weak(
            {"battery_file": _knee_file(tmp, -0.04)})(),
        "sag 0.03 ohm beyond the learnt resistance from 300 s": _sag_beyond(0.03, 300.0),
    }


def case_runs(tmp: Path) -> dict:
    """name -> (callable returning (Run, onset_s))."""
    sf = str(tmp / "state.json")

    def ground_swap():
        r = Run().fly(3000.0, until_soc=0.30).rest(60.0)
        onset = r.t
        r.new_pack(0.50).rest(60.0)
        r.t_mission = 0.0
        return r.fly(900.0), onset

    def hot_swap():
        r = Run().fly(300.0)
        r.new_pack(1.0)
        return r.fly(600.0), 300.0

    def swap_down():
        r = Run(est_params={"state_file": sf}).fly(3000.0, until_soc=0.80)
        onset = r.t
        r.restart().new_pack(0.45)
        return r.fly(600.0), math.inf       # not a fault: nothing to flag (onset unused)

    def restart_no_state():
        r = Run().fly(300.0)
        return r.restart().fly(900.0), 300.0

    def no_sag():
        r = Run()

        def flat(m, t):
            m.voltage = round(r.sim.circuit.open_circuit_voltage_v(r.sim.x), 2)
            return m
        return r.fly(1500.0, flat), 0.0

    def bursts():
        return Run().fly(600.0, arrival=lambda t: t if abs(t - round(t)) < 0.05 else None), math.inf

    def pad_spin_up():
        # on the pad, then the motors idling at a few A for 15 s before take-off (no flight
        # condition yet: the model has nothing to say); then the flight
        r = Run().rest(60.0)
        idle = SimpleNamespace(valid=True, predicted_discharge_current_a=3.0)
        for _ in range(150):
            for meas, truth in r.sim.on_propulsion(idle, r.t):
                r._deliver(meas, truth.percentage, r.t, None)
            r._keep(r.est.check_staleness(r.t), r.sim.soc, r.t)
            r.t += 1.0 / RATE_HZ
        return r.fly(600.0), math.inf       # not a fault: nothing to flag (onset unused)

    return {
        "offset +0.3 V at 70 %": lambda: (Run(sim_params={"initial_soc": 0.7})
                                          .fly(900.0, _offset(0.3)), 0.0),
        "offset -0.3 V at 70 %": lambda: (Run(sim_params={"initial_soc": 0.7})
                                          .fly(900.0, _offset(-0.3)), 0.0),
        "drift +1 mV/s for 10 min": lambda: (Run().fly(1500.0, _drift), 60.0),
        "nameplate 6.6 Ah, pack 4.5 Ah": lambda: (Run(sim_params={"capacity_scale": 4.5 / 6.6})
                                                  .fly(3000.0, until_soc=0.05), 0.0),
        "current scale x1.25": lambda: (Run().fly(1500.0, _scale), 0.0),
        "sign flip from 300 s": lambda: (Run().fly(1200.0, _from(300.0, _flip)), 300.0),
        "restart without state at 300 s": restart_no_state,
        "stamp 1e6 s ahead once": lambda: (Run().fly(900.0, _future_once), 300.0),
        "ground swap 30 % -> 50 %": ground_swap,
        "hot swap in flight": hot_swap,
        "swap while down 0.8 -> 0.45": swap_down,
        "regen -5 A for 30 s": lambda: (Run().fly(600.0, _regen), 300.0),
        "bursts of 10 per second": bursts,
        "battery at 1 kHz": lambda: (Run(sim_params={"rate_hz": 1000.0}).fly(120.0), math.inf),
        "flown to 5 %": lambda: (Run().fly(6000.0, until_soc=0.05), math.inf),
        "pack 30 % below nameplate": lambda: (Run(sim_params={"capacity_scale": 0.7})
                                              .fly(6000.0, until_soc=0.05), 0.0),
        "no sag (voltage = OCV)": no_sag,
        "pad 60 s then flight": lambda: (Run().rest(60.0).fly(600.0), math.inf),
        "landed at 5 %, relaxing 120 s": _landed_relaxing,
        "nominal": lambda: (Run().fly(1500.0), math.inf),
        "pad, idle spin-up 3 A 15 s, flight": pad_spin_up,
        **_near_empty_cases(tmp),     # issue 27 item 3 (weak_pack_check)
    }


COLUMNS = list(zip(
    ("case", "outputs", "valid_pct", "beyond_2sigma_pct", "ok_beyond_4sigma", "confident_wrong",
     "max_valid_error_pts", "flagged_after_s", "named_beyond_2sigma_pct", "named_end_error_pts",
     "met", "flag_text"),
    ("{:<32}", "{:>7}", "{:>6.1f}", "{:>7.1f}", "{:>6}", "{:>6}", "{:>6.1f}", "{:>7.1f}",
     "{:>7.1f}", "{:>+7.1f}", " {:<16}", " {}")))
HEAD = ("case", "outputs", "valid%", ">2sig%", "OK>4s", "c.wrong", "maxerr", "flag s", "nmd>2s%",
        "nmd.err", " met            ", "flag text")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m uav_prop_model.bench.fault_cases",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", nargs="*", default=None, help="cases whose name has one of these")
    ap.add_argument("--json", default="", help="write the figures to this file")
    a = ap.parse_args(argv)
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        cases = case_runs(Path(tmp))
        print(" ".join(f"{h:>7}" if i else f"{h:<32}" for i, h in enumerate(HEAD)))
        for name, make in cases.items():
            if a.only and not any(s in name for s in a.only):
                continue
            t0 = time.perf_counter()
            run, onset = make()
            res = judge(name, run.rows, onset, time.perf_counter() - t0)
            results.append(res)
            print(" ".join(fmt.format(res[k]) for k, fmt in COLUMNS), flush=True)
    if a.json:
        Path(a.json).write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
