"""uav_prop calibrate on a multirotor: a synthetic bag of a known quad (hover and forward
legs, power = the rotorcraft chain at a truth figure of merit and drag area + noise) -> the
figure of merit recovered within 2 sigma, hover segments kept (airspeed 0)."""
import numpy as np
import yaml

from uav_prop_model.autopilot import decode as D
from uav_prop_model.autopilot.bridge_core import BatteryOut, FlightOut
from uav_prop_model.bags.log_import import write_bag
from uav_prop_model.aircraft_file import load_aircraft
from uav_prop_model.config import config_dir
from uav_prop_model.identification import multirotor
from uav_prop_model.propulsion.vehicle import power_chain
from uav_prop_model.ros.mavlink_bridge_node import output_to_msg

TRUTH = {"figure_of_merit": 0.5, "drag_area_m2": 0.03}
VOLT = 15.5


def _base(tmp_path):
    """generic_quad.yaml with its battery file beside it (a relative ``file:``)."""
    (tmp_path / "battery.yaml").write_text((config_dir() / "battery.yaml").read_text())
    data = yaml.safe_load((config_dir() / "aircraft" / "generic_quad.yaml").read_text())
    data["battery"] = {"file": "battery.yaml"}
    base = tmp_path / "quad.yaml"
    base.write_text(yaml.safe_dump(data))
    return base


def _bag(path, base):
    """Rest on the ground, then 20 s legs: hover, 3-12 m/s level; 5 Hz; noise 3 W."""
    model = multirotor.MultirotorPower.from_aircraft(load_aircraft(str(base)))
    rng = np.random.default_rng(1)
    items, t = [], 100.0

    class Pt:
        climb_rate_mps, altitude_m, air_density_kgpm3, voltage_v = 0.0, 50.0, 1.2, VOLT
    legs = [(0.0, 0.2)] * 1 + [(v, None) for v in (0.0, 3.0, 6.0, 9.0, 12.0, 0.0, 10.0)]
    for v, rest_a in legs:
        pt = Pt()
        pt.airspeed_mps, pt.current_a = v, 0.0
        if rest_a is None:
            for _ in range(3):          # current consistent with the power at VOLT
                pt.current_a = model(TRUTH, pt) / VOLT
        p = model(TRUTH, pt) if rest_a is None else rest_a * VOLT
        for _ in range(100):
            w = p + rng.normal(0, 3.0)
            for o in (FlightOut(t, v, 0.0, 50.0, 1.2, v),
                      BatteryOut(t, D.BatterySample(0, VOLT, w / VOLT, np.nan, np.nan, np.nan))):
                topic, msg = output_to_msg(o)
                items.append((int(t * 1e9), "/" + topic, msg))
            t += 0.2
    write_bag(path, items, overwrite=True, source="synthetic", notes=[])
    return path


def test_calibrate_a_multirotor_recovers_its_figure_of_merit(tmp_path, capsys):
    from uav_prop_model.cli.main import main
    base = _base(tmp_path)
    bag = _bag(tmp_path / "bag", base)
    out = tmp_path / "cal.yaml"
    assert main(["calibrate", str(bag), "--aircraft", str(base), "--out", str(out)]) == 0
    assert "figure_of_merit" in capsys.readouterr().out
    ident = yaml.safe_load(out.read_text())["identified"]
    assert ident["term_order"] == list(multirotor.DEFAULT_FIT)
    assert ident["segments"] >= 10                    # hover legs kept; the rest not
    fm = ident["terms"]["figure_of_merit"]
    assert abs(fm["value"] - TRUTH["figure_of_merit"]) < 2.0 * fm["sigma"], fm
    prior = multirotor.prior_from_aircraft(load_aircraft(str(base)))
    assert fm["sigma"] < 0.5 * prior["figure_of_merit"].sigma      # the data told
    # the identified terms apply on load: the chain is the fitted one
    chain = power_chain(load_aircraft(str(out)))
    assert chain.figure_of_merit == fm["value"]
    assert chain.drag_area_m2 == ident["terms"]["drag_area_m2"]["value"]


def test_multirotor_segments_include_hover_not_the_ground(tmp_path):
    """Airborne = current above half the described hover current, at any airspeed."""
    af = load_aircraft(str(_base(tmp_path)))
    c = multirotor.segment_criteria(af)
    hover = multirotor.hover_current_a(multirotor.described_chain(af))
    assert c.min_airspeed_mps == 0.0 and 0.2 < c.airborne_current_a == 0.5 * hover
