"""Beside a real autopilot, ROS-free: MAVLink decoding, the mission download handshake,
mission items -> plan legs, PX4/ArduPilot differences, estimates back to the ground station.

* :mod:`.decode` -- pymavlink message objects -> dataclasses in SI units, sentinels -> NaN.
* :mod:`.mission_sync` -- the MISSION_REQUEST_LIST / COUNT / REQUEST_INT / ITEM_INT / ACK
  download as a state machine (time passed in, requests returned).
* :mod:`.mission_legs` -- downloaded items -> :class:`~uav_prop_model.forecast.plan.Leg` (the
  ``uav_prop_msgs/MissionLeg`` fields).
* :mod:`.flavour` -- PX4 vs ArduPilot: cruise-speed parameters and their fetch, home item.
* :mod:`.vehicle_type` -- the vehicle type the autopilot flies (HEARTBEAT, PX4 MAV_TYPE,
  ArduPilot firmware) against the configured aircraft's.
* :mod:`.bridge_core` -- the bridge state: inputs in, outputs and requests out.
* :mod:`.gcs_report` -- an endurance estimate as BATTERY_STATUS + NAMED_VALUE_FLOAT fields.
* :mod:`.link` -- the pymavlink connection: open, receive, send, reconnect, bad packets.

The ROS node is ``uav_prop_model.ros.mavlink_bridge_node``; nothing here imports rclpy.
"""
