"""Default topic names of the uav_prop graph -- the one place they are defined.

Names are *relative* (no leading ``/``) so a node namespace prefixes them; in the root
namespace they resolve to the absolute names in the comments. Remap any of them with the
standard ``--ros-args -r <from>:=<to>`` (e.g. ``-r battery:=/mavros/battery``).
``/clock`` is always absolute (ROS time source).
"""
FLIGHT_CONDITION = "uav_prop/flight_condition"      # uav_prop_msgs/FlightCondition
AIRSPEED = "uav_prop/airspeed_mps"                  # std_msgs/Float64 (input_mode: separate)
CLIMB_RATE = "uav_prop/climb_rate_mps"              # std_msgs/Float64 (input_mode: separate)
ALTITUDE = "uav_prop/altitude_m"                    # std_msgs/Float64 (input_mode: separate)
PROPULSION_STATE = "uav_prop/propulsion_state"      # uav_prop_msgs/PropulsionState
BATTERY = "battery"                                 # sensor_msgs/BatteryState, measured
ENDURANCE = "uav_prop/endurance"                    # uav_prop_msgs/EnduranceEstimate
ESTIMATOR_STATE = "uav_prop/estimator_state"        # uav_prop_msgs/EstimatorState
BATTERY_ESTIMATE = "uav_prop/battery_estimate"      # sensor_msgs/BatteryState, estimated
BATTERY_TRUTH = "sim/battery_truth"                 # sensor_msgs/BatteryState, simulator truth
CLOCK = "/clock"                                    # rosgraph_msgs/Clock (mission_player)
NAVIGATION = "uav_prop/navigation"                  # uav_prop_msgs/NavigationState (bridge)
MISSION_PLAN = "uav_prop/mission_plan"              # uav_prop_msgs/MissionPlan, transient local
PLAN_FORECAST = "uav_prop/plan_forecast"            # uav_prop_msgs/PlanForecast

DIAGNOSTICS = "/diagnostics"                        # diagnostic_msgs/DiagnosticArray

# the message type of each topic (the one table bags, the recorder, echo and the dashboard
# read; a topic's absolute name in the root namespace: :func:`absolute`)
TYPES = {
    FLIGHT_CONDITION: "uav_prop_msgs/msg/FlightCondition",
    AIRSPEED: "std_msgs/msg/Float64",
    CLIMB_RATE: "std_msgs/msg/Float64",
    ALTITUDE: "std_msgs/msg/Float64",
    PROPULSION_STATE: "uav_prop_msgs/msg/PropulsionState",
    BATTERY: "sensor_msgs/msg/BatteryState",
    ENDURANCE: "uav_prop_msgs/msg/EnduranceEstimate",
    ESTIMATOR_STATE: "uav_prop_msgs/msg/EstimatorState",
    BATTERY_ESTIMATE: "sensor_msgs/msg/BatteryState",
    BATTERY_TRUTH: "sensor_msgs/msg/BatteryState",
    CLOCK: "rosgraph_msgs/msg/Clock",
    NAVIGATION: "uav_prop_msgs/msg/NavigationState",
    MISSION_PLAN: "uav_prop_msgs/msg/MissionPlan",
    PLAN_FORECAST: "uav_prop_msgs/msg/PlanForecast",
    DIAGNOSTICS: "diagnostic_msgs/msg/DiagnosticArray",
}

# what `uav_prop record` records by default: every topic the flight report (report.data), the
# viewer layouts (docs/foxglove_layout.json, docs/plotjuggler_layout.xml) and the dashboard
# (cli.dash_state) read, and the suite's other inputs and outputs (test_cli_commands checks
# it against those readers)
RECORDED = (FLIGHT_CONDITION, BATTERY, PROPULSION_STATE, ENDURANCE, ESTIMATOR_STATE,
            BATTERY_ESTIMATE, BATTERY_TRUTH, MISSION_PLAN, NAVIGATION, PLAN_FORECAST, DIAGNOSTICS)


def absolute(name: str) -> str:
    """The topic's name in the root namespace (as a bag records it): ``/`` + the name."""
    return name if name.startswith("/") else "/" + name


def typed(*names: str) -> dict[str, str]:
    """{absolute name: message type} of the given topics, in their order."""
    return {absolute(n): TYPES[n] for n in names}


SENSOR_QOS_DEPTH = 50


def sensor_qos(depth: int = SENSOR_QOS_DEPTH):
    """QoS of the nodes' sensor subscriptions (flight condition, battery): as
    ``qos_profile_sensor_data`` (best effort, volatile, keep last) but a history of 50
    instead of 5, so a burst (replay under load, a slow callback) is queued rather than
    dropped; still matches best-effort and reliable publishers."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)
