"""Benchmark scenarios: truth batteries, sensor model, mission load profiles (no ROS).

Load. Each mission (docile, dynamic) is simulated once through the powertrain
(:func:`uav_prop_model.bench.simulation.simulate`, nominal pack from battery.yaml, SOC 1.0, 10 Hz):
its battery power P_k [W] is the *demand* every truth battery must deliver, and its battery
current I_plan,k [A] is the *planned current profile* that the common endurance forecast uses
(see metrics.py). A truth battery draws I_k such that V_t I_k = P_k at its own state, so a
faded / high-resistance / different pack draws its own, different current. After the mission
ends the truth keeps flying at the last segment's power until it reaches the reserve SOC.

Truth stepping (10 Hz, dt = 0.1 s): I_k = current for P_k at state x_{k-1};
x_k = step(x_{k-1}, I_k, dt); V_k = V_t(x_k, I_k). (The current applies over the interval
ending at sample k, which is the convention of BatteryEKF.step(I_k, V_k, dt).)

Measurements (BatteryState-like): V_meas = round((V + N(0, s_V)) / q_V) q_V,
I_meas = round((I + b_I + N(0, s_I)) / q_I) q_I; seeds from the scenario name (stable).

Truth batteries:

* ``gong``: the uav_prop circuit (battery.yaml) itself, optionally aged: capacity fade k_c
  (q_max, C_max and C_b(SOC) x k_c: same OCV(SOC) curve, less charge) and resistance growth
  k_r (R_i, R_s, R_cp0, R_cp1 x k_r).
* ``progpy_matched``: NASA ProgPy ``BatteryCircuit`` (Daigle & Sankararaman 2013; a different
  structure: constant C_cp, R_cp(1-SOC), cubic C_b in other coefficients, no series R_i,
  a thermal state) in its own FORM, with its parameters scaled so the *pack* matches a
  3S 6.6 Ah 25C LiPo like ours (:func:`progpy_matched_pack_parameters`): charges x k_q with
  k_q = C_max(battery.yaml) / CMax (7777 C -> 26 400 C, 7.33 Ah usable as ours), capacitances
  x k_q/3 and resistances x 3/k_q (3 cells in series: ProgPy's OCV-curve shape, i.e. its C_b
  polynomial, scaled to 3S), then all series resistances (Rs, Rcp0, Rcp1) x rho and their
  capacitances (Cs, Ccp) / rho so that the DC resistance Rs + Rcp(SOC 0.5) equals our pack's
  R_i + R_s + R_cp(0.5) = 17.9 mOhm while ProgPy's RC time constants (12.6 s, 1.03 s) are
  kept. What differs from our model is then structure only: OCV curve shape, time
  constants, R split and SOC dependence, no R_i, thermal state.
* ``progpy`` (raw, a stress case): ProgPy's per-cell defaults (an 18650-like 2.2 Ah cell)
  x 3 in series, charges x k with k = 6.6 Ah / qMax (qMax 7856 C = 2.18 Ah -> 23 760 C),
  capacitances x k/3, resistances x 3/k, voltages x 3: 6.7x our pack's DC resistance
  (0.12 vs 0.018 ohm) -- a different chemistry, not a structure mismatch. Its estimators know
  only the nameplate, 3S 6.6 Ah (``estimator_pack="nameplate"``, :func:`estimator_params`);
  every other scenario's know the truth's own battery file.

Both are integrated with ProgPy's own ``next_state`` (Euler) in two 0.05 s sub-steps per
sample. Their SOC is ProgPy's (CMax - qMax + qb)/CMax.
"""
from __future__ import annotations

import math
import zlib
from dataclasses import dataclass, field

import numpy as np

from ..battery.circuit import BatteryCircuit
from ..battery.chemistry import BatteryParams
from ..battery.pack import PackNameplate, pack_params

DT_S = 0.1
RESERVE_SOC = 0.2


# ---- truth batteries ---------------------------------------------------------------------------
def aged_params(p: BatteryParams, capacity_scale: float = 1.0,
                resistance_scale: float = 1.0) -> BatteryParams:
    """Alias of :meth:`BatteryParams.aged` (kept for callers of ``scenarios.aged_params``)."""
    return p.aged(capacity_scale, resistance_scale)


