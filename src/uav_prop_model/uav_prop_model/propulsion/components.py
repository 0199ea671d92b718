"""The components of an aircraft file's sections, by what the owner wrote (issue 23).

* ``propeller``: ``{uiuc: NAME}`` a measured UIUC table shipped in ``data/propellers/NAME``
  (:class:`.propeller.Propeller`; ``diameter_m`` defaults to the name's ``DxP`` inches),
  ``{data_dir: ...}`` the same in the older propeller-file form, or ``{diameter_m, pitch_m}``
  the generic BEMT propeller (:class:`.generic_propeller.GenericPropeller`);
* ``motor``: ``{kv_rpm_per_v, resistance_ohm, no_load_current_a}`` a Kv motor
  (:class:`.kv_motor.KvMotor`), or ``v1_v_per_rpm .. i3_a`` the paper's fit
  (:class:`.motor.MotorFit`);
* ``esc``: ``{efficiency}`` a constant-efficiency ESC, or ``ri_esc_ohm, ptf_v,
  max_current_a`` the paper's eq. 11 (:class:`.esc.Esc`).

Every key is checked against its model's table (ConfigError naming the source and key).
"""
from __future__ import annotations

import re

from ..config import ConfigError, data_dir
from ..params import validate_params
from .esc import CONSTANT_ESC_PARAMS, ESC_PARAMS, ConstantEfficiencyEsc, Esc
from .generic_propeller import GENERIC_PROPELLER_PARAMS, GenericPropeller
from .kv_motor import KV_MOTOR_PARAMS, KvMotor
from .motor import MOTOR_PARAMS, MotorFit
from .propeller import PROPELLER_PARAMS, Propeller

__all__ = ["propeller_from_section", "motor_from_section", "esc_from_section"]

_INCH_M = 0.0254
_UIUC_DEFAULTS = {"rpm_min": 1000.0, "rpm_max": 9000.0}


def _need(values: dict, src: str, what: str) -> None:
    if not values:
        raise ConfigError(f"{src}: missing section ({what})")


def propeller_from_section(values: dict, src: str):
    """The propeller of a section (module docstring)."""
    _need(values, src, "a propeller: {uiuc: NAME} or {diameter_m, pitch_m}")
    raw = dict(values)
    if "data_dir" in raw:
        return Propeller.from_mapping(raw, src)
    if "uiuc" in raw:
        name = str(raw.pop("uiuc"))
        directory = data_dir() / "propellers" / name
        if not directory.is_dir():
            raise ConfigError(f"{src}: key 'uiuc': no UIUC table {name!r} in "
                              f"{directory.parent}")
        m = re.search(r"(\d+(?:\.\d+)?)x(\d+(?:\.\d+)?)", name)
        if "diameter_m" not in raw and m:
            raw["diameter_m"] = float(m.group(1)) * _INCH_M
        p = validate_params({**_UIUC_DEFAULTS, **raw}, PROPELLER_PARAMS, src)
        return Propeller.from_uiuc_dir(directory, p["diameter_m"], name, p["rpm_min"],
                                       p["rpm_max"])
    p = validate_params(raw, GENERIC_PROPELLER_PARAMS, src)
    return GenericPropeller.from_geometry(p["diameter_m"], p["pitch_m"], p["blade_count"],
                                          p["rpm_min"], p["rpm_max"])


def motor_from_section(values: dict, src: str):
    """A Kv motor when the section has ``kv_rpm_per_v``, else the paper's fit."""
    _need(values, src, "a motor: {kv_rpm_per_v, resistance_ohm, no_load_current_a}")
    if "kv_rpm_per_v" in values:
        return KvMotor(**validate_params(values, KV_MOTOR_PARAMS, src))
    return MotorFit(**validate_params(values, MOTOR_PARAMS, src))


def esc_from_section(values: dict, src: str):
    """A constant-efficiency ESC when the section has ``efficiency``, else eq. 11."""
    _need(values, src, "an ESC: {efficiency} or {ri_esc_ohm, ptf_v, max_current_a}")
    if "efficiency" in values:
        return ConstantEfficiencyEsc(**validate_params(values, CONSTANT_ESC_PARAMS, src))
    return Esc(**validate_params(values, ESC_PARAMS, src))
