"""The bridge's mission plan (:class:`PlanOut`) from the downloaded items, as the autopilot
flies them (:func:`.mission_legs.legs_from_items`), with what the autopilot says: the vehicle
type of its HEARTBEAT (a multirotor hovers on NAV_DELAY / loiters), ``MISSION_CURRENT`` (the
plan starts at the current item when the mission is downloaded, and again when the current
item moves outside the plan: past a landing that ended it, or back before its start) and
ArduPilot's ``MIS_OPTIONS`` (bit 2: continue after a landing), read with PARAM_REQUEST_READ
like the cruise speed, or from any PARAM_VALUE that names it. ROS-free.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..estimation.input_checks import LEVEL_ERROR, LEVEL_OK, DiagEntry
from .flavour import CruiseSpeedFetch
from .mission_legs import Leg, active_leg, legs_from_items
from .mission_sync import MissionItem
from .vehicle_type import from_mav_type

NAN = math.nan
MIS_OPTIONS_CONTINUE_AFTER_LAND = 4


@dataclass(frozen=True)
class PlanOut:
    t_s: float
    name: str
    legs: list[Leg]
    active_leg: int
    notes: list[str] = field(default_factory=list)
    active_leg_elapsed_s: float = NAN   # 0 when published because the active leg changed


class ParamRead(CruiseSpeedFetch):
    """One parameter read like the cruise speed, any finite value accepted (0 included)."""

    def on_param(self, name: str, value: float) -> bool:
        for cand, scale in self.candidates:
            if name == cand and math.isfinite(value):
                self.value_mps, self.name = value * scale, cand
                self._deadline = math.inf
                return True
        return False


def mission_options_read(hb, timeout_s: float) -> ParamRead:
    """The read of MIS_OPTIONS from an ArduPilot autopilot (PX4 has none: nothing asked)."""
    names = (("MIS_OPTIONS", 1.0),) if hb.flavour == "ardupilot" else ()
    return ParamRead(names, hb.system_id, hb.component_id, timeout_s)


def hovers(hb) -> bool:
    """A multirotor holds position (hovers) where a fixed wing circles."""
    return hb is not None and from_mav_type(hb.vehicle_type).vehicle_type == "multirotor"


class MissionPlanner:
    """The items -> the plan, and when to rebuild it (see the module docstring)."""

    def __init__(self, options: ParamRead | None = None):
        self.options = options
        self.start_item = -1            # the current item the plan was built from
        self.key = None

    @property
    def continue_after_land(self) -> bool:
        v = self.options.value_mps if self.options is not None else NAN
        return math.isfinite(v) and int(v) & MIS_OPTIONS_CONTINUE_AFTER_LAND != 0

    def build(self, items: list[MissionItem], hb, home, cruise_mps: float, start: int,
              current: int, t_s: float):
        """(PlanOut, home the items gave) of ``items`` from item ``start``, its active leg
        that of the current item ``current``."""
        p = legs_from_items(items, hb.flavour, home, cruise_mps, hovers=hovers(hb),
                            continue_after_land=self.continue_after_land, current_item=start)
        return PlanOut(t_s, "autopilot", p.legs, active_leg(p.legs, current), p.notes), p.home

    def outside(self, plan: PlanOut | None, items: list[MissionItem], current: int) -> bool:
        """True when the current item lies outside ``plan`` (past a landing that ended it,
        or before its start) and is a mission item: the plan must start there."""
        if plan is None or not plan.legs or current < 0 or \
                not any(it.seq == current for it in items):
            return False
        seqs = [leg.autopilot_item_index for leg in plan.legs]
        return current > max(seqs) or current < min(self.start_item, min(seqs))


def with_active_leg(plan: PlanOut, current: int, t_s: float) -> PlanOut | None:
    """``plan`` at ``t_s`` with the active leg of the current item ``current`` (elapsed 0: it
    has just become current; -1 if no leg is its), None if that is its active leg already."""
    idx = active_leg(plan.legs, current)
    if idx == plan.active_leg:
        return None
    return PlanOut(t_s, plan.name, plan.legs, idx, plan.notes, 0.0 if idx >= 0 else NAN)


def mission_diag(ms, plan: PlanOut | None, current: int, cruise_mps: float, cruise_read,
                 modes=None) -> DiagEntry:
    """The bridge's ``mission`` entry of /diagnostics (``ms``: its MissionDownload; ``modes``:
    its flight_mode.ModePlans: the mode, and what was published for it)."""
    flown = modes is None or modes.flying_mission
    mode = modes.mode.name if modes is not None and modes.mode.name else "unknown"
    sent = modes.published if modes is not None else None    # None: nothing to replace yet
    why = "; ".join(sent.notes) if sent is not None else "no plan sent"
    return DiagEntry("mission", LEVEL_ERROR if ms.state == "failed" else LEVEL_OK,
                     (ms.error or ms.state) + ("" if flown else f"; not flown ({mode}): {why}"),
                     {
                         "flight_mode": mode, "mission_flown": flown,
                         "items": len(ms.items), "legs": len(plan.legs) if plan else 0,
                         "downloads": ms.downloads, "failures": ms.failures,
                         "resends": ms.resends, "current_item": current,
                         "cruise_airspeed_mps": cruise_mps,
                         "cruise_parameter": (cruise_read.name if cruise_read else "") or "none",
                         "notes": "; ".join(plan.notes) if plan else ""})
