"""``uav_prop fleet``: every flight log of a fleet through import + offline + metrics on Dask,
then the fleet table, the pack histories and the fleet page.

    uav_prop fleet LOGS... --out out/fleet [--workers N | --address tcp://HOST:8786]
        [--pack-map packs.yaml] [-p NAME:=VALUE ...] [--aircraft NAME] [--battery-only]
        [--bags] [--output-rate-hz HZ] [--no-resume]

LOGS: directories (searched recursively), globs, list files (.txt/.list) or logs: ULog,
DataFlash .bin, .tlog, rosbag2 bags, the flight CSV formats. A log already run with the same
options is not run again (delete OUT/flights/NAME or pass --no-resume). A log that fails is a
row with its error; the rest go on. The pack map is YAML, ``{glob on the log name or path:
pack id}``, used for logs whose battery has no serial number.

Out: fleet.parquet, pack_history.parquet, packs.parquet, fleet_report.html, and per flight
flights/NAME/ (tables/*.parquet, flight.json). Query them with DuckDB:
``duckdb -c "select flight, status, soc_rmse_vs_coulomb from 'OUT/fleet.parquet'"``.
"""
from __future__ import annotations

import argparse
import sys


def parse_args(argv):
    ap = argparse.ArgumentParser(prog="python -m uav_prop_model.cli.fleet",
                                 description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog=__doc__.split("\n\n", 2)[2].replace("``", ""))
    ap.add_argument("logs", nargs="+", help="log files, folders, globs or list files")
    ap.add_argument("--out", required=True, help="output folder")
    ap.add_argument("--workers", type=int, default=None,
                    help="local Dask workers (default: the machine's cores; 0: in this "
                         "process, no Dask)")
    ap.add_argument("--address", default="", help="a Dask scheduler's address "
                    "(tcp://HOST:8786): run on that cluster instead of locally")
    ap.add_argument("--pack-map", default="", help="YAML {glob: pack id} for logs whose "
                    "battery has no serial number")
    ap.add_argument("-p", "--param", action="append", default=[], metavar="NAME:=VALUE",
                    help="a parameter for every node that declares it (repeat)")
    ap.add_argument("--aircraft", default="", help="aircraft file for logs that name none")
    ap.add_argument("--battery-only", action="store_true",
                    help="ignore the logs' flight condition: the estimator alone on V x I")
    ap.add_argument("--bags", action="store_true", help="also write each flight's output bag")
    ap.add_argument("--output-rate-hz", type=float, default=0.0,
                    help="at most this many outputs per second per topic (default all)")
    ap.add_argument("--no-resume", action="store_true", help="run every log again")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    return ap.parse_args(argv)


def read_pack_map(path: str) -> tuple[tuple[str, str], ...]:
    import yaml
    if not path:
        return ()
    data = yaml.safe_load(open(path)) or {}
    if not isinstance(data, dict):
        raise SystemExit(f"fleet: {path}: expected a mapping {{glob: pack id}}")
    return tuple((str(k), str(v)) for k, v in data.items())


def main(argv: list[str] | None = None) -> int:
    a = parse_args(argv)
    from ..fleet.flight import FleetOptions
    from ..fleet.runner import run_fleet
    opts = FleetOptions(params=tuple(a.param), aircraft=a.aircraft,
                        pack_map=read_pack_map(a.pack_map), battery_only=a.battery_only,
                        write_bag=a.bags, output_rate_hz=a.output_rate_hz)
    try:
        res = run_fleet(a.logs, a.out, opts, workers=a.workers, address=a.address,
                        resume=not a.no_resume, quiet=a.quiet)
    except (ValueError, FileNotFoundError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    ok = len(res.rows) - res.failed
    print(f"fleet: {len(res.rows)} logs, {ok} ok, {res.failed} failed; ran {res.ran} in "
          f"{res.wall_s:.1f} s on {res.engine} ({res.flights_per_s:.2f} flights/s)")
    assumed: dict[tuple[str, str], int] = {}
    for r in res.rows:
        if r.get("status") == "ok":
            key = (r.get("aircraft", ""), r.get("pack", ""))
            assumed[key] = assumed.get(key, 0) + 1
    for (aircraft, pack), n in assumed.items():     # what the runs assumed, as offline says
        print(f"  assumed ({n} flights): aircraft {aircraft}; pack {pack}")
    for name, path in res.files.items():
        print(f"  {name}: {path}")
    for r in res.rows:
        if r.get("status") != "ok":
            print(f"  failed: {r.get('log')}: {r.get('error')}", file=sys.stderr)
    return 1 if res.failed and not ok else 0


if __name__ == "__main__":
    sys.exit(main())
