"""The battery load learnt in flight (ROS-free): for a forecast without a plan, and the
measured-minus-model power that every forecast adds.

:class:`LoadLearner` is fed one sample per battery message: the measured battery power
V x I (NaN when the sensor is not healthy), the model's predicted battery power for the
present flight condition (NaN when stale), the climb rate and the climb power: the battery
power the present climb (or descent, negative) costs above level flight at the same airspeed
and altitude, from the powertrain (:meth:`~.power_model.PowerModel.climb_power_w`; NaN:
not known, then 0). The load forecasts learn the **level-flight equivalent** power (drawn
minus climb power): a climb's power is not cruise power, and the energy a climb stores is
largely recovered in the descent, whose lower draw is not cruise either (issue 24: counted as
drawn, a climb to 400 m put the flight's mean 12-73 % above the survey's power). It keeps

* ``bias_w``: the low-pass (``bias_tau_s``, default 20 s: 95 % of a step in 60 s) of
  measured - model power while both are known: load the model does not know (a payload
  switched on, more drag). Every forecast adds it, so an unmodelled 40 W shows within a
  minute. Its uncertainty, ``bias_sigma_w``, is the scatter of the 60 s block residuals.
* per 60 s block: the mean level-flight equivalent power (measured, else model + bias);
* the load forecasts without a plan (``forecast(name)``):
  (all of level-flight equivalent power)
  ``since_takeoff`` mean power since the first sample (take-off);
  ``window``        mean power of the last ``window_s`` (default 600 s);
  ``level``         mean power of the level-flight blocks (|climb| < 0.3 m/s) since
                    take-off plus the measured-minus-model bias -- climbs and descents are
                    transients whose energy is largely spent and recovered; NaN before the
                    first level block (the caller then keeps the present level-flight power:
                    a climb-out's power is no forecast, PX4's fixed-wing false alarm).
  ``recent``        the measured power low-passed with ``recent_tau_s`` (default 30 s, the
                    node's ``endurance_power_tau_s``): the draw now, climbs included;
  ``higher``        max(``since_takeoff``, ``recent``): the higher of the flight's average
                    and the present draw. The average covers a flight that keeps changing
                    phase (passes, climbs, descents), the present draw a sustained change
                    the average lags (a dash, a payload switched on); taking the higher errs
                    towards a short forecast, the side an operator can afford. But the
                    present mean is not the future mean when the flight has already shown
                    the present level as a phase that ends: a draw no higher than a level
                    block the flight has flown more than ``SAME_PHASE_REL`` above its
                    average and come back from (a later level block at or below the
                    average; ``SAME_PHASE_REL`` above that block at most: the same phase,
                    the pack's sag raises a repeated sprint's power by < 1 %)
                    is part of the mix the average already holds, so ``higher`` is the
                    average then (issue 24: each repeated 22 m/s sprint was forecast as the
                    whole future, 40-47 % short). Judged on the flight-condition power (the
                    draw without the measured-minus-model load): an unmodelled load (a
                    payload switched on) is no phase, so its change since the flight's
                    average is added. NaN before the first level block (a
                    climb-out alone is no forecast, as ``level``).
  The present-power forecast (the node's filtered level-flight power) lives in
  :class:`~uav_prop_model.forecast.endurance_power.EndurancePower`; :meth:`forecast` gives NaN for
  unknown names or before anything is known.
* ``relative_sigma(name)``: the 1-sigma relative error of a load forecast before the flight
  has measured it (:class:`RealisedError`): the scatter of the 60 s blocks of **drawn**
  power seen so far over their mean (the load's observed variability, climbs included:
  flight phases last minutes, so the future mean is not an average of many independent
  blocks: it can sit anywhere in the spread the flight has shown), floored at
  ``min_rel_sigma``.
* ``energy_j``: the energy drawn since take-off (measured, else model + bias), which
  :class:`RealisedError` compares forecasts with.

:class:`RealisedError` measures a forecast's accuracy in flight against what followed:
every ``every_s`` it keeps the energy the forecast expects over ``horizons_s`` (300, 600 and
1200 s); once a horizon has passed, the relative error (realised - expected)/expected of
that energy is one sample. ``sigma(T)`` = over the horizons h with at least 3 samples
(NaN before), the RMS of the last ``keep`` samples grown as sqrt(T / h) to a forecast
reaching T > h, the largest of them: the load-forecast sigma the bounds widen their prior
to once the flight has shown how good the forecast is -- whatever the reason it is off
(drag, wind, a payload, the plan itself) -- and wider the further the forecast reaches
beyond what could be checked (issue 24: a change no past data foresee, the dynamic
mission's 22 m/s return, then widens the bounds).
"""
from __future__ import annotations

