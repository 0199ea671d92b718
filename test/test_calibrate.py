"""uav_prop calibrate: a synthetic bag of a known aircraft -> the description with an
identified block; a battery-only bag -> a clear error."""
import numpy as np
import pytest
import yaml

from uav_prop_model.autopilot import decode as D
from uav_prop_model.autopilot.bridge_core import BatteryOut, FlightOut
from uav_prop_model.bags.log_import import write_bag
from uav_prop_model.identification import fixed_wing
from uav_prop_model.ros.mavlink_bridge_node import output_to_msg

BASE = {"vehicle_type": "fixed_wing", "mass_kg": 3.5, "payload_power_w": 10.0,
        "propulsive_efficiency": 0.5,
        "fixed_wing": {"wing_area_m2": 0.5, "wingspan_m": 2.3, "cd0": 0.03, "k_induced": 0.05,
                       "cl_min_drag": 0.15}}
TRUTH = {"cd0": 0.024, "k_induced": 0.045, "propulsive_efficiency": 0.6}


def _bag(path, battery_only=False):
    """Ten 20 s legs at 9-20 m/s, level; power = the model at TRUTH + noise; 5 Hz."""
    model = fixed_wing.FixedWingPower.from_description(BASE)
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
    base = tmp_path / "base.yaml"
    base.write_text(yaml.safe_dump(BASE))
    bag = _bag(tmp_path / "bag")
    out = tmp_path / "cal.yaml"
    assert main(["calibrate", str(bag), "--aircraft", str(base), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "steady segments" in text and "cd0" in text and "residual RMS" in text
    got = yaml.safe_load(out.read_text())
    assert got["fixed_wing"] == BASE["fixed_wing"]            # the base file kept
    ident = got["identified"]
    assert ident["segments"] >= 15 and ident["logs"] == [str(bag.resolve())]
    assert ident["term_order"] == list(fixed_wing.DEFAULT_FIT)
    for k, v in TRUTH.items():
        t = ident["terms"][k]
        assert abs(t["value"] - v) < 2.5 * t["sigma"], (k, t)
    assert ident["relative_error"] < 0.1
    assert fixed_wing.term_values(got, identified=True)["cd0"] == ident["terms"]["cd0"]["value"]


def test_calibrate_refuses_a_battery_only_bag(tmp_path, capsys):
    from uav_prop_model.cli.main import main
    base = tmp_path / "base.yaml"
    base.write_text(yaml.safe_dump(BASE))
    bag = _bag(tmp_path / "bag", battery_only=True)
    rc = main(["calibrate", str(bag), "--aircraft", str(base), "--out", str(tmp_path / "x")])
    assert rc == 2
    err = capsys.readouterr().err
    assert "no steady airborne segments" in err and "/uav_prop/flight_condition" in err
    assert not (tmp_path / "x").exists()
