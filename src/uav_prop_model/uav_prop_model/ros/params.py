"""Node parameters declared up front, with descriptors, ranges and clear start-up errors.

Each node module has a table ``PARAMS: dict[str, Param]``. :func:`declare_all` declares every
entry on the node with a ``ParameterDescriptor`` (description with unit, a
``floating_point_range``/``integer_range`` where one applies) and returns the values as a dict;
an invalid value raises :class:`ParameterError` whose text names the node, the key and the
allowed range. :func:`run_node` turns that (and :class:`~uav_prop_model.config.ConfigError`)
into a one-line message on stderr and exit status 2 instead of a traceback.

:func:`read_params_file` reads the standard ROS 2 parameter YAML
(``node_name: {ros__parameters: {...}}``, ``/**`` wildcard accepted) for the in-process graph.
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import ParameterException

from ..config import ConfigError, read_yaml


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

    def descriptor(self, name: str) -> ParameterDescriptor:
        unit = f" [{self.unit}]" if self.unit else ""
        d = ParameterDescriptor(name=name, description=self.description + unit,
                                additional_constraints=self.range_text(),
                                read_only=not self.dynamic)
        if not self.allow_nan and self.min is not None and self.max is not None:
            if isinstance(self.default, bool):
                pass
            elif isinstance(self.default, int):
                d.integer_range = [IntegerRange(from_value=int(self.min), to_value=int(self.max),
                                                step=0)]
            elif isinstance(self.default, float):
                d.floating_point_range = [FloatingPointRange(from_value=float(self.min),
                                                             to_value=float(self.max), step=0.0)]
        return d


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


def declare_all(node, specs: Mapping[str, Param]) -> dict[str, Any]:
    """Declare every parameter of ``specs`` on ``node``; return {name: value}."""
    node_name = node.get_fully_qualified_name()
    out: dict[str, Any] = {}
    for name, spec in specs.items():
        try:
            p = node.declare_parameter(name, spec.default, spec.descriptor(name))
        except ParameterException as exc:
            raise ParameterError(f"{node_name}: parameter '{name}' rejected ({_reason(exc)}); "
                                 f"allowed {spec.range_text()} ({spec.description}); "
                                 f"type {type(spec.default).__name__}") from None
        out[name] = check_value(node_name, name, spec, p.value)
    check_overrides(node, specs)
    return out


_BUILTIN = {"use_sim_time", "start_type_description_service"}


def _params_files(argv) -> list[str]:
    """The ``--params-file`` arguments after ``--ros-args`` in ``argv``."""
    out, ros = [], False
    for k, a in enumerate(argv):
        if a == "--ros-args":
            ros = True
        elif ros and a == "--params-file" and k + 1 < len(argv):
            out.append(argv[k + 1])
    return out


def _file_keys(path: str) -> dict[str, set[str]]:
    """{section: parameter names (nested mappings dotted)} of a ROS 2 params file."""
    def flat(d, pre=""):
        for k, v in d.items():
            if isinstance(v, dict):
                yield from flat(v, f"{pre}{k}.")
            else:
                yield f"{pre}{k}"
    out = {}
    for sect, body in (read_yaml(path) or {}).items():
        params = body.get("ros__parameters") if isinstance(body, dict) else None
        if isinstance(params, dict):
            out[str(sect)] = set(flat(params))
    return out


def check_overrides(node, specs: Mapping[str, Any], argv: list[str] | None = None) -> None:
    """Refuse parameter names given to ``node`` (params file, ``-p``, launch) that it does
    not declare -- a typo such as ``reserve_sco`` would otherwise be ignored silently by
    rclpy. The error names the file and key; a key in a ``/**`` section (shared by several
    nodes) is only warned about."""
    given = set(getattr(node, "_parameter_overrides", {}) or {})
    unknown = {n for n in given - set(specs) - _BUILTIN if not n.startswith("qos_overrides.")}
    if not unknown:
        return
    where: dict[str, str] = {}
    shared: set[str] = set()
    for path in _params_files(sys.argv if argv is None else argv):
        try:
            sections = _file_keys(path)
        except (ConfigError, OSError, AttributeError):
            continue
        for sect, keys in sections.items():
            for k in keys & unknown:
                if sect == "/**":
                    shared.add(k)
                else:
                    where.setdefault(k, f"{path} [{sect}]")
    hard = sorted(unknown - (shared - set(where)))
    name = node.get_fully_qualified_name()
    if hard:
        raise ParameterError(
            f"{name}: unknown parameter(s) " + ", ".join(
                f"'{k}' ({where.get(k, 'command line / launch')})" for k in hard) +
            f"; known: {sorted(specs)}")
    node.get_logger().warning(f"{name}: parameter(s) {sorted(unknown)} of a '/**' section "
                              "are not parameters of this node: ignored")


def _reason(exc: Exception) -> str:
    text = str(exc).strip()
    return text.split(". Reason: ")[-1] if ". Reason: " in text else text


def read_params_file(path: str | Path, node_name: str) -> dict[str, Any]:
    """``ros__parameters`` of ``node_name`` (or ``/**``) in a standard ROS 2 params YAML."""
    data = read_yaml(path)
    out: dict[str, Any] = {}
    for key in ("/**", node_name, "/" + node_name):
        sect = data.get(key)
        if isinstance(sect, dict):
            params = sect.get("ros__parameters")
            if not isinstance(params, dict):
                raise ConfigError(f"{path}: section '{key}' has no 'ros__parameters' mapping")
            out.update(params)
    return out


def run_node(make_node: Callable[..., Any], args: list[str] | None = None) -> int:
    """``main`` of a console script: init, build, spin, and turn start-up errors into exit 2."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    rclpy.init(args=args)
    node = None
    try:
        node = make_node()
        rclpy.spin(node)
    except (ParameterError, ConfigError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0