import math
from collections import deque

__all__ = ["LoadLearner", "RealisedError", "LOAD_FORECASTS"]

NAN = math.nan
LOAD_FORECASTS = ("since_takeoff", "window", "level", "recent", "higher")
LEVEL_CLIMB_MPS = 0.3
# a draw within this fraction above a level block the flight has flown and come back from is
# the same phase again (``higher``: the flight's average, not the present draw)
SAME_PHASE_REL = 0.1


class LoadLearner:
    def __init__(self, window_s: float = 600.0, bias_tau_s: float = 20.0,
                 block_s: float = 60.0, min_rel_sigma: float = 0.02,
                 recent_tau_s: float = 30.0):
        self.window_s = float(window_s)
        self.recent_tau_s = float(recent_tau_s)
        self.bias_tau_s = float(bias_tau_s)
        self.block_s = float(block_s)
        self.min_rel_sigma = float(min_rel_sigma)
        self.reset()

    def reset(self) -> None:
        self.bias_w = 0.0
        self._bias_known = False
        self._t = NAN
        self._t0 = NAN
        self._e = 0.0           # energy since take-off [J]
        self._e_lev = 0.0       # its level-flight equivalent (climb power taken out) [J]
        self._dur = 0.0
        # level-equivalent energy, time, residual energy, model energy, |climb| time, drawn energy
        self._blk = [0.0] * 6
        self._blk_start = NAN
        # (end time, mean level-equivalent power, level?, mean residual, mean drawn power)
        self.blocks: deque = deque(maxlen=100000)
        self._lvl_e = self._lvl_t = 0.0
        self._recent = NAN      # low-passed power [W] (recent_tau_s)
        self._res_e = self._res_t = 0.0   # measured - model energy [J], its time [s]
        # the flight-condition part (the model's, without the unmodelled load) of the level
        # blocks: the highest since the flight was last at its average, the highest the
        # flight has come back from [W] (``higher``)
        self._run_peak_w = NAN
        self._left_peak_w = NAN

    def update(self, t_s: float, measured_w: float, model_w: float,
               climb_rate_mps: float = NAN, climb_power_w: float = NAN) -> None:
        if not math.isfinite(t_s):
            return
        if math.isfinite(self._t) and t_s < self._t:
            self.reset()
        meas_ok = math.isfinite(measured_w)
        model_ok = math.isfinite(model_w)
        p = measured_w if meas_ok else (model_w + self.bias_w if model_ok else NAN)
        if not math.isfinite(self._t):
            self._t, self._t0, self._blk_start = t_s, t_s, t_s
            if meas_ok and model_ok:
                self.bias_w, self._bias_known = measured_w - model_w, True
            return
        dt = t_s - self._t
        self._t = t_s
        if dt <= 0.0 or not math.isfinite(p):
            return
        if meas_ok and model_ok:
            resid = measured_w - model_w
            if not self._bias_known:
                self.bias_w, self._bias_known = resid, True
            else:
                self.bias_w += min(1.0, dt / self.bias_tau_s) * (resid - self.bias_w)
            self._blk[2] += resid * dt
            self._blk[3] += model_w * dt
            self._res_e += resid * dt
            self._res_t += dt
        self._e += p * dt
        self._dur += dt
        self._blk[5] += p * dt
        p = p - climb_power_w if math.isfinite(climb_power_w) else p   # level equivalent
        self._e_lev += p * dt
        if not math.isfinite(self._recent) or self.recent_tau_s <= 0.0:
            self._recent = p
        else:
            self._recent += min(1.0, dt / self.recent_tau_s) * (p - self._recent)
        b = self._blk
        b[0] += p * dt
        b[1] += dt
        if math.isfinite(climb_rate_mps) and abs(climb_rate_mps) >= LEVEL_CLIMB_MPS:
            b[4] += dt
        if t_s - self._blk_start >= self.block_s:
            mean = b[0] / b[1]
            level = b[4] < 0.5 * b[1]
            rr = (b[2] / b[1]) if b[3] > 0.0 else NAN      # mean residual power [W]
            self.blocks.append((t_s, mean, level, rr, b[5] / b[1]))
            if level:
                self._lvl_e += b[0]
                self._lvl_t += b[1]
                self._track_phases(mean - rr if math.isfinite(rr) else mean)
            self._blk = [0.0] * 6
            self._blk_start = t_s

    def _residual_mean_w(self) -> float:
        """Mean measured - model power since take-off [W] (0 while the model is unknown)."""
        return self._res_e / self._res_t if self._res_t > 0.0 else 0.0

    def _track_phases(self, level_block_w: float) -> None:
        """A level block's flight-condition power (its mean without the unmodelled load):
        the highest since the flight was last at its average becomes a level the flight has
        come back from once a level block is back at or below the average, if it stood more
        than ``SAME_PHASE_REL`` above the average (a phase, not the scatter of cruise and
        loiter around it) (``higher``)."""
        if not math.isfinite(self._run_peak_w) or level_block_w > self._run_peak_w:
            self._run_peak_w = level_block_w
        mean_w = self._e_lev / self._dur - self._residual_mean_w()
        if level_block_w <= mean_w:
            peak = self._run_peak_w    # a phase only if above the average (not its scatter)
            if peak > mean_w * (1.0 + SAME_PHASE_REL) and not peak <= self._left_peak_w:
                self._left_peak_w = peak
            self._run_peak_w = level_block_w

    def _higher(self) -> float:
        """``higher`` (module docstring); NaN while still climbing out."""
        a, b = self.forecast("since_takeoff"), self._recent
        if not (math.isfinite(a) and math.isfinite(b) and self._lvl_t > 0.0):
            return NAN
        res_mean = self._residual_mean_w()
        bias = self.bias_w if self._bias_known else res_mean
        if math.isfinite(self._left_peak_w) and \
                b - bias <= self._left_peak_w * (1.0 + SAME_PHASE_REL):
            # a flight condition the flight has shown to end: the average holds it, plus
            # the change of the unmodelled load (a payload switched on is no phase)
            return a + (bias - res_mean)
        return max(a, b)

    # ---- outputs ---------------------------------------------------------------------------
    @property
    def flight_time_s(self) -> float:
        return self._dur

    @property
    def energy_j(self) -> float:
        return self._e

    def forecast(self, name: str) -> float:
        """Battery power [W] the named load forecast expects from now on (NaN: not known)."""
        if name == "since_takeoff":
            return self._e_lev / self._dur if self._dur > 0.0 else NAN
        if name == "window":
            t_from = self._t - self.window_s
            e = t = 0.0
            for t_end, mean, *_ in reversed(self.blocks):
                if t_end <= t_from:
                    break
                e += mean * self.block_s
                t += self.block_s
            b = self._blk
            e, t = e + b[0], t + b[1]
            return e / t if t > 0.0 else NAN
        if name == "level":      # NaN while still climbing out (no level block yet)
            return self._lvl_e / self._lvl_t if self._lvl_t > 0.0 else NAN
        if name == "recent":
            return self._recent
        if name == "higher":     # NaN while still climbing out, as ``level``
            return self._higher()
        return NAN

    def bias_sigma_w(self) -> float:
        """1-sigma of the bias: scatter of the block residual powers (NaN: < 3 blocks)."""
        rr = [b[3] for b in self.blocks if math.isfinite(b[3])]
        if len(rr) < 3:
            return NAN
        m = sum(rr) / len(rr)
        return math.sqrt(sum((v - m) ** 2 for v in rr) / (len(rr) - 1))

    def relative_sigma(self, name: str) -> float:
        """1-sigma relative error of the named forecast's mean power (module docstring)."""
        if name == "level":
            ps = [b[4] for b in self.blocks if b[2]] or [b[4] for b in self.blocks]
        else:
            ps = [b[4] for b in self.blocks]
        if len(ps) < 3:
            return 0.5          # not learnt yet: a wide prior
        m = sum(ps) / len(ps)
        if m <= 0.0:
            return 0.5
        sd = math.sqrt(sum((v - m) ** 2 for v in ps) / (len(ps) - 1))
        return max(sd / m, self.min_rel_sigma)


