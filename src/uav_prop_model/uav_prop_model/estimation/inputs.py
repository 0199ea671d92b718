"""The estimator's input monitor: the battery and propulsion inputs' rates, staleness, stamps
and the clock they are judged on, the propulsion model's latest sample, and the current the
filter is stepped with (measured, corrected, or the model's).

:class:`EstimatorInputs` keeps what arrived; the estimator's loop (:mod:`.estimator`) asks
it which current to use and whether the model is fresh.
"""
from __future__ import annotations

import collections
import math
from dataclasses import dataclass, replace

from ..params import Settings
from .fault_checks import IMPLAUSIBLE, OK, SIGN_FLIP
from .fault_detector import FaultDetector
from .model_trust import ModelTrust
from .input_checks import (DUPLICATE, IRREGULAR_STAMP_WARN_S, JUMP_BACK, JUMP_FORWARD,
                            LEVEL_ERROR, LEVEL_OK, LEVEL_STALE, LEVEL_WARN, NEW, OUT_OF_ORDER,
                            BatteryCheck, DiagEntry, InputMonitor, StampMonitor, finite)
from .sag_check import SagCheck, hold_resistance_at_prior
from .sample_window import SampleWindow
from .samples import PropulsionSample

NAN = math.nan
SIGN_SAMPLE_A = 1.0    # [A] a measured current beyond +/- this says which sign went in
OFFSET_WINDOW = 100    # battery samples the stamp-clock offset is judged over (10 s at 10 Hz)


@dataclass(frozen=True)
class ModelSample:
    """The propulsion model's latest usable prediction."""
    stamp_s: float
    current_a: float        # predicted discharge current
    power_w: float          # predicted battery power
    speed_mps: float        # ground speed, else airspeed


@dataclass(frozen=True)
class FlightCondition:
    """The latest flight condition the level-flight power is computed at."""
    stamp_s: float
    airspeed_mps: float
    altitude_m: float


@dataclass(frozen=True)
class CurrentChoice:
    """The current the filter is stepped with and where it comes from."""
    current_a: float | None       # None: no usable current
    source: str = ""              # measured | measured_sign_corrected | model | ''
    note: str = ""                # a current fault's note for the outputs
    reinit: str = ""              # why the filter must start over first ('' = no need)


def _limit(mon: InputMonitor) -> str:
    """What an input is stale after, said: '> 2 x 0.1 s' (+ its delivery jitter)."""
    jit = f" + {mon.jitter_s:.2f} s delivery jitter" if mon.jitter_s >= 0.005 else ""
    return f"> {mon.stale_factor:g} x {mon.period_s:.3g} s{jit}"


