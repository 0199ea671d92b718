"""The forecast bench (issue 13): plan-aware and learnt-load endurance, bounds, landing SOC,
point of no return -- against the simulator's truth (no ROS).

Three estimators are added to every scenario, fed the same measured samples as the others,
on the adaptive filter (``filters.adaptive.AdaptiveBatteryEKF``, the node's
``adapt_parameters: true``) unless said, all through :class:`~uav_prop_model.forecast.processor.
ForecastProcessor` exactly as the estimator node calls it:

* ``uav_prop_plan``: the mission's plan (``forecast.plan.plan_from_mission``), progress as the
  mission player reports it (a new active leg at every segment change), the navigation
  (position from the mission's tracks, the mission's wind), the learnt measured-minus-model
  power bias (the model power = the nominal powertrain's for the flight condition, the
  measured = V x I of the noisy samples);
* ``uav_prop_plan_fixed``: the same on the fixed-parameter ``BatteryEKF`` (the node's
  ``adapt_parameters: false``; its bounds from its consider priors, capacity 10 % and
  resistance 30 % relative 1-sigma, correlated with its SOC error):
  what the forecast does when the battery estimate is (nearly) right;
* ``uav_prop_learnt_load``: no plan; the learnt load (``forecast.load_forecast``). Every
  candidate load forecast is scored too (``load_candidates``: endurance median error of a
  constant-power discharge at each, the present power where a candidate is not known yet,
  as the processor does; ``present_power`` = level flight at the present airspeed and
  altitude + the bias, the node's forecast before issue 13), which is how
  ``no_plan_forecast`` was chosen (the lowest median over the scenarios); ``oracle_err_median``
  at the truth's mean power to its reserve, ``load_err_median`` |learnt load / it - 1|.

Metrics, at the evaluation points of the other estimators (every 10 s from 5 min while >= 60 s
remain): ``endurance_err_median``/``_p90`` (|predicted - true| / true time to the truth's
reserve), ``bound_coverage`` (fraction of truths inside the bounds; nominal
``forecast.uncertainty.NOMINAL_COVERAGE``), ``pit_hist`` (10-bin PIT histogram counts),
``crps_rel_mean`` (mean CRPS / true remaining), both of the log-normal forecast time
(``uncertainty.pit_time``/``crps_time``); plan-aware also ``landing_soc_err`` (largest
|predicted - true SOC at the plan end| [fraction] from 5 min until the plan end, the truth
flown to the plan end without stopping at the reserve; none when it is empty before the plan
end: the truth has no cut-off and its SOC goes below 0), ``landing_soc_err_median``,
``landing_soc_coverage`` and, on missions with positions, ``pnr_err_median``/``_p90``
(|t + PNR(t) - t*| / (t* - t), t* = the truth's point of no return: the latest turn time from
which a simulated return flown by the truth pack at the best-range airspeed with the wind
arrives over home at the reserve, found by bisection) and ``pnr_coverage``;
``reserve_not_reached_wrong``: the share of forecasts saying neither the reserve nor the
cut-off voltage is reached within the plan when the truth reaches the reserve there (issue 24;
a pack whose voltage limit comes first, progpy_raw's, is told to end the plan at the cut-off).
"""
from __future__ import annotations

import copy
import math
import time

import numpy as np

from ..battery.circuit import BatteryCircuit, PowerLimitError
from ..filters import AdaptiveBatteryEKF, BatteryEKF
from ..battery.endurance import endurance_quasi_steady
from ..forecast import uncertainty as unc
from ..forecast.best_speeds import best_speeds
from ..forecast.load_forecast import LOAD_FORECASTS
from ..forecast.plan import plan_from_mission
from ..forecast.power_model import PowerModel
from ..forecast.battery_estimate import battery_estimate_of
from ..forecast.processor import ForecastProcessor
from ..forecast.settings import ForecastSettings
from ..forecast.wind import bearing_rad, ground_speed_mps
from ..forecast.mission import Mission
from .scenarios import DT_S, RESERVE_SOC, estimator_params, make_truth, simulate_truth

PLAN_EST, PLAN_FIXED_EST, LEARNT_EST = ("uav_prop_plan", "uav_prop_plan_fixed",
                                        "uav_prop_learnt_load")
FORECAST_NAMES = (PLAN_EST, PLAN_FIXED_EST, LEARNT_EST)
NAN = math.nan


def _stats(rel: list[float]) -> tuple[float, float]:
    if not rel:
        return NAN, NAN
    a = np.array(rel)
    return float(np.median(a)), float(np.percentile(a, 90))