class GongTruth:
    """uav_prop equivalent circuit as the truth (plain floats)."""

    kind = "gong"

    def __init__(self, params: BatteryParams, soc0: float):
        self.c = BatteryCircuit(params)
        self.x = tuple(self.c.initial_state(soc0))

    def current_for_power(self, power_w: float) -> float:
        c = self.c
        return c.current_for_power_vp(c.node_voltage_v(*self.x), power_w)

    def step(self, current_a: float, dt_s: float) -> None:
        self.x = self.c.step_scalar(*self.x, current_a, dt_s)

    def voltage_v(self, current_a: float) -> float:
        return self.c.node_voltage_v(*self.x) - current_a * self.c.r_i_ohm

    def soc(self) -> float:
        return self.c.soc_at_charge(self.x[0])


def progpy_pack_parameters(cells_series: int = 3, capacity_ah: float = 6.6) -> dict:
    """ProgPy BatteryCircuit per-cell defaults scaled to ``cells_series`` x ``capacity_ah``."""
    from progpy.models import BatteryCircuit as PPBattery

    d = PPBattery.default_parameters
    k = capacity_ah * 3600.0 / d["qMax"]
    m = float(cells_series)
    cf, rf = k / m, m / k
    out = {
        "qMax": d["qMax"] * k, "CMax": d["CMax"] * k,
        "Cb0": d["Cb0"] * cf, "Cbp0": d["Cbp0"] * cf, "Cbp1": d["Cbp1"] * cf,
        "Cbp2": d["Cbp2"] * cf, "Cbp3": d["Cbp3"] * cf,
        "Rs": d["Rs"] * rf, "Cs": d["Cs"] * cf, "Rcp0": d["Rcp0"] * rf, "Rcp1": d["Rcp1"] * rf,
        "Ccp": d["Ccp"] * cf, "Rp": d["Rp"] * rf, "Rcp2": d["Rcp2"],
        "V0": d["V0"] * m, "VEOD": d["VEOD"] * m, "VDropoff": d["VDropoff"] * m,
    }
    out["x0"] = {"tb": d["x0"]["tb"], "qb": out["qMax"], "qcp": 0.0, "qcs": 0.0}
    return out


def progpy_dc_resistance_ohm(p: dict, soc: float = 0.5) -> float:
    """Rs + Rcp(SOC) of a ProgPy BatteryCircuit parameter set (it has no series R_i)."""
    return p["Rs"] + p["Rcp0"] + p["Rcp1"] * math.exp(p["Rcp2"] * (1.0 - soc))


def progpy_matched_pack_parameters(pack: BatteryParams | None = None) -> dict:
    """ProgPy BatteryCircuit FORM scaled to our 3S pack's capacity and DC resistance.

    k_q = pack C_max / CMax (usable charge as the pack's), 3 cells in series (voltages x 3,
    capacitances x k_q/3, resistances x 3/k_q), then Rs, Rcp0, Rcp1 x rho and Cs, Ccp / rho
    with rho chosen so Rs + Rcp(0.5) = R_i + R_s + R_cp(0.5) of the pack: same DC resistance,
    ProgPy's own RC time constants and OCV-curve shape. Rp (self-discharge) only x 3/k_q.
    """
    pack = pack if pack is not None else BatteryParams.from_yaml()
    n = pack.cells_series
    from progpy.models import BatteryCircuit as PPBattery

    d = PPBattery.default_parameters
    cap_ah = pack.c_max_c / d["CMax"] * d["qMax"] / 3600.0   # so that CMax -> pack C_max
    out = progpy_pack_parameters(n, cap_ah)
    c = BatteryCircuit(pack)
    r_target = pack.r_i_ohm + pack.r_s_ohm + c.polarization_resistance_ohm(0.5)
    rho = r_target / progpy_dc_resistance_ohm(out, 0.5)
    for key in ("Rs", "Rcp0", "Rcp1"):
        out[key] *= rho
    for key in ("Cs", "Ccp"):
        out[key] /= rho
    out["resistance_match_factor"] = rho
    return out


def progpy_pack_model(matched: bool = False, **kwargs):
    """A ProgPy BatteryCircuit for the 3S pack (noise-free by default): ``matched`` =
    :func:`progpy_matched_pack_parameters`, else the raw per-cell scaling."""
    from progpy.models import BatteryCircuit as PPBattery

    params = progpy_matched_pack_parameters() if matched else progpy_pack_parameters()
    params.pop("resistance_match_factor", None)
    params.setdefault("process_noise", 0.0)
    params.setdefault("measurement_noise", 0.0)
    params.update(kwargs)
    return PPBattery(**params)


