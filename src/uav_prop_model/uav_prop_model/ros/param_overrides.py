"""``-p NAME:=VALUE`` one-parameter overrides for the tools that start several nodes.

The offline runner (``bag_offline``), the demo and bringup accept ``-p NAME:=VALUE``
(repeatable). Each override is applied to **every node of the tool that declares NAME**
(e.g. ``-p initial_soc:=0.9`` reaches the estimator, the propulsion node and battery_sim),
after the node's params file and the tool's own flags, so nobody copies two YAML files to
change one value.

VALUE is read as YAML, as ``ros2 run ... --ros-args -p`` reads it (``6`` an integer, ``4.5``
a float, ``true`` a bool, anything else a string; ``nan``/``inf`` are accepted for float
parameters), then validated against the node's parameter table (``PARAMS``: type, range,
choices -- :func:`~uav_prop_model.params.check_value`, the same check the YAML values
get). A name no node of the tool declares is refused with the name (and the closest known
names); a malformed item is refused with the item. Errors are
:class:`~uav_prop_model.params.ParameterError` (the CLIs print one line, exit 2).

The aircraft has shorthands everywhere (one parameter name, ``aircraft``):
``aircraft:=NAME`` as a bare argument (ros2-like) and ``--aircraft NAME`` are
``-p aircraft:=NAME`` (:func:`aircraft_args`, applied before parsing).
"""
from __future__ import annotations

import difflib
import math
import sys
from typing import Any, Iterable, Mapping

import yaml

from ..params import Param, ParameterError, check_value

HELP = ("override one parameter of every node that declares NAME (VALUE read as YAML, "
        "validated like the params files); repeatable")


def add_argument(ap) -> None:
    """Add ``-p/--param NAME:=VALUE`` (repeatable) to an argparse parser (dest ``param``)."""
    ap.add_argument("-p", "--param", action="append", default=[], metavar="NAME:=VALUE",
                    help=HELP)


_VALUE_OPTIONS = ("-p", "--param", "-r", "--remap")


def aircraft_args(argv: Iterable[str] | None, to: str = "-p") -> list[str]:
    """``argv`` with ``aircraft:=NAME`` (a bare argument) and ``--aircraft NAME`` /
    ``--aircraft=NAME`` written as ``-p aircraft:=NAME`` (``to='--aircraft'``: as
    ``--aircraft NAME``, for the commands with that option); ParameterError without a NAME.
    ``argv`` None: ``sys.argv[1:]`` (as argparse reads it)."""
    args, out = list(sys.argv[1:] if argv is None else argv), []
    i = 0
    while i < len(args):
        a, name = args[i], None
        if a.startswith("aircraft:=") and not (out and out[-1] in _VALUE_OPTIONS):
            name = a.partition(":=")[2]
        elif a.startswith("--aircraft="):
            name = a.partition("=")[2]
        elif a == "--aircraft":
            if i + 1 >= len(args) or args[i + 1].startswith("-"):
                raise ParameterError("--aircraft needs a NAME (config/aircraft/NAME.yaml) or "
                                     "a PATH")
            i, name = i + 1, args[i + 1]
        if name is None:
            out.append(a)
        elif not name.strip():
            raise ParameterError(f"{a!r}: give the aircraft, e.g. aircraft:=paper_uav")
        else:
            out += ["--aircraft", name] if to == "--aircraft" else ["-p", f"aircraft:={name}"]
        i += 1
    return out


def node_aircraft_args(argv: list[str]) -> list[str]:
    """A node's command line (``sys.argv``) with ``aircraft:=NAME`` / ``--aircraft NAME``
    before ``--ros-args`` moved into it as ``-p aircraft:=NAME`` (for ``rclpy.init``)."""
    i = argv.index("--ros-args") if "--ros-args" in argv else len(argv)
    head, ros = argv[:i], argv[i:] or ["--ros-args"]
    new = aircraft_args(head)
    if new == head:
        return list(argv)
    keep, extra, k = [], [], 0
    while k < len(new):
        if new[k] == "-p" and k + 1 < len(new) and new[k + 1].startswith("aircraft:="):
            extra += new[k:k + 2]
            k += 2
            continue
        keep.append(new[k])
        k += 1
    return keep + ros + extra


def split_item(item: str) -> tuple[str, str]:
    """``'NAME:=VALUE'`` -> (name, value text); ParameterError if malformed."""
    name, sep, text = str(item).partition(":=")
    name = name.strip()
    if not sep or not name or any(c.isspace() for c in name):
        raise ParameterError(f"-p {item!r}: expected NAME:=VALUE (e.g. -p "
                             f"pack_capacity_ah:=4.5)")
    return name, text.strip()


def _typed(text: str, spec: Param) -> Any:
    """The YAML reading of ``text``, adjusted to what ROS would accept for ``spec``'s type."""
    want = type(spec.default)
    try:
        value = yaml.safe_load(text) if text else None
    except yaml.YAMLError:
        value = text
    if want is str:
        return text if not isinstance(value, str) else value
    if want is float and isinstance(value, str) and value.lower().lstrip("+-") in (
            "nan", "inf", "infinity"):
        return float(value)
    return value


def apply_overrides(items: Iterable[str], nodes: Mapping[str, Mapping[str, Param]],
                    base: Mapping[str, Mapping[str, Any]] | None = None,
                    ) -> dict[str, dict[str, Any]]:
    """``base`` ({node: {name: value}}) with each ``-p`` item applied to every node of
    ``nodes`` ({node: PARAMS}) that declares the name; each value checked per node.

    Later items win over earlier ones and over ``base``.
    """
    out = {n: dict(v) for n, v in (base or {}).items()}
    for item in items or []:
        name, text = split_item(item)
        targets = [n for n, specs in nodes.items() if name in specs]
        if not targets:
            known = sorted({k for specs in nodes.values() for k in specs})
            close = difflib.get_close_matches(name, known, n=3)
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            raise ParameterError(f"-p {item!r}: unknown parameter '{name}': no node of this "
                                 f"tool ({', '.join(nodes)}) declares it{hint}")
        for node in targets:
            spec = nodes[node][name]
            out.setdefault(node, {})[name] = check_value(node, name, spec, _typed(text, spec))
    return out


def describe(overrides: Mapping[str, Mapping[str, Any]]) -> str:
    """One line: ``node.name=value, ...`` (for the tools' start-up print)."""
    parts = []
    for node, vals in overrides.items():
        for k, v in vals.items():
            shown = "nan" if isinstance(v, float) and math.isnan(v) else repr(v)
            parts.append(f"{node}.{k}={shown}")
    return ", ".join(parts)
