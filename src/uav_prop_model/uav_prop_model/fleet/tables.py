"""The fleet's tables (Parquet, queryable with DuckDB) and its pack health.

* ``fleet.parquet``: one row per flight log (the rows of :func:`.flight.run_flight`: status and
  error, pack id and its source, aircraft and pack assumed, the realdata metrics, the learnt
  pack ``pack_*``, wall time, worker memory);
* ``pack_history.parquet``: one row per flight of a known pack: the learnt capacity and
  resistance with their sigma, what the flight's own data said of them (the capacity from the
  flight's rests, else the prior divided out: ``estimation.pack_health.FlightPackEstimate.
  capacity_likelihood``; NaN where it said nothing);
* ``packs.parquet``: one row per pack: capacity and resistance now with sigma, their trends per
  flight with sigma and direction, the replace verdict and its reasons, the caveats
  (``estimation.pack_health.REPLACE_RULE``);
* ``fleet_report.html``: the fleet page (:mod:`.page`).

    duckdb -c "select pack_id, capacity_now_ah, replace_soon from 'out/fleet/packs.parquet'"
"""
from __future__ import annotations

import math
from pathlib import Path

from ..estimation.pack_health import FlightPackEstimate, PackHealth, fleet_health

PACK_FIELDS = [f for f in FlightPackEstimate.__dataclass_fields__ if f not in ("pack_id",
                                                                              "flight")]


def _write(rows: list[dict], path: Path) -> Path:
    import pyarrow as pa
    import pyarrow.parquet as pq
    keys: list[str] = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    cols = {k: [r.get(k) for r in rows] for k in keys}
    table = pa.table({k: pa.array(v) for k, v in cols.items()}) if rows else pa.table({})
    tmp = path.with_suffix(".parquet.tmp")
    pq.write_table(table, tmp)
    tmp.replace(path)
    return path


def pack_flights(rows: list[dict]) -> list[FlightPackEstimate]:
    """The learnt pack of every successful flight with a pack id."""
    out = []
    for r in rows:
        if r.get("status") != "ok" or not r.get("pack_id") or \
                r.get("pack_capacity_ah") is None:
            continue
        vals = {k: r.get(f"pack_{k}") for k in PACK_FIELDS}
        vals = {k: (math.nan if v is None else v) for k, v in vals.items()}
        out.append(FlightPackEstimate.from_dict({"pack_id": r["pack_id"],
                                                 "flight": r["flight"], **vals}))
    return out


def history_rows(health: dict[str, PackHealth]) -> list[dict]:
    rows = []
    for pid, h in health.items():
        for k, f in enumerate(h.flights):
            c, r = f.capacity_likelihood(), f.resistance_likelihood()
            rows.append({"pack_id": pid, "flight_number": k, "flight": f.flight,
                         "start_stamp_s": f.start_stamp_s, "capacity_ah": f.capacity_ah,
                         "capacity_sigma_ah": f.capacity_sigma_ah,
                         "capacity_data_ah": c[0] if c else math.nan,
                         "capacity_data_sigma_ah": c[1] if c else math.nan,
                         "resistance_scale": f.resistance_scale,
                         "resistance_sigma": f.resistance_sigma,
                         "resistance_data": r[0] if r else math.nan,
                         "resistance_data_sigma": r[1] if r else math.nan,
                         "charge_drawn_ah": f.charge_drawn_ah})
    return rows


def pack_rows(health: dict[str, PackHealth]) -> list[dict]:
    rows = []
    for pid, h in health.items():
        c, r = h.capacity, h.resistance
        rows.append({"pack_id": pid, "flights": len(h.flights),
                     "informative_flights": c.n, "nameplate_ah": h.nameplate_ah,
                     "capacity_now_ah": c.now, "capacity_now_sigma_ah": c.now_sigma,
                     "capacity_fraction": h.capacity_fraction,
                     "capacity_trend_ah_per_flight": c.slope_per_flight,
                     "capacity_trend_sigma": c.slope_sigma, "capacity_direction": c.direction,
                     "capacity_chi2_dof": c.chi2_dof,
                     "resistance_now": r.now, "resistance_now_sigma": r.now_sigma,
                     "resistance_trend_per_flight": r.slope_per_flight,
                     "resistance_trend_sigma": r.slope_sigma,
                     "resistance_direction": r.direction,
                     "replace_soon": h.replace_soon, "reasons": "; ".join(h.reasons),
                     "caveats": "; ".join(h.caveats)})
    return rows


def write_fleet(rows: list[dict], out: str | Path) -> dict[str, Path]:
    """Every table and the page into ``out``; {name: path}."""
    from .page import write_page
    out = Path(out)
    health = fleet_health(pack_flights(rows))
    files = {"fleet": _write(rows, out / "fleet.parquet"),
             "pack_history": _write(history_rows(health), out / "pack_history.parquet"),
             "packs": _write(pack_rows(health), out / "packs.parquet")}
    files["page"] = write_page(rows, health, out / "fleet_report.html")
    return files
