"""Node parameters declared up front, with descriptors, ranges and clear start-up errors.

Each node module has a table ``PARAMS: dict[str, Param]`` (:mod:`uav_prop_model.params`).
:func:`declare_all` declares every entry on the node with a ``ParameterDescriptor``
(description with unit, a ``floating_point_range``/``integer_range`` where one applies,
read-only unless ``runtime_changeable``) and returns the values as a frozen ``Settings``;
an invalid value raises :class:`ParameterError` whose text names the node, the key and the
allowed range. :func:`run_node` turns that (and :class:`~uav_prop_model.config.ConfigError`)
into a one-line message on stderr and exit status 2 instead of a traceback.

:func:`read_params_file` reads the standard ROS 2 parameter YAML
(``node_name: {ros__parameters: {...}}``, ``/**`` wildcard accepted) for the in-process graph.
"""
from __future__ import annotations

import sys
from pathlib import Path
from typing import Any, Callable, Mapping

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import ParameterException

from ..config import ConfigError, read_yaml
from ..interrupt import caught
from ..params import Param, ParameterError, Settings, check_value

__all__ = ["declare_all", "descriptor", "check_overrides", "read_params_file", "run_node"]


def descriptor(spec: Param, name: str) -> ParameterDescriptor:
    """The ROS ParameterDescriptor of ``spec``: description with unit, range, read-only."""
    unit = f" [{spec.unit}]" if spec.unit else ""
    d = ParameterDescriptor(name=name, description=spec.description + unit,
                            additional_constraints=spec.range_text(),
                            read_only=not spec.runtime_changeable)
    if not spec.allow_nan and spec.min is not None and spec.max is not None:
        if isinstance(spec.default, bool):
            pass
        elif isinstance(spec.default, int):
            d.integer_range = [IntegerRange(from_value=int(spec.min), to_value=int(spec.max),
                                            step=0)]
        elif isinstance(spec.default, float):
            d.floating_point_range = [FloatingPointRange(from_value=float(spec.min),
                                                         to_value=float(spec.max), step=0.0)]
    return d


def declare_all(node, specs: Mapping[str, Param]) -> Settings:
    """Declare every parameter of ``specs`` on ``node``; return their checked values."""
    node_name = node.get_fully_qualified_name()
    out: dict[str, Any] = {}
    for name, spec in specs.items():
        try:
            p = node.declare_parameter(name, spec.default, descriptor(spec, name))
        except ParameterException as exc:
            raise ParameterError(f"{node_name}: parameter '{name}' rejected ({_reason(exc)}); "
                                 f"allowed {spec.range_text()} ({spec.description}); "
                                 f"type {type(spec.default).__name__}") from None
        out[name] = check_value(node_name, name, spec, p.value)
    check_overrides(node, specs)
    return Settings(out)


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
    """``main`` of a console script: init, build, spin, and turn start-up errors into exit 2.
    Ctrl-C / SIGTERM at any moment (while the node is built included) is a clean exit 0:
    the signal is a flag checked between callbacks (:mod:`~uav_prop_model.interrupt`), never
    an exception inside one, and rclpy installs no handler of its own."""
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    with caught() as stop:
        if stop:            # Ctrl-C while the node's module was being imported
            return 0
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        node = executor = None
        try:
            node = make_node()
            executor = SingleThreadedExecutor()
            executor.add_node(node)
            while not stop and rclpy.ok():
                executor.spin_once(timeout_sec=0.1)
        except (ParameterError, ConfigError) as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        finally:
            if executor is not None:
                executor.shutdown(timeout_sec=1.0)
            if node is not None:
                node.destroy_node()
            if rclpy.ok():
                rclpy.shutdown()
    return 0
