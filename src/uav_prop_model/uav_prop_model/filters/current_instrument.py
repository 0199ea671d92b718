"""The current at which the adaptive filter linearises dh/dk_r: an instrument against the
errors-in-variables bias of the resistance scale.

The measurement model is h = OCV(SOC) - I R_i k_r - V_pairs + b_v at the *measured* current,
so the innovation holds the current sensor's noise n_I as + n_I R_i k_r. With the Jacobian
dh/dk_r = -I_meas R_i the update's gain to k_r is correlated with that same n_I, and every
update pushes k_r down by ~ P_kr R_i^2 k_r var(n_I) / S: a bias of the size var(n_I) / var(I)
relative, where var(I) is what tells k_r apart from the SOC -- the current's *changes*. In a
steady cruise they are of the order of the noise itself: the simulated pack (current noise
0.1 A, the configured ``current_noise_std_a``) walked k_r 1.10 -> 0.78 in 20 minutes of the
docile mission, the SOC 1 point low, and after a restart in flight to its lower clip (0.3)
and the SOC 11 points low; 0.2 A: 0.37. Without current noise it stays at the truth.

The fix is the textbook one for errors in variables: linearise at a current that is not
correlated with this sample's noise but with its true current -- the previous sample's
(an instrument). Where the current truly stepped (more than ``STEP_SIGMAS`` x the configured
current noise from the previous sample: take-off, a manoeuvre, a payload) the step itself is
the information and the present current is used; the bias of those few samples is of the
order var(n_I) / step^2, negligible. Measured: simulated 0-0.1 A noise k_r 1.09-1.11 (truth
1.10), 0.2 A (twice the configured noise) 0.60; on the 21 real M100 flights, alone, the table
of ``make realdata`` was unchanged but for flight_131 (SOC vs coulomb count 0.007 -> 0.022;
docs/adaptive_filter.md, "The current noise and k_r").
"""
from __future__ import annotations

import math

__all__ = ["CurrentInstrument", "STEP_SIGMAS"]

STEP_SIGMAS = 4.0   # a current change beyond this many noise sigmas is a step, not noise


class CurrentInstrument:
    """The current [A] for dh/dk_r of each update (module docstring); ``noise_var_a2``: the
    configured current noise variance [A^2]."""

    def __init__(self, noise_var_a2: float):
        self.step_a = STEP_SIGMAS * math.sqrt(max(noise_var_a2, 0.0))
        self.reset()

    def reset(self) -> None:
        """A new state: no previous sample."""
        self._prev_a: float | None = None

    def __call__(self, current_a: float) -> float:
        """The instrument for this update's ``current_a`` (remembered for the next)."""
        prev, self._prev_a = self._prev_a, current_a
        if prev is None or not abs(current_a - prev) <= self.step_a:
            return current_a
        return prev
