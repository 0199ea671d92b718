"""``make fleet``: the figures of uav_prop fleet and of pack health, into results.json.

    python -m uav_prop_model.fleet.check [--out out/fleet] [--flights-per-pack 40] [--quick]

1. **The 21 real M100 flights** (``../shared/data/flights/cmu_m100``, the nameplate only,
   battery only as ``make realdata`` runs them) through ``uav_prop fleet`` with 1 worker and
   then with 2 (fresh outputs each, one after the other in this run): the throughput ratio,
   and every per-flight figure against :func:`~..bench.realdata.run_all` run in the same
   session (value for value).
2. **A simulated fleet of known ageing** (:mod:`~..bench.fleet_sim`: 5 packs x 40 flights,
   packs swapped between two aircraft) through the fleet on 2 workers: each pack's final
   capacity against the truth (within 2 sigma?), the sign of its capacity and resistance
   trends, the replace verdicts.
   The first 8 flights of each pack (40 flights of 6-12 minutes) again with 1 and 2
   workers: the throughput ratio when the flights, not the engine's start-up, dominate.
3. **Cost**: CPU seconds per flight hour (the 1-worker run's flight wall times over the
   flights' durations), the workers' peak memory.
"""
from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
import time
from pathlib import Path
from types import SimpleNamespace


def _same(a, b) -> bool:
    if a is None or b is None:
        return (a is None or (isinstance(a, float) and math.isnan(a))) and \
            (b is None or (isinstance(b, float) and math.isnan(b)))
    return a == b


def m100(out: Path, quiet: bool) -> dict:
    from ..bench.realdata import PACK_FLAGS, default_data_dir, run_all
    from .flight import FleetOptions
    from .runner import run_fleet
    opts = FleetOptions(params=tuple(PACK_FLAGS), battery_only=True)
    runs = {}
    for workers in (1, 2):
        d = out / f"m100_{workers}w"
        shutil.rmtree(d, ignore_errors=True)
        runs[workers] = run_fleet([str(default_data_dir())], d, opts, workers=workers,
                                  resume=False, quiet=quiet)
    real = run_all(default_data_dir(), out / "realdata", jobs=2)["flights"]
    compared = differ = 0
    for r in runs[2].rows:
        for k, v in real[r["flight"]]["metrics"].items():
            compared += 1
            differ += not _same(v, r.get(k))
    rows = runs[1].rows
    flight_h = sum(r["bag_duration_s"] for r in rows) / 3600.0
    return {"flights": len(rows), "failed": runs[2].failed,
            "wall_s_1_worker": runs[1].wall_s, "wall_s_2_workers": runs[2].wall_s,
            "throughput_ratio_2_vs_1": runs[1].wall_s / runs[2].wall_s,
            "metrics_compared": compared, "metrics_differing": differ,
            "cpu_s_per_flight_hour": sum(r["wall_s"] for r in rows) / flight_h,
            "worker_peak_rss_mb": max(r["worker_max_rss_mb"] for r in runs[2].rows),
            "flight_hours": flight_h, "files": {k: str(v) for k, v in runs[2].files.items()}}


def simulated(out: Path, flights_per_pack: int, quiet: bool) -> dict:
    import pyarrow.parquet as pq
    from ..bench.fleet_sim import pack_params, simulate_fleet
    from .flight import FleetOptions
    from .runner import run_fleet
    sim = out / "simulated"
    shutil.rmtree(sim, ignore_errors=True)
    t0 = time.perf_counter()
    truth = simulate_fleet(sim, flights_per_pack=flights_per_pack)
    t_sim = time.perf_counter() - t0
    res = run_fleet([str(sim / "logs")], sim / "out", FleetOptions(params=pack_params()),
                    workers=2, quiet=quiet)
    packs = [SimpleNamespace(**row) for row in pq.read_table(res.files["packs"]).to_pylist()]
    per = {}
    for r in sorted(packs, key=lambda r: r.pack_id):
        t = truth["packs"][r.pack_id]
        err = r.capacity_now_ah - t["final_capacity_ah"]
        per[r.pack_id] = {
            "capacity_truth_ah": t["final_capacity_ah"], "capacity_now_ah": r.capacity_now_ah,
            "capacity_sigma_ah": r.capacity_now_sigma_ah,
            "capacity_error_sigmas": err / r.capacity_now_sigma_ah,
            "capacity_within_2_sigma": bool(abs(err) <= 2 * r.capacity_now_sigma_ah),
            "capacity_trend_truth": t["fade_per_flight"] * truth["nameplate_ah"],
            "capacity_trend": r.capacity_trend_ah_per_flight,
            "capacity_direction": r.capacity_direction,
            "capacity_sign_right": r.capacity_direction == "falling",
            "resistance_truth": t["final_resistance_scale"], "resistance_now": r.resistance_now,
            "resistance_sigma": r.resistance_now_sigma,
            "resistance_direction": r.resistance_direction,
            "resistance_sign_right": r.resistance_direction == "rising",
            "replace_soon": bool(r.replace_soon), "reasons": r.reasons, "caveats": r.caveats,
            "truth_below_80_percent": t["final_capacity_ah"] < 0.8 * truth["nameplate_ah"]}
    return {"packs": per, "flights": len(res.rows), "failed": res.failed,
            "simulate_s": t_sim, "fleet_wall_s": res.wall_s,
            "scaling": scaling(sim, truth, quiet),
            "capacity_within_2_sigma": sum(p["capacity_within_2_sigma"] for p in per.values()),
            "capacity_sign_right": sum(p["capacity_sign_right"] for p in per.values()),
            "resistance_sign_right": sum(p["resistance_sign_right"] for p in per.values()),
            "files": {k: str(v) for k, v in res.files.items()}}


