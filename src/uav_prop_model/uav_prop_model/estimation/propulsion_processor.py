"""The propulsion model as a processor: flight condition in, every component's operating
point out.

:class:`PropulsionProcessor` (no ROS, no clock) turns each flight-condition sample
(:class:`~.samples.FlightConditionSample`) into one :class:`~.results.PropulsionPrediction`
by calling :meth:`Powertrain.solve`; the propulsion node (``ros/propulsion_node.py``) converts
the messages (uav_prop_msgs/FlightCondition in, PropulsionState out) and publishes.

Battery voltage seen by the ESC:

* no measured battery (or it is older than ``battery_timeout_s``): the processor integrates its
  own battery circuit (as the paper), holding the last predicted current between inputs
  (zero-order hold, step at most ``max_step_s``); the circuit sub-message then carries its
  charges, OCV and SOC.
* measured battery samples (``use_measured_battery``): the chain is solved for the
  *rested circuit state with the same internal voltage* V_p as the measured terminal voltage
  (``BatteryCircuit.node_voltage_of_terminal_v``; I measured if finite, else the last
  predicted current), so the ESC input voltage is the measured one at the measured load;
  the circuit sub-message's charges/SOC are then NaN (SOC is the estimator's job) and
  ``battery_measured`` is true.

Invalid input (NaN, airspeed out of range, |climb| >= airspeed for a fixed wing, altitude
outside the ISA troposphere, a model exception) gives a prediction that is not valid (no operating point) with
the reason in ``status``; the own battery is not advanced with a made-up current (the last
valid current is held). In ``input_mode: separate`` the airspeed message triggers the output
(climb rate and altitude are the latest values; missing or older than ``separate_timeout_s``
-> invalid).

Vehicle type (the chain's ``hovers``): a multirotor or VTOL flies at any airspeed >= 0 (for
a rotorcraft the airspeed is the horizontal air-relative speed and the climb rate is apart
from it): ``min_airspeed_mps`` and the stall-speed floor apply to a fixed wing only. Whether
a multirotor at 0 m/s is hovering or on the ground is not decided here (the model's hover
power is published; the estimator compares it with the measured power).
"""
from __future__ import annotations

import math
from pathlib import Path

from ..aircraft_file import load_aircraft
from ..battery.pack_params import PACK_PARAMS, node_pack
from ..params import Param, changed_at_runtime, validate_all
from ..propulsion.atmosphere import RHO0_KGPM3
from ..propulsion.powertrain import Powertrain
from ..propulsion.vehicle import power_chain
from .input_checks import (DUPLICATE, JUMP_BACK, JUMP_FORWARD, LEVEL_OK, LEVEL_STALE,
                           LEVEL_WARN, OUT_OF_ORDER, DiagEntry, FlightGate, InputMonitor,
                           StampMonitor)
from .propulsion_inputs import BatteryReading, battery_reading, flight_from_values, wide_limits
from .results import PropulsionPrediction
from .samples import BatterySample, FlightConditionSample, stamp_or

__all__ = ["PropulsionProcessor", "NODE_NAME", "PARAMS"]

DENSITY_RANGE_KGPM3 = (0.3, 1.6)        # a measured density outside this is a sensor fault
NODE_NAME = "propulsion_node"
_BATTERY_LIMITS = wide_limits(min_voltage_v=1.0)   # the measured battery the ESC sees

