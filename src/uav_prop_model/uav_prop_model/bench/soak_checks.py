"""What the soak (:mod:`.soak`) counts and judges: the tally of its fuzz and its flight, and the
faults it injects on purpose into the flight (a battery swap at rest, a voltage offset on a
full pack) with whether the estimator named each one.

Judged per valid EnduranceEstimate against the simulated truth: |SOC error| within 2 sigma
(overall and in every segment between two events: the loop start, a restart, a swap), and the
published SOC sigma never below the floor the voltage calibration alone leaves
(``fault_checks.soc_sigma_floor`` at the configured ``voltage_calibration_std_v``: what the
sensor's own calibration uncertainty implies, whatever the filter believes; a sigma below it
is overconfident by construction, without needing an error to show it).
"""
from __future__ import annotations

import math
import resource
from pathlib import Path

import numpy as np

from ..estimation.fault_checks import soc_sigma_floor
from ..estimation.pack_filter import min_eigenvalue

END_FLOATS = ("soc", "soc_std", "endurance_s", "endurance_lower_s", "endurance_upper_s",
              "power_draw_w")
UNBOUNDED_AT_NO_LOAD = ("endurance_s", "endurance_lower_s", "endurance_upper_s")
PROP_FLOATS = ("predicted_discharge_current_a", "predicted_battery_power_w")
Z_STEP, Z_BINS = 0.05, 400  # |SOC error|/sigma histogram (0 .. 20, then the last bin)
SOC_WITHIN_2SIGMA = 0.9     # issue 12: |error| <= 2 sigma in >= 90 % of the valid outputs
SEGMENT_MIN_OUTPUTS = 100   # a segment's share is judged from this many valid outputs (10 s)
LATENCY_S = 0.03            # receive times = stamps + up to this (uniform)
DETECT_WITHIN_S = 60.0      # issue 27: an injected fault named in a diagnostic within this


def _unbounded_not_flying(e, field: str) -> bool:
    """Not flying (no load) a valid output's endurance is inf, said (estimation/outputs.py)."""
    return field in UNBOUNDED_AT_NO_LOAD and getattr(e, field) == math.inf and \
        e.power_draw_w <= 0.0 and "not flying" in e.status_text


