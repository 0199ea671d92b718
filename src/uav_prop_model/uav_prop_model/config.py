"""Loading validated parameter sets from YAML files.

Every component declares its parameters as a table of :class:`ParamSpec` (name, unit,
allowed range, description). :func:`load_params` reads one YAML file, checks that every
required key is present, numeric, finite and inside its range, and raises
:class:`ConfigError` naming the file, the key and the allowed range otherwise.
"""
from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Mapping

import yaml


class ConfigError(ValueError):
    """A parameter file is missing, unreadable, or holds a missing/out-of-range value."""


@dataclass(frozen=True)
class ParamSpec:
    """One numeric parameter: its unit, inclusive allowed range and meaning."""

    unit: str
    min: float
    max: float
    description: str
    default: float | None = None  # None: the key is required

    def range_text(self) -> str:
        return f"[{self.min:g}, {self.max:g}] {self.unit}".rstrip()


def spec_field(unit: str, lo: float, hi: float, default: float, description: str):
    """A settings-dataclass field declared once: its default, and (in the field's metadata)
    the :class:`ParamSpec` with unit, allowed range and meaning; the field's annotation is
    its type (int or float). :func:`specs_of` collects them, :func:`config_from_values`
    builds the dataclass from validated values."""
    return field(default=default,
                 metadata={"spec": ParamSpec(unit, lo, hi, description, default)})


def specs_of(cls) -> dict[str, ParamSpec]:
    """{name: ParamSpec} of the :func:`spec_field` fields of a settings dataclass (in order)."""
    return {f.name: f.metadata["spec"] for f in fields(cls) if "spec" in f.metadata}


def required(specs: Mapping[str, ParamSpec]) -> dict[str, ParamSpec]:
    """The same specs with no defaults: a file read with them must give every key."""
    return {k: replace(s, default=None) for k, s in specs.items()}


def config_from_values(cls, values: Mapping[str, float], source: str):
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
                                  f"{f.metadata['spec'].range_text()}")
            v = int(v)
        out[f.name] = v
    return cls(**out)


def read_yaml(path: str | os.PathLike) -> dict[str, Any]:
    """Read a YAML mapping, raising ConfigError (not a yaml traceback) on any problem."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read parameter file ({exc.strerror})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML ({exc})") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping of parameters at the top level")
    return data


_FLOAT_RE = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+$")


def _yaml11_number(raw: Any) -> Any:
    """PyYAML (YAML 1.1) reads ``2.64e4`` (no sign in the exponent) as a string: accept it."""
    if isinstance(raw, str) and _FLOAT_RE.match(raw.strip()):
        return float(raw)
    return raw


def validate_params(values: Mapping[str, Any], specs: Mapping[str, ParamSpec],
                    source: str = "<parameters>") -> dict[str, float]:
    """Check ``values`` against ``specs``; return a dict of floats (defaults filled in).

    Unknown keys are rejected too, so a typo does not silently fall back to a default.
    """
    unknown = sorted(set(values) - set(specs))
    if unknown:
        raise ConfigError(f"{source}: unknown key(s) {unknown}; known keys: {sorted(specs)}")
    out: dict[str, float] = {}
    for key, spec in specs.items():
        if key not in values or values[key] is None:
            if spec.default is None:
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


def load_params(path: str | os.PathLike, specs: Mapping[str, ParamSpec],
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


def config_dir() -> Path:
    """Directory holding the YAML parameter files.

    Order: ``$UAV_PROP_CONFIG_DIR``; the repository's ``config/`` when running from a source
    checkout; the installed ``share/uav_prop_model/config`` (ament index) otherwise.
    """
    env = os.environ.get("UAV_PROP_CONFIG_DIR")
    if env:
        return Path(env)
    here = Path(__file__).resolve()
    for parent in here.parents:
        candidate = parent / "config"
        if (candidate / "missions").is_dir() or (candidate / "battery.yaml").exists():
            return candidate
    prefix = os.environ.get("AMENT_PREFIX_PATH", "")
    for root in prefix.split(os.pathsep):
        candidate = Path(root) / "share" / "uav_prop_model" / "config"
        if candidate.is_dir():
            return candidate
    raise ConfigError("cannot find the uav_prop config directory; set UAV_PROP_CONFIG_DIR")


def data_dir() -> Path:
    """Directory of the data files shipped inside the Python package (propeller tables)."""
    return Path(__file__).resolve().parent / "data"
