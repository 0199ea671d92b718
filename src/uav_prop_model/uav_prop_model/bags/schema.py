"""Bags recorded with an older definition of a ``uav_prop_msgs`` type: read with their own.

A bag keeps each topic's message definition (the ``ros2msg`` schema). When a ``uav_prop_msgs``
type has changed since the bag was recorded (a field added, e.g. MissionLeg's
``turn_radius_m``), its CDR bytes no longer parse as the current type: rclpy would read the
fields shifted, a silent wrong number. :func:`migration_for` compares the bag's definition of
a custom type (every ``uav_prop_msgs`` type in it, comments and layout aside) with the
current one; when they differ, :class:`SchemaMigration` deserialises each message with the
bag's own definition (``rosbags``) and carries it into the current rclpy type field by field,
by name: a field the old definition lacks keeps the current type's default, a field the
current type no longer has is dropped, and :attr:`SchemaMigration.note` says which. Nothing
recorded is lost that the current type can hold.
"""
from __future__ import annotations

from .io import CUSTOM_PACKAGE, msg_class, serialize, typestore

__all__ = ["SchemaMigration", "migration_for"]


def _full_name(name: str) -> str:
    parts = name.strip().split("/")
    return f"{parts[0]}/msg/{parts[-1]}" if len(parts) == 2 else name.strip()


def _sections(msgtype: str, text: str) -> dict[str, str]:
    """A concatenated ros2msg schema -> {pkg/msg/Name: its own text}: the first section is
    ``msgtype``; each later one follows a line of '=' and is named by its ``MSG:`` line."""
    out: dict[str, list[str]] = {msgtype: []}
    name, lines = msgtype, iter(text.splitlines())
    for line in lines:
        if line.strip() and set(line.strip()) == {"="}:
            head = next(lines, "").strip()
            name = _full_name(head[4:]) if head.startswith("MSG:") else head
            out[name] = []
        else:
            out[name].append(line)
    return {k: "\n".join(v) for k, v in out.items()}


def _bag_types(msgtype: str, text: str) -> dict:
    """The ``uav_prop_msgs`` types of a bag's schema, as rosbags type definitions."""
    from rosbags.typesys import get_types_from_msg

    types: dict = {}
    for name, body in _sections(msgtype, text).items():
        if name.startswith(CUSTOM_PACKAGE + "/"):
            types.update(get_types_from_msg(body, name))
    return types


def migration_for(msgtype: str, schema_text: str) -> "SchemaMigration | None":
    """A migration for a topic of ``msgtype`` recorded with ``schema_text``, or None when the
    bag's definitions of the custom types in it are the current ones (or it has none)."""
    if not msgtype.startswith(CUSTOM_PACKAGE + "/") or not schema_text:
        return None
    types = _bag_types(msgtype, schema_text)
    current = typestore().fielddefs
    changed = {n: t for n, t in types.items() if current.get(n) != t}
    return SchemaMigration(msgtype, types, changed) if changed else None


class SchemaMigration:
    """Old CDR bytes of ``msgtype`` -> CDR bytes of the current type (module docstring)."""

    def __init__(self, msgtype: str, bag_types: dict, changed: dict):
        from rosbags.typesys import Stores, get_typestore

        self.msgtype = msgtype
        self.store = get_typestore(Stores.ROS2_JAZZY)
        self.store.register(bag_types)
        current = typestore().fielddefs
        notes = []
        for name, (_, old_fields) in sorted(changed.items()):
            old = {f[0] for f in old_fields}
            new = {f[0] for f in current.get(name, ((), ()))[1]}
            added, dropped = sorted(new - old), sorted(old - new)
            what = [f"{', '.join(added)} at the default" if added else "",
                    f"{', '.join(dropped)} dropped" if dropped else ""]
            notes.append(f"{name.split('/')[-1]} (" + "; ".join(w for w in what if w) + ")"
                         if any(what) else f"{name.split('/')[-1]} (field types changed)")
        self.note = ("recorded with an older definition of " + ", ".join(notes) +
                     ": read with the bag's own, carried into the current type by field name")

    def __call__(self, data: bytes) -> bytes:
        old = self.store.deserialize_cdr(bytes(data), self.msgtype)
        return serialize(_to_current(old, msg_class(self.msgtype)))


def _to_current(old, cls):
    """A rosbags message object -> an rclpy ``cls`` message, the fields both have, by name."""
    msg = cls()
    for name, ftype in cls.get_fields_and_field_types().items():
        if not hasattr(old, name):
            continue                        # a field the old definition lacks: its default
        value = getattr(old, name)
        base = ftype.split("<", 1)[-1].rstrip(">").split("[", 1)[0]
        if "/" in base:                     # a nested message, or a sequence of them
            sub = msg_class(base)
            value = ([_to_current(v, sub) for v in value] if ftype != base
                     else _to_current(value, sub))
        elif hasattr(value, "tolist"):      # primitive arrays come as numpy arrays
            value = value.tolist()
        setattr(msg, name, value)
    return msg