def rss_kb() -> int:
    """Resident set size now [kB] (VmRSS), falling back to the peak from getrusage."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


class Tally:
    def __init__(self):
        self.messages = 0
        self.crashes = 0
        self.nan_valid = 0
        self.valid_outputs = 0
        self.min_eig = math.inf
        self.first_crash = ""
        self.internal_errors = 0     # exceptions the processors caught (a bug each)
        self.soc_checked = 0         # valid outputs compared with the true SOC
        self.soc_outside_2sigma = 0
        self.z_hist = np.zeros(Z_BINS + 1, dtype=np.int64)   # |e|/sigma, bins of Z_STEP
        self.z_max = 0.0
        self.cuts = 0                # battery input cuts, and those flagged STALE in time
        self.cuts_flagged = 0
        self.cut_detect_s: list[float] = []   # silence when first flagged / 2x period
        self.resumes = 0
        self.resumed = 0
        self.false_faults = 0        # sensor faults declared on the healthy simulated sensors
        self.below_floor = 0         # valid outputs whose sigma < the calibration floor
        self.floor_worst = math.inf  # smallest published sigma / floor seen
        self.soc_rises = 0           # valid outputs under discharge whose SOC rose (issue 24)
        self._shown = None           # (SOC, filter start) of the last valid output discharging
        self.segments: list[tuple[str, int, int]] = []   # (label, checked, beyond 2 sigma)
        self._seg = ["loop 1", 0, 0]
        self.events = Events()
        self._cut: tuple[float, float] | None = None   # (last valid arrival, 2x period)

    def soc(self, e, true_soc: float, est=None) -> None:
        """A valid output against the truth (and, given the EstimatorProcessor ``est``, its
        sigma against the voltage-calibration floor of its configured pack)."""
        if e is None or not e.valid or not math.isfinite(true_soc):
            return
        self.soc_checked += 1
        z = abs(e.soc - true_soc) / max(e.soc_std, 1e-12)
        self.z_hist[min(int(z / Z_STEP), Z_BINS)] += 1    # bounded memory (RSS is a target)
        self.z_max = max(self.z_max, z)
        self.soc_outside_2sigma += z > 2.0
        self._seg[1] += 1
        self._seg[2] += z > 2.0
        if est is not None:
            self._rise(e, est)
            f = est.filter
            floor = soc_sigma_floor(f.circuit.ocv_at_soc_v, e.soc,
                                    f.p.voltage_calibration_std_v)
            if floor > 0.0:
                self.floor_worst = min(self.floor_worst, e.soc_std / floor)
                self.below_floor += e.soc_std < floor * (1.0 - 1e-9)

    def _rise(self, e, est) -> None:
        """The SOC shown under a discharge current never rises between two valid outputs of
        one filter (estimation/discharge_hold.py)."""
        start = est.filter.anchor.since_s
        if not est.outputs.hold.discharging:
            self._shown = None
            return
        if self._shown is not None and self._shown[1] == start:
            self.soc_rises += e.soc > self._shown[0] + 1e-12
        self._shown = (e.soc, start)

    def segment(self, label: str) -> None:
        """An event: the outputs from here on are judged as the next segment."""
        self.segments.append(tuple(self._seg))
        self._seg = [label, 0, 0]

    def new_loop(self, loop: int) -> None:
        """Loop ``loop`` starts (a fresh pack on a healthy sensor): a new segment."""
        self.events.new_loop()
        if loop > 1:
            self.segment(f"loop {loop}")

    def sigma_figures(self) -> dict:
        """The sigma floor, the worst segment and the injected faults, for the JSON."""
        worst, ev = self.worst_segment(), self.events
        return {"sigma_below_calibration_floor": self.below_floor,
                "sigma_over_floor_min": self.floor_worst, "worst_segment": worst[0],
                "worst_segment_within_2sigma": worst[1], "swaps_at_rest": ev.swaps,
                "swaps_named": ev.swaps_found, "offsets_on_a_full_pack": ev.offsets,
                "offsets_named": ev.offsets_found}

    def sigma_line(self) -> str:
        f = self.sigma_figures()
        return (f"sigma: below the voltage-calibration floor in {self.below_floor} valid "
                f"outputs (smallest sigma/floor {self.floor_worst:.2f}); worst segment "
                f"{f['worst_segment']!r}: within 2 sigma {f['worst_segment_within_2sigma']:.1%}; "
                f"swaps at rest named within {DETECT_WITHIN_S:.0f} s {f['swaps_named']}/"
                f"{f['swaps_at_rest']}; voltage offsets on a full pack named "
                f"{f['offsets_named']}/{f['offsets_on_a_full_pack']}")

    def worst_segment(self) -> tuple[str, float]:
        """(label, within-2-sigma share) of the worst judged segment (('', nan) if none)."""
        judged = [(lab, 1.0 - out / n) for lab, n, out in self.segments + [tuple(self._seg)]
                  if n >= SEGMENT_MIN_OUTPUTS]
        return min(judged, key=lambda s: s[1], default=("", math.nan))

    @property
    def z_median(self) -> float:
        """Median |e|/sigma to Z_STEP (from the histogram)."""
        n = int(self.z_hist.sum())
        if not n:
            return math.nan
        return (int(np.searchsorted(np.cumsum(self.z_hist), (n + 1) // 2)) + 0.5) * Z_STEP

    def cut_start(self, est) -> None:
        self.cuts += 1
        self._cut = (est.inputs.batt_in.last_valid_s, est.inputs.batt_in.stale_after_s)

    def cut_tick(self, est, now: float) -> None:
        """The node's 0.1 s staleness timer during a cut: the first STALE output counts."""
        if self._cut is None:
            return
        out = est.check_staleness(now)
        if out is not None and out.endurance is not None and \
                out.endurance.status == out.endurance.STATUS_STALE and not out.endurance.valid:
            last, limit = self._cut
            self.cut_detect_s.append((now - last) / limit)
            # + the timer period and the arrival jitter of the last sample
            self.cuts_flagged += (now - last) <= limit + 0.1 + LATENCY_S + 1e-9
            self._cut = None

    def faults_of(self, est) -> None:
        """Current faults and pack faults the estimator declared (the simulated sensors are
        healthy: each one is a false alarm, or a bug the fault logic papers over) -- but the
        voltage offset this soak injects on purpose, when it was found."""
        injected = self.events.offset_v > 0.0 and bool(est.faults.voltage_offset_v)
        self.false_faults += est.faults.false_alarms() - injected

    def cut_end(self) -> None:
        self._cut = None

    @property
    def soc_within_2sigma(self) -> float:
        return 1.0 - self.soc_outside_2sigma / self.soc_checked if self.soc_checked else \
            math.nan

    def endurance(self, e) -> None:
        if e is None or not e.valid:
            return
        self.valid_outputs += 1
        if not all(math.isfinite(getattr(e, f)) or _unbounded_not_flying(e, f)
                   for f in END_FLOATS):
            self.nan_valid += 1

    def propulsion(self, ps) -> None:
        if ps.valid and not all(math.isfinite(getattr(ps, f)) for f in PROP_FLOATS):
            self.nan_valid += 1

    def covariance(self, est) -> None:
        if est.ekf.initialized:
            P = est.ekf.charge_covariance_c2.tolist()
            if not all(math.isfinite(v) for r in P for v in r):
                self.min_eig = -math.inf
            else:
                self.min_eig = min(self.min_eig, min_eigenvalue(P))

    def crash(self, exc: Exception) -> None:
        self.crashes += 1
        if not self.first_crash:
            self.first_crash = f"{type(exc).__name__}: {exc}"


