"""The real flight CSV importer (bags/flight_csv.py): both data sets, units, signs, counts."""
import math
from pathlib import Path

import numpy as np
import pytest

from uav_prop_model.bags import flight_csv as fc
from uav_prop_model.bags.io import BagReader, deserialize

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "flights"
SS, M100 = DATA / "solar_surfer", DATA / "cmu_m100" / "flight_001.csv"
needs_ss = pytest.mark.skipif(not SS.is_dir(), reason="no ../shared/data/flights/solar_surfer")
needs_m100 = pytest.mark.skipif(not M100.is_file(), reason="no cmu_m100 data")


def _read(bag):
    with BagReader(bag) as r:
        out = {}
        for m in r.messages():
            out.setdefault(m.topic, []).append((m.log_time_ns, deserialize(m.data, m.msgtype)))
    return out


@needs_ss
def test_solar_surfer_series_units_and_signs():
    s = fc.read_flight(SS)
    assert s.kind == "px4_csv" and len(s.flight_t_s) == len(s.airspeed_mps) > 4000
    t0 = 539.330432                             # SOURCE.md t0 in s
    assert s.flight_t_s[0] == pytest.approx(t0, abs=0.01)   # PX4 us -> s, the log's own time
    air = (s.flight_t_s > t0 + 600) & (s.flight_t_s < t0 + 800)
    assert 8.0 < np.median(s.airspeed_mps[air]) < 14.0       # true airspeed in flight
    unknown = np.isnan(s.airspeed_mps)                       # negatives: unknown ...
    assert unknown.sum() == 1613 and (s.airspeed_mps[~unknown] >= 0).all()
    assert any("1613 of 4872 samples: unknown (NaN)" in n for n in s.notes)   # ... said so
    assert 115 < np.nanmedian(s.altitude_m) < 160               # baro altitude AMSL [m]
    assert 1.15 < np.nanmedian(s.air_density_kgpm3) < 1.26   # measured rho
    cur = s.current_a[(s.battery_t_s > t0 + 575) & (s.battery_t_s < t0 + 590)]
    assert cur.max() > 30.0                                  # take-off climb, discharging > 0
    # climb = -vz: the take-off climb is upward
    climb = s.climb_rate_mps[(s.flight_t_s > t0 + 578) & (s.flight_t_s < t0 + 598)]
    assert climb.mean() > 0.3


@needs_ss
def test_solar_surfer_bag_is_an_imported_log(tmp_path):
    res = fc.convert(SS, tmp_path / "bag")
    got = _read(tmp_path / "bag")
    fcs, bats = got["/uav_prop/flight_condition"], got["/battery"]
    assert res.counts == {"/battery": len(bats), "/uav_prop/flight_condition": len(fcs)}
    assert len(fcs) == len(fc.read_flight(SS).flight_t_s)
    k = int(np.argmax([-m.current for _, m in bats]))
    assert bats[k][1].current < -30.0                       # negative while discharging
    t_ns, m = fcs[0]
    assert m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec == pytest.approx(t_ns / 1e9)
    assert t_ns / 1e9 == pytest.approx(539.330432, abs=0.01)
    assert all(x.airspeed_mps >= 0 or math.isnan(x.airspeed_mps) for _, x in fcs)
    assert "unknown (NaN), not flight" in res.summary()


@needs_m100
def test_m100_bag_columns_signs(tmp_path):
    s = fc.read_flight(M100)
    assert s.kind == "cmu_m100" and math.isnan(s.air_density_kgpm3[0])
    res = fc.convert(M100, tmp_path / "bag")
    got = _read(tmp_path / "bag")
    fcs, bats = got["/uav_prop/flight_condition"], got["/battery"]
    assert len(fcs) == len(bats) == len(s.flight_t_s)
    assert fcs[0][0] / 1e9 == pytest.approx(fc.M100_T0_S + s.flight_t_s[0])
    k = int(np.argmax(s.current_a))
    assert bats[k][1].current == pytest.approx(-s.current_a[k]) and s.current_a[k] > 5
    up = int(np.argmax(s.climb_rate_mps))
    assert fcs[up][1].climb_rate_mps == pytest.approx(s.climb_rate_mps[up])
    assert s.climb_rate_mps[up] > 0.5                       # z up: the take-off climbs
    assert 200 < fcs[0][1].altitude_m < 400                 # m MSL (Pittsburgh)
    assert math.isnan(fcs[0][1].air_density_kgpm3)
    assert res.duration_s > 60


def test_not_a_flight_csv(tmp_path):
    from uav_prop_model.bags.io import BagError
    p = tmp_path / "x.csv"
    p.write_text("a,b\n1,2\n")
    with pytest.raises(BagError, match="not a known flight CSV"):
        fc.read_flight(p)
    assert not fc.is_flight_csv(tmp_path)


@needs_ss
def test_uav_prop_import_recognises_the_folder_and_the_csv(tmp_path):
    from uav_prop_model.bags.importers import importer_for
    from uav_prop_model.cli.main import main
    assert importer_for(str(SS)) == "uav_prop_model.bags.flight_csv"
    assert main(["import", str(SS), "--out", str(tmp_path / "a")]) == 0
    assert (tmp_path / "a" / "metadata.yaml").is_file()
    if M100.is_file():       # aircraft:= on every import, recorded for offline and report
        assert main(["import", str(M100), "--out", str(tmp_path / "b"),
                     "aircraft:=dji_m100"]) == 0
        from uav_prop_model.bags.io import read_metadata
        assert "dji_m100" in str(read_metadata(tmp_path / "b"))