def run_forecasts(scn, params, profile: dict, bs, ekf_cfg, adaptive_cfg, powertrain,
                  settings: ForecastSettings | None = None, max_duration_s: float | None = None,
                  keep_traces: bool = False, with_pnr: bool = True, observe=None) -> dict:
    """Metrics of the forecast estimators for one scenario (see module docstring);
    ``with_pnr=False`` skips the truth's point of no return (a bisection of simulated
    returns, the slow part); ``observe(name, out, bat, truth)``, if given, is called with
    every forecast (``ForecastOutput``, the ``BatteryEstimate`` it was made from and the
    truth then: ``t_s``, ``remaining_s``, ``soc``, ``mean_power_w`` until its reserve)."""
    fb = _ForecastFlight(scn, params, profile, bs, ekf_cfg, adaptive_cfg, powertrain,
                         settings or ForecastSettings(), max_duration_s, with_pnr)
    for k in range(fb.n):
        fb.step(k)
        if k in fb.eval_set:
            fb.evaluate(k, observe)
    out_all = fb.results(scn, bs)
    if keep_traces:
        out_all["traces"] = {"rec": fb.rec, "t_star": fb.t_star, "land_true": fb.land_true}
    return out_all


class _ForecastFlight:
    """One scenario flown by the two filters and the three forecast processors (one load
    learner, as in the node), with what each forecast said at the evaluation points."""

    def __init__(self, scn, params, profile: dict, bs, ekf_cfg, adaptive_cfg, powertrain,
                 settings: ForecastSettings, max_duration_s: float | None, with_pnr: bool):
        self.settings = settings
        data = simulate_truth(scn, params, profile)
        t_all = data["t_s"]
        if max_duration_s is not None:
            t_all = t_all[:int(round(max_duration_s / DT_S)) + 1]
        eval_k = bs.eval_points(t_all, data["t_reserve_s"])
        self.eval_set = set(eval_k)
        mission = self.mission = Mission.builtin(scn.mission)
        self.plan = plan_from_mission(mission, RESERVE_SOC)
        self.has_pos = any(math.isfinite(s.track_rad) for s in mission.segments)
        t_res = self.t_res = data["t_reserve_s"]
        self.n = eval_k[-1] + 1 if eval_k else 0
        self.im, self.vm = data["current_meas_a"].tolist(), data["voltage_meas_v"].tolist()
        self.soc_true = data["soc_true"]
        self.p_true = data["power_w"]          # the truth's battery power demand [W]
        self.p_model = profile["power_w"].tolist()
        self.alt = profile["altitude_m"].tolist()
        self.v_air = profile["airspeed_mps"].tolist()
        self.n_plan = len(self.p_model)
        self.climb = np.gradient(profile["altitude_m"], DT_S).tolist()
        self.seg_of = [mission.segment_index(k * DT_S) for k in range(self.n_plan)]
        self.t_end = mission.duration_s
        self.circuit = circuit = BatteryCircuit(estimator_params(scn, params))
        self.filters = {"adaptive": AdaptiveBatteryEKF(circuit, ekf_cfg, adaptive_cfg,
                                                       soc0=scn.assumed_soc0),
                        "fixed": BatteryEKF(circuit, ekf_cfg, soc0=scn.assumed_soc0)}
        # (estimator, filter, processor, with the plan); one load learner, as in the node
        self.runs = [(PLAN_EST, "adaptive", ForecastProcessor(powertrain, settings), True),
                     (PLAN_FIXED_EST, "fixed", ForecastProcessor(powertrain, settings), True),
                     (LEARNT_EST, "adaptive", ForecastProcessor(powertrain, settings), False)]
        self.learner = self.runs[0][2].load
        self.pm_level = self.runs[0][2].power
        for _, _, fp, _ in self.runs:
            fp.load = self.learner
        self.land_true = _true_landing_soc(scn, params, profile, self.t_end) \
            if t_res > 300.0 else NAN
        self.t_star = _true_pnr(scn, params, profile, mission, powertrain, t_res) \
            if self.has_pos and with_pnr else NAN
        self.rec = {name: {"pred": [], "lo": [], "hi": [], "sig": [], "true": [], "t": [],
                           "land": [], "pnr": [], "ms": [], "reached": []}
                    for name, _, _, _ in self.runs}
        self.cand = {name: [] for name in (*LOAD_FORECASTS, "present_power")}
        self.oracle: list = []      # (oracle's error, the learnt load's)
        self.last_leg = -1
        self.soc_est = {k: np.empty(self.n) for k in self.filters}

    def _navigate(self, fp, t: float, kk: int) -> None:
        if self.has_pos:
            pn, pe = self.mission.position_m(t)
            fp.set_navigation(t, pn, pe, self.alt[kk], self.mission.wind_north_mps,
                              self.mission.wind_east_mps)

    def step(self, k: int) -> None:
        """Sample k into both filters and the load learner; the plan's progress at a leg
        change (the mission player republishes at every leg change)."""
        for name, f in self.filters.items():
            f.step(self.im[k], self.vm[k], DT_S)
            self.soc_est[name][k] = f.soc
        t = k * DT_S
        kk = min(k, self.n_plan - 1)
        fp0 = self.runs[0][2]    # the node: flight condition, then the battery sample
        fp0.set_flight(self.v_air[kk], self.alt[kk])
        fp0.on_power(t, self.vm[k] * self.im[k], self.p_model[kk],
                     self.climb[kk] if k < self.n_plan else 0.0)
        seg = self.seg_of[kk]
        if seg != self.last_leg:
            el = t - self.mission.segments[seg].start_time_s
            for _, _, fp, with_plan in self.runs:
                self._navigate(fp, t, kk)
                if with_plan:
                    fp.set_flight(self.v_air[kk], self.alt[kk])
                    fp.set_plan(self.plan, seg, el, t)
            self.last_leg = seg

    def evaluate(self, k: int, observe) -> None:
        """Every processor's forecast at sample k against the truth; the load candidates."""
        t = k * DT_S
        kk = min(k, self.n_plan - 1)
        true_rem = self.t_res - t
        bats = {name: battery_estimate_of(f, self.circuit) for name, f in self.filters.items()}
        k_res = min(int(self.t_res / DT_S), len(self.p_true) - 1)
        p_ahead = float(np.mean(self.p_true[k:k_res + 1]))   # the truth's, to its reserve
        outs = {}
        for name, fk, fp, _ in self.runs:
            fp.set_flight(self.v_air[kk], self.alt[kk])
            self._navigate(fp, t, kk)
            t0 = time.perf_counter()
            o = outs[name] = fp.forecast(t, bats[fk], RESERVE_SOC, self.p_model[kk])
            r = self.rec[name]
            r["ms"].append((time.perf_counter() - t0) * 1e3)
            if observe is not None:
                observe(name, o, bats[fk], {"t_s": t, "remaining_s": true_rem, "mean_power_w":
                                            p_ahead, "soc": float(self.soc_true[k])})
            self._record(r, o, t, true_rem)
        self._score_candidates(bats["adaptive"], kk, true_rem)
        self._score_oracle(bats["adaptive"], p_ahead, true_rem, outs[LEARNT_EST].power_w)

    def _record(self, r: dict, o, t: float, true_rem: float) -> None:
        r["pred"].append(o.time_to_reserve_s)
        r["lo"].append(o.time_to_reserve_lower_s)
        r["hi"].append(o.time_to_reserve_upper_s)
        r["sig"].append(o.time_to_reserve_sigma_s)
        r["true"].append(true_rem)
        r["t"].append(t)
        r["reached"].append(bool(o.reserve_reached or o.cutoff_reached))
        if t < self.t_end and math.isfinite(self.land_true):
            r["land"].append((t, o.landing_soc, o.landing_soc_lower, o.landing_soc_upper))
        if self.has_pos and math.isfinite(self.t_star) and self.t_star - t >= 60.0:
            r["pnr"].append((t, o.point_of_no_return_s, o.point_of_no_return_lower_s,
                             o.point_of_no_return_upper_s))

    def _score_candidates(self, bat, kk: int, true_rem: float) -> None:
        """Each candidate load forecast's endurance error (constant-power discharge from the
        adaptive filter's state)."""
        learner = self.learner
        c, x = bat.circuit, bat.state
        p_present = self.pm_level.battery_power_w(self.v_air[kk], 0.0, self.alt[kk], bat.soc) \
            + learner.bias_w   # level flight at the present airspeed/altitude + the bias
        for name in self.cand:   # NaN (not learnt yet): the present power, as the processor
            p = learner.forecast(name) if name != "present_power" else p_present
            if name == "level":
                p += learner.bias_w
            if not math.isfinite(p):
                p = p_present
            e = endurance_quasi_steady(c, [x], p, RESERVE_SOC)[0].endurance_s \
                if p > 0.0 else NAN
            self.cand[name].append(abs(e - true_rem) / true_rem)

    def _score_oracle(self, bat, p: float, true_rem: float, learnt_w: float) -> None:
        """At the truth's mean power to its reserve p: a miss with this right is the load's."""
        e = endurance_quasi_steady(bat.circuit, [bat.state], p, RESERVE_SOC)[0].endurance_s
        self.oracle.append((abs(e - true_rem) / true_rem, abs(learnt_w / p - 1.0)))

    def results(self, scn, bs) -> dict:
        """Metrics per forecast estimator (module docstring)."""
        n = self.n
        m = np.arange(n) * DT_S >= bs.soc_rmse_start_s
        out_all = {}
        for name, fk, _, with_plan in self.runs:
            r = self.rec[name]
            rmse = float(np.sqrt(np.mean((self.soc_est[fk][m] - self.soc_true[:n][m]) ** 2))) \
                if m.any() else NAN
            res = out_all[name] = _metrics(r, rmse)
            if math.isfinite(scn.payload_step_t_s):   # once the payload has had a minute
                after = [i for i, t in enumerate(r["t"]) if t >= scn.payload_step_t_s + 60.0]
                sub = {key: [r[key][i] for i in after] for key in ("pred", "lo", "hi", "sig",
                                                                    "true", "t")}
                part = _metrics(sub, rmse)
                for key in ("endurance_err_median", "endurance_err_p90", "bound_coverage"):
                    res[key + "_after_payload"] = part[key]
            if with_plan:
                _plan_metrics(res, r, self.land_true, self.t_star)
                # "reserve not reached within the plan" said while the truth reaches it there
                res["reserve_not_reached_wrong"] = float(np.mean(
                    [not x for x in r["reached"]])) if self.t_res < self.t_end else 0.0
        out_all[LEARNT_EST]["load_candidates"] = {
            k: float(np.median(v)) if v else NAN for k, v in self.cand.items()}
        out_all[LEARNT_EST]["load_forecast"] = self.settings.no_plan_forecast
        oracle, load = np.array(self.oracle or [(NAN, NAN)]).T
        out_all[LEARNT_EST]["oracle_err_median"] = float(np.nanmedian(oracle))
        out_all[LEARNT_EST]["load_err_median"] = float(np.nanmedian(load))
        return out_all


