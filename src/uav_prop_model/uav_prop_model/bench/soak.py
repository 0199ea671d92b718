"""Soak test: random-message fuzz plus a long simulated flight through the processors.

    python -m uav_prop_model.bench.soak [--fuzz-messages 100000] [--hours 10] [--rate-hz 10]

1. Fuzz: ``--fuzz-messages`` random FlightCondition / BatteryState messages (valid values
   mixed with NaN/Inf/negatives/0 V/-1 A sentinels; stamps with duplicates, out-of-order,
   backwards jumps and gaps; silences checked with ``check_staleness``) into a
   PropulsionProcessor -> EstimatorProcessor pair (through the nodes' message conversions,
   ``ros.propulsion_node.PropulsionMsgProcessor``, ``ros.estimator_node.EstimatorMsgProcessor``).
2. Flight: missions (docile, dynamic, alternating) looped for ``--hours`` of simulated time
   through mission -> PropulsionProcessor -> BatterySimProcessor -> EstimatorProcessor, as
   fast as possible. Each loop restarts the stamps at 0 and a fresh simulated (full) pack,
   like a looping bag; the estimator must detect the jump back and reset. The estimator also
   saves its state file every 5 s of sim time (tmpfs when available).

Printed: messages, crashes (exceptions escaping a processor), NaN/Inf in a float of an
output flagged valid, RSS growth (VmRSS from /proc/self/status after warm-up -> end), the
smallest eigenvalue of the EKF covariance seen, resets, wall time. Exit 1 if a target is
missed (0 crashes, 0 NaN published valid, RSS growth < 5 MB, covariance PD).
"""
from __future__ import annotations

import json
import math
import resource
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from ..forecast.mission import Mission
from ..ros import conversions as cv
from ..estimation import EstimatorProcessor
from ..estimation.pack_filter import min_eigenvalue
from ..ros.battery_sim_node import BatterySimProcessor
from ..ros.estimator_node import EstimatorMsgProcessor
from ..ros.propulsion_node import PropulsionMsgProcessor
from .command_lines import parse_soak_args

END_FLOATS = ("soc", "soc_std", "endurance_s", "endurance_lower_s", "endurance_upper_s",
              "power_draw_w")