PARAMS: dict[str, Param] = {
    "input_mode": Param("flight_condition", "input topics: one stamped FlightCondition, or "
                        "airspeed/climb rate/altitude as separate std_msgs/Float64",
                        choices=("flight_condition", "separate")),
    "use_measured_battery": Param(True, "subscribe to the measured sensor_msgs/BatteryState and "
                                  "let the ESC see its voltage"),
    "battery_timeout_s": Param(2.0, "measured battery older than this is ignored (own circuit "
                               "used)", "s", 0.01, 3600.0, runtime_changeable=True),
    "initial_soc": Param(1.0, "initial SOC of the node's own battery circuit", "-", 0.0, 1.0),
    "max_step_s": Param(1.0, "largest own-circuit integration step (longer input gaps are "
                        "clipped)", "s", 0.001, 60.0),
    "separate_timeout_s": Param(1.0, "separate mode: climb rate/altitude older than this are "
                                "treated as missing", "s", 0.01, 3600.0, runtime_changeable=True),
    "config_dir": Param("", "directory of aircraft/propeller/motor/esc/battery.yaml (the "
                        "older form of an aircraft); empty = the aircraft file's"),
    **PACK_PARAMS,
    # ---- hardening (docs/hardening.md)
    "flight_period_s": Param(0.05, "expected period of the flight condition; silent for more "
                             "than 2x -> an invalid PropulsionState is published", "s",
                             0.001, 60.0),
    "loop_jump_s": Param(1.0, "a stamp this much older than the previous one is a time jump "
                         "back (bag loop): the own battery circuit resets", "s", 0.001, 1e6),
    "min_airspeed_mps": Param(3.0, "plausible airspeed, lower limit (a fixed wing's; a "
                              "multirotor or VTOL accepts 0)", "m/s", 0.0, 100.0,
                              runtime_changeable=True),
    "max_airspeed_mps": Param(60.0, "plausible airspeed, upper limit", "m/s", 1.0, 150.0,
                              runtime_changeable=True),
    "min_model_airspeed_mps": Param(0.0, "below this airspeed the aircraft is on the ground or "
                                    "water, not flying: no model power is published (the "
                                    "estimator uses the measured power); 0 = the aircraft's "
                                    "stall speed at ISA sea level (a multirotor or VTOL: 0, "
                                    "it hovers)", "m/s", 0.0, 100.0),
    "max_vertical_speed_mps": Param(50.0, "altitude changes faster than this between two "
                                    "samples are jumps (rejected)", "m/s", 0.1, 1000.0,
                                    runtime_changeable=True),
}