def progpy_params_from_pack(p: BatteryParams, fast_tau_s: float = 1.0) -> dict:
    """ProgPy BatteryCircuit parameters *configured for the pack* from battery.yaml.

    What maps exactly: qMax, CMax, Rp, Rs, Cs; the C_b cubic (ProgPy Cbp3 + Cbp2 s +
    Cbp1 s^2 + Cbp0 s^3 = Gong c_b0 + c_b1 s + c_b2 s^2 + c_b3 s^3); R_cp(SOC) (Gong
    r_cp0 + r_cp1 e^{r_cp2 s} = ProgPy Rcp0 + Rcp1 e^{Rcp2 (1-s)} with Rcp1 = r_cp1 e^{r_cp2},
    Rcp2 = -r_cp2). What cannot: ProgPy has no series R_i and a constant C_cp, so R_i is folded
    into the fast pair (Rcp0 + R_i) and C_cp is chosen for a ``fast_tau_s`` time constant at
    SOC 0.5 (the Gong fast pair is only 0.3-0.8 mOhm of the 18 mOhm; R_i dominates it).
    """
    from progpy.models import BatteryCircuit as PPBattery

    d = dict(PPBattery.default_parameters)
    rcp1 = p.r_cp1_ohm * math.exp(p.r_cp2)
    r_fast = p.r_cp0_ohm + p.r_i_ohm + p.r_cp1_ohm * math.exp(p.r_cp2 * 0.5)
    d.update({
        "qMax": p.q_max_c, "CMax": p.c_max_c, "Rp": p.r_p_ohm,
        "Cbp3": p.c_b0_f, "Cbp2": p.c_b1_f, "Cbp1": p.c_b2_f, "Cbp0": p.c_b3_f,
        "Cb0": p.c_b0_f + p.c_b1_f + p.c_b2_f + p.c_b3_f,
        "Rs": p.r_s_ohm, "Cs": p.c_s_f,
        "Rcp0": p.r_cp0_ohm + p.r_i_ohm, "Rcp1": rcp1, "Rcp2": -p.r_cp2,
        "Ccp": fast_tau_s / r_fast,
        "VEOD": p.v_cutoff_per_cell_v * p.cells_series,
        "VDropoff": 0.1 * p.cells_series, "V0": p.q_max_c / (p.c_b0_f + p.c_b1_f + p.c_b2_f
                                                             + p.c_b3_f),
        "process_noise": 0.0, "measurement_noise": 0.0,
    })
    d["x0"] = {"tb": d["x0"]["tb"], "qb": p.q_max_c, "qcp": 0.0, "qcs": 0.0}
    return d


def progpy_soc(params, qb: float) -> float:
    return (params["CMax"] - params["qMax"] + qb) / params["CMax"]


def progpy_qb_of_soc(params, soc: float) -> float:
    return soc * params["CMax"] - params["CMax"] + params["qMax"]


class ProgPyTruth:
    """ProgPy BatteryCircuit (scaled pack) as the truth, stepped by ProgPy's next_state."""

    kind = "progpy"

    def __init__(self, soc0: float, substeps: int = 2, matched: bool = False):
        self.kind = "progpy_matched" if matched else "progpy"
        self.m = progpy_pack_model(matched)
        p = self.m.parameters
        self._p = p
        x0 = dict(p["x0"])
        x0["qb"] = progpy_qb_of_soc(p, soc0)
        self.x = self.m.StateContainer(x0)
        self.substeps = substeps

    def _vp(self) -> float:
        return float(self.m.output(self.x)["v"])

    def current_for_power(self, power_w: float) -> float:
        return power_w / self._vp()  # no series resistance: V_t = V_p(x)

    def step(self, current_a: float, dt_s: float) -> None:
        u = self.m.InputContainer({"i": current_a})
        h = dt_s / self.substeps
        for _ in range(self.substeps):
            self.x = self.m.next_state(self.x, u, h)

    def voltage_v(self, current_a: float) -> float:
        return self._vp()

    def soc(self) -> float:
        return progpy_soc(self._p, float(self.x["qb"]))


# ---- scenarios ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class Sensors:
    voltage_noise_v: float = 0.005
    current_noise_a: float = 0.05
    current_bias_a: float = 0.0
    voltage_lsb_v: float = 0.001
    current_lsb_a: float = 0.01
    voltage_bias_v: float = 0.0       # sensor offset [V] (bench/prior_draws.py)


