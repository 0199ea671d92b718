"""Runtime parameter changes: validated against the node's PARAMS table, refused with a reason.

:func:`attach_parameter_validation` registers an ``add_on_set_parameters_callback`` on a node.
For each changed parameter: unknown -> refused; not ``runtime_changeable`` -> refused
("read-only at runtime; restart the node"); value outside its range/choices/type -> refused
with the same text as the start-up check (node, key, allowed range). If every change passes,
``apply(dict)`` (the processor's ``set_params``) may still refuse with ``(False, reason)``.
Returns ``SetParametersResult(successful=..., reason=...)``.
"""
from __future__ import annotations

from typing import Callable, Mapping

from rcl_interfaces.msg import SetParametersResult

from ..params import Param, ParameterError, check_value


def validate_changes(node_name: str, specs: Mapping[str, Param], changes: Mapping
                     ) -> tuple[dict, str]:
    """({name: checked value}, "") or ({}, reason)."""
    out = {}
    for name, value in changes.items():
        if name == "use_sim_time":
            continue
        spec = specs.get(name)
        if spec is None:
            return {}, f"{node_name}: unknown parameter '{name}'"
        if not spec.runtime_changeable:
            return {}, (f"{node_name}: parameter '{name}' is read-only at runtime; restart the "
                        f"node to change it")
        try:
            out[name] = check_value(node_name, name, spec, value)
        except ParameterError as exc:
            return {}, str(exc)
    return out, ""


def attach_parameter_validation(node, node_name: str, specs: Mapping[str, Param],
                                apply: Callable[[dict], tuple[bool, str]]) -> None:
    def callback(params) -> SetParametersResult:
        checked, reason = validate_changes(node_name, specs,
                                           {p.name: p.value for p in params})
        if reason:
            node.get_logger().warning(f"parameter change refused: {reason}")
            return SetParametersResult(successful=False, reason=reason)
        if checked:
            ok, why = apply(checked)
            if not ok:
                node.get_logger().warning(f"parameter change refused: {why}")
                return SetParametersResult(successful=False, reason=why)
            node.get_logger().info(f"parameters changed: {checked}")
        return SetParametersResult(successful=True, reason="")

    node.add_on_set_parameters_callback(callback)
    _name_undeclared(node, node_name)


def _name_undeclared(node, node_name: str) -> None:
    """Make ``set_parameters`` with an undeclared name say which name: rclpy (Jazzy) raises
    ParameterNotDeclaredException with a generator that ``any()`` has already consumed, so
    the service answers "undeclared parameter(s): []". Checked here before rclpy's own."""
    orig = node.set_parameters_atomically

    def set_parameters_atomically(parameter_list):
        unknown = [p.name for p in parameter_list if not node.has_parameter(p.name)]
        if unknown:
            reason = f"{node_name}: unknown parameter(s) {unknown}; not declared by this node"
            node.get_logger().warning(f"parameter change refused: {reason}")
            return SetParametersResult(successful=False, reason=reason)
        return orig(parameter_list)

    node.set_parameters_atomically = set_parameters_atomically
