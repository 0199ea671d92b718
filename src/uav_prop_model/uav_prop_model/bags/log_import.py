"""What the log importers (:mod:`.ulog`, :mod:`.mavlog`) share: the bag they write.

The bag has the topics the live ``mavlink_bridge`` publishes, with the same types and
conventions, so ``uav_prop offline``, ``uav_prop report`` and ``uav_prop replay`` treat an
imported log as a recording of the bridge:

* ``/uav_prop/flight_condition`` FlightCondition (true airspeed; only where the log has an
  airspeed: a multicopter log gives none, and the bag is then battery-only)
* ``/battery`` sensor_msgs/BatteryState (current negative while discharging; "not measured"
  sentinels -> NaN)
* ``/uav_prop/navigation`` NavigationState, ``/uav_prop/mission_plan`` MissionPlan (if the
  log holds the mission).

Log time = header stamp = the log's own time (see each importer). Messages are written in
time order with the project's atomic writer (:class:`~uav_prop_model.bags.io.BagWriter`).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..ros import topics as T
from .io import BagError, BagWriter, qos_profile, type_name

TOPICS = T.typed(T.FLIGHT_CONDITION, T.BATTERY, T.NAVIGATION, T.MISSION_PLAN)


@dataclass
class ImportResult:
    out: Path
    counts: dict[str, int]
    duration_s: float
    notes: list[str] = field(default_factory=list)

    def summary(self) -> str:
        lines = [f"{self.out}: {self.duration_s:.1f} s of log -> " + ", ".join(
            f"{t} {n}" for t, n in self.counts.items())]
        lines += [f"note: {n}" for n in self.notes]
        return "\n".join(lines)


def write_bag(out: str | Path, items: list[tuple[int, str, object]], *, overwrite: bool,
              source: str, notes: list[str]) -> ImportResult:
    """``items`` = (log time ns, absolute topic, rclpy message); written sorted by time."""
    if not items:
        raise BagError(f"{source}: nothing to import (no battery, airspeed or position data "
                       f"found)")
    items.sort(key=lambda it: it[0])
    qos = [qos_profile(reliable=True, depth=50)]
    with BagWriter(out, overwrite=overwrite, custom_data={"uav_prop.imported_from": source}
                   ) as w:
        for topic in sorted({t for _, t, _ in items}):
            want = TOPICS.get(topic)
            got = type_name(next(m for _, t, m in items if t == topic))
            if want is not None and got != want:
                raise BagError(f"internal: {topic} is {got}, expected {want}")
            w.add_topic(topic, got, qos)
        for t_ns, topic, msg in items:
            w.write(topic, t_ns, msg)
        counts = dict(w.counts)
    return ImportResult(Path(out), counts, (items[-1][0] - items[0][0]) / 1e9, notes)


def check_input(path: str | Path, suffixes: tuple[str, ...]) -> Path:
    p = Path(path)
    if not p.is_file():
        raise BagError(f"log '{p}' does not exist or is not a file")
    if p.suffix.lower() not in suffixes:
        raise BagError(f"log '{p}': expected a {'/'.join(suffixes)} file")
    return p
