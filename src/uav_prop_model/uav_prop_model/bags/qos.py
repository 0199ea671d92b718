"""A bag topic's QoS: the one place bags, replay, record and offline get and convert it.

A rosbag2 bag keeps each topic's publishers' QoS in metadata.yaml (``offered_qos_profiles``,
rosbags :class:`~rosbags.interfaces.Qos`). What is written there and played back from it
must be what the graph's publishers offer, else a subscriber does not match: the mission
plan is *latched* (reliable, transient local, keep last 1: :data:`LATCHED`, as the mission
player, the MAVLink bridge and the estimator use it) so a node started after the plan was
published still gets it.

* :func:`qos_profile` -- a rosbags Qos for metadata.yaml;
* :func:`topic_qos` -- the Qos a topic is written with (latched topics always latched);
* :func:`from_rclpy` / :func:`to_rclpy` -- between rclpy ``QoSProfile`` and rosbags Qos;
* :func:`replay_qos` -- the rclpy profile a player publishes a bag topic with.

Importing this module needs no ROS; only the rclpy conversions import rclpy.
"""
from __future__ import annotations

from ..ros import topics as T

# topics published reliable + transient local with a history of 1 (a late subscriber gets
# the last message): absolute names
LATCHED = frozenset({T.absolute(T.MISSION_PLAN)})
LATCHED_DEPTH = 1


def qos_profile(reliable: bool = True, depth: int = 10, transient_local: bool = False):
    """A rosbags Qos for metadata.yaml's offered_qos_profiles (keep last)."""
    from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                    QosReliability, QosTime)

    inf = QosTime(sec=9223372036, nsec=854775807)   # what rosbag2 writes for "infinite"
    return Qos(history=QosHistory.KEEP_LAST, depth=depth,
               reliability=QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
               durability=(QosDurability.TRANSIENT_LOCAL if transient_local
                           else QosDurability.VOLATILE),
               deadline=inf, lifespan=inf, liveliness=QosLiveliness.AUTOMATIC,
               liveliness_lease_duration=inf, avoid_ros_namespace_conventions=False)


def topic_qos(topic: str, reliable: bool = True, depth: int = 10) -> list:
    """offered_qos_profiles for ``topic`` (absolute): latched topics as the graph latches
    them, any other one keep last ``depth``, volatile."""
    if topic in LATCHED:
        return [qos_profile(True, LATCHED_DEPTH, transient_local=True)]
    return [qos_profile(reliable, depth)]


def is_transient_local(q) -> bool:
    from rosbags.interfaces import QosDurability
    return q.durability == QosDurability.TRANSIENT_LOCAL


def is_best_effort(q) -> bool:
    from rosbags.interfaces import QosReliability
    return q.reliability == QosReliability.BEST_EFFORT


def from_rclpy(p):
    """rclpy QoSProfile -> rosbags Qos for metadata.yaml (reliability/depth/durability)."""
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
    return qos_profile(reliable=p.reliability != ReliabilityPolicy.BEST_EFFORT,
                       depth=int(p.depth) if p.depth else 10,
                       transient_local=p.durability == DurabilityPolicy.TRANSIENT_LOCAL)


def to_rclpy(q, depth: int | None = None):
    """rosbags Qos -> rclpy QoSProfile (keep last ``depth``, default the Qos's own)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(history=HistoryPolicy.KEEP_LAST,
                      depth=int(depth if depth is not None else (q.depth or 10)),
                      reliability=(ReliabilityPolicy.BEST_EFFORT if is_best_effort(q)
                                   else ReliabilityPolicy.RELIABLE),
                      durability=(DurabilityPolicy.TRANSIENT_LOCAL if is_transient_local(q)
                                  else DurabilityPolicy.VOLATILE))


def replay_qos(topic: str, offered: list, mode: str, depth: int):
    """The rclpy profile a player publishes bag topic ``topic`` (its name in the graph) with.

    ``mode`` "bag": as the bag's first offered profile (reliable ones with a history of
    ``depth``, so a fast replay does not overwrite what is still being delivered; transient
    local ones with their own depth: what a late subscriber gets); no profile in the bag:
    sensor data. "sensor" / "reliable": that for every topic. A latched topic is always
    published latched (an older bag may have recorded it volatile)."""
    from rclpy.qos import qos_profile_sensor_data
    if topic in LATCHED:
        return to_rclpy(qos_profile(True, LATCHED_DEPTH, transient_local=True))
    if mode == "bag" and offered:
        q = offered[0]
        if is_transient_local(q) or is_best_effort(q):
            return to_rclpy(q)
        return to_rclpy(q, depth)
    if mode == "reliable":
        return to_rclpy(qos_profile(True, depth))
    return qos_profile_sensor_data
