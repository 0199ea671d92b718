"""The vehicle type the autopilot says it flies (issue 23 item 2), and its check against the
configured aircraft's (:data:`uav_prop_model.aircraft_file.VEHICLE_TYPES`).

Three sources, one answer (:class:`AutopilotVehicle`: the type and where it was read):

* MAVLink ``HEARTBEAT.type`` (MAV_TYPE, common.xml): 1 fixed wing; 2 quadrotor, 3 coaxial,
  4 helicopter, 13 hexa-, 14 octo-, 15 tricopter, 29 dodeca-, 35 decarotor -> multirotor;
  19-25 the VTOL types -> vtol; anything else (a rover, a boat, a gimbal) -> not an
  aircraft type ('');
* PX4 ULog: the parameter ``MAV_TYPE`` (the same numbers), :func:`from_px4_params`;
* ArduPilot DataFlash: the firmware string of the ``MSG``/``VER`` records (``ArduCopter``,
  ``ArduPlane``, with ``Q_ENABLE`` 1 a QuadPlane: vtol), :func:`from_ardupilot`.

:func:`mismatch` is the one sentence used wherever a configured aircraft and the autopilot
disagree (the bridge's ``vehicle`` diagnostic, offline, report): never a silent choice.
:func:`vehicle_diag` is the bridge's ``vehicle`` diagnostic: the autopilot's type, the
configured aircraft's, WARN with both when they differ; for a multirotor it says that the
flight condition's airspeed is the ground speed (PX4 sends VFR_HUD.airspeed = ground speed
for multicopters; the bridge keeps publishing it). ROS-free.
"""
from __future__ import annotations

from ..assumptions import AutopilotVehicle, mismatch
from ..estimation.input_checks import LEVEL_OK, LEVEL_WARN, DiagEntry

__all__ = ["AutopilotVehicle", "from_mav_type", "from_px4_params", "from_ardupilot",
           "mismatch", "vehicle_diag", "MAV_TYPE_NAMES", "GROUND_SPEED_NOTE"]

GROUND_SPEED_NOTE = "multirotor: airspeed is the ground speed"

MAV_TYPE_NAMES = {1: "fixed wing", 2: "quadrotor", 3: "coaxial", 4: "helicopter",
                  13: "hexarotor", 14: "octorotor", 15: "tricopter", 29: "dodecarotor",
                  35: "decarotor", 19: "VTOL tailsitter duorotor",
                  20: "VTOL tailsitter quadrotor", 21: "VTOL tiltrotor",
                  22: "VTOL fixed rotor", 23: "VTOL tailsitter", 24: "VTOL tiltwing",
                  25: "VTOL"}
_MULTIROTOR = frozenset({2, 3, 4, 13, 14, 15, 29, 35})
_VTOL = frozenset(range(19, 26))


def _kind(mav_type: int) -> str:
    if mav_type == 1:
        return "fixed_wing"
    if mav_type in _MULTIROTOR:
        return "multirotor"
    return "vtol" if mav_type in _VTOL else ""


def from_mav_type(mav_type: int, where: str = "HEARTBEAT type") -> AutopilotVehicle:
    """The vehicle of a MAV_TYPE number (module docstring)."""
    n = int(mav_type)
    name = MAV_TYPE_NAMES.get(n, "not an aircraft type here")
    return AutopilotVehicle(_kind(n), f"{where} {n} ({name})")


def from_px4_params(params: dict) -> AutopilotVehicle | None:
    """PX4 ULog initial parameters -> the vehicle (None: no ``MAV_TYPE`` in the log)."""
    if "MAV_TYPE" not in params:
        return None
    return from_mav_type(int(params["MAV_TYPE"]), "PX4 parameter MAV_TYPE")


def from_ardupilot(firmware: str, params: dict | None = None) -> AutopilotVehicle | None:
    """An ArduPilot firmware string (``ArduCopter V4.3.6 (...)``) and its parameters -> the
    vehicle (None: not a firmware string)."""
    params = params or {}
    fw = firmware.strip().split(" ")[0] if firmware else ""
    frame = params.get("FRAME_CLASS")
    extra = f", FRAME_CLASS {int(frame)}" if frame is not None else ""
    if fw in ("ArduCopter", "APM:Copter"):
        return AutopilotVehicle("multirotor", f"ArduPilot firmware {fw}{extra}")
    if fw in ("ArduPlane", "APM:Plane"):
        if float(params.get("Q_ENABLE", 0)) > 0:
            return AutopilotVehicle("vtol", f"ArduPilot firmware {fw}, Q_ENABLE 1 (QuadPlane)")
        return AutopilotVehicle("fixed_wing", f"ArduPilot firmware {fw}")
    if fw.startswith("Ardu") or fw.startswith("APM:"):
        return AutopilotVehicle("", f"ArduPilot firmware {fw}: not an aircraft")
    return None


def vehicle_diag(mav_type: int | None, aircraft: str, aircraft_type: str) -> DiagEntry:
    """The bridge's ``vehicle`` entry of /diagnostics (module docstring); ``mav_type`` of
    the autopilot's HEARTBEAT (None: none yet)."""
    values = {"aircraft": aircraft or "none", "aircraft_vehicle_type": aircraft_type or "none"}
    if mav_type is None:
        return DiagEntry("vehicle", LEVEL_OK, "no autopilot heartbeat yet",
                         {**values, "vehicle_type": "unknown", "mav_type": -1})
    ap = from_mav_type(mav_type)
    bad = mismatch(aircraft, aircraft_type, ap)
    ground = ap.vehicle_type == "multirotor"
    msg = bad or (f"{ap.text()}" + (f"; aircraft {aircraft} ({aircraft_type})"
                                    if aircraft else ""))
    return DiagEntry("vehicle", LEVEL_WARN if bad else LEVEL_OK,
                     msg + (f"; {GROUND_SPEED_NOTE}" if ground else ""), {
                         **values, "vehicle_type": ap.vehicle_type or "unknown",
                         "mav_type": int(mav_type), "source": ap.source,
                         "airspeed_is_ground_speed": ground})
