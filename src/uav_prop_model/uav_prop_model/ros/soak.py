"""Soak test: random-message fuzz plus a long simulated flight through the processors.

    python -m uav_prop_model.ros.soak [--fuzz-messages 100000] [--hours 10] [--rate-hz 10]

1. Fuzz: ``--fuzz-messages`` random FlightCondition / BatteryState messages (valid values
   mixed with NaN/Inf/negatives/0 V/-1 A sentinels; stamps with duplicates, out-of-order,
   backwards jumps and gaps; silences checked with ``check_staleness``) into a
   PropulsionProcessor -> EstimatorProcessor pair.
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

import argparse
import json
import math
import resource
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from ..mission import Mission
from . import conversions as cv
from .battery_sim import BatterySimProcessor
from .estimator import EstimatorProcessor, min_eigenvalue
from .propulsion import PropulsionProcessor

END_FLOATS = ("soc", "soc_std", "endurance_s", "endurance_lower_s", "endurance_upper_s",
              "power_draw_w")
PROP_FLOATS = ("predicted_discharge_current_a", "predicted_battery_power_w")
BAD = (math.nan, math.inf, -math.inf, 0.0, -1.0, -1e9, 1e9)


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
            P = est.ekf._P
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


def fuzz(n_messages: int, seed: int = 1, seq_len: int = 500, tally: Tally | None = None
         ) -> Tally:
    """Random message sequences into fresh processor pairs (``seq_len`` messages each)."""
    rng = np.random.default_rng(seed)
    tally = tally or Tally()
    prop = est = None
    t = 0.0
    for k in range(n_messages):
        if k % seq_len == 0:
            prop, est = PropulsionProcessor(), EstimatorProcessor({"initial_soc_sigma": 0.02})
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
                msg.current = _pick(rng, -20, 0.5)
                prop.on_battery(msg, ts)
                tally.endurance(est.on_battery(msg, ts).endurance)
            tally.covariance(est)
        except Exception as exc:  # a crash: count it, go on
            tally.crash(exc)
    return tally


def fly(hours: float, rate_hz: float = 10.0, state_file: str = "",
        tally: Tally | None = None, progress=None) -> tuple[Tally, dict]:
    """Looped missions for ``hours`` of simulated time through the four processors."""
    tally = tally or Tally()
    missions = [Mission.builtin("docile"), Mission.builtin("dynamic")]
    params = {"state_file": state_file, "state_save_period_s": 5.0} if state_file else {}
    prop, est = PropulsionProcessor(), EstimatorProcessor(params)
    total_s = hours * 3600.0
    flown = 0.0
    loops = 0
    dt = 1.0 / rate_hz
    rss0 = None
    while flown < total_s:
        m = missions[loops % 2]
        sim = BatterySimProcessor()      # a fresh full pack per loop, stamps restart at 0
        loops += 1
        n = int(round(min(m.duration_s, total_s - flown) * rate_hz))
        if n <= 0:
            break
        ticks = 0
        for k in range(n):
            ticks += 1
            t = k * dt
            f = m.sample(t)
            try:
                fc = cv.make_flight_condition(t + 1e-3, f.airspeed_mps, f.climb_rate_mps,
                                              f.altitude_m)
                ps = prop.on_flight_condition(fc, t)
                tally.propulsion(ps)
                est.on_propulsion(ps, t)
                for meas, _truth in sim.on_propulsion(ps, t):
                    tally.messages += 1
                    prop.on_battery(meas, t)
                    tally.endurance(est.on_battery(meas, t).endurance)
                tally.messages += 1
                if k % 10 == 0:
                    tally.covariance(est)
                    est.diagnostics(t)
            except Exception as exc:
                tally.crash(exc)
            if sim.soc < 0.05:   # pack empty before the mission end: next loop
                break
        flown += ticks * dt
        if rss0 is None:
            rss0 = rss_kb()      # after the first loop: caches and allocator warmed up
        if progress:
            progress(flown, total_s, loops)
    info = {"loops": loops, "simulated_s": flown, "estimator_resets": est.resets,
            "propulsion_resets": prop.resets, "state_saves": est.state_saves,
            "gate_rejected": est.ekf.n_rejected, "rss_after_warmup_kb": rss0}
    return tally, info


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fuzz-messages", type=int, default=100_000)
    ap.add_argument("--hours", type=float, default=10.0)
    ap.add_argument("--rate-hz", type=float, default=10.0, help="flight-condition rate")
    ap.add_argument("--json", default="", help="also write the figures to this file")
    a = ap.parse_args(argv)
    t0 = time.monotonic()
    rss_start = rss_kb()
    fz = fuzz(a.fuzz_messages)
    t_fuzz = time.monotonic() - t0
    print(f"fuzz: {fz.messages} messages, {fz.crashes} crashes, {fz.nan_valid} NaN/Inf "
          f"published valid, {fz.valid_outputs} valid endurance outputs, min eig "
          f"{fz.min_eig:.3g} C^2, {t_fuzz:.0f} s", flush=True)
    shm = Path("/dev/shm")   # state saves fsync: on tmpfs they cost no disk latency
    with tempfile.TemporaryDirectory(dir=shm if shm.is_dir() else None) as tmp:
        from ..tools.progress import Progress
        with Progress(a.hours * 3600.0, label="soak flight") as bar:   # UAV_PROP_QUIET=1
            fl, info = fly(a.hours, a.rate_hz, str(Path(tmp) / "estimator_state.json"),
                           progress=lambda done, total, loops: bar.update(
                               done, note=f"{loops} mission loops", force=True))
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
    }
    print(f"flight: {res['flight_hours']:.1f} h simulated, {fl.messages} messages, "
          f"{info['loops']} mission loops ({info['estimator_resets']} estimator resets on the "
          f"time jumps back), {fl.crashes} crashes, {fl.nan_valid} NaN/Inf published valid, "
          f"{fl.valid_outputs} valid endurance outputs, min eig {fl.min_eig:.3g} C^2, "
          f"{info['state_saves']} state saves")
    print(f"RSS: start {rss_start / 1024:.1f} MB, after warm-up "
          f"{info['rss_after_warmup_kb'] / 1024:.1f} MB, end {rss_end / 1024:.1f} MB, growth "
          f"{growth_mb:+.2f} MB; wall {wall:.0f} s")
    if a.json:
        Path(a.json).write_text(json.dumps(res, indent=1))
    ok = (fz.crashes == fl.crashes == 0 and fz.nan_valid == fl.nan_valid == 0
          and growth_mb < 5.0 and min(fz.min_eig, fl.min_eig) > 0.0)
    print("SOAK PASS" if ok else f"SOAK FAIL {res['first_crash']}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
