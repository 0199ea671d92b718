"""A flight's usable capacity from its rests (ROS-free): the charge drawn between the rest
before take-off and the rest after landing, over the SOC the open-circuit voltage fell by.

    C = (q_end - q_start) / (SOC_start - SOC_end),   SOC = OCV^-1(V_rest + V_cp + V_cs)

q is the charge the measured current counted [C] (discharge positive, in the current
sensor's units, as the adaptive filter's k_c is); V_rest the terminal voltage of the rest's
last sample, V_cp + V_cs the polarisation the filter's RC pairs still hold there after
landing (the aged circuit at the learnt scales, its charges), so a rest that has not yet
relaxed is corrected by the circuit. Before the first load the pack is taken as relaxed
(V_cp + V_cs = 0: a pack rests between its charge and its flight, and the filter's pairs
there are only its first guess, split from one rest voltage against the SOC; that guess,
-30 to -50 mV on the simulated fleet's 6S packs, made every capacity 1.5 % high).

No prior enters: this is what the flight's data say of the capacity, which the filter's
posterior is not once the prior is divided out (its information depends on the prior, and
under load the voltage says almost nothing of the capacity: docs/fleet.md).

The SOC's sigma at each end (:meth:`RestToRestCapacity.estimate`):

* the polarisation still held, all of it (|V_cp + V_cs| / dOCV/dSOC): the circuit's relaxation
  is a model, and a real pack relaxes with diffusion it does not have; at the start the
  filter's guess of it (the pack's history before power-on is unknown);
* the voltage sensor's offset b_v (``voltage_calibration_std_v``) only through the OCV slope's
  change between the ends (an offset shifts both ends' SOC by b_v / slope);
* the voltage noise of one sample;
* apart, as *systematic* (the same on every flight of a pack, so averaging flights does not
  reduce it): the OCV curve's error against this pack, ``ocv_error_std_v_per_cell`` (the
  adaptive filter's b_v prior, 0.01 V per cell, "sensor offset and OCV-curve error"), at each
  end independently. The capacity is only as good as the configured OCV curve: a pack charged
  above the configured chemistry's full (7 of the 21 real M100 flights start at 4.29 V per cell
  on the LiPo curve's 4.2), found by the full-charge offset check, gives none
  (:func:`~.pack_health.learnt_from`).

A flight that drew less than ``MIN_DRAWN_FRACTION`` of the nameplate, fell less than
``MIN_SOC_FALL`` in SOC, or has no rest before its first load (a log that starts airborne)
or none after its last, gives no estimate.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..battery.circuit import aged_circuit

NAN = math.nan
MIN_DRAWN_FRACTION = 0.10     # of the nameplate's charge
MIN_SOC_FALL = 0.10


@dataclass(frozen=True)
class RestPoint:
    """One rest sample: terminal voltage [V] and current [A], the charge counted so far [C],
    and the filter's scales (k_c, k_r, k_s, rounded as its aged circuit is) and charges
    then, of which the polarisation its pairs hold is computed only for the two rests used
    (:meth:`polarization_v`). Plain numbers: the state file carries it (:meth:`as_list`)."""
    voltage_v: float
    current_a: float
    charge_c: float
    scales: tuple
    charges: tuple

    def polarization_v(self, params) -> float:
        """V_cp + V_cs [V] the pairs hold, on the configured pack ``params`` aged by the
        scales."""
        v_cp, v_cs = aged_circuit(params, *self.scales).branch_voltages_v(self.charges)
        return v_cp + v_cs

    def as_list(self) -> list:
        return [self.voltage_v, self.current_a, self.charge_c, list(self.scales),
                list(self.charges)]

    @classmethod
    def from_list(cls, vals) -> "RestPoint":
        """From :meth:`as_list`; ValueError/TypeError when it does not parse."""
        v, i, q, scales, charges = vals
        scales, charges = tuple(float(a) for a in scales), tuple(float(a) for a in charges)
        if len(scales) != 3 or len(charges) != 3:
            raise ValueError(f"rest point {vals!r}: 3 scales and 3 charges expected")
        return cls(float(v), float(i), float(q), scales, charges)


class RestToRestCapacity:
    """The rests of one filter's life (a new filter: :meth:`reset`), fed by
    :meth:`observe` after each update of the adaptive filter."""

    def __init__(self, rest_current_a: float, voltage_std_v: float, noise_std_v: float,
                 ocv_error_std_v_per_cell: float):
        self.rest_current_a = float(rest_current_a)
        self.voltage_std_v = float(voltage_std_v)
        self.noise_std_v = float(noise_std_v)
        self.ocv_error_std_v_per_cell = float(ocv_error_std_v_per_cell)
        self.reset()

    def reset(self) -> None:
        self.charge_c = 0.0
        self.start: RestPoint | None = None       # the last rest sample before the first load
        self.last_rest: RestPoint | None = None   # the latest rest sample
        self._loaded = False

    def count(self, current_a: float, dt_s: float) -> None:
        """The charge of one prediction step (``current_a`` discharge positive)."""
        if math.isfinite(current_a) and dt_s > 0.0:
            self.charge_c += current_a * dt_s

    def observe(self, voltage_v: float, current_a: float, ekf) -> None:
        """One updated sample of the adaptive filter ``ekf`` (its aged circuit and charges)."""
        if not (math.isfinite(voltage_v) and math.isfinite(current_a)):
            return
        if abs(current_a) >= self.rest_current_a:
            if not self._loaded:          # the take-off: the rest before it is the start
                self.start = self.last_rest
            self._loaded = True
            return
        scales = (ekf.capacity_scale, ekf.resistance_scale, ekf.slow_resistance_scale)
        self.last_rest = RestPoint(float(voltage_v), float(current_a), self.charge_c,
                                   tuple(round(float(k), 3) for k in scales),
                                   ekf.charge_state)

    def get_state(self) -> dict:
        """What the state file carries (a restart in flight keeps the rest before take-off)."""
        return {"charge_c": self.charge_c, "loaded": self._loaded,
                "start": self.start.as_list() if self.start else None,
                "last_rest": self.last_rest.as_list() if self.last_rest else None}

    def set_state(self, state) -> None:
        """From :meth:`get_state`; a section that does not parse leaves it reset (the flight
        then has no rest-to-rest capacity, as a log that starts airborne)."""
        self.reset()
        if not isinstance(state, dict):
            return
        try:
            start, last = (RestPoint.from_list(state[k]) if state.get(k) is not None else None
                           for k in ("start", "last_rest"))
            charge, loaded = float(state["charge_c"]), bool(state["loaded"])
        except (KeyError, TypeError, ValueError):
            return
        if math.isfinite(charge):
            self.start, self.last_rest, self.charge_c, self._loaded = start, last, charge, loaded

    def estimate(self, circuit, nameplate_c: float) -> tuple[float, float, float] | None:
        """(capacity [Ah], its sigma [Ah], its systematic sigma [Ah]: the OCV curve's) from
        the rest before the first load to the latest rest after it, on ``circuit`` (the
        configured pack: its OCV curve, its R_i); None when the flight does not show it
        (module docstring)."""
        a, b = self.start, self.last_rest
        if a is None or b is None or not self._loaded or b.charge_c <= a.charge_c:
            return None
        drawn = b.charge_c - a.charge_c
        if drawn < MIN_DRAWN_FRACTION * nameplate_c:
            return None
        ends = [_soc(circuit, a, relaxed=True), _soc(circuit, b)]
        (s_a, slope_a), (s_b, slope_b) = ends
        fall = s_a - s_b
        if not fall >= MIN_SOC_FALL:
            return None
        var = sum((p.polarization_v(circuit.params) / sl) ** 2 + (self.noise_std_v / sl) ** 2
                  for p, (_, sl) in zip((a, b), ends))
        var += (self.voltage_std_v * (1.0 / slope_a - 1.0 / slope_b)) ** 2
        ocv_err_v = self.ocv_error_std_v_per_cell * circuit.params.cells_series
        sys_var = ocv_err_v ** 2 * (1.0 / slope_a ** 2 + 1.0 / slope_b ** 2)
        cap_ah = drawn / fall / 3600.0
        return cap_ah, cap_ah * math.sqrt(var) / fall, cap_ah * math.sqrt(sys_var) / fall


def _soc(circuit, p: RestPoint, relaxed: bool = False) -> tuple[float, float]:
    """(SOC, dOCV/dSOC [V]) of a rest point: the OCV its voltage and polarisation give (the
    voltage alone when the pack is taken as ``relaxed``)."""
    ocv = p.voltage_v + p.current_a * circuit.r_i_ohm + \
        (0.0 if relaxed else p.polarization_v(circuit.params))
    soc = circuit.soc_from_rest_voltage(ocv)
    return soc, max(circuit.ocv_slope_v(soc), 1e-3)