class EstimatorInputs:
    """Input rates, staleness, stamps, the model's latest sample and the current choice
    (``trust``: the estimator's ModelTrust part, which the measured samples are shown to)."""

    def __init__(self, p: Settings, trust: ModelTrust):
        self.p = p      # the estimator's settings (set_params hands a new one)
        self.trust = trust
        self.terms = None              # the estimator's InFlightTerms (aircraft_terms.py)
        self.model_flight = None       # the FlightSample of the latest model sample
        self.batt_in = InputMonitor("battery", p.battery_period_s)
        self.prop_in = InputMonitor("propulsion", p.propulsion_period_s)
        self.batt_stamps = StampMonitor(p.loop_jump_s, max_gap_s=p.max_dt_s)
        self.prop_stamps = StampMonitor(p.loop_jump_s, max_gap_s=1e9)
        self.stamp_offset_s = NAN           # last header stamp - node clock [s]
        self.stamp_offset_reports = 0
        # (stamp - node clock, node clock, arrival) of the last OFFSET_WINDOW samples [s]
        self._clock_samples: collections.deque = collections.deque(maxlen=OFFSET_WINDOW)
        self.arrival_s = -math.inf          # arrival-clock time of the sample in hand
        self.window = SampleWindow(p.min_update_period_s)   # fast inputs averaged
        self.sag = SagCheck()          # does the voltage sag with the current?
        self.reset()

    def reset(self) -> None:
        """Forget the model's samples (the estimator's fresh state)."""
        self.model: ModelSample | None = None
        self.flight: FlightCondition | None = None
        self.current_note = ""              # why the model current is used
        self._flip_went_in = False          # 'charging' samples reached the filter as measured
        self.window.clear()
        self.sag.reset()

    def restart(self) -> None:
        """Stamps restart (time jumped back): the monitors start over."""
        self.batt_in.restart()
        self.prop_in.restart()
        self.batt_stamps.reset()
        self.prop_stamps.reset()
        self._clock_samples.clear()

    def take_propulsion(self, msg: PropulsionSample, t: float, arrival_s: float) -> bool:
        """Check a propulsion sample (stamp ``t``) and keep it; True when it was used."""
        self.prop_in.arrived(arrival_s)
        kind = self.prop_stamps.classify(t)
        if kind in (DUPLICATE, OUT_OF_ORDER):
            self.prop_in.reject(f"{kind} stamp")
            return False
        if kind == JUMP_BACK:   # only the model inputs restart; the battery input decides resets
            self.model = self.flight = None
            self.prop_in.restart()
            self.prop_in.arrived(arrival_s)
        if not msg.valid:
            self.prop_in.reject(f"invalid: {msg.status}"[:80])
            return False
        i, p = msg.predicted_discharge_current_a, msg.predicted_battery_power_w
        gs, v = msg.flight.ground_speed_mps, msg.flight.airspeed_mps
        speed = gs if finite(gs) and gs >= 0.0 else v
        if finite(i, p, speed) and abs(i) <= self.p.max_abs_current_a:
            self.model = ModelSample(t, float(i), float(p), float(speed))
            self.model_flight = msg.flight
            if finite(v, msg.flight.altitude_m):
                self.flight = FlightCondition(t, float(v), float(msg.flight.altitude_m))
            self.prop_in.accept(arrival_s)
            return True
        self.prop_in.reject("non-finite or absurd model current/power")
        return False

    def classify_battery_stamp(self, t: float, last_stamp_s: float | None,
                               notes: list[str]) -> str:
        """The battery sample's stamp (input_checks.StampMonitor); a duplicate or
        out-of-order one is rejected, it and a jump forward (since ``last_stamp_s``) said."""
        kind = self.batt_stamps.classify(t)
        if kind == NEW:
            self.batt_in.stamped(t, self.arrival_s)    # its delivery jitter
        else:
            self.window.clear()     # (a duplicate's, a jump's samples are not averaged)
        if kind in (DUPLICATE, OUT_OF_ORDER):
            self.batt_in.reject(f"{kind} stamp")
            notes.append(f"{kind.replace('_', '-')} stamp {t:.3f} s: sample ignored")
        elif kind == JUMP_FORWARD:
            notes.append(f"time jumped forward {t - (last_stamp_s or t):.1f} s")
        return kind

    def averaged(self, t: float, r: BatteryCheck) -> BatteryCheck | None:
        """The sample to step the filter with (sample_window.SampleWindow), None when it went
        into the window: then accepted here (a valid sample: the input is not silent)."""
        out = self.window.take(t, r)
        if out is None:
            self.batt_in.accept(self.arrival_s)
        return out

    def restarted_at(self, t: float) -> None:
        """After a reset for a jump back: the stamp ``t`` and this arrival start the new
        time line."""
        self.batt_stamps.classify(t)
        self.batt_in.arrived(self.arrival_s)

    def silence(self, now_s: float, last_stamp_s: float | None) -> tuple[float, str] | None:
        """The battery input silent at ``now_s`` (arrival clock): (the output's stamp on the
        data's time line: last stamp + the silence, the note); None while it is fresh or
        before anything was received (no time line to stamp on; the diagnostics say it)."""
        if not math.isfinite(now_s) or not self.batt_in.is_stale(now_s):
            return None
        if last_stamp_s is None and not self.batt_in.received:
            return None
        self.arrival_s = now_s
        silence = self.batt_in.silence_s(now_s)
        t = last_stamp_s + silence if last_stamp_s is not None and math.isfinite(silence) \
            else now_s
        return t, f"battery input silent for {silence:.2f} s ({_limit(self.batt_in)})"

    def check_stamp_clock(self, t: float, t_s: float) -> None:
        """Header stamps that disagree with the node clock (a bag without --clock, sim time
        without /clock, an unsynchronised autopilot clock) are counted and reported."""
        off = t - t_s
        self.stamp_offset_s = off
        if math.isfinite(off):
            self._clock_samples.append((off, t_s, self.arrival_s))
            if abs(off) > self.p.stamp_clock_tolerance_s:
                self.stamp_offset_reports += 1

    @property
    def stamp_offset_closest_s(self) -> float:
        """The offset closest to zero over the last OFFSET_WINDOW samples: what the clocks
        differ by. A sample that waited in a queue adds its wait to its own offset (on a busy
        machine at 10x sim speed, 0.1 s of latency is 1 s of node clock) and the node's
        /clock can lag the stamps by as much; a clock mismatch is in every sample."""
        return min((c[0] for c in self._clock_samples), key=abs) if self._clock_samples else NAN

    @property
    def node_clock_rate(self) -> float:
        """Node-clock seconds per arrival (steady) second over the window, at least 1: a sim
        clock at 10x makes a queue's 0.1 s wait 1 s of node clock. 1 offline (one clock)."""
        if len(self._clock_samples) < 2:
            return 1.0
        (_, t0, a0), (_, t1, a1) = self._clock_samples[0], self._clock_samples[-1]
        rate = (t1 - t0) / (a1 - a0) if a1 > a0 else 1.0
        return rate if math.isfinite(rate) and rate > 1.0 else 1.0

    @property
    def stamp_offset_judged_s(self) -> float:
        """The closest offset as a clock mismatch is judged: stamps behind the clock (samples
        delivered late) in arrival seconds, since a wait is steady time; ahead: as is."""
        off = self.stamp_offset_closest_s
        return off / self.node_clock_rate if off < 0.0 else off

    def stale_timeout_s(self) -> float:
        """stale_timeout_s, or longer for a slower battery input (1.25 x its stale time)."""
        return max(self.p.stale_timeout_s, 1.25 * self.batt_in.stale_after_s)

    def model_fresh(self, t: float) -> bool:
        return self.model is not None and \
            abs(t - self.model.stamp_s) <= self.p.model_timeout_s

    def model_current_a(self, voltage_v: float) -> float:
        """The model's current, + the learnt unmodelled load / V while the model is trusted."""
        i = self.model.current_a
        if self.trust.trusted and math.isfinite(voltage_v) and voltage_v > 0.0:
            i += self.trust.learnt_load_w() / voltage_v
        return i

    def _compare(self, t: float, r: BatteryCheck, current_a: float, fresh: bool) -> None:
        """A measured current that passed the checks: its V x I shown to the model trust
        and to the in-flight terms (``terms``, set by the estimator)."""
        if fresh and r.voltage_ok:
            self.trust.observe(t, r.voltage_v * current_a, self.model.power_w)
            if self.terms is not None:
                self.terms.observe(t, r.voltage_v, current_a, self.model_flight,
                                   self.trust.power_sigma_w(self.model.power_w))

    def choose_current(self, r: BatteryCheck, t: float, faults: FaultDetector,
                       arbiter=None, pack=None) -> CurrentChoice:
        """:meth:`_choose_current`, then the voltage's sag against the measured current
        (sag_check.SagCheck): while it does not sag, said in the note, and the filter's
        resistance is held at its prior (``pack``: the estimator's PackFilter, passed per
        call rather than kept)."""
        choice = self._choose_current(r, t, faults, arbiter)
        if not (r.voltage_ok and choice.source == "measured" and faults.current_check.quiet):
            if choice.source != "measured" or not faults.current_check.quiet:
                self.sag.clear_window()     # a current in doubt says nothing about the sag
            return self._with_sag_note(choice)
        if pack is not None:
            self.sag.r_i_ohm = pack.circuit.r_i_ohm
        changed = self.sag.observe(t, r.voltage_v, choice.current_a)
        if pack is not None:
            hold_resistance_at_prior(pack.ekf, self.sag.reason, changed, r.voltage_v)
        return self._with_sag_note(choice)

    def _with_sag_note(self, choice: CurrentChoice) -> CurrentChoice:
        if not self.sag.reason:
            return choice
        return replace(choice, note="; ".join(n for n in (choice.note, self.sag.reason) if n))

    def _choose_current(self, r: BatteryCheck, t: float, faults: FaultDetector,
                        arbiter=None) -> CurrentChoice:
        """The current for this sample (``current_source``; the current check's verdict,
        ``arbiter``: the filter's voltage test, PackFilter.arbiter). A measured current that
        passed the model-free checks is replaced by the model's only when the voltage
        declared it implausible, or, while the model is trusted, when the voltage makes it
        suspect; a measured current not suspect is compared with the model (ModelTrust)."""
        mode = self.p.current_source
        fresh = self.model_fresh(t)
        self.current_note = ""
        if mode != "model" and r.current_ok:
            i = r.discharge_current_a
            if not (self.p.current_check and r.voltage_ok):
                self._compare(t, r, i, fresh)
                self._note_sign(i)
                return CurrentChoice(i, "measured")
            m = self.model if fresh else None
            v = faults.check_current(t, r.voltage_v, i, m and m.current_a, m and m.power_w,
                                     arbiter)
            if v.fault == SIGN_FLIP and math.isfinite(v.current_a):
                # re-initialised only when the samples before the detection went in with the
                # wrong sign (not when the model's current replaced them: a brief negative
                # current is then no damage to undo, and a restart would be)
                reinit = "current sign flip detected" if v.new and self._flip_went_in else ""
                self._flip_went_in = False
                return CurrentChoice(v.current_a, "measured_sign_corrected", v.note, reinit)
            if v.fault == SIGN_FLIP and fresh and mode != "measured":
                self.current_note = v.note          # the flip in doubt: the model's current
                return CurrentChoice(self.model_current_a(r.voltage_v), "model", v.note)
            if mode != "measured" and fresh and (v.fault == IMPLAUSIBLE or
                                                 (v.suspect and self.trust.trusted)):
                # declared (by the voltage), or suspect by the voltage with a trusted model:
                # it must not reach the filter (one sample can move an adaptive filter's SOC
                # by points)
                self.current_note = "" if v.fault == IMPLAUSIBLE else f"suspect {v.suspect}"
                return CurrentChoice(self.model_current_a(r.voltage_v), "model")
            if v.fault == OK and not v.suspect:
                self._compare(t, r, i, fresh)
            self._note_sign(i)
            return CurrentChoice(i, "measured", v.note if v.fault == IMPLAUSIBLE else "")
        if mode != "measured" and fresh:
            return CurrentChoice(self.model_current_a(r.voltage_v), "model")
        return CurrentChoice(None)

    def _note_sign(self, current_a: float) -> None:
        """A measured current goes into the filter: a 'charging' one (< -1 A) means a sign
        flip declared later has wrong-sign samples to undo (re-initialise), a discharge
        (> 1 A) that it has none (yet)."""
        if current_a < -SIGN_SAMPLE_A:
            self._flip_went_in = True
        elif current_a > SIGN_SAMPLE_A:
            self._flip_went_in = False

    def note_model_current(self, r: BatteryCheck, fault_note: str) -> None:
        """The model current is used for this sample: say why."""
        self.current_note = r.current_reason or self.current_note or fault_note

    def input_diags(self, now_s: float) -> list[DiagEntry]:
        """Input rates and staleness, one entry per input."""
        out = []
        for mon, what in ((self.batt_in, "battery input"), (self.prop_in, "propulsion input")):
            if mon is self.prop_in and not mon.received:   # battery-only: nothing is missing
                out.append(DiagEntry(what, LEVEL_OK, "none received: battery-only, power from "
                                     "the measured V x I", mon.summary(now_s)))
                continue
            stale = mon.is_stale(now_s)
            lvl = LEVEL_STALE if stale else (LEVEL_WARN if mon.last_reason and
                                             mon.rejected > 0 and not mon.accepted
                                             else LEVEL_OK)
            if mon is self.batt_in and self.sag.reason and not stale:
                out.append(DiagEntry(what, LEVEL_WARN, self.sag.reason,
                                     {**mon.summary(now_s), **self.sag.values()}))
                continue
            msg = (f"silent {mon.silence_s(now_s):.2f} s ({_limit(mon)})" if stale else
                   f"{mon.rate_hz():.1f} Hz" + (f", delivered with {mon.jitter_s:.2f} s jitter"
                                                if mon.jitter_s > mon.period_s else ""))
            out.append(DiagEntry(what, lvl, msg, mon.summary(now_s)))
        return out

    def time_diag(self, resets: int, internal_errors: int, last_reset_reason: str
                  ) -> DiagEntry:
        """Stamps (duplicates, out of order, jumps), resets and the stamp-clock offset."""
        sm = self.batt_stamps
        st = sm.counts                            # a dropped stamp warns while recent:
        age = sm.last_s - sm.irregular_s if None not in (sm.last_s, sm.irregular_s) else math.inf
        t_lvl = LEVEL_WARN if resets or age <= IRREGULAR_STAMP_WARN_S else LEVEL_OK
        t_msg = f"{resets} resets" + (f" (last: {last_reset_reason})"
                                      if last_reset_reason else "")
        if st[DUPLICATE] or st[OUT_OF_ORDER]:
            t_msg += (f"; {st[DUPLICATE]} duplicate and {st[OUT_OF_ORDER]} out-of-order stamps "
                      "dropped" + (f", the last {age:.0f} s ago" if math.isfinite(age) else ""))
        if internal_errors:
            t_lvl = LEVEL_ERROR
            t_msg = f"{internal_errors} internal error(s) (a bug: please report); " + t_msg
        off = self.stamp_offset_closest_s       # judged on it, the latest said
        judged = self.stamp_offset_judged_s
        if math.isfinite(off) and abs(judged) > self.p.stamp_clock_tolerance_s:
            t_lvl = max(t_lvl, LEVEL_WARN)
            # behind the clock, by less than a steady minute, in every sample of the window:
            # most likely delivered late (a queue that does not drain: a busy machine)
            late = "samples delivered late (a busy machine), " if -60.0 < judged < 0.0 else ""
            t_msg = (f"stamps differ from the node clock by {self.stamp_offset_s:+.1f} s "
                     f"({late}bag without --clock, "
                     "use_sim_time without /clock, or unsynchronised clocks); staleness is "
                     "judged on arrival; " + t_msg)
        return DiagEntry("time", t_lvl, t_msg, {
            "duplicate_stamps": st[DUPLICATE], "out_of_order_stamps": st[OUT_OF_ORDER],
            "time_jumps_back": st[JUMP_BACK], "time_jumps_forward": st[JUMP_FORWARD],
            "resets": resets, "internal_errors": internal_errors,
            "stamp_minus_clock_s": self.stamp_offset_s, "stamp_minus_clock_closest_s": off,
            "stamp_clock_mismatches": self.stamp_offset_reports})
