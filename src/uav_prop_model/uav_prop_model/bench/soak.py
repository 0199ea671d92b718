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
   saves its state file every 5 s of sim time (tmpfs when available). At 90 % of each loop
   the aircraft lands, rests 30 s, gets a full pack (in odd loops one whose battery monitor
   reads 0.3 V high), rests 30 s and flies on (stamps go on): the swap and the offset are
   to be named within 60 s (:mod:`.soak_checks`).

Printed: messages, crashes (exceptions escaping a processor), NaN/Inf in a float of an
output flagged valid, RSS growth (VmRSS from /proc/self/status after warm-up -> end), the
smallest eigenvalue of the EKF covariance seen, resets, wall time, SOC against the truth
(overall and per segment between events), the published sigma against the voltage-calibration
floor, the injected faults named. Exit 1 if a target is missed (``soak_checks.targets``).
"""
from __future__ import annotations

import json
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from uav_prop_msgs.msg import PropulsionState

from ..forecast.mission import Mission
from ..ros import conversions as cv
from ..ros.battery_sim_node import BatterySimProcessor
from ..ros.estimator_node import EstimatorMsgProcessor
from ..ros.propulsion_node import PropulsionMsgProcessor
from .command_lines import parse_soak_args
from .soak_checks import LATENCY_S, Tally, rss_kb, targets

BAD = (math.nan, math.inf, -math.inf, 0.0, -1.0, -1e9, 1e9)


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
SWAP_AT = 0.9         # lands here, rests, another (full) pack, rests, flies on (every loop)
GROUND_S = 30.0       # each rest on the ground (motors off, 0 A), before and after the swap
OFFSET_V = 0.3        # the new pack's battery monitor reads this high (odd loops' swaps)
ARRIVAL0_S = 1.0e5    # steady clock of the arrivals: far from the stamps


def fly(hours: float, rate_hz: float = 10.0, state_file: str = "",
        tally: Tally | None = None, progress=None, seed: int = 7) -> tuple[Tally, dict]:
    """Looped missions for ``hours`` of simulated time through the four processors.

    Outcomes checked, not only "no crash": every valid EnduranceEstimate's SOC against the
    simulated pack's true SOC (within 2 sigma, and its sigma not below the calibration
    floor: soak_checks), a battery-input cut per loop flagged STALE within 2x the input
    period (by the clock-driven check a node timer runs), internal errors caught by the
    processors (0 required), a restart from the state file every other loop (resumed, then
    judged like the rest), and a landing per loop with a swap at rest to a full pack -- in odd
    loops one whose battery monitor reads ``OFFSET_V`` high -- each to be named (soak_checks.
    Events). Receive times differ from the stamps (latency) and the arrival clock from both."""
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
        n, n_ground, k_swap, k_cut, k_resume = _plan(min(m.duration_s, total_s - flown),
                                                     rate_hz)
        if n <= 0:
            break
        tally.new_loop(loops)
        cut_until = -1.0
        ticks = 0
        t_ground = 0.0                    # stamps = mission time + the time on the ground
        for k in range(n):
            ticks += 1
            t = k * dt + t_ground
            f = m.sample(k * dt)
            t_rx = t + float(rng.uniform(0.0, LATENCY_S))
            arrival = ARRIVAL0_S + flown + t_rx
            try:
                if k == k_cut and state_file:
                    cut_until = t + CUT_S
                    tally.cut_start(est.core)
                if k == k_resume and loops % 2 == 1 and state_file:
                    est = _restart(est, params, tally, gone)
                    tally.segment(f"loop {loops} resumed")
                if k == k_swap:
                    sim = _ground_swap(prop, est, sim, tally, t, ARRIVAL0_S + flown - t_ground,
                                       rate_hz, loops)
                    t_ground += 2 * GROUND_S
                    ticks += n_ground
                    continue
                _exchange(prop, est, sim, tally, f, t, t_rx, arrival, t < cut_until)
                if t < cut_until:
                    tally.cut_tick(est.core, ARRIVAL0_S + flown + t)   # the timer: no latency
                tally.messages += 1
                if k % 10 == 0:
                    tally.covariance(est.core)
                    tally.events.tick(est.core.diagnostics(arrival), arrival)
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


def _ground_swap(prop, est, sim, tally: Tally, t0: float, arrival0: float, rate_hz: float,
                 loop: int) -> BatterySimProcessor:
    """Landed at ``t0`` (stamps; arrivals = ``arrival0`` + stamps): ``GROUND_S`` at rest, a
    full pack plugged in (in odd loops its monitor reading ``OFFSET_V`` high), ``GROUND_S`` at
    rest; the battery messages (the simulator's, at 0 A) judged like in flight. Returns the
    new pack's simulator."""
    idle = None
    for phase in (0, 1):
        if phase:
            sim = BatterySimProcessor({"seed": 42 + loop})
            tally.segment(f"loop {loop} swapped")
            tally.events.swap(est.core.diagnostics(arrival0 + t), arrival0 + t,
                              OFFSET_V if loop % 2 else 0.0)
        sim.current_a = 0.0                      # motors off
        for j in range(int(round(GROUND_S * rate_hz))):
            t = t0 + phase * GROUND_S + j / rate_hz
            idle = _idle(idle, t)
            for meas, truth in sim.on_propulsion(idle, t):
                meas.voltage += tally.events.offset_v
                prop.on_battery(meas, t)
                e = est.on_battery(meas, t, arrival0 + t).endurance
                tally.messages += 1
                tally.endurance(e)
                tally.soc(e, truth.percentage, est.core)
            if j % 10 == 0:
                tally.events.tick(est.core.diagnostics(arrival0 + t), arrival0 + t)
    return sim


def _idle(msg, t: float) -> PropulsionState:
    """A PropulsionState at ``t`` that drives the simulator at the current it holds (not
    valid, NaN: nothing to follow, motors off)."""
    if msg is None:
        msg = cv.nan_fill(PropulsionState())
        msg.valid = False
    msg.header.stamp = cv.s_to_stamp(t)
    return msg


def _plan(seconds: float, rate_hz: float) -> tuple[int, int, int, int, int]:
    """A loop of ``seconds``: (flight ticks, ground ticks, tick of the landing and swap (-1:
    too short for one), of the input cut, of the restart); the rests are in the loop's time."""
    n = int(round(seconds * rate_hz))
    n_ground = int(round(2 * GROUND_S * rate_hz))
    k_swap = int(SWAP_AT * (n - n_ground)) if n > 2 * n_ground else -1
    n -= n_ground if k_swap >= 0 else 0
    return n, n_ground, k_swap, int(CUT_AT * n), int(RESUME_AT * n)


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
        meas.voltage += tally.events.offset_v
        e = est.on_battery(meas, t_rx, arrival).endurance
        tally.endurance(e)
        tally.soc(e, truth.percentage, est.core)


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
        **fl.sigma_figures(),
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
    print(fl.sigma_line())
    if a.json:
        Path(a.json).write_text(json.dumps(res, indent=1))
    checks = targets(fz, fl, growth_mb)
    failed = [k for k, ok in checks.items() if not ok]
    print("SOAK PASS" if not failed else
          f"SOAK FAIL: {'; '.join(failed)} {res['first_crash']}")
    return 0 if not failed else 1


if __name__ == "__main__":
    sys.exit(main())
