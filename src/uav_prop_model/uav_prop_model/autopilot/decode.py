"""MAVLink messages (pymavlink objects) -> dataclasses in SI units; "unknown" -> NaN.

Sentinels and units (MAVLink common.xml):

* ``BATTERY_STATUS``: ``voltages[]`` mV per cell, ``UINT16_MAX`` = no such cell / not
  measured (if only the pack voltage is known it is in cell 0; above 65.534 V cell 0 is
  65534 and cell 1 holds the rest, so the pack voltage is the sum of the valid cells);
  ``voltages_ext[]`` mV, 0 = not present; ``current_battery`` cA, -1 = not measured,
  **positive while discharging**; ``current_consumed`` mAh, -1 = unknown;
  ``battery_remaining`` %, -1 = unknown; ``temperature`` cdegC, INT16_MAX = unknown;
  ``time_remaining`` s, 0 = not provided.
* ``SYS_STATUS``: ``voltage_battery`` mV (UINT16_MAX unknown; 0 = no battery monitor, as
  ArduPilot and PX4 send it -> NaN too), ``current_battery`` cA (-1 unknown),
  ``battery_remaining`` % (-1 unknown). A cell of 0 mV in ``BATTERY_STATUS.voltages[]`` is
  not measured either. A sample with neither voltage nor current
  (:attr:`BatterySample.has_data` False) is "no battery data": the bridge does not publish
  it and counts it.
* ``VFR_HUD``: ``airspeed`` is the indicated/calibrated airspeed (MAVLink: "typically CAS or
  IAS"); :func:`true_airspeed_mps` turns it into true airspeed with the air density.
* ``GLOBAL_POSITION_INT``: degE7, mm AMSL, cm/s NED; ``HOME_POSITION``: degE7, mm AMSL.
* ``WIND_COV`` (PX4): wind towards north/east [m/s], ``var_horiz`` = sum of the north and
  east variances [m^2/s^2] (PX4 fills it so), NaN unknown. ``WIND`` (ArduPilot dialect):
  ``direction`` the wind comes FROM [deg], ``speed`` [m/s].
* ``SCALED_PRESSURE``: ``press_abs`` hPa, ``temperature`` cdegC -> density p / (R T).
* ``ALTITUDE``: ``altitude_amsl`` m (NaN unknown). ``EXTENDED_SYS_STATE``: ``landed_state``
  with the same numbers as ``uav_prop_msgs/NavigationState`` LANDED_*.

The model core and ``uav_prop_msgs`` count current positive while discharging, as MAVLink
does; the flip to ``sensor_msgs/BatteryState`` (negative discharging, the MAVROS convention)
happens only in ``ros/conversions.make_battery_state``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..propulsion.atmosphere import H_MAX_M, H_MIN_M, RHO0_KGPM3, density_kgpm3, gas_density_kgpm3

NAN = math.nan
UINT16_MAX = 65535
INT16_MAX = 32767

# MAV_AUTOPILOT
AUTOPILOT_ARDUPILOT = 3
AUTOPILOT_PX4 = 12
AUTOPILOT_INVALID = 8
# MAV_TYPE groups (enough to pick the cruise parameter)
MAV_TYPE_GCS = 6
MAV_TYPE_ONBOARD_CONTROLLER = 18
FIXED_WING_TYPES = frozenset({1, 19, 20, 21, 22, 23, 24, 25})   # plane and VTOLs
MAV_MODE_FLAG_SAFETY_ARMED = 128
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1


@dataclass(frozen=True)
class Heartbeat:
    system_id: int
    component_id: int
    autopilot: int            # MAV_AUTOPILOT
    vehicle_type: int         # MAV_TYPE
    armed: bool
    system_status: int        # MAV_STATE
    custom_mode: int = 0      # the autopilot's own mode number (.flight_mode)
    custom_mode_enabled: bool = False   # base_mode has MAV_MODE_FLAG_CUSTOM_MODE_ENABLED

    @property
    def is_autopilot(self) -> bool:
        return self.autopilot not in (AUTOPILOT_INVALID,) and self.vehicle_type not in (
            MAV_TYPE_GCS, MAV_TYPE_ONBOARD_CONTROLLER)

    @property
    def flavour(self) -> str:
        return {AUTOPILOT_PX4: "px4", AUTOPILOT_ARDUPILOT: "ardupilot"}.get(self.autopilot,
                                                                             "generic")

    @property
    def fixed_wing(self) -> bool:
        return self.vehicle_type in FIXED_WING_TYPES


@dataclass(frozen=True)
class BatterySample:
    battery_id: int           # BATTERY_STATUS id; -1 = from SYS_STATUS
    voltage_v: float
    current_a: float          # positive while discharging; NaN = not measured
    remaining: float          # [0..1]; NaN unknown
    consumed_ah: float
    temperature_c: float
    cell_voltages_v: tuple[float, ...] = ()
    time_remaining_s: float = NAN

    @property
    def has_data(self) -> bool:
        """A measured voltage or current (a remaining % alone is the autopilot's guess)."""
        return math.isfinite(self.voltage_v) or math.isfinite(self.current_a)


@dataclass(frozen=True)
class VfrHud:
    airspeed_mps: float       # as sent: indicated/calibrated
    ground_speed_mps: float
    altitude_m: float         # AMSL
    climb_rate_mps: float


@dataclass(frozen=True)
class GlobalPosition:
    latitude_deg: float
    longitude_deg: float
    altitude_m: float         # AMSL
    vn_mps: float
    ve_mps: float
    vd_mps: float

    @property
    def ground_speed_mps(self) -> float:
        return math.hypot(self.vn_mps, self.ve_mps)


@dataclass(frozen=True)
class Home:
    latitude_deg: float
    longitude_deg: float
    altitude_m: float


@dataclass(frozen=True)
class Wind:
    north_mps: float          # wind blowing towards north
    east_mps: float
    std_mps: float            # one sigma of each horizontal component; NaN unknown


@dataclass(frozen=True)
class Air:
    density_kgpm3: float


@dataclass(frozen=True)
class AltitudeAmsl:
    altitude_m: float


@dataclass(frozen=True)
class LandedState:
    state: int                # 0 unknown, 1 on ground, 2 in air, 3 takeoff, 4 landing


@dataclass(frozen=True)
class MissionCurrent:
    seq: int
    total: int                # -1 = not sent (MAVLink 1 message / old autopilot)


@dataclass(frozen=True)
class ParamValue:
    name: str
    value: float


def _f(v) -> float:
    v = float(v)
    return v if math.isfinite(v) else NAN


def _cells_mv(values, missing: int) -> list[float]:
    """The measured cells [mV]: ``missing`` and 0 (nothing connected) are not."""
    return [float(v) for v in (values or ()) if int(v) not in (missing, 0)]


def battery_status(m) -> BatterySample:
    cells = _cells_mv(m.voltages, UINT16_MAX)
    ext = _cells_mv(getattr(m, "voltages_ext", ()) or (), 0)
    cells_v = [c / 1000.0 for c in cells + ext]
    volt = sum(cells_v) if cells_v else NAN
    # per-cell only when several cells are listed, not a pack voltage split over two slots
    per_cell = tuple(cells_v) if len(cells_v) > 1 and max(cells_v) < 5.0 else ()
    cur = NAN if int(m.current_battery) == -1 else m.current_battery / 100.0
    rem = NAN if int(m.battery_remaining) < 0 else min(m.battery_remaining, 100) / 100.0
    used = NAN if int(m.current_consumed) < 0 else m.current_consumed / 1000.0
    temp = NAN if int(m.temperature) == INT16_MAX else m.temperature / 100.0
    trem = float(getattr(m, "time_remaining", 0) or 0)
    return BatterySample(int(m.id), volt, cur, rem, used, temp, per_cell,
                         trem if trem > 0 else NAN)


def sys_status(m) -> BatterySample:
    volt = NAN if int(m.voltage_battery) in (UINT16_MAX, 0) else m.voltage_battery / 1000.0
    cur = NAN if int(m.current_battery) == -1 else m.current_battery / 100.0
    rem = NAN if int(m.battery_remaining) < 0 else min(m.battery_remaining, 100) / 100.0
    return BatterySample(-1, volt, cur, rem, NAN, NAN)


def vfr_hud(m) -> VfrHud:
    return VfrHud(_f(m.airspeed), _f(m.groundspeed), _f(m.alt), _f(m.climb))


def global_position_int(m) -> GlobalPosition:
    return GlobalPosition(m.lat * 1e-7, m.lon * 1e-7, m.alt / 1000.0, m.vx / 100.0,
                          m.vy / 100.0, m.vz / 100.0)


def home_position(m) -> Home:
    return Home(m.latitude * 1e-7, m.longitude * 1e-7, m.altitude / 1000.0)


def wind_cov(m) -> Wind:
    var = _f(m.var_horiz)
    std = math.sqrt(var / 2.0) if var >= 0.0 else NAN
    return Wind(_f(m.wind_x), _f(m.wind_y), std)


def wind_ardupilot(m) -> Wind:
    d = math.radians(_f(m.direction))           # direction the wind comes from
    s = _f(m.speed)
    return Wind(-s * math.cos(d), -s * math.sin(d), NAN)


def baro_density_kgpm3(p_pa: float, t_k: float) -> float:
    """Air density [kg/m^3] of a barometer's pressure [Pa] and temperature [K]
    (:func:`~uav_prop_model.propulsion.atmosphere.gas_density_kgpm3`); NaN if the reading is
    not physical (p <= 0, T <= 150 K)."""
    return gas_density_kgpm3(p_pa, t_k) if p_pa > 0 and t_k > 150.0 else NAN


def scaled_pressure(m) -> Air:
    rho = baro_density_kgpm3(_f(m.press_abs) * 100.0, m.temperature / 100.0 + 273.15)
    return Air(rho if 0.05 < rho < 2.0 else NAN)


def altitude(m) -> AltitudeAmsl:
    return AltitudeAmsl(_f(m.altitude_amsl))


def extended_sys_state(m) -> LandedState:
    s = int(m.landed_state)
    return LandedState(s if 0 <= s <= 4 else 0)


def heartbeat(m) -> Heartbeat:
    return Heartbeat(int(m.get_srcSystem()), int(m.get_srcComponent()), int(m.autopilot),
                     int(m.type), bool(m.base_mode & MAV_MODE_FLAG_SAFETY_ARMED),
                     int(m.system_status), int(m.custom_mode),
                     bool(m.base_mode & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED))


def mission_current(m) -> MissionCurrent:
    """``total`` (MAVLink 2 extension): 0 = not supported -> -1; UINT16_MAX = no mission -> 0;
    it excludes a home item stored in the mission (ArduPilot)."""
    total = getattr(m, "total", None)
    total = -1 if total in (None, 0) else (0 if total == UINT16_MAX else int(total))
    return MissionCurrent(int(m.seq), total)


def param_value(m) -> ParamValue:
    name = m.param_id
    if isinstance(name, bytes):
        name = name.decode("ascii", "replace")
    return ParamValue(name.rstrip("\x00"), _f(m.param_value))


def true_airspeed_mps(indicated_mps: float, rho_kgpm3: float, altitude_m: float) -> float:
    """IAS/CAS (~ EAS at these speeds) -> TAS = EAS sqrt(rho0 / rho); the measured density if
    finite, else the ISA density at ``altitude_m``; NaN if neither is known."""
    rho = rho_kgpm3
    if not (rho > 0.0) and math.isfinite(altitude_m) and H_MIN_M <= altitude_m <= H_MAX_M:
        rho = density_kgpm3(altitude_m)
    if not (rho > 0.0) or not math.isfinite(indicated_mps):
        return NAN
    return indicated_mps * math.sqrt(RHO0_KGPM3 / rho)