def _plan_metrics(res: dict, r: dict, land_true: float, t_star: float) -> None:
    land, pnr = r["land"], r["pnr"]
    res["landing_soc_true"] = land_true
    errs = [abs(s - land_true) for t, s, _, _ in land if math.isfinite(s) and t >= 300.0]
    cov = [lo <= land_true <= hi for t, _, lo, hi in land if math.isfinite(lo) and t >= 300.0]
    res["landing_soc_err"] = max(errs) if errs else NAN
    res["landing_soc_err_median"] = float(np.median(errs)) if errs else NAN
    res["landing_soc_coverage"] = float(np.mean(cov)) if cov else NAN
    if pnr:
        rel = [abs(t + p - t_star) / (t_star - t) for t, p, _, _ in pnr if math.isfinite(p)]
        cov = [t + lo <= t_star <= t + hi for t, _, lo, hi in pnr if math.isfinite(lo)]
        res["pnr_err_median"], res["pnr_err_p90"] = _stats(rel)
        res["pnr_coverage"] = float(np.mean(cov)) if cov else NAN
        res["pnr_true_s"] = t_star


def _metrics(r: dict, soc_rmse: float) -> dict:
    ms = r.get("ms", [])
    pred, true = np.array(r["pred"], float), np.array(r["true"], float)
    ok = np.isfinite(pred) & (true > 0)
    rel = (np.abs(np.nan_to_num(pred, nan=0.0) - true) / true).tolist() if len(true) else []
    med, p90 = _stats(rel)
    lo, hi, sig = (np.array(r[k], float) for k in ("lo", "hi", "sig"))
    cover = [bool(lo[i] <= true[i] <= hi[i]) if np.isfinite(lo[i]) else False
             for i in range(len(true))]
    pits = [unc.pit_time(true[i], pred[i], sig[i]) for i in range(len(true))
            if ok[i] and math.isfinite(sig[i])]
    crps = [unc.crps_time(true[i], pred[i], sig[i]) / true[i] for i in range(len(true))
            if ok[i] and math.isfinite(sig[i])]
    return {"soc_rmse": soc_rmse, "soc_err_final": NAN,
            "endurance_err_median": med, "endurance_err_p90": p90,
            "endurance_err_median_common_load": NAN, "endurance_err_p90_common_load": NAN,
            "voltage_rmse_v": NAN, "cpu_us_per_update": NAN,
            "bound_coverage": float(np.mean(cover)) if cover else NAN,
            "bound_nominal_coverage": unc.NOMINAL_COVERAGE,
            "pit_hist": np.histogram(pits, bins=10, range=(0.0, 1.0))[0].tolist(),
            "crps_rel_mean": float(np.mean(crps)) if crps else NAN,
            "forecast_ms_median": float(np.median(ms)) if ms else NAN,
            "eval_points": int(len(true))}