class RealisedError:
    """The relative error of a forecast's expected energy, measured as the flight goes on."""

    def __init__(self, horizons_s=(300.0, 600.0, 1200.0), every_s: float = 30.0, keep: int = 30):
        self.horizons_s = tuple(float(h) for h in horizons_s)
        self.every_s = float(every_s)
        self.keep = int(keep)
        self.reset()

    def reset(self) -> None:
        self._pending: deque = deque()      # (t made, energy then, {horizon: expected J})
        self._errors = {h: deque(maxlen=self.keep) for h in self.horizons_s}
        self._t_last = -math.inf

    def offer(self, t_s: float, energy_now_j: float, expected_j) -> None:
        """A forecast at ``t_s``: ``expected_j(h)`` = energy it expects over the next h s."""
        if t_s - self._t_last < self.every_s or not math.isfinite(energy_now_j):
            return
        self._t_last = t_s
        exp = {h: expected_j(h) for h in self.horizons_s}
        self._pending.append((t_s, energy_now_j, exp))

    def update(self, t_s: float, energy_now_j: float) -> None:
        if not math.isfinite(energy_now_j):
            return
        if self._pending and t_s < self._pending[-1][0]:
            self.reset()                    # time went back
            return
        keep = deque()
        for t0, e0, exp in self._pending:
            for h in list(exp):
                if t_s - t0 >= h:
                    want = exp.pop(h)
                    if want > 0.0 and math.isfinite(want):
                        self._errors[h].append((energy_now_j - e0 - want) / want)
            if exp:
                keep.append((t0, e0, exp))
        self._pending = keep

    def sigma(self, horizon_s: float = NAN) -> float:
        """The relative energy error a forecast over ``horizon_s`` has shown (NaN before any
        horizon has 3 samples): each measured horizon h's RMS, grown as sqrt(T / h) to a
        longer horizon T (the error of a mean power taken from the past drifts like a random
        walk as the flight moves to phases the past did not show), the largest of them: a
        long horizon's few samples (``every_s`` apart, overlapping: about one independent
        error) can have averaged a climb and a descent out, which the shorter horizons,
        grown to T, still show. Without ``horizon_s``: the longest measured horizon's RMS."""
        out = NAN
        for h in sorted(self.horizons_s, reverse=True):
            e = self._errors[h]
            if len(e) < 3:
                continue
            rms = math.sqrt(sum(v * v for v in e) / len(e))
            if not math.isfinite(horizon_s):
                return rms
            grown = rms * math.sqrt(max(horizon_s, h) / h)
            out = grown if not math.isfinite(out) else max(out, grown)
        return out
