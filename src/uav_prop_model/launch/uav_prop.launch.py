"""Launch the uav_prop graph on a real ROS 2 install (one process per node).

    ros2 launch uav_prop_model uav_prop.launch.py                      # full simulation
    ros2 launch uav_prop_model uav_prop.launch.py sim:=false \
        battery_topic:=/mavros/battery                                 # on the aircraft
    ros2 launch uav_prop_model uav_prop.launch.py sim:=false \
        mavlink:=udpin:0.0.0.0:14540                                   # beside PX4/ArduPilot

sim:=true starts mission_player (publishes /clock), battery_sim and the two estimator-side
nodes with use_sim_time; sim:=false starts only propulsion_node and estimator_node on the
autopilot's topics (remap the flight condition / battery topics with the arguments below);
mavlink:=<pymavlink connection> adds mavlink_bridge, which publishes them from MAVLink
(docs/autopilot.md).
Parameters: share/uav_prop_model/config/<executable>.yaml (one documented file per node).
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import Node

PACKAGE = "uav_prop_model"


def _params(name):
    return os.path.join(get_package_share_directory(PACKAGE), "config", name + ".yaml")


def generate_launch_description():
    sim = LaunchConfiguration("sim")
    use_sim_time = PythonExpression(["'", sim, "' == 'true'"])
    battery_topic = LaunchConfiguration("battery_topic")
    flight_topic = LaunchConfiguration("flight_condition_topic")
    mavlink = LaunchConfiguration("mavlink")
    remaps = [("battery", battery_topic), ("uav_prop/flight_condition", flight_topic)]
    return LaunchDescription([
        DeclareLaunchArgument("sim", default_value="true",
                              description="true: mission_player + battery_sim + sim time"),
        DeclareLaunchArgument("battery_topic", default_value="battery",
                              description="measured sensor_msgs/BatteryState, e.g. "
                                          "/mavros/battery"),
        DeclareLaunchArgument("flight_condition_topic", default_value="uav_prop/flight_condition",
                              description="uav_prop_msgs/FlightCondition input"),
        DeclareLaunchArgument("mavlink", default_value="",
                              description="pymavlink connection of the autopilot (e.g. "
                                          "udpin:0.0.0.0:14540, /dev/ttyUSB0); empty = no "
                                          "mavlink_bridge"),
        Node(package=PACKAGE, executable="propulsion_node", name="propulsion_node",
             parameters=[_params("propulsion_node"), {"use_sim_time": use_sim_time}],
             remappings=remaps, output="screen"),
        Node(package=PACKAGE, executable="estimator_node", name="estimator_node",
             parameters=[_params("estimator_node"), {"use_sim_time": use_sim_time}],
             remappings=remaps, output="screen"),
        Node(package=PACKAGE, executable="mavlink_bridge", name="mavlink_bridge",
             parameters=[_params("mavlink_bridge"), {"connection": mavlink}],
             remappings=remaps, output="screen",
             condition=IfCondition(PythonExpression(["'", mavlink, "' != ''"]))),
        Node(package=PACKAGE, executable="battery_sim", name="battery_sim",
             parameters=[_params("battery_sim"), {"use_sim_time": True}],
             remappings=remaps, output="screen", condition=IfCondition(sim)),
        Node(package=PACKAGE, executable="mission_player", name="mission_player",
             parameters=[_params("mission_player")],
             remappings=remaps, output="screen", condition=IfCondition(sim)),
    ])