@dataclass(frozen=True)
class Scenario:
    name: str
    mission: str
    variant: str
    truth: str = "gong"                   # gong | progpy_matched | progpy (raw)
    truth_soc0: float = 1.0               # true initial SOC
    assumed_soc0: float = 1.0             # configured initial SOC given to the estimators
    capacity_scale: float = 1.0           # truth ageing (gong only)
    resistance_scale: float = 1.0
    sensors: Sensors = field(default_factory=Sensors)
    description: str = ""
    payload_step_w: float = 0.0           # unplanned payload power switched on (truth only)
    payload_step_t_s: float = math.inf    # ... at this time [s]
    # what the estimators are configured with: "file" = the truth's characterised pack
    # (battery.yaml), "nameplate" = only its cells and capacity (battery.pack.pack_params)
    estimator_pack: str = "file"

    @property
    def seed(self) -> int:
        return zlib.crc32(self.name.encode())


VARIANTS = {
    "nominal": dict(description="truth = estimator model, correct initial SOC"),
    "soc_plus30": dict(truth_soc0=0.7, assumed_soc0=1.0, description="configured initial "
                       "SOC 30 points too high (pack at 0.7, assumed full)"),
    "soc_minus30": dict(truth_soc0=1.0, assumed_soc0=0.7,
                        description="configured initial SOC 30 points too low"),
    "capacity_fade10": dict(capacity_scale=0.9, description="usable capacity -10 %"),
    "resistance_plus30": dict(resistance_scale=1.3, description="all resistances +30 %"),
    "sensor_noise_bias": dict(sensors=Sensors(0.010, 0.1, 0.3),
                              description="10 mV / 0.1 A noise, +0.3 A current bias"),
    "progpy_matched": dict(truth="progpy_matched",
                           description="truth = ProgPy BatteryCircuit form, scaled to the "
                                       "pack's capacity and DC resistance (structure mismatch)"),
    "progpy_raw": dict(truth="progpy", estimator_pack="nameplate",
                       description="stress: ProgPy per-cell defaults x 3S, capacity-scaled "
                                   "(6.7x our DC resistance: a different chemistry); the "
                                   "estimators know only the nameplate, 3S 6.6 Ah"),
    "real_pack": dict(resistance_scale=3.0, sensors=Sensors(0.040, 0.1, 0.0),
                      description="a real power module and pack: 40 mV voltage noise, 3x the "
                                  "configured resistance (issue 11)"),
}
MISSIONS = ("docile", "dynamic")


def estimator_params(scn: Scenario, params: BatteryParams) -> BatteryParams:
    """The pack the estimators of ``scn`` are configured with: ``params`` (the battery file)
    or, for ``estimator_pack == "nameplate"``, only its nameplate (cells, capacity) through
    :func:`~uav_prop_model.battery.pack.pack_params`, as a user of a real pack would."""
    if scn.estimator_pack == "file":
        return params
    if scn.estimator_pack != "nameplate":
        raise ValueError(f"scenario {scn.name}: estimator_pack {scn.estimator_pack!r} is not "
                         "'file' or 'nameplate'")
    return pack_params(params, PackNameplate(params.cells_series, params.capacity_ah))


def all_scenarios(missions=MISSIONS, variants=None) -> list[Scenario]:
    variants = list(VARIANTS) if variants is None else list(variants)
    return [Scenario(name=f"{m}_{v}", mission=m, variant=v, **VARIANTS[v])
            for m in missions for v in variants]


# Held-out missions of the forecast bench (issue 13; bench/plan_aware.py): name, mission,
# extra fields. payload_step: the dynamic mission with 40 W the plan does not know from 15 min.
PLAN_SCENARIOS = (
    ("dynamic_payload_step", "dynamic", dict(payload_step_w=40.0, payload_step_t_s=900.0,
        description="unplanned payload: +40 W battery power from 15 min (truth only)")),
    ("dynamic_aged_pack", "dynamic", dict(
        capacity_scale=0.85, resistance_scale=1.5,
        description="pack aged: capacity -15 %, resistances +50 % (the configuration does not "
                    "know)")),
    ("climb400_nominal", "climb400", dict(description="climb to 400 m, survey, descent, "
                                                      "loiter, transit")),
    ("survey_climbs_nominal", "survey_climbs", dict(description="survey loiters between "
                                                    "long climbs, a 3 m/s windmilling descent")),
    ("climb400_soc70", "climb400", dict(truth_soc0=0.7, assumed_soc0=0.7, description="climb400 "
                                        "from a rested pack at 70 %")),
    ("sprints_nominal", "sprints", dict(description="cruise with 4 x 2 min sprints at 22 m/s")),
    ("out_and_back_nominal", "out_and_back", dict(
        description="9 km out against a 6 m/s headwind, survey, back with the tailwind")),
)


