# Source this file (bash) to get the uav_prop environment: ROS 2 Jazzy (apt or venv wheels),
# the venv, the built workspace, and the model sources on PYTHONPATH.
UAV_PROP_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
_venv="${UAV_PROP_VENV:-$UAV_PROP_ROOT/.venv}"
if [ "${UAV_PROP_MODE:-}" != venv ] && [ -f /opt/ros/jazzy/setup.bash ]; then
  . /opt/ros/jazzy/setup.bash
  . "$_venv/bin/activate"
else
  . "$_venv/bin/activate"
  export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
  export CMAKE_PREFIX_PATH="$VIRTUAL_ENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
fi
if [ -f "$UAV_PROP_ROOT/install/setup.bash" ]; then
  . "$UAV_PROP_ROOT/install/setup.bash"
fi
export PYTHONPATH="$UAV_PROP_ROOT/src/uav_prop_model${PYTHONPATH:+:$PYTHONPATH}"
export UAV_PROP_CONFIG_DIR="${UAV_PROP_CONFIG_DIR:-$UAV_PROP_ROOT/config}"
# keep DDS discovery on this machine unless the user says otherwise
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export MPLBACKEND="${MPLBACKEND:-Agg}"
unset _venv