class PropulsionProcessor:
    """Flight condition (+ optional measured battery) -> prediction. No ROS inside."""

    def __init__(self, params: dict | None = None, powertrain: Powertrain | None = None):
        self.p = validate_all(NODE_NAME, PARAMS, params)
        self.aircraft = load_aircraft(self.p.aircraft)
        self.pt = powertrain or self._chain()
        self.circuit = self.pt.battery
        self.hovers = bool(getattr(self.pt, "hovers", False))    # multirotor, VTOL
        self._min_model_airspeed_mps = self.p.min_model_airspeed_mps or \
            self.pt.min_flying_airspeed_mps(RHO0_KGPM3)
        self.x = self.circuit.initial_state(self.p.initial_soc)
        self._t_last: float | None = None
        self._i_last = 0.0
        self._meas: BatteryReading | None = None
        self._meas_t = -math.inf
        self._meq_vp = math.nan      # cache of _measured_equivalent_state
        self._meq_x = None
        self._sep: dict[str, tuple[float, float]] = {}
        self.inputs = 0
        self.invalid = 0
        self.saturated = 0
        self.resets = 0
        self.internal_errors = 0
        self.last_status = ""
        self.flight_in = InputMonitor("flight_condition", self.p.flight_period_s)
        self.batt_in = InputMonitor("battery", self.p.battery_timeout_s / 2.0)
        self.stamps = StampMonitor(self.p.loop_jump_s, max_gap_s=self.p.max_step_s)
        self.gate = FlightGate(**self._gate_limits())
        self._last_msg: FlightConditionSample | None = None

    def _chain(self):
        """The aircraft's chain (``config_dir``: the old directory of component files)."""
        if self.p.config_dir:
            return Powertrain.from_config(self.p.config_dir, battery=node_pack(
                self.p, str(Path(self.p.config_dir) / "battery.yaml")))
        return power_chain(self.aircraft, node_pack(self.p))

    def _gate_limits(self) -> dict:
        p = self.p
        lowest = 0.0 if getattr(self, "hovers", False) else p.min_airspeed_mps
        return {"min_airspeed_mps": lowest, "max_airspeed_mps": p.max_airspeed_mps,
                "max_vertical_speed_mps": p.max_vertical_speed_mps}

    # ------------------------------------------------------------------ inputs
    def on_battery(self, msg: BatterySample, t_s: float, arrival_s: float | None = None
                   ) -> None:
        """Store a measured battery sample (used by the next flight-condition input).
        ``arrival_s``: receive time on the steady clock (rates, staleness; default t_s)."""
        arr = t_s if arrival_s is None else arrival_s
        self.batt_in.arrived(arr)
        r = battery_reading(msg, _BATTERY_LIMITS)
        if r.voltage_valid:
            self._meas, self._meas_t = r, float(t_s)
            self.batt_in.accept(arr)
        else:
            self.batt_in.reject(r.reason)

    def on_separate(self, kind: str, value: float, t_s: float,
                    arrival_s: float | None = None) -> PropulsionPrediction | None:
        """``kind`` in airspeed|climb_rate|altitude; the airspeed sample returns an output."""
        self._sep[kind] = (float(value), float(t_s))
        if kind != "airspeed":
            return None
        vals, stale = {"climb_rate": math.nan, "altitude": math.nan}, []
        for key in vals:
            val, t = self._sep.get(key, (math.nan, -math.inf))
            if t_s - t <= self.p.separate_timeout_s:
                vals[key] = val
            else:
                stale.append(key)
        msg = FlightConditionSample(float(t_s), float(value), vals["climb_rate"],
                                    vals["altitude"])
        out = self.on_flight_condition(msg, t_s, arrival_s)
        if stale:
            out.status = f"missing/stale {', '.join(stale)}; " + out.status
        return out

    def on_flight_condition(self, msg: FlightConditionSample, t_s: float,
                            arrival_s: float | None = None) -> PropulsionPrediction:
        """One prediction for one input (never raises). ``t_s`` = receive time on the
        node clock, ``arrival_s`` on the steady clock: rates and staleness are judged on it
        (default ``t_s``, as offline)."""
        self._last_msg = msg
        try:
            return self._on_flight_condition(msg, t_s, t_s if arrival_s is None else arrival_s)
        except Exception as exc:  # last line of defence
            self.internal_errors += 1     # a bug: counted; soak/fuzz need 0
            return self._invalid(msg, f"internal error {type(exc).__name__}: {exc}", t_s)

    def _on_flight_condition(self, msg: FlightConditionSample, t_s: float, arr: float
                             ) -> PropulsionPrediction:
        self.inputs += 1
        t = stamp_or(msg.stamp_s, t_s)      # the output is stamped t (the node: the header's)
        self.flight_in.arrived(arr)
        kind = self.stamps.classify(t)
        if kind in (DUPLICATE, OUT_OF_ORDER):
            self.flight_in.reject(f"{kind} stamp")
            return self._invalid(msg, f"{kind.replace('_', '-')} stamp {t:.3f} s: ignored", t)
        pre = ""
        if kind == JUMP_BACK:
            back = (self._t_last or t) - t
            self.resets += 1
            self.x = self.circuit.initial_state(self.p.initial_soc)
            self._t_last, self._i_last = None, 0.0
            self.gate.reset()
            self.flight_in.restart()
            self.flight_in.arrived(arr)
            pre = f"time jumped back {back:.1f} s: own battery reset; "
        elif kind == JUMP_FORWARD:
            pre = f"time jumped forward {t - (self._t_last or t):.1f} s; "
        self._advance_own_battery(t)
        fin = flight_from_values(msg.airspeed_mps, msg.climb_rate_mps, msg.altitude_m,
                                 msg.air_density_kgpm3, msg.ground_speed_mps, self.hovers)
        if not fin.valid:
            self.flight_in.reject(fin.reason)
            return self._invalid(msg, pre + fin.reason, t)
        g = self.gate.check(msg.airspeed_mps, msg.climb_rate_mps, msg.altitude_m, t)
        if not g.ok:
            self.flight_in.reject(g.reason)
            return self._invalid(msg, pre + g.reason, t)
        self.flight_in.accept(arr)
        if msg.airspeed_mps < self._min_model_airspeed_mps:
            return self._invalid(msg, pre + f"airspeed {msg.airspeed_mps:.1f} m/s below "
                                 f"{self._min_model_airspeed_mps:.1f} m/s: on the "
                                 "ground/water, the flight model does not apply (measured "
                                 "power is used)", t)
        rho = fin.air_density_kgpm3
        density_note = ""
        if math.isfinite(rho) and not (DENSITY_RANGE_KGPM3[0] <= rho <= DENSITY_RANGE_KGPM3[1]):
            density_note = f"measured_density_{rho:.3g}_implausible_isa_used"
            rho = math.nan
        measured = self._measured_ok(t_s)
        try:
            x = self._measured_equivalent_state() if measured else self.x
            op = self.pt.solve(fin.flight, x, rho)
        except Exception as exc:  # model refused the point: report, never crash
            return self._invalid(msg, f"model error: {exc}", t)
        if not (math.isfinite(op.battery_current_a) and math.isfinite(op.battery_power_w) and
                math.isfinite(op.battery_voltage_v)):
            return self._invalid(msg, "non-finite model output", t)
        out = PropulsionPrediction(t, msg, op, "", None if measured else self.x, measured)
        self._i_last = op.battery_current_a
        notes = list(op.flags)
        if op.saturated:
            self.saturated += 1
        if density_note:
            notes.append(density_note)
        if g.reason:
            notes.append(g.reason.replace(" ", "_"))
        out.status = pre + (",".join(notes) if notes else "ok")
        self.last_status = out.status
        return out

    def check_staleness(self, now_s: float) -> PropulsionPrediction | None:
        """Clock-driven: an invalid prediction when the flight condition has been silent
        for more than 2x its period (None while fresh or before the first input). ``now_s``
        on the arrival clock (the node: steady time); stamped on the data's time line."""
        if self._last_msg is None or not math.isfinite(now_s) or \
                not self.flight_in.is_stale(now_s):
            return None
        silence = self.flight_in.silence_s(now_s)
        t = self._t_last + silence if self._t_last is not None and math.isfinite(silence) \
            else now_s
        msg = FlightConditionSample(t, math.nan, math.nan, math.nan,
                                    frame_id=self._last_msg.frame_id)
        return PropulsionPrediction(t, msg, None, (
            f"stale: no valid flight condition for {self.flight_in.silence_s(now_s):.2f} s "
            f"(> 2 x {self.p.flight_period_s:g} s)"))

    def diagnostics(self, now_s: float) -> list[DiagEntry]:
        out = []
        for mon, what in ((self.flight_in, "flight condition input"),
                          (self.batt_in, "battery input")):
            if what == "battery input" and not self.p.use_measured_battery:
                continue
            stale = mon.is_stale(now_s)
            out.append(DiagEntry(what, LEVEL_STALE if stale else LEVEL_OK,
                                 (f"silent {mon.silence_s(now_s):.2f} s" if stale
                                  else f"{mon.rate_hz():.1f} Hz"), mon.summary(now_s)))
        st = self.stamps.counts
        lvl = LEVEL_WARN if self.saturated or self.resets else LEVEL_OK
        out.append(DiagEntry("model", lvl, self.last_status or "no output yet", {
            "inputs": self.inputs, "invalid_outputs": self.invalid,
            "propeller_saturated_outputs": self.saturated,
            "duplicate_stamps": st[DUPLICATE], "out_of_order_stamps": st[OUT_OF_ORDER],
            "time_jumps_back": st[JUMP_BACK], "time_jumps_forward": st[JUMP_FORWARD],
            "resets": self.resets, "battery_measured": self._measured_ok(now_s),
        }))
        return out

    def set_params(self, changes: dict) -> tuple[bool, str]:
        try:
            checked = changed_at_runtime(NODE_NAME, PARAMS, self.p, changes)
        except ValueError as exc:
            return False, str(exc)
        if checked.min_airspeed_mps >= checked.max_airspeed_mps:
            return False, (f"{NODE_NAME}: min_airspeed_mps {checked.min_airspeed_mps:g} must "
                           f"be below max_airspeed_mps {checked.max_airspeed_mps:g}")
        self.p = checked
        self.gate.limits = self._gate_limits()
        return True, ""

    # ------------------------------------------------------------------ internals
    def _advance_own_battery(self, t: float) -> None:
        if self._t_last is not None and t > self._t_last:
            dt = min(t - self._t_last, self.p.max_step_s)
            self.x = self.circuit.step(self.x, self._i_last, dt)
        if self._t_last is None or t > self._t_last:
            self._t_last = t

    def _measured_ok(self, t_s: float) -> bool:
        return (self.p.use_measured_battery and self._meas is not None
                and t_s - self._meas_t <= self.p.battery_timeout_s)

    def _measured_equivalent_state(self):
        """Rested circuit state whose internal voltage V_p is the measured terminal voltage's
        (BatteryCircuit.node_voltage_of_terminal_v).

        The OCV inversion is redone only when V_p changes (a new battery sample arrives at
        10 Hz, flight conditions at 20 Hz); the cached state is the same array as computed."""
        r = self._meas
        i = r.discharge_current_a if r.current_valid else self._i_last
        vp = self.circuit.node_voltage_of_terminal_v(r.voltage_v, i)
        if vp != self._meq_vp:
            self._meq_vp = vp
            self._meq_x = self.circuit.initial_state(self.circuit.soc_from_rest_voltage(vp))
        return self._meq_x

    def _invalid(self, msg: FlightConditionSample, reason: str, t: float
                 ) -> PropulsionPrediction:
        self.invalid += 1
        out = PropulsionPrediction(t, msg, None, f"invalid: {reason}")
        self.last_status = out.status
        return out