# ---- truths -------------------------------------------------------------------------------------
def _true_landing_soc(scn, params, profile, t_end: float) -> float:
    """Truth SOC at the plan end, flown there without stopping at the reserve; NaN when the
    pack is empty (SOC < 0) or collapses before: no landing to compare."""
    try:
        d = simulate_truth(scn, params, profile, stop_at_reserve=False, max_duration_s=t_end)
    except PowerLimitError:      # the pack collapses before the plan end: no landing
        return NAN
    soc_end = float(d["soc_true"][-1])
    return soc_end if d["t_s"][-1] >= t_end - 2 * DT_S and soc_end >= 0.0 else NAN


def _truth_along(scn, params, profile, snap_every_s: float = 30.0):
    """The truth pack flown along the mission demand (as simulate_truth), snapshots every
    ``snap_every_s``: [(t, truth copy)] until the reserve."""
    truth = make_truth(scn, params)
    power = profile["power_w"]
    snaps = [(0.0, copy.deepcopy(truth))]
    every = int(round(snap_every_s / DT_S))
    for k in range(1, len(power)):
        pk = float(power[k]) + (scn.payload_step_w if k * DT_S >= scn.payload_step_t_s else 0.0)
        truth.step(truth.current_for_power(pk), DT_S)
        if k % every == 0:
            snaps.append((k * DT_S, copy.deepcopy(truth)))
        if truth.soc() <= RESERVE_SOC:
            break
    return snaps


