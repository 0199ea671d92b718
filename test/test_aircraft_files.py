"""Every aircraft file in config/aircraft/ loads and flies; a broken file says which file and
key; the paper's file is the paper's chain; the M100's hover power is what DJI publishes
(a description check, not a fit)."""
import math
from pathlib import Path

import pytest

from uav_prop_model.aircraft_file import available_aircraft, load_aircraft
from uav_prop_model.battery.pack_params import node_pack
from uav_prop_model.config import ConfigError
from uav_prop_model.params import Settings
from uav_prop_model.propulsion import atmosphere
from uav_prop_model.propulsion.aerodynamics import FlightCondition
from uav_prop_model.propulsion.powertrain import Powertrain
from uav_prop_model.propulsion.vehicle import power_chain

ROOT = Path(__file__).resolve().parents[1]
FILES = sorted(p.stem for p in (ROOT / "config" / "aircraft").glob("*.yaml"))
RHO0 = atmosphere.RHO0_KGPM3


def chain_of(name):
    """The chain on the file's nameplate pack, as the nodes build it."""
    p = Settings({"aircraft": name, "pack_cells_series": 0, "pack_capacity_ah": 0.0,
                  "pack_chemistry": "lipo", "pack_resistance_ohm": 0.0})
    return power_chain(load_aircraft(name), node_pack(p))


def test_every_file_is_found():
    assert FILES == available_aircraft()
    assert {"paper_uav", "generic_quad", "dji_m100", "solar_surfer", "generic_vtol"} <= set(FILES)


@pytest.mark.parametrize("name", FILES)
def test_every_file_solves_hover_cruise_climb(name):
    af = load_aircraft(name)
    ch = chain_of(name)
    x = ch.initial_state(0.9)
    cruise_v = 12.0
    if af.vehicle_type == "fixed_wing":
        cruise_v = 1.5 * ch.aircraft.stall_speed_mps(RHO0)
    points = [FlightCondition(cruise_v, 0.0, 100.0), FlightCondition(cruise_v, 2.0, 100.0)]
    if af.vehicle_type != "fixed_wing":
        points += [FlightCondition(0.0, 0.0, 100.0), FlightCondition(0.0, 3.0, 100.0)]
    powers = []
    for fc in points:
        op = ch.solve(fc, x)
        assert math.isfinite(op.battery_power_w) and not op.saturated, (fc, op.flags)
        assert 10.0 < op.battery_power_w < 5000.0, (fc, op.battery_power_w)
        assert 0.0 < op.overall_efficiency < 1.0
        powers.append(op.battery_power_w)
    assert powers[1] > powers[0]                      # climbing costs power


@pytest.mark.parametrize("name", FILES)
def test_every_file_runs_in_the_nodes_processors(name):
    """aircraft:=NAME on the propulsion and estimator processors, as the nodes build them:
    a valid prediction at cruise (and hover), an estimator that starts on the file's pack."""
    from uav_prop_model.estimation import BatterySample, EstimatorProcessor
    from uav_prop_model.estimation.propulsion_processor import PropulsionProcessor
    from uav_prop_model.estimation.samples import FlightConditionSample
    af = load_aircraft(name)
    prop = PropulsionProcessor({"aircraft": name})
    v = 12.0 if af.vehicle_type != "fixed_wing" else \
        1.5 * prop.pt.aircraft.stall_speed_mps(RHO0)
    speeds = [v] + ([0.0] if af.vehicle_type != "fixed_wing" else [])
    for k, speed in enumerate(speeds):
        out = prop.on_flight_condition(FlightConditionSample(float(k), speed, 0.0, 100.0),
                                       float(k))
        assert out.op is not None and not out.status.startswith("invalid"), \
            out.status
    est = EstimatorProcessor({"aircraft": name})
    cells = est.filter.params.cells_series if est.filter.params.cells_series else 4
    o = est.on_battery(BatterySample.discharging(0.0, 4.0 * cells, 1.0), 0.0)
    assert o.estimator_state is not None
    assert any(d.name == "model" for d in est.diagnostics(0.0))


def _write(tmp_path, text):
    p = tmp_path / "broken.yaml"
    p.write_text(text)
    return str(p)


QUAD = (ROOT / "config" / "aircraft" / "generic_quad.yaml").read_text().replace(
    "../battery.yaml", str(ROOT / "config" / "battery.yaml"))


@pytest.mark.parametrize("change, key", [
    (("  mass_kg: 1.5", "  mass_kgg: 1.5"), "mass_kgg"),
    (("vehicle_type: multirotor", "vehicle_type: helicopter"), "vehicle_type"),
    (("  kv_rpm_per_v: 920", "  kv_rpm_per_vv: 920"), "kv_rpm_per_vv"),
    (("  pitch_m: 0.1143", "  pitch: 0.1143"), "pitch"),
    (("  efficiency: 0.95", "  efficiency: 1.5"), "key 'efficiency' = 1.5"),
])
def test_a_broken_file_names_file_and_key(tmp_path, change, key):
    path = _write(tmp_path, QUAD.replace(*change))
    with pytest.raises(ConfigError) as e:
        power_chain(load_aircraft(path))
    assert "broken.yaml" in str(e.value) and key in str(e.value)


def test_a_missing_section_is_named(tmp_path):
    text = QUAD[:QUAD.index("propeller:")] + QUAD[QUAD.index("motor:"):]
    with pytest.raises(ConfigError, match=r"broken.yaml \[propeller\]: missing section"):
        power_chain(load_aircraft(_write(tmp_path, text)))


@pytest.mark.parametrize("fc", [FlightCondition(14.0, 0.0, 304.8), FlightCondition(12.0, 2.0, 50.0),
                                FlightCondition(20.0, -1.0, 500.0), FlightCondition(9.0, 0.5, 0.0)])
def test_paper_file_is_the_paper_chain(fc):
    a, b = power_chain(load_aircraft("paper_uav")), Powertrain.from_config()
    for soc in (1.0, 0.4):
        assert a.solve(fc, a.initial_state(soc)) == b.solve(fc, b.initial_state(soc))


def test_m100_hover_power_is_dji_published_hover_time():
    """DJI publishes ~22 min hover with the TB47D (99.9 Wh) at the 2355 g take-off weight:
    99.9 Wh / (22/60 h) = 272 W if the whole label energy were used (less is usable, so the
    real mean hover power is lower, ~230-270 W). Band +/-35 %: the file is a description."""
    ch = chain_of("dji_m100")
    op = ch.solve(FlightCondition(0.0, 0.0, 0.0), ch.initial_state(0.6), RHO0)
    published_w = 99.9 / (22.0 / 60.0)
    assert 0.65 * published_w < op.battery_power_w < 1.35 * published_w
