"""A simulated fleet with known pack ageing, as bags: the truth ``uav_prop fleet``'s pack
health is checked against (``make fleet``, test_pack_health).

Packs (:data:`PACKS`) of one nameplate (6S 4.5 Ah LiPo, the estimator's pack for it) age
linearly per flight: usable capacity k_c(n) = k_c0 + fade x n, resistance k_r(n) = k_r0 +
growth x n (the slow pair's scale k_s = 0.8 k_r: not the filter's assumption k_s = k_r).
Two aircraft draw different loads (hover about 17 A and 23 A, with slow and fast variations
and noise); packs are swapped between them (each pack flies on both), so a history keyed by
aircraft would mix packs. Each flight: a rest at the start (the pack charged to 0.90-1.00),
6-12 minutes airborne but landing before the true SOC reaches :data:`LAND_SOC`, a rest of
1-2 minutes after landing; 10 Hz, voltage noise 10 mV,
current noise 0.1 A. The battery's serial number in every message is the pack id (as a smart
battery reports it), so no map file is needed.

The truth circuit is the estimator's own equivalent circuit with the pack's scales: a sanity
check of the history's arithmetic (the prior divided out, the trend, the replace rule), not
evidence about real packs (the real M100 flights are; they have no capacity truth).
"""
from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

CELLS, CAPACITY_AH = 6, 4.5
DT_S = 0.1
DAY_S = 86400.0
LAND_SOC = 0.25           # no flight goes below this true SOC (the operator's reserve)
T0_S = 1_700_000_000.0


@dataclass(frozen=True)
class SimPack:
    pack_id: str
    capacity_scale_0: float          # k_c at flight 0
    fade_per_flight: float           # d k_c / flight
    resistance_scale_0: float
    growth_per_flight: float         # d k_r / flight

    def scales(self, n: int) -> tuple[float, float]:
        return (self.capacity_scale_0 + self.fade_per_flight * n,
                self.resistance_scale_0 + self.growth_per_flight * n)


PACKS = (SimPack("PK-A", 1.00, -0.0025, 1.0, 0.010),
         SimPack("PK-B", 0.97, -0.0050, 1.2, 0.020),
         SimPack("PK-C", 0.90, -0.0010, 1.5, 0.005),
         SimPack("PK-D", 1.03, -0.0030, 0.9, 0.015),
         SimPack("PK-E", 0.85, -0.0040, 1.8, 0.030))
AIRCRAFT_CURRENT_A = {"quad-1": 17.0, "quad-2": 23.0}


def _current(t_air_s: float, mean_a: float, rng) -> float:
    return (mean_a + 0.2 * mean_a * math.sin(t_air_s / 37.0)
            + 0.12 * mean_a * math.sin(t_air_s / 6.3) + rng.normal(0.0, 0.4))


def fly(pack: SimPack, n: int, aircraft: str, seed: int, out: Path, circuit_of,
        t0_s: float) -> dict:
    """One flight of ``pack`` (its n-th) on ``aircraft``, starting at ``t0_s``, into the bag
    ``out``; its truth."""
    from ..bags.io import NS_PER_S, BagWriter
    from ..bags.qos import qos_profile
    from ..ros import conversions as cv
    rng = np.random.default_rng(seed)
    kc, kr = pack.scales(n)
    c = circuit_of(kc, kr)
    soc0 = rng.uniform(0.90, 1.00)
    x = c.initial_state(soc0)
    # 6-12 minutes airborne, landing before the pack's reserve (an operator does)
    full_s = (soc0 - LAND_SOC) * kc * CAPACITY_AH * 3600.0 / AIRCRAFT_CURRENT_A[aircraft]
    rest0, air = 20.0, min(rng.uniform(360.0, 720.0), full_s)
    total = rest0 + air + rng.uniform(60.0, 120.0)
    t0 = t0_s
    drawn_c = 0.0
    with BagWriter(out, overwrite=True, custom_data={"uav_prop.source": "fleet_sim"}) as w:
        w.add_topic("/battery", "sensor_msgs/msg/BatteryState", [qos_profile(False, 10)])
        for k in range(int(total / DT_S)):
            t = k * DT_S
            i = _current(t - rest0, AIRCRAFT_CURRENT_A[aircraft], rng) \
                if rest0 <= t < rest0 + air else 0.2
            v = c.terminal_voltage_v(x, i) + rng.normal(0.0, 0.01)
            msg = cv.make_battery_state(t0 + t, float(v), float(i + rng.normal(0.0, 0.1)))
            msg.serial_number = pack.pack_id
            w.write("/battery", int(round((t0 + t) * NS_PER_S)), msg)
            x = c.step(x, i, DT_S)
            drawn_c += i * DT_S
    return {"pack_id": pack.pack_id, "flight_number": n, "aircraft": aircraft,
            "capacity_scale": kc, "capacity_ah": kc * CAPACITY_AH, "resistance_scale": kr,
            "soc_start": soc0, "airborne_s": air, "charge_drawn_ah": drawn_c / 3600.0,
            "bag": str(out)}


def circuit_factory():
    """(k_c, k_r) -> the truth circuit: the estimator's configured 6S 4.5 Ah pack, aged."""
    from ..battery.circuit import BatteryCircuit
    from ..estimation import EstimatorProcessor
    base = EstimatorProcessor({"pack_cells_series": CELLS,
                               "pack_capacity_ah": CAPACITY_AH}).filter.params
    return lambda kc, kr: BatteryCircuit(base.aged(kc, kr, 0.8 * kr))


def simulate_fleet(out: str | Path, flights_per_pack: int = 40, packs=PACKS,
                   seed: int = 0) -> dict:
    """Write every flight's bag into OUT/logs/ and the truth into OUT/truth.json."""
    out = Path(out)
    (out / "logs").mkdir(parents=True, exist_ok=True)
    circuit_of = circuit_factory()
    names = list(AIRCRAFT_CURRENT_A)
    flights = []
    for n in range(flights_per_pack):
        for j, p in enumerate(packs):
            # swaps: a pack changes aircraft every few flights
            aircraft = names[(j + n // 3) % len(names)]
            s = seed * 100_003 + n * len(packs) + j
            flights.append(fly(p, n, aircraft, s, out / "logs" / f"{p.pack_id}_{n:03d}",
                               circuit_of, T0_S + DAY_S * n + 3600.0 * j))
    truth = {"packs": {p.pack_id: {**asdict(p),
                                   "final_capacity_ah": p.scales(flights_per_pack - 1)[0]
                                   * CAPACITY_AH,
                                   "final_resistance_scale": p.scales(flights_per_pack - 1)[1]}
                       for p in packs},
             "flights": flights, "nameplate_ah": CAPACITY_AH, "cells": CELLS}
    (out / "truth.json").write_text(json.dumps(truth, indent=1) + "\n")
    return truth


def pack_params() -> tuple[str, ...]:
    """The ``-p`` items the fleet runs the simulated logs with (the nameplate)."""
    return (f"pack_cells_series:={CELLS}", f"pack_capacity_ah:={CAPACITY_AH}")