def scaling(sim: Path, truth: dict, quiet: bool, per_pack: int = 8) -> dict:
    """The first ``per_pack`` flights of every simulated pack (6-12 minute flights, unlike
    the M100's 1-7) with 1 and then 2 workers: the throughput ratio of a fleet whose flights
    outweigh the engine's fixed start-up."""
    from ..bench.fleet_sim import pack_params
    from .flight import FleetOptions
    from .runner import run_fleet
    bags = [f["bag"] for f in truth["flights"] if f["flight_number"] < per_pack]
    listing = sim / "scaling.txt"
    listing.write_text("\n".join(bags) + "\n")
    wall = {}
    for workers in (1, 2):
        d = sim / f"scaling_{workers}w"
        shutil.rmtree(d, ignore_errors=True)
        wall[workers] = run_fleet([str(listing)], d, FleetOptions(params=pack_params()),
                                  workers=workers, resume=False, quiet=quiet).wall_s
    return {"flights": len(bags), "wall_s_1_worker": wall[1], "wall_s_2_workers": wall[2],
            "throughput_ratio_2_vs_1": wall[1] / wall[2]}


def print_table(r: dict) -> None:
    m = r["m100"]
    print(f"M100 fleet: {m['flights']} flights, {m['failed']} failed; per-flight figures "
          f"{m['metrics_compared'] - m['metrics_differing']}/{m['metrics_compared']} identical "
          f"to make realdata; 1 worker {m['wall_s_1_worker']:.1f} s, 2 workers "
          f"{m['wall_s_2_workers']:.1f} s: x{m['throughput_ratio_2_vs_1']:.2f}; "
          f"{m['cpu_s_per_flight_hour']:.1f} CPU s per flight hour, worker peak "
          f"{m['worker_peak_rss_mb']:.0f} MB")
    s = r["simulated"]
    sc = s["scaling"]
    print(f"simulated flights, {sc['flights']} of them: 1 worker {sc['wall_s_1_worker']:.1f} "
          f"s, 2 workers {sc['wall_s_2_workers']:.1f} s: x{sc['throughput_ratio_2_vs_1']:.2f}")
    print(f"simulated fleet: {s['flights']} flights, {s['failed']} failed, fleet "
          f"{s['fleet_wall_s']:.0f} s; final capacity within 2 sigma "
          f"{s['capacity_within_2_sigma']}/{len(s['packs'])}, fade found "
          f"{s['capacity_sign_right']}/{len(s['packs'])}, resistance growth found "
          f"{s['resistance_sign_right']}/{len(s['packs'])}")
    for pid, p in s["packs"].items():
        print(f"  {pid}: capacity {p['capacity_now_ah']:.3f} +/- {p['capacity_sigma_ah']:.3f} "
              f"Ah (truth {p['capacity_truth_ah']:.3f}, {p['capacity_error_sigmas']:+.1f} "
              f"sigma), trend {p['capacity_trend'] * 1000:+.1f} mAh/flight (truth "
              f"{p['capacity_trend_truth'] * 1000:+.1f}); resistance {p['resistance_now']:.2f}"
              f" +/- {p['resistance_sigma']:.2f} (truth {p['resistance_truth']:.2f}, "
              f"{p['resistance_direction']}); replace soon {p['replace_soon']} (truth below "
              f"80 %: {p['truth_below_80_percent']})")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m uav_prop_model.fleet.check",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="out/fleet")
    ap.add_argument("--flights-per-pack", type=int, default=40)
    ap.add_argument("--quiet", action="store_true")
    a = ap.parse_args(argv)
    from ..report.metrics import json_safe
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    r = {"m100": m100(out, a.quiet), "simulated": simulated(out, a.flights_per_pack, a.quiet)}
    (out / "results.json").write_text(json.dumps(json_safe(r), indent=1) + "\n")
    print_table(r)
    print(f"results: {out / 'results.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
