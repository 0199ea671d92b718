"""Offline outputs as Parquet tables: the same numbers as the bag, an output rate, table only."""
import math
from pathlib import Path

import pyarrow.parquet as pq
import numpy as np
import pytest

from uav_prop_model.bags.io import BagReader, deserialize
from uav_prop_model.bags.offline import OUTPUTS, run_offline
from uav_prop_model.bags.table import OutputRate, _columns, table_file, table_metadata

REMAP = {"/mavros/battery": "/battery"}
BAGS = Path(__file__).resolve().parents[1] / "bags"


@pytest.fixture(scope="module")
def bags_dir():
    return BAGS


def _same(a, b) -> bool:
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


@pytest.fixture(scope="module")
def both(tmp_path_factory, bags_dir):
    out = tmp_path_factory.mktemp("table")
    res = run_offline(bags_dir / "docile", out / "bag", remaps=REMAP, duration_s=120.0,
                      tables=out / "tables")
    return res


def test_the_table_holds_the_bags_numbers_field_for_field(both):
    res = both
    assert set(res.tables) == {t for t in OUTPUTS if t != "/uav_prop/plan_forecast"}
    with BagReader(res.out) as r:
        for topic, path in res.tables.items():
            table = pq.read_table(path)
            assert table_metadata(table)["topic"] == topic
            msgs = [(m.log_time_ns, deserialize(m.data, m.msgtype))
                    for m in r.messages([topic])]
            assert table.num_rows == len(msgs) > 0
            spec = _columns(msgs[0][1])
            cols = {name: table.column(name).to_pylist() for name, _, _ in spec}
            log_t = table.column("log_time_s").to_pylist()
            for k, (t_ns, msg) in enumerate(msgs):
                assert log_t[k] == t_ns / 1_000_000_000
                for name, get, f32 in spec:     # float32 fields: as serialisation rounds
                    want = float(np.float32(get(msg))) if f32 else get(msg)
                    assert _same(cols[name][k], want), (topic, name, k)
    # and one field read the plain way: the published SOC
    soc = pq.read_table(res.tables["/uav_prop/endurance"]).column("soc").to_pylist()
    with BagReader(res.out) as r:
        bag_soc = [deserialize(m.data, m.msgtype).soc for m in r.messages(["/uav_prop/endurance"])]
    assert all(_same(a, b) for a, b in zip(soc, bag_soc)) and len(soc) == len(bag_soc)


def test_float32_fields_are_as_the_bag_holds_them(both):
    t = pq.read_table(both.tables["/uav_prop/battery_estimate"])
    with BagReader(both.out) as r:
        first = next(iter(r.messages(["/uav_prop/battery_estimate"])))
        msg = deserialize(first.data, first.msgtype)
    assert t.column("voltage").to_pylist()[0] == msg.voltage
    assert t.column("percentage").to_pylist()[0] == msg.percentage


def test_output_rate_thins_each_topic_and_keeps_the_same_messages(tmp_path, bags_dir, both):
    res = run_offline(bags_dir / "docile", tmp_path / "bag", remaps=REMAP, duration_s=120.0,
                      tables=tmp_path / "tables", write_bag=False, output_rate_hz=1.0)
    assert not (tmp_path / "bag").exists()          # tables only
    full = pq.read_table(both.tables["/uav_prop/estimator_state"])
    thin = pq.read_table(res.tables["/uav_prop/estimator_state"])
    lt = full.column("log_time_s").to_pylist()
    assert abs(thin.num_rows - (lt[-1] - lt[0])) <= 1.5 and full.num_rows > 5 * thin.num_rows
    by_t = dict(zip(full.column("log_time_s").to_pylist(), full.column("qb_c").to_pylist()))
    for t, q in zip(thin.column("log_time_s").to_pylist(), thin.column("qb_c").to_pylist()):
        assert by_t[t] == q
    assert res.output_messages == sum(pq.read_table(p).num_rows for p in res.tables.values())


def test_output_rate_rules():
    r = OutputRate(2.0)
    kept = [t for t in range(0, 2_000_000_000, 100_000_000) if r.keep("/a", t)]
    assert kept == [0, 500_000_000, 1_000_000_000, 1_500_000_000]
    assert all(OutputRate(0.0).keep("/a", t) for t in (0, 1, 2))
    with pytest.raises(ValueError):
        OutputRate(-1.0)
    assert table_file("/uav_prop/endurance") == "uav_prop.endurance.parquet"


def test_nothing_to_write_is_refused(tmp_path, bags_dir):
    with pytest.raises(ValueError, match="nothing to write"):
        run_offline(bags_dir / "docile", tmp_path / "bag", remaps=REMAP, write_bag=False)
