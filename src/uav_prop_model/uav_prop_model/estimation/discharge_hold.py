"""The SOC shown under a discharge current never rises (issue 24, item 5).

Under a discharge the pack's charge only falls, but the filter's SOC can step up: a voltage
above the prediction is read as more charge (at a start, the RC pairs' unknown polarisation
and the SOC are one error; on a real PX4 quadrotor log the SOC rose 0.572 -> 0.623 within
0.6 s of its first valid output, at 0.6 A). An operator reads a fuel gauge that rises in
flight as a broken one, and PX4's own battery estimate only lets its remaining charge fall
while armed.

:class:`DischargeHold` shows, from the first valid output under discharge on, the filter's SOC
or, when lower, the SOC shown before less what was drawn since: ``shown = min(soc, shown_before
- dQ / C + closing)``. The filter's estimate itself is untouched (EstimatorState's charges are
the filter's), and the gap between the two is added in quadrature to the shown sigma: the
filter may be right about the rise, so the shown SOC is not known better than that.

How the gap closes. Carried down with the whole charge drawn, the shown SOC keeps every rise
out for the rest of the discharge: a cold pack's take-off dip, read as a low SOC until the
filter learnt the resistance, stayed 7 points low for the whole flight (``make faults``: cold
pack x5, outputs beyond 2 sigma 13.5 -> 41.5 %). Held flat instead, it drifts from the charge
count by everything drawn while the filter stays above it (the PX4 log: flat for 57 s of hover
at 15-21 A, 69 % within 2 sigma of the coulomb count). So the shown SOC falls with the charge
drawn less ``closing`` = min(gap (1 - exp(-dt / tau_s)), dQ / C): a rise the filter keeps for
longer than the slow RC pair's time constant tau_s (the longest transient the circuit has:
relaxation, a load step's polarisation) is information, not a transient, and the gap closes
on that time scale -- by falling slower than the charge drawn, never by rising. After
``soc_hold_rest_s`` at rest (the current below the rest threshold: landed, on the pad; one idle
sample between two loaded ones is no rest) and after every (re-)initialisation of the filter
the SOC shown is the filter's again: a rested pack's voltage may say it holds more than
thought, and a new pack is a new pack.
"""
from __future__ import annotations

import math

__all__ = ["DischargeHold"]


class DischargeHold:
    """The SOC shown under discharge (see the module docstring)."""

    def __init__(self):
        self.reset()

    def reset(self) -> None:
        self.held_soc = math.nan        # the SOC shown while discharging (NaN: none held)
        self.gap_soc = 0.0              # filter SOC - shown SOC [-] (>= 0)
        self._drawn_c = 0.0             # charge drawn since the last output [C]
        self._t_last_s = math.nan       # stamp of the last output shown
        self._started_s = math.nan      # the filter's initialisation the hold belongs to
        self._rest_since_s = math.nan   # stamp of the first rest sample of the present rest
        self.discharging = False        # the last output's current was a discharge

    def draw(self, charge_c: float) -> None:
        """A sample's discharge current x its dt [C] (negative: charging; not counted)."""
        if charge_c > 0.0:
            self._drawn_c += charge_c

    def show(self, soc: float, sigma: float, t_s: float, *, discharging: bool, valid: bool,
             started_s: float, capacity_c: float, tau_s: float,
             release_s: float) -> tuple[float, float]:
        """(SOC, sigma) to publish at ``t_s`` [s] for the filter's ``soc`` +/- ``sigma``.
        ``discharging``: the current is at or above the rest threshold; ``valid``: the output
        is judged valid (a hold begins only at a valid output: a converging filter's SOC is
        no value to keep); ``started_s``: when the filter was last initialised (a new value
        ends the hold); ``capacity_c``: the usable capacity [C]; ``tau_s``: the pack's slow
        time constant [s] (the gap's closing); ``release_s``: the rest that ends the hold."""
        drawn = self._drawn_c / capacity_c if capacity_c > 0.0 else 0.0
        dt = t_s - self._t_last_s if math.isfinite(self._t_last_s) else 0.0
        self._drawn_c, self.gap_soc, self._t_last_s = 0.0, 0.0, t_s
        self.discharging = discharging
        if started_s != self._started_s and not (math.isnan(started_s) and
                                                 math.isnan(self._started_s)):
            self.held_soc, self._started_s = math.nan, started_s
        if discharging:
            self._rest_since_s = math.nan
        elif math.isnan(self._rest_since_s):
            self._rest_since_s = t_s
        if not math.isfinite(soc) or (math.isnan(self.held_soc) and not (discharging and valid)):
            return soc, sigma
        if not discharging and t_s - self._rest_since_s >= release_s:
            self.held_soc = math.nan            # rested long enough: the filter's again
            return soc, sigma
        carried = self.held_soc - drawn
        if not (soc > carried):                 # the filter's is lower (or none held yet)
            self.held_soc = soc
            return soc, sigma
        closing = min((soc - carried) * -math.expm1(-max(dt, 0.0) / tau_s), drawn) \
            if tau_s > 0.0 else drawn
        self.held_soc = max(carried + closing, 0.0)
        self.gap_soc = soc - self.held_soc
        return self.held_soc, math.hypot(sigma, self.gap_soc)