def plan_scenarios() -> list[Scenario]:
    return [Scenario(name=n, mission=m, variant=n[len(m) + 1:], **kw)
            for n, m, kw in PLAN_SCENARIOS]


def make_truth(scn: Scenario, params: BatteryParams):
    if scn.truth in ("progpy", "progpy_matched"):
        return ProgPyTruth(scn.truth_soc0, matched=scn.truth == "progpy_matched")
    return GongTruth(params.aged(scn.capacity_scale, scn.resistance_scale),
                     scn.truth_soc0)


def mission_profile(mission_name: str, dt_s: float = DT_S, duration_s: float | None = None,
                    powertrain=None) -> dict[str, np.ndarray]:
    """Battery power [W], current [A], airspeed [m/s] and altitude [m] of the nominal
    powertrain simulation at dt_s."""
    from ..forecast.mission import Mission
    from .simulation import simulate

    rec = simulate(Mission.builtin(mission_name), powertrain, dt_s=dt_s, endurance=False)
    t, p, i = rec["t_s"], rec["battery_power_w"], rec["battery_current_a"]
    v, h = rec["airspeed_mps"], rec["altitude_m"]
    if duration_s is not None:
        keep = t <= duration_s + 1e-9
        t, p, i, v, h = t[keep], p[keep], i[keep], v[keep], h[keep]
    return {"t_s": t.copy(), "power_w": p.copy(), "current_a": i.copy(),
            "airspeed_mps": np.asarray(v, float).copy(), "altitude_m": np.asarray(h, float).copy()}


def simulate_truth(scn: Scenario, params: BatteryParams, profile: dict,
                   dt_s: float = DT_S, max_extend_s: float = 4 * 3600.0,
                   stop_at_reserve: bool = True, max_duration_s: float | None = None) -> dict:
    """Truth + measurements at dt_s until the reserve SOC (see module docstring)."""
    truth = make_truth(scn, params)
    power = profile["power_w"]
    n_mission = len(power)
    p_last = float(power[-1])
    n_max = n_mission + int(max_extend_s / dt_s)
    if max_duration_s is not None:
        n_max = min(n_max, int(round(max_duration_s / dt_s)) + 1)
    t_l, i_l, v_l, s_l, p_l = [], [], [], [], []
    soc_prev = truth.soc()
    t_reserve = math.nan
    for k in range(n_max):
        pk = float(power[k]) if k < n_mission else p_last
        if k * dt_s >= scn.payload_step_t_s:
            pk += scn.payload_step_w
        cur = truth.current_for_power(pk)
        if k > 0:
            truth.step(cur, dt_s)
        v = truth.voltage_v(cur)
        s = truth.soc()
        t = k * dt_s
        t_l.append(t)
        i_l.append(cur)
        v_l.append(v)
        s_l.append(s)
        p_l.append(pk)
        if s <= RESERVE_SOC and soc_prev > RESERVE_SOC:
            frac = (soc_prev - RESERVE_SOC) / (soc_prev - s) if soc_prev != s else 1.0
            t_reserve = t - dt_s + frac * dt_s
            if stop_at_reserve:
                break
        soc_prev = s
    out = {"t_s": np.array(t_l), "current_true_a": np.array(i_l),
           "voltage_true_v": np.array(v_l), "soc_true": np.array(s_l),
           "power_w": np.array(p_l), "t_reserve_s": t_reserve,
           "mission_duration_s": float(profile["t_s"][-1]),
           "extended_past_mission": len(t_l) > n_mission}
    rng = np.random.default_rng(scn.seed)
    sn = scn.sensors
    n = len(t_l)
    vm = out["voltage_true_v"] + sn.voltage_bias_v + rng.normal(0.0, sn.voltage_noise_v, n)
    im = out["current_true_a"] + sn.current_bias_a + rng.normal(0.0, sn.current_noise_a, n)
    out["voltage_meas_v"] = np.round(vm / sn.voltage_lsb_v) * sn.voltage_lsb_v
    out["current_meas_a"] = np.round(im / sn.current_lsb_a) * sn.current_lsb_a
    return out
