"""A (re-)initialisation is a beginning, not an answer (issue 27, item 2).

:class:`Anchor` -- what the filter's SOC rests on since its last initialisation: a rest
voltage, ``initial_soc``, the state file, or a *loaded* voltage. A loaded voltage gives the
SOC only through the circuit's sag (OCV = V + I R_DC + the RC pairs), whose error
(``load_model_sigma_rel`` of the sag: temperature, diffusion the circuit does not have) is
systematic, not the white noise the filter's updates average: every later loaded voltage
repeats it. So while the SOC rests on loaded voltages the published sigma holds that error
through the OCV slope, ``load_model_sigma_rel x sag / (dOCV/dSOC)`` at the operating point
now, and the status is not OK; a rest voltage whose remaining polarisation is within the
voltage calibration earns the anchor back (the SOC is then an OCV's).
"""
from __future__ import annotations

import math


REST = "rest voltage"
LOADED = "loaded voltage"
GIVEN = "initial_soc"
STATE = "state file"


class Anchor:
    """What the SOC rests on (see the module docstring)."""

    def __init__(self):
        self.kind = ""          # '' (not initialised) | REST | LOADED | GIVEN | STATE
        self.why = ""           # the event that started it (a swap, a restart, ...)
        self.since_s = math.nan
        self.pending_why = "start"

    def started(self, kind: str, t_s: float) -> None:
        """The filter was initialised (``kind``), after the pending event."""
        self.kind, self.why, self.since_s = kind, self.pending_why, t_s
        self.pending_why = "start"

    @property
    def loaded(self) -> bool:
        return self.kind == LOADED

    @property
    def from_voltage(self) -> bool:
        """The filter started from a voltage (rest or loaded), not a given SOC or the state."""
        return self.kind in (REST, LOADED)

    @staticmethod
    def sag_v(circuit, charges, soc: float, current_a: float) -> float:
        """|What the circuit puts between the OCV and the terminal voltage| [V] of the
        configured circuit: |I| R_DC at ``soc``, or the RC pairs' polarisation (after a load
        drop) when larger."""
        vcp, vcs = circuit.branch_voltages_v(charges)
        i = abs(current_a) if math.isfinite(current_a) else 0.0
        return max(i * circuit.dc_resistance_ohm(soc), abs(vcp + vcs))

    def floor(self, circuit, charges, soc: float, current_a: float, rel: float) -> float:
        """The SOC sigma a loaded anchor leaves (0 otherwise): rel x sag / dOCV/dSOC."""
        if not self.loaded:
            return 0.0
        slope = circuit.ocv_slope_v(min(max(soc, 0.02), 0.98))
        sag = rel * self.sag_v(circuit, charges, soc, current_a)
        return min(sag / slope, 0.5) if slope > 0.0 else 0.5

    def maybe_earned(self, circuit, charges, soc: float, current_a: float, rel: float,
                     rest_current_a: float, calibration_v: float) -> bool:
        """A rested sample whose remaining polarisation's error (rel x sag) is within the
        voltage calibration: the SOC is an OCV's again (REST); True when it happened now."""
        if not self.loaded or not abs(current_a) < rest_current_a:
            return False
        if rel * self.sag_v(circuit, charges, soc, current_a) > calibration_v:
            return False
        self.kind = REST
        return True

    def note(self, t_s: float) -> str:
        """'' or what the status says while the SOC rests on loaded voltages."""
        if not self.loaded:
            return ""
        return (f"SOC from the voltage under load for {t_s - self.since_s:.0f} s "
                f"({self.why}): not confirmed at rest, the sag's error in the sigma")