def _true_pnr(scn, params, profile, mission, powertrain, t_reserve_s: float) -> float:
    """The latest turn time from which the truth pack, flying home at the best-range airspeed
    with the mission's wind (level, at the altitude of the turn), arrives at the reserve."""
    snaps = _truth_along(scn, params, profile)
    pm = PowerModel(powertrain)
    power = profile["power_w"]
    wind = (mission.wind_north_mps, mission.wind_east_mps)

    def truth_at(tau):
        i = max(j for j in range(len(snaps)) if snaps[j][0] <= tau)
        t0, tr = snaps[i]
        tr = copy.deepcopy(tr)
        for k in range(int(round(t0 / DT_S)) + 1, int(round(tau / DT_S)) + 1):
            kk = min(k, len(power) - 1)
            pk = float(power[kk]) + (scn.payload_step_w if k * DT_S >= scn.payload_step_t_s
                                     else 0.0)
            tr.step(tr.current_for_power(pk), DT_S)
        return tr

    def margin(tau):
        try:
            return _margin(tau)
        except (PowerLimitError, ArithmeticError, ValueError):
            return -1.0       # the pack cannot fly that return at all: not home

    def _margin(tau):
        tr = truth_at(tau)
        pn, pe = mission.position_m(tau)
        h = mission.sample(min(tau, mission.duration_s)).altitude_m
        dist = math.hypot(pn, pe)
        if dist < 1.0:
            return tr.soc() - RESERVE_SOC
        track = bearing_rad(-pn, -pe)
        extra = scn.payload_step_w if tau >= scn.payload_step_t_s else 0.0
        va = best_speeds(pm, h, tr.soc(), track_rad=track, wind=wind,
                         extra_w=extra).best_range_airspeed_mps
        gs = ground_speed_mps(va, track, *wind)
        t_ret = dist / gs
        n = max(1, int(round(t_ret / DT_S)))
        p = NAN
        for k in range(n):
            if k % 100 == 0:   # re-solve the power every 10 s (ESC voltage)
                from ..propulsion.aerodynamics import FlightCondition
                xs = powertrain.battery.initial_state(min(max(tr.soc(), 0.0), 1.0))
                p = powertrain.solve(FlightCondition(va, 0.0, h), xs).battery_power_w + extra
            tr.step(tr.current_for_power(p), t_ret / n)
        return tr.soc() - RESERVE_SOC

    lo, hi = 0.0, t_reserve_s
    if margin(lo) <= 0.0:
        return 0.0
    if margin(hi) > 0.0:
        return NAN
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        if margin(mid) > 0.0:
            lo = mid
        else:
            hi = mid
        if hi - lo < 0.5:
            break
    return 0.5 * (lo + hi)