def targets(fz: Tally, fl: Tally, growth_mb: float) -> dict[str, bool]:
    """The soak's targets (name -> met) from its fuzz ``fz`` and flight ``fl``."""
    worst, ev = fl.worst_segment(), fl.events
    return {
        "no crash": fz.crashes == fl.crashes == 0,
        "no internal error": fz.internal_errors == fl.internal_errors == 0,
        "no NaN published valid": fz.nan_valid == fl.nan_valid == 0,
        "RSS growth < 5 MB": growth_mb < 5.0,
        "covariance PD": min(fz.min_eig, fl.min_eig) > 0.0,
        f"SOC within 2 sigma >= {SOC_WITHIN_2SIGMA:.0%}":
            fl.soc_checked > 0 and fl.soc_within_2sigma >= SOC_WITHIN_2SIGMA,
        "every input cut flagged in time": fl.cuts > 0 and fl.cuts_flagged == fl.cuts,
        "every restart resumed": fl.resumes > 0 and fl.resumed == fl.resumes,
        "no sensor fault declared on healthy sensors": fl.false_faults == 0,
        "sigma never below the calibration floor": fl.below_floor == 0,
        "SOC shown never rises under discharge": fl.soc_rises == 0,
        f"every segment within 2 sigma >= {SOC_WITHIN_2SIGMA:.0%}":
            not worst[1] < SOC_WITHIN_2SIGMA,
        "every swap at rest named": ev.swaps > 0 and ev.swaps_found == ev.swaps,
        "every offset on a full pack named": ev.offsets > 0 and ev.offsets_found == ev.offsets,
    }


def _faults_values(diags) -> dict:
    """The values of the "faults" entry of the estimator's diagnostics (as /diagnostics
    publishes them)."""
    return next((d.values for d in diags if d.name == "faults"), {})


class Events:
    """The faults injected on purpose, each to be named by the estimator within
    ``DETECT_WITHIN_S`` of its onset: a swap at rest (the pack re-initialised: "pack_reinits"
    of the faults diagnostic up) and a voltage offset on a full pack ("voltage_offset_v" > 0)."""

    def __init__(self):
        self.swaps = self.swaps_found = self.offsets = self.offsets_found = 0
        self.offset_v = 0.0             # on the measured voltage now (0: a healthy sensor)
        self._swap: tuple[float, float] | None = None     # (onset, pack_reinits before)
        self._offset_t: float | None = None                # onset, until found

    def swap(self, diags, now_s: float, offset_v: float = 0.0) -> None:
        """Another pack plugged in now (its battery monitor reading ``offset_v`` high);
        ``diags`` = the estimator's diagnostics before."""
        self.swaps += 1
        self._swap = (now_s, _faults_values(diags).get("pack_reinits", 0))
        self.offset_v = offset_v
        if offset_v > 0.0:
            self.offsets += 1
            self._offset_t = now_s

    def new_loop(self) -> None:
        """A fresh pack on a healthy sensor (the loop's start): nothing pending is found
        any more."""
        self._swap = self._offset_t = None
        self.offset_v = 0.0

    def tick(self, diags, now_s: float) -> None:
        """The estimator's diagnostics ``diags`` now: a pending swap or offset named?"""
        if self._swap is None and self._offset_t is None:
            return
        vals = _faults_values(diags)
        if self._swap is not None:
            t0, before = self._swap
            if vals.get("pack_reinits", 0) > before:
                self.swaps_found += now_s - t0 <= DETECT_WITHIN_S
                self._swap = None
        if self._offset_t is not None and vals.get("voltage_offset_v", 0.0) > 0.0:
            self.offsets_found += now_s - self._offset_t <= DETECT_WITHIN_S
            self._offset_t = None
