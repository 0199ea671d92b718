"""uav_prop calibrate: a synthetic bag of a known aircraft -> the description with an
identified block; a battery-only bag -> a clear error."""
import numpy as np
import pytest
import yaml

from uav_prop_model.autopilot import decode as D
from uav_prop_model.autopilot.bridge_core import BatteryOut, FlightOut
from uav_prop_model.bags.log_import import write_bag
from uav_prop_model.aircraft_file import load_aircraft
from uav_prop_model.config import config_dir
from uav_prop_model.identification import fixed_wing
from uav_prop_model.propulsion.aerodynamics import FlightCondition
from uav_prop_model.propulsion.efficiency_chain import EfficiencyChain
from uav_prop_model.propulsion.vehicle import power_chain
from uav_prop_model.ros.mavlink_bridge_node import output_to_msg

BASE = {"name": "synthetic", "vehicle_type": "fixed_wing",
        "airframe": {"wingspan_m": 2.3, "wing_area_m2": 0.5, "aspect_ratio": 10.58,
                     "empty_mass_kg": 3.5, "payload_mass_kg": 0.0, "payload_power_w": 10.0,
                     "cd0": 0.03, "k_induced": 0.05, "cl_min_drag": 0.15},
        "propulsion": {"efficiency": 0.5}, "battery": {"file": "battery.yaml"}}
TRUTH = {"cd0": 0.024, "k_induced": 0.045, "propulsive_efficiency": 0.6}


def _base(tmp_path):
    """The base aircraft file, its battery file beside it (a relative ``file:``)."""
    (tmp_path / "battery.yaml").write_text((config_dir() / "battery.yaml").read_text())
    base = tmp_path / "base.yaml"
    base.write_text(yaml.safe_dump(BASE))
    return base


def _bag(path, battery_only=False):
    """Ten 20 s legs at 9-20 m/s, level; power = the model at TRUTH + noise; 5 Hz."""
    model = fixed_wing.FixedWingPower.from_aircraft(load_aircraft(str(_base(path.parent))))
    rng = np.random.default_rng(0)
    items, t = [], 100.0

    class Pt:
        climb_rate_mps, air_density_kgpm3, accel_mps2 = 0.0, 1.2, 0.0
    for v in np.linspace(9, 20, 10):
        pt = Pt()
        pt.airspeed_mps = float(v)
        p = model(TRUTH, pt)
        for _ in range(100):
            w = p + rng.normal(0, 5.0)
            for o in ([] if battery_only else [FlightOut(t, float(v), 0.0, 100.0, 1.2, v)]) + [
                    BatteryOut(t, D.BatterySample(0, 15.0, w / 15.0, np.nan, np.nan, np.nan))]:
                topic, msg = output_to_msg(o)
                items.append((int(t * 1e9), "/" + topic, msg))
            t += 0.2
    write_bag(path, items, overwrite=True, source="synthetic", notes=[])
    return path


