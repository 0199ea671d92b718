"""Node parameter tables, ROS-free: one :class:`Param` per parameter (default, meaning, unit,
range) and the checks every processor runs on its parameters, with or without a node.

The tables (``PARAMS``) of the processors in :mod:`uav_prop_model.estimation` and of the
nodes are made of these; :mod:`uav_prop_model.ros.params` declares them on a ROS node (with
a ``ParameterDescriptor`` from :meth:`Param.range_text`), ``tools.params_files`` writes the
documented YAML from them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

__all__ = ["Param", "ParameterError", "check_value", "validate_all"]


class ParameterError(ValueError):
    """A node parameter is missing, of the wrong type or outside its allowed range."""


@dataclass(frozen=True)
class Param:
    """One node parameter: default (its Python type fixes the ROS type), meaning and range."""

    default: Any
    description: str
    unit: str = ""
    min: float | None = None
    max: float | None = None
    allow_nan: bool = False          # NaN is a legal value (a sentinel such as "from voltage")
    choices: tuple[str, ...] = ()    # for string parameters
    dynamic: bool = False            # may be changed at runtime (validated by the node)

    def range_text(self) -> str:
        if self.choices:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        if self.min is None and self.max is None:
            return "any value" if not isinstance(self.default, float) else "any finite value"
        lo = "-inf" if self.min is None else f"{self.min:g}"
        hi = "inf" if self.max is None else f"{self.max:g}"
        txt = f"[{lo}, {hi}]" + (f" {self.unit}" if self.unit and self.unit != "-" else "")
        return txt + (" or NaN" if self.allow_nan else "")


def check_value(node_name: str, name: str, spec: Param, value: Any) -> Any:
    """Validate one value against its spec (also used by processors built without a node)."""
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
                 values: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Defaults overlaid with ``values``, each checked; unknown keys rejected."""
    values = dict(values or {})
    unknown = sorted(set(values) - set(specs) - {"use_sim_time"})
    if unknown:
        raise ParameterError(f"{node_name}: unknown parameter(s) {unknown}; known: "
                             f"{sorted(specs)}")
    return {k: check_value(node_name, k, s, values.get(k, s.default)) for k, s in specs.items()}
