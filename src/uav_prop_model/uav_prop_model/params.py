"""Parameters, declared once: one :class:`Param` per parameter (default -- its Python type is
the parameter's type --, meaning, unit, range, choices, whether NaN is legal, whether it may
change at runtime), ROS-free.

Everything else comes from these declarations:

* node tables (``PARAMS`` of the processors in :mod:`uav_prop_model.estimation` and of the
  nodes): :func:`validate_all` checks a node's values and returns a frozen :class:`Settings`;
  :mod:`uav_prop_model.ros.params` declares them on a ROS node with a
  ``ParameterDescriptor``, :mod:`uav_prop_model.ros.validation` checks runtime changes
  (only ``runtime_changeable`` ones pass) and the processors' ``set_params`` apply them
  (:func:`changed_at_runtime`);
* settings dataclasses (the filters', the forecast's): each field is a :func:`setting`,
  :func:`params_of` gives their table, :func:`dataclass_from_values` builds the dataclass;
* parameter files (battery, aircraft, propeller, ...): :func:`load_params` reads one YAML
  file and checks it with :func:`validate_params` (every key numeric, finite, in range;
  a key declared with default :data:`REQUIRED` must be given), raising
  :class:`~uav_prop_model.config.ConfigError` with file, key and range;
* the documented files: ``python -m uav_prop_model.cli.params_files`` writes the
  ``config/*.yaml`` defaults and ``docs/parameters.md`` from them.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Iterator, Mapping

from .config import ConfigError, read_yaml

__all__ = ["Param", "REQUIRED", "ParameterError", "Settings", "check_value", "validate_all",
           "read_only_at_runtime", "changed_at_runtime", "setting", "params_of", "dataclass_from_values",
           "validate_params", "load_params"]


class ParameterError(ValueError):
    """A node parameter is missing, of the wrong type or outside its allowed range."""


class _Required:
    """The default of a parameter-file key that must be given (no default)."""

    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED: Any = _Required()


@dataclass(frozen=True)
class Param:
    """One parameter: default (its Python type fixes the type), meaning, unit and range."""

    default: Any
    description: str
    unit: str = ""
    min: float | None = None
    max: float | None = None
    allow_nan: bool = False          # NaN is a legal value (a sentinel such as "from voltage")
    choices: tuple[str, ...] = ()    # for string parameters
    runtime_changeable: bool = False  # may be changed on a running node (ros.validation)

    def range_text(self) -> str:
        if self.choices:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        if self.min is None and self.max is None:
            return "any value" if not isinstance(self.default, float) else "any finite value"
        lo = "-inf" if self.min is None else f"{self.min:g}"
        hi = "inf" if self.max is None else f"{self.max:g}"
        txt = f"[{lo}, {hi}]" + (f" {self.unit}" if self.unit and self.unit != "-" else "")
        return txt + (" or NaN" if self.allow_nan else "")


class Settings(Mapping):
    """Validated parameter values of one table, frozen: ``settings.max_dt_s``; a Mapping too,
    for code that walks a table's keys (``settings[k] for k in TABLE``), never for a name
    written out. :meth:`replace` gives a changed copy. The values have the types of their
    :class:`Param` (checked by :func:`validate_all`)."""

    __slots__ = ("_values",)

    def __init__(self, values: Mapping[str, Any]):
        object.__setattr__(self, "_values", dict(values))

    def __getattr__(self, name: str) -> Any:
        try:
            return object.__getattribute__(self, "_values")[name]
        except KeyError:
            raise AttributeError(f"no parameter '{name}'") from None

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError("Settings are frozen; use replace()")

    def __getitem__(self, name: str) -> Any:
        return self._values[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    def __repr__(self) -> str:
        return f"Settings({self._values!r})"

    def __reduce__(self):
        return Settings, (self._values,)

    def replace(self, **changes: Any) -> "Settings":
        return Settings({**self._values, **changes})


def check_value(node_name: str, name: str, spec: Param, value: Any) -> Any:
    """Validate one value against its spec: the one check behind :func:`validate_all`, the
    ROS declarations, runtime changes and ``-p`` overrides."""
    where = f"{node_name}: parameter '{name}'"
    want = type(spec.default)
    if want is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if not isinstance(value, want) or (want is not bool and isinstance(value, bool)):
        raise ParameterError(f"{where} = {value!r} must be a {want.__name__} "
                             f"({spec.description}); allowed {spec.range_text()}")
    if spec.choices and value not in spec.choices:
        raise ParameterError(f"{where} = {value!r} is not allowed; allowed {spec.range_text()}")
    if want is float:
        if math.isnan(value):
            if not spec.allow_nan:
                raise ParameterError(f"{where} = NaN is not allowed; allowed {spec.range_text()}")
            return value
        if not math.isfinite(value) and (spec.min is not None or spec.max is not None):
            raise ParameterError(f"{where} = {value!r} must be finite; allowed "
                                 f"{spec.range_text()}")
    if want in (int, float):
        if (spec.min is not None and value < spec.min) or (spec.max is not None and
                                                          value > spec.max):
            raise ParameterError(f"{where} = {value!r} is outside the allowed range "
                                 f"{spec.range_text()} ({spec.description})")
    return value


def validate_all(node_name: str, specs: Mapping[str, Param],
                 values: Mapping[str, Any] | None = None) -> Settings:
    """Defaults overlaid with ``values``, each checked; unknown keys rejected."""
    values = dict(values or {})
    unknown = sorted(set(values) - set(specs) - {"use_sim_time"})
    if unknown:
        raise ParameterError(f"{node_name}: unknown parameter(s) {unknown}; known: "
                             f"{sorted(specs)}")
    return Settings({k: check_value(node_name, k, s, values.get(k, s.default))
                     for k, s in specs.items()})


def read_only_at_runtime(specs: Mapping[str, Param], names) -> list[str]:
    """The names among ``names`` that may not change on a running node (not declared
    ``runtime_changeable``, or not declared at all)."""
    return [n for n in names if n not in specs or not specs[n].runtime_changeable]


def changed_at_runtime(node_name: str, specs: Mapping[str, Param], current: Mapping[str, Any],
                       changes: Mapping[str, Any]) -> Settings:
    """``current`` with the runtime ``changes`` applied and checked (a processor's
    ``set_params``); ParameterError if one may not change at runtime or a value is invalid."""
    bad = read_only_at_runtime(specs, changes)
    if bad:
        raise ParameterError(f"{node_name}: {bad} read-only at runtime; restart the node")
    return validate_all(node_name, specs, {**current, **changes})


# ----------------------------------------------------------------------------- dataclasses
def setting(*args: Any, **kwargs: Any):
    """A settings-dataclass field declared once: ``setting(default, description, unit, min,
    max, ...)`` takes :class:`Param`'s arguments; the field gets the default, its metadata
    the Param (:func:`params_of`)."""
    param = Param(*args, **kwargs)
    return field(default=param.default, metadata={"param": param})


def params_of(cls) -> dict[str, Param]:
    """{name: Param} of the :func:`setting` fields of a settings dataclass (in order)."""
    return {f.name: f.metadata["param"] for f in fields(cls) if "param" in f.metadata}


def dataclass_from_values(cls, values: Mapping[str, float], source: str):
    """The settings dataclass ``cls`` from validated values (:func:`validate_params`): an
    int field must get an integral value (ConfigError naming ``source``, key, range)."""
    out: dict[str, Any] = {}
    for f in fields(cls):
        if f.name not in values:
            continue
        v = values[f.name]
        if f.type in (int, "int"):
            if v != int(v):
                raise ConfigError(f"{source}: key '{f.name}' = {v!r} must be an integer in "
                                  f"{f.metadata['param'].range_text()}")
            v = int(v)
        out[f.name] = v
    return cls(**out)


# ----------------------------------------------------------------------------- files
_FLOAT_RE = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+$")


def _yaml11_number(raw: Any) -> Any:
    """PyYAML (YAML 1.1) reads ``2.64e4`` (no sign in the exponent) as a string: accept it."""
    if isinstance(raw, str) and _FLOAT_RE.match(raw.strip()):
        return float(raw)
    return raw


def validate_params(values: Mapping[str, Any], specs: Mapping[str, Param],
                    source: str = "<parameters>") -> dict[str, float]:
    """Check the numbers of a parameter file against ``specs``; return a dict of floats
    (defaults filled in). Unknown keys are rejected too, so a typo does not silently fall
    back to a default."""
    unknown = sorted(set(values) - set(specs))
    if unknown:
        raise ConfigError(f"{source}: unknown key(s) {unknown}; known keys: {sorted(specs)}")
    out: dict[str, float] = {}
    for key, spec in specs.items():
        if key not in values or values[key] is None:
            if spec.default is REQUIRED:
                raise ConfigError(
                    f"{source}: missing required key '{key}' ({spec.description}), "
                    f"allowed range {spec.range_text()}")
            out[key] = float(spec.default)
            continue
        raw = _yaml11_number(values[key])
        if isinstance(raw, bool) or not isinstance(raw, (int, float)):
            raise ConfigError(f"{source}: key '{key}' must be a number in {spec.range_text()}, "
                              f"got {raw!r}")
        val = float(raw)
        if not math.isfinite(val) or not (spec.min <= val <= spec.max):
            raise ConfigError(f"{source}: key '{key}' = {raw!r} is outside the allowed range "
                              f"{spec.range_text()} ({spec.description})")
        out[key] = val
    return out


def load_params(path: str | Path, specs: Mapping[str, Param],
                section: str | None = None) -> dict[str, float]:
    """Load and validate the numeric parameters of one YAML file (optionally one sub-mapping)."""
    data = read_yaml(path)
    source = str(path)
    if section is not None:
        if section not in data or not isinstance(data[section], dict):
            raise ConfigError(f"{path}: missing section '{section}'")
        other = sorted(str(k) for k in data if k != section)
        if other:   # a misspelt or misplaced section is not silently ignored
            raise ConfigError(f"{path}: unknown top-level key(s) {other}; this file holds "
                              f"only the '{section}' section")
        data = data[section]
        source = f"{path} [{section}]"
    return validate_params(data, specs, source)
