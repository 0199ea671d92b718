"""Message -> YAML text in the layout of ``ros2 topic echo`` (rosidl_runtime_py is absent here).

Nested messages become indented mappings, arrays become ``- item`` lists, floats keep full
precision (``repr``), NaN/inf print as ``.nan``/``.inf`` (YAML 1.1), strings are quoted when
YAML would misread them. ``to_dict`` gives the same as plain Python data (for JSON/tests).
"""
from __future__ import annotations

import math

import yaml


def to_dict(msg):
    """Message (recursively) -> dict / list / scalars."""
    if hasattr(msg, "get_fields_and_field_types"):
        return {name: to_dict(getattr(msg, name)) for name in msg.get_fields_and_field_types()}
    if isinstance(msg, (list, tuple)) or type(msg).__name__ == "ndarray" or \
            type(msg).__name__ == "array":
        return [to_dict(v) for v in msg]
    if isinstance(msg, bytes):   # a 'byte' field (e.g. DiagnosticStatus.level)
        return msg[0] if len(msg) == 1 else list(msg)
    return msg


def yaml_number(v, float_text=repr) -> str | None:
    """YAML 1.1 text of a bool (``true``/``false``), float or int, else None.

    NaN/inf are ``.nan``/``.inf``/``-.inf``; a finite float is ``float_text(v)`` (default
    ``repr``: full precision); an int is ``str(v)``. (Used by this module and params_files.)
    """
    if type(v).__module__ == "numpy":   # fixed-size array items come back as numpy scalars
        v = v.item()
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isnan(v):
            return ".nan"
        if math.isinf(v):
            return ".inf" if v > 0 else "-.inf"
        return float_text(v)
    if isinstance(v, int):
        return str(v)
    return None


def _scalar(v) -> str:
    num = yaml_number(v)
    if num is not None:
        return num
    if isinstance(v, str):
        dumped = yaml.safe_dump(v, default_style=None, width=10**9).strip()
        if dumped.endswith("\n..."):
            dumped = dumped[:-4].strip()
        if dumped.endswith("..."):
            dumped = dumped[:-3].strip()
        return dumped if v else "''"
    return str(v)


def _lines(obj, indent: int) -> list[str]:
    pad = "  " * indent
    out: list[str] = []
    for key, val in obj.items():
        if isinstance(val, dict):
            out.append(f"{pad}{key}:")
            out.extend(_lines(val, indent + 1))
        elif isinstance(val, list):
            if not val:
                out.append(f"{pad}{key}: []")
                continue
            out.append(f"{pad}{key}:")
            for item in val:
                if isinstance(item, dict):
                    sub = _lines(item, indent + 1)   # "  " deeper than the "- " marker
                    out.append(f"{pad}- {sub[0].lstrip()}")
                    out.extend(sub[1:])
                else:
                    out.append(f"{pad}- {_scalar(item)}")
        else:
            out.append(f"{pad}{key}: {_scalar(val)}")
    return out


def to_yaml(msg) -> str:
    """YAML text of a message, as ``ros2 topic echo`` prints it (without the ``---``)."""
    return "\n".join(_lines(to_dict(msg), 0)) + "\n"