PROP_FLOATS = ("predicted_discharge_current_a", "predicted_battery_power_w")
BAD = (math.nan, math.inf, -math.inf, 0.0, -1.0, -1e9, 1e9)
Z_STEP, Z_BINS = 0.05, 400  # |SOC error|/sigma histogram (0 .. 20, then the last bin)
SOC_WITHIN_2SIGMA = 0.9     # issue 12: |error| <= 2 sigma in >= 90 % of the valid outputs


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
        self._cut: tuple[float, float] | None = None   # (last valid arrival, 2x period)

    def soc(self, e, true_soc: float) -> None:
        if e is None or not e.valid or not math.isfinite(true_soc):
            return
        self.soc_checked += 1
        z = abs(e.soc - true_soc) / max(e.soc_std, 1e-12)
        self.z_hist[min(int(z / Z_STEP), Z_BINS)] += 1    # bounded memory (RSS is a target)
        self.z_max = max(self.z_max, z)
        self.soc_outside_2sigma += z > 2.0

    @property
    def z_median(self) -> float:
        """Median |e|/sigma to Z_STEP (from the histogram)."""
        n = int(self.z_hist.sum())
        if not n:
            return math.nan
        return (int(np.searchsorted(np.cumsum(self.z_hist), (n + 1) // 2)) + 0.5) * Z_STEP

    def cut_start(self, est: EstimatorProcessor) -> None:
        self.cuts += 1
        self._cut = (est.inputs.batt_in.last_valid_s, est.inputs.batt_in.stale_after_s)

    def cut_tick(self, est: EstimatorProcessor, now: float) -> None:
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

    def faults_of(self, est: EstimatorProcessor) -> None:
        """Current faults and pack faults the estimator declared (the simulated sensors are
        healthy: each one is a false alarm, or a bug the fault logic papers over)."""
        self.false_faults += est.faults.false_alarms()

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
        if not all(math.isfinite(getattr(e, f)) for f in END_FLOATS):
            self.nan_valid += 1

    def propulsion(self, ps) -> None:
        if ps.valid and not all(math.isfinite(getattr(ps, f)) for f in PROP_FLOATS):
            self.nan_valid += 1

    def covariance(self, est: EstimatorProcessor) -> None:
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


def _pick(rng, good_lo: float, good_hi: float) -> float:
    if rng.random() < 0.2:
        return BAD[rng.integers(len(BAD))]
    return float(rng.uniform(good_lo, good_hi))


def fuzz(n_messages: int, seed: int = 1, seq_len: int = 500, tally: Tally | None = None,
         progress=None) -> Tally:
    """Random message sequences into fresh processor pairs (``seq_len`` messages each);
    ``progress(done, total)`` at each new sequence."""
    rng = np.random.default_rng(seed)
    tally = tally or Tally()
    prop = est = None
    t = 0.0
    for k in range(n_messages):
        if k % seq_len == 0:
            if progress is not None:
                progress(k, n_messages)
            if est is not None:
                tally.internal_errors += est.core.internal_errors + prop.core.internal_errors
            prop = PropulsionMsgProcessor()
            est = EstimatorMsgProcessor({"initial_soc_sigma": 0.02})
            t = 100.0
        u = rng.random()
        t += (0.05 if u < 0.7 else 0.0 if u < 0.78 else -rng.uniform(0, 0.5) if u < 0.84
              else -rng.uniform(1, 500) if u < 0.88 else rng.uniform(0, 30))
        ts = max(t, 0.0)
        tally.messages += 1
        try:
            if rng.random() < 0.05:
                out = est.check_staleness(ts + rng.uniform(0, 5))
                tally.endurance(out.endurance if out is not None else None)
                prop.check_staleness(ts + rng.uniform(0, 5))
            if rng.random() < 0.5:
                msg = cv.make_flight_condition(ts, _pick(rng, 10, 25), _pick(rng, -2, 2.5),
                                               _pick(rng, 0, 400))
                ps = prop.on_flight_condition(msg, ts)
                tally.propulsion(ps)
                est.on_propulsion(ps, ts)
            else:
                msg = cv.make_battery_state(ts, _pick(rng, 10.5, 12.6))
                # ROS sign; 30 % over the full signed range (charging, beyond the limit)
                msg.current = _pick(rng, -200, 200) if rng.random() < 0.3 else \
                    _pick(rng, -20, 0.5)
                prop.on_battery(msg, ts)
                tally.endurance(est.on_battery(msg, ts).endurance)
            tally.covariance(est.core)
        except Exception as exc:  # a crash: count it, go on
            tally.crash(exc)
    if est is not None:
        tally.internal_errors += est.core.internal_errors + prop.core.internal_errors
    return tally


CUT_AT = 0.4          # each loop cuts the battery input at this fraction of its length
CUT_S = 2.0           # for this long (the node's staleness timer runs every 0.1 s meanwhile)
RESUME_AT = 0.7       # and restarts the estimator from its state file here (odd loops)
ARRIVAL0_S = 1.0e5    # steady clock of the arrivals: far from the stamps
LATENCY_S = 0.03      # receive times = stamps + up to this (uniform)


def fly(hours: float, rate_hz: float = 10.0, state_file: str = "",
        tally: Tally | None = None, progress=None, seed: int = 7) -> tuple[Tally, dict]:
    """Looped missions for ``hours`` of simulated time through the four processors.

    Outcomes checked, not only "no crash": every valid EnduranceEstimate's SOC against the
    simulated pack's true SOC (within 2 sigma), a battery-input cut per loop flagged STALE
    within 2x the input period (by the clock-driven check a node timer runs), internal
    errors caught by the processors (0 required), and a restart from the state file every
    other loop (resumed, then judged like the rest). Receive times differ from the stamps
    (latency) and the arrival clock from both."""
    tally = tally or Tally()
    rng = np.random.default_rng(seed)
    missions = [Mission.builtin("docile"), Mission.builtin("dynamic")]
    params = {"state_file": state_file, "state_save_period_s": 5.0} if state_file else {}
    prop, est = PropulsionMsgProcessor(), EstimatorMsgProcessor(params)
    total_s = hours * 3600.0
    flown = 0.0
    loops = 0
    dt = 1.0 / rate_hz
    rss0 = None
    # of estimators replaced by a restart
    gone = {"resets": 0, "saves": 0, "rejected": 0, "errors": 0}
    while flown < total_s:
        m = missions[loops % 2]
        sim = BatterySimProcessor()      # a fresh full pack per loop, stamps restart at 0
        loops += 1
        n = int(round(min(m.duration_s, total_s - flown) * rate_hz))
        if n <= 0:
            break
        k_cut, k_resume = int(CUT_AT * n), int(RESUME_AT * n)
        cut_until = -1.0
        ticks = 0
        for k in range(n):
            ticks += 1
            t = k * dt
            f = m.sample(t)
            t_rx = t + float(rng.uniform(0.0, LATENCY_S))
            arrival = ARRIVAL0_S + flown + t_rx
            try:
                if k == k_cut and state_file:
                    cut_until = t + CUT_S
                    tally.cut_start(est.core)
                if k == k_resume and loops % 2 == 1 and state_file:
                    est = _restart(est, params, tally, gone)
                _exchange(prop, est, sim, tally, f, t, t_rx, arrival, t < cut_until)
                if t < cut_until:
                    tally.cut_tick(est.core, ARRIVAL0_S + flown + t)   # the timer: no latency
                tally.messages += 1
                if k % 10 == 0:
                    tally.covariance(est.core)
                    est.core.diagnostics(arrival)
            except Exception as exc:
                tally.crash(exc)
            if sim.soc < 0.05:   # pack empty before the mission end: next loop
                break
        tally.cut_end()
        flown += ticks * dt
        if rss0 is None:
            rss0 = rss_kb()      # after the first loop: caches and allocator warmed up
        if progress:
            progress(flown, total_s, loops)
    core = est.core
    tally.internal_errors += gone["errors"] + core.internal_errors + prop.core.internal_errors
    tally.faults_of(core)
    info = {"loops": loops, "simulated_s": flown,
            "estimator_resets": gone["resets"] + core.resets,
            "propulsion_resets": prop.core.resets, "state_saves": gone["saves"] + core.state.saves,
            "gate_rejected": gone["rejected"] + core.ekf.n_rejected, "rss_after_warmup_kb": rss0}
    return tally, info


def _restart(est, params: dict, tally: Tally, gone: dict):
    """The node restarts (from its state file): the old estimator's counts go to ``gone``."""
    gone["errors"] += est.core.internal_errors
    tally.faults_of(est.core)
    gone["resets"] += est.core.resets
    gone["saves"] += est.core.state.saves
    gone["rejected"] += est.core.ekf.n_rejected
    est = EstimatorMsgProcessor(params)
    tally.resumes += 1
    tally.resumed += est.core.resumed
    return est


def _exchange(prop, est, sim, tally: Tally, f, t: float, t_rx: float, arrival: float,
              battery_cut: bool) -> None:
    """One flight-condition sample ``f`` through propulsion, the simulated pack and the
    estimator (its battery messages dropped while the input is cut)."""
    fc = cv.make_flight_condition(t + 1e-3, f.airspeed_mps, f.climb_rate_mps, f.altitude_m)
    ps = prop.on_flight_condition(fc, t_rx)
    tally.propulsion(ps)
    est.on_propulsion(ps, t_rx, arrival)
    for meas, truth in sim.on_propulsion(ps, t):
        if battery_cut:
            continue
        tally.messages += 1
        prop.on_battery(meas, t_rx)
        e = est.on_battery(meas, t_rx, arrival).endurance
        tally.endurance(e)
        tally.soc(e, truth.percentage)


def main(argv=None) -> int:
    a = parse_soak_args(argv)
    t0 = time.monotonic()
    rss_start = rss_kb()
    from ..progress import Progress
    with Progress(a.fuzz_messages, label="soak fuzz", unit="msgs") as bar:   # UAV_PROP_QUIET=1
        fz = fuzz(a.fuzz_messages, progress=bar)
        bar.close(done=a.fuzz_messages)
    t_fuzz = time.monotonic() - t0
    print(f"fuzz: {fz.messages} messages, {fz.crashes} crashes, {fz.nan_valid} NaN/Inf "
          f"published valid, {fz.valid_outputs} valid endurance outputs, min eig "
          f"{fz.min_eig:.3g} C^2, {t_fuzz:.0f} s", flush=True)
    shm = Path("/dev/shm")   # state saves fsync: on tmpfs they cost no disk latency
    with tempfile.TemporaryDirectory(dir=shm if shm.is_dir() else None) as tmp:
        with Progress(a.hours * 3600.0, label="soak flight") as bar:
            fl, info = fly(a.hours, a.rate_hz, str(Path(tmp) / "estimator_state.json"),
                           progress=lambda done, total, loops: bar.update(
                               done, note=f"{loops} mission loops"))
    rss_end = rss_kb()
    growth_mb = (rss_end - info["rss_after_warmup_kb"]) / 1024.0
    wall = time.monotonic() - t0
    res = {
        "fuzz_messages": fz.messages, "fuzz_crashes": fz.crashes, "fuzz_nan_valid": fz.nan_valid,
        "fuzz_min_eigenvalue_c2": fz.min_eig,
        "flight_hours": info["simulated_s"] / 3600.0, "flight_messages": fl.messages,
        "flight_crashes": fl.crashes, "flight_nan_valid": fl.nan_valid,
        "flight_valid_outputs": fl.valid_outputs, "flight_min_eigenvalue_c2": fl.min_eig,
        "rss_start_mb": rss_start / 1024.0, "rss_growth_flight_mb": growth_mb,
        "rss_end_mb": rss_end / 1024.0, "wall_s": wall, **info,
        "first_crash": fz.first_crash or fl.first_crash,
        "fuzz_internal_errors": fz.internal_errors, "flight_internal_errors": fl.internal_errors,
        "soc_checked": fl.soc_checked, "soc_within_2sigma": fl.soc_within_2sigma,
        "soc_err_over_sigma_median": fl.z_median,
        "soc_err_over_sigma_max": fl.z_max,
        "input_cuts": fl.cuts, "input_cuts_flagged_in_time": fl.cuts_flagged,
        "cut_detection_over_limit_max": max(fl.cut_detect_s, default=math.nan),
        "resumes": fl.resumes, "resumed": fl.resumed, "false_faults": fl.false_faults,
    }
    print(f"flight: {res['flight_hours']:.1f} h simulated, {fl.messages} messages, "
          f"{info['loops']} mission loops ({info['estimator_resets']} estimator resets on the "
          f"time jumps back), {fl.crashes} crashes, {fl.nan_valid} NaN/Inf published valid, "
          f"{fl.valid_outputs} valid endurance outputs, min eig {fl.min_eig:.3g} C^2, "
          f"{info['state_saves']} state saves")
    print(f"RSS: start {rss_start / 1024:.1f} MB, after warm-up "
          f"{info['rss_after_warmup_kb'] / 1024:.1f} MB, end {rss_end / 1024:.1f} MB, growth "
          f"{growth_mb:+.2f} MB; wall {wall:.0f} s")
    print(f"outcomes: internal errors fuzz {fz.internal_errors}, flight {fl.internal_errors}; "
          f"SOC vs truth within 2 sigma in {fl.soc_within_2sigma:.1%} of {fl.soc_checked} valid "
          f"outputs (median |e|/sigma {res['soc_err_over_sigma_median']:.2f}, max "
          f"{res['soc_err_over_sigma_max']:.1f}); input cuts flagged STALE within 2x the "
          f"period {fl.cuts_flagged}/{fl.cuts}; resumes from the state file "
          f"{fl.resumed}/{fl.resumes}; sensor faults declared on healthy sensors "
          f"{fl.false_faults}")
    if a.json:
        Path(a.json).write_text(json.dumps(res, indent=1))
    checks = {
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
    }
    failed = [k for k, ok in checks.items() if not ok]
    print("SOAK PASS" if not failed else
          f"SOAK FAIL: {'; '.join(failed)} {res['first_crash']}")
    return 0 if not failed else 1


if __name__ == "__main__":
    sys.exit(main())
