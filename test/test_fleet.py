"""uav_prop fleet: many logs on Dask, the same per-flight figures as make realdata, resumable,
a failure recorded while the rest go on, tables DuckDB can query."""
import json
import shutil
from pathlib import Path

import duckdb
import pytest

from uav_prop_model.config import shared_data
from uav_prop_model.fleet.flight import FleetOptions
from uav_prop_model.fleet.logs import discover
from uav_prop_model.fleet.runner import run_fleet

M100 = shared_data("flights", "cmu_m100")
PACK = ("pack_cells_series:=6", "pack_capacity_ah:=4.5")
pytestmark = pytest.mark.skipif(not M100.is_dir(), reason="../shared/data not beside the repo")


@pytest.fixture(scope="module")
def fleet(tmp_path_factory):
    base = tmp_path_factory.mktemp("fleet")
    logs = base / "logs"
    logs.mkdir()
    for name in ("flight_001.csv", "flight_011.csv"):
        shutil.copy(M100 / name, logs / name)
    (logs / "broken.ulg").write_bytes(b"not a ulog at all")
    (logs / "README.md").write_text("not a log")
    (base / "list.txt").write_text("# the fleet\nlogs\n")
    (base / "packs.yaml").write_text("'flight_0[01]1*': TB47D-7\n")
    opts = FleetOptions(params=PACK, battery_only=True,
                        pack_map=(("flight_0[01]1*", "TB47D-7"),))
    res = run_fleet([str(base / "list.txt")], base / "out", opts, workers=2, quiet=True,
                    log=lambda *a: None)
    return base, opts, res


def test_discovery_finds_the_logs_and_skips_the_rest(fleet):
    base, _, _ = fleet
    names = [e.name for e in discover([str(base / "logs")])]
    assert names == ["broken", "flight_001", "flight_011"]


def test_a_broken_log_is_recorded_and_the_rest_run_on_dask(fleet):
    _, _, res = fleet
    assert res.engine.startswith("dask LocalCluster (2 workers")
    by = {r["flight"]: r for r in res.rows}
    assert by["broken"]["status"] == "failed" and "ULog" in by["broken"]["error"]
    assert by["flight_001"]["status"] == by["flight_011"]["status"] == "ok"
    assert res.failed == 1 and res.ran == 3


def test_per_flight_figures_are_those_of_make_realdata(fleet, tmp_path):
    from uav_prop_model.bench.realdata import PACK_FLAGS, run_flight
    _, _, res = fleet
    real = run_flight(str(M100 / "flight_011.csv"), str(tmp_path), list(PACK_FLAGS))["metrics"]
    row = next(r for r in res.rows if r["flight"] == "flight_011")
    assert real and all(row[k] == (None if v != v else v) for k, v in real.items()), \
        {k: (v, row[k]) for k, v in real.items() if row[k] != v}


def test_the_tables_answer_duckdb(fleet):
    _, _, res = fleet
    q = duckdb.sql(f"select flight, status, pack_id, soc_rmse_vs_coulomb from "
                   f"'{res.files['fleet']}' order by flight").fetchall()
    assert [r[:3] for r in q] == [("broken", "failed", ""), ("flight_001", "ok", "TB47D-7"),
                                  ("flight_011", "ok", "TB47D-7")]
    assert all(r[3] < 0.02 for r in q[1:])
    packs = duckdb.sql(f"select pack_id, flights from '{res.files['packs']}'").fetchall()
    assert packs == [("TB47D-7", 2)]
    per_flight = duckdb.sql(f"select count(*) from '{res.out}/flights/*/tables/"
                            f"uav_prop.endurance.parquet'").fetchall()[0][0]
    assert per_flight == sum(r.get("n_outputs") or 0 for r in res.rows)
    assert "Failed logs" in Path(res.files["page"]).read_text()


def test_a_second_run_redoes_nothing_but_what_changed(fleet):
    base, opts, first = fleet
    again = run_fleet([str(base / "list.txt")], base / "out", opts, workers=0, quiet=True,
                      log=lambda *a: None)
    assert again.ran == 1            # only the failed log is tried again
    ok = {r["flight"]: r for r in again.rows if r["status"] == "ok"}
    first_ok = {r["flight"]: r for r in first.rows if r["status"] == "ok"}
    assert {k: v["soc_rmse_vs_coulomb"] for k, v in ok.items()} == \
        {k: v["soc_rmse_vs_coulomb"] for k, v in first_ok.items()}
    other = FleetOptions(params=PACK + ("pack_chemistry:=lipo",), battery_only=True)
    assert run_fleet([str(base / "logs" / "flight_001.csv")], base / "out", other, workers=0,
                     quiet=True, log=lambda *a: None).ran == 1


def test_the_command_line(fleet, capsys):
    from uav_prop_model.cli.fleet import main
    base, _, _ = fleet
    rc = main([str(base / "logs" / "flight_001.csv"), "--out", str(base / "cli"), "--workers",
               "0", "--battery-only", "--pack-map", str(base / "packs.yaml"), "--quiet",
               "-p", PACK[0], "-p", PACK[1]])
    out = capsys.readouterr().out
    assert rc == 0 and "1 logs, 1 ok, 0 failed" in out
    assert "assumed (1 flights): aircraft paper_uav" in out and "pack 6S 4.5 Ah" in out
    row = json.loads((base / "cli" / "flights" / "flight_001" / "flight.json").read_text())
    assert row["pack_id"] == "TB47D-7" and row["pack_id_source"] == "map"


def test_the_same_code_on_a_cluster_by_its_address(tmp_path):
    """--address: the flights go to that scheduler's workers (here a cluster started apart,
    as `dask scheduler` + `dask worker ADDR` would be on other machines)."""
    from dask.distributed import LocalCluster
    opts = FleetOptions(params=PACK, battery_only=True)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        res = run_fleet([str(M100 / "flight_001.csv")], tmp_path, opts,
                        address=cluster.scheduler_address, quiet=True, log=lambda *a: None)
        assert cluster.scheduler.status.name == "running"    # not closed by the fleet
    assert res.engine == f"dask {cluster.scheduler_address}"
    assert [r["status"] for r in res.rows] == ["ok"]