def test_calibrate_a_synthetic_bag(tmp_path, capsys):
    from uav_prop_model.cli.main import main
    base = _base(tmp_path)
    bag = _bag(tmp_path / "bag")
    out = tmp_path / "elsewhere" / "cal.yaml"
    out.parent.mkdir()
    assert main(["calibrate", str(bag), "--aircraft", str(base), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "steady segments" in text and "cd0" in text and "residual RMS" in text
    got = yaml.safe_load(out.read_text())
    assert got["airframe"] == BASE["airframe"]                # the base file kept
    ident = got["identified"]
    assert ident["segments"] >= 15 and ident["logs"] == [str(bag.resolve())]
    assert ident["term_order"] == list(fixed_wing.DEFAULT_FIT)
    for k, v in TRUTH.items():
        t = ident["terms"][k]
        assert abs(t["value"] - v) < 2.5 * t["sigma"], (k, t)
    assert ident["relative_error"] < 0.1
    # the written file loads from its new place (its battery file found) and its identified
    # terms apply on load: the chain is the fitted one
    af = load_aircraft(str(out))
    assert af.battery_file() == str((tmp_path / "battery.yaml").resolve())
    assert af.power_rel_std == ident["relative_error"] and af.calibrated
    chain = power_chain(af)
    assert isinstance(chain, EfficiencyChain)
    assert chain.aircraft.cd0 == ident["terms"]["cd0"]["value"]
    assert chain.efficiency == ident["terms"]["propulsive_efficiency"]["value"]
    assert fixed_wing.term_values(af, identified=True)["cd0"] == ident["terms"]["cd0"]["value"]
    assert fixed_wing.term_values(af)["cd0"] == BASE["airframe"]["cd0"]   # the prior: described


def test_calibrate_time_window(tmp_path, capsys):
    """--until-s: only the segments that end by that log time (the bag starts at 100 s)."""
    from uav_prop_model.cli.main import main
    base, bag = _base(tmp_path), _bag(tmp_path / "bag")
    out = tmp_path / "cal.yaml"
    assert main(["calibrate", str(bag), "--aircraft", str(base), "--out", str(out),
                 "--from-s", "120", "--until-s", "181"]) == 0
    ident = yaml.safe_load(out.read_text())["identified"]
    assert 4 <= ident["segments"] <= 6 and ident["log_time_s"] == [120.0, 181.0]


def test_calibrate_refuses_a_vtol(tmp_path, capsys):
    """A multirotor is calibrated (test_calibrate_multirotor.py); a VTOL is not yet."""
    from uav_prop_model.cli.main import main
    base = tmp_path / "vtol.yaml"
    base.write_text(yaml.safe_dump({"vehicle_type": "vtol", "name": "v"}))
    bag = _bag(tmp_path / "bag")
    rc = main(["calibrate", str(bag), "--aircraft", str(base), "--out", str(tmp_path / "x")])
    assert rc == 2 and "needs a fixed-wing" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_efficiency_chain_is_the_fitted_power():
    """One home of the equation: the chain's battery power (solve) = the fit's model, and the
    Solar Surfer's file builds this chain; the paper's stays on the paper chain."""
    af = load_aircraft("solar_surfer")
    chain = power_chain(af)
    assert isinstance(chain, EfficiencyChain) and chain.efficiency == 0.55
    assert type(power_chain(load_aircraft("paper_uav"))).__name__ == "Powertrain"
    model = fixed_wing.FixedWingPower.from_aircraft(af)

    class Pt:
        airspeed_mps, climb_rate_mps, air_density_kgpm3, accel_mps2 = 12.0, 0.5, 1.2, 0.0
    op = chain.solve(FlightCondition(12.0, 0.5, 0.0), chain.initial_state(0.8), 1.2)
    tv = op.aero.thrust_power_w
    assert op.battery_power_w == pytest.approx(model({}, Pt()), rel=1e-9)
    assert op.battery_power_w == pytest.approx(tv / 0.55 + 5.0, rel=1e-9)
    assert op.battery_voltage_v * op.battery_current_a == pytest.approx(op.battery_power_w)
    assert op.overall_efficiency == 0.55 and op.propeller.thrust_n * 12.0 == pytest.approx(tv)
    glide = chain.solve(FlightCondition(12.0, -3.0, 0.0), chain.initial_state(0.8), 1.2)
    assert glide.battery_power_w == pytest.approx(5.0) and "windmill" in glide.flags


def test_calibrate_refuses_a_battery_only_bag(tmp_path, capsys):
    from uav_prop_model.cli.main import main
    base = _base(tmp_path)
    bag = _bag(tmp_path / "bag", battery_only=True)
    rc = main(["calibrate", str(bag), "--aircraft", str(base), "--out", str(tmp_path / "x")])
    assert rc == 2
    err = capsys.readouterr().err
    assert "no steady airborne segments" in err and "/uav_prop/flight_condition" in err
    assert not (tmp_path / "x").exists()
