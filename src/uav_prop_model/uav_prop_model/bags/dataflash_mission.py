"""The mission of an ArduPilot DataFlash log from its ``CMD`` records (ROS-free).

ArduPilot writes ``CMD`` records for two things:

* the mission itself, item 0 (home) to ``CTot - 1`` in order, in one burst: at log start and
  after every upload;
* each command the autopilot *starts* in AUTO (``ModeAuto::start_command`` /
  ``Plane::start_command`` log it with ``Write_Mission_Cmd`` when ``LOG_BITMASK`` has CMD):
  the mission's current item, as ``MISSION_CURRENT`` says it over MAVLink.

:class:`DataflashMission` tells them apart -- a record with ``CNum`` 0 starts the mission
again, the next numbers in order continue it until ``CTot`` items are there; any other record
is a started command -- and gives the plan as the live bridge does
(:mod:`~uav_prop_model.autopilot.bridge_plan`): built when the mission is complete, from
the current item if one was started; its active leg moved (elapsed 0) when a started command
is another leg's; built again from the current item when that lies outside the plan (past a
landing that ended it: :meth:`~uav_prop_model.autopilot.bridge_plan.MissionPlanner.outside`).
The ``MODE`` records (``Mode``: the custom mode number) and ``ARM`` records (``ArmState``) say
whether the mission is being flown: in another mode the plan of that mode is published instead
(a return home, a landing here, or none: :mod:`~uav_prop_model.autopilot.flight_mode`), and the
mission again when AUTO is back.
"""
from __future__ import annotations

from ..autopilot.bridge_plan import MissionPlanner, PlanOut, with_active_leg
from ..autopilot.flight_mode import ModePlans, flight_mode
from ..autopilot.mission_legs import active_leg, legs_from_items
from ..autopilot.mission_sync import MissionItem

__all__ = ["DataflashMission", "dataflash_plan_builder"]


class DataflashMission:
    """See the module docstring. ``plans`` of :meth:`on_cmd` are to be published."""

    def __init__(self):
        self.items: dict[int, MissionItem] = {}
        self.current_item = -1        # the last command started in AUTO (-1: none yet)
        self.started = 0              # started commands seen
        self.plan: PlanOut | None = None
        self._next = -1               # the CNum that continues the mission's burst (-1: none)
        self._planner = MissionPlanner()   # when a started command lies outside the plan
        self.modes = ModePlans()           # the plan of the autopilot's mode
        self.modes_seen: list[str] = []    # the MODE records' modes, in order (once each)

    def on_mode(self, kind: str, t_s: float, g: dict, firmware: str, here, home,
                cruise_mps: float) -> list[PlanOut]:
        """A MODE or ARM record: the plans to publish (:class:`ModePlans`)."""
        modes, copter = self.modes, firmware.startswith("ArduCopter")
        mode, armed = modes.mode, modes.armed
        if kind == "ARM":
            armed = bool(int(g["ArmState"]))
        else:
            mode = flight_mode("ardupilot", firmware.startswith("ArduPlane"), int(g["Mode"]))
            if mode.name not in self.modes_seen:
                self.modes_seen.append(mode.name)
        return modes.on_mode(mode, armed, t_s, here, home, cruise_mps, copter)

    def on_cmd(self, t_s: float, g: dict, build) -> list[PlanOut]:
        """One CMD record (``g``: its fields); ``build(items, current_item)`` makes the plan
        (:func:`~uav_prop_model.autopilot.mission_legs.legs_from_items` with the log's
        home, cruise speed and vehicle). Returns the plans to publish."""
        n, total = int(g["CNum"]), int(g.get("CTot", 0))
        if n == 0 or n == self._next:              # the mission, item by item
            if n == 0:
                self.items = {}
            self.items[n] = MissionItem(
                n, int(g.get("Frame", 3)), int(g["CId"]), 0, 1, float(g["Prm1"]),
                float(g["Prm2"]), float(g["Prm3"]), float(g["Prm4"]), float(g["Lat"]),
                float(g["Lng"]), float(g["Alt"]))
            self._next = n + 1
            if len(self.items) < max(total, 1):
                return []
            self._next = -1
            return self.modes.mission(self._build(t_s, build, self.current_item))
        self.current_item, self.started = n, self.started + 1
        if self.plan is None:
            return []
        if self._planner.outside(self.plan, list(self.items.values()), n):
            return self.modes.mission(self._build(t_s, build, n))   # outside: it starts here
        moved = with_active_leg(self.plan, n, t_s)
        if moved is None:
            return []
        self.plan = moved
        return self.modes.mission(moved)

    def _build(self, t_s: float, build, start: int) -> PlanOut:
        self._planner.start_item = start
        pl = build(list(self.items.values()), start)
        self.plan = PlanOut(t_s, "autopilot", pl.legs, active_leg(pl.legs, self.current_item),
                            pl.notes)
        return self.plan


def dataflash_plan_builder(home, cruise_mps: float, hovers: bool, continue_after_land: bool):
    """``build`` for :meth:`DataflashMission.on_cmd`: the items as ArduPilot flies them."""
    def build(items, current_item):
        return legs_from_items(items, "ardupilot", home, cruise_mps, hovers=hovers,
                               continue_after_land=continue_after_land,
                               current_item=current_item)
    return build
