# colcon/ament environment hook (listed in colcon.pkg): the package's executables (uav_prop,
# the nodes) are installed to lib/uav_prop_model for `ros2 run`; this puts them on PATH too.
_colcon_prepend_unique_value PATH "$COLCON_CURRENT_PREFIX/lib/uav_prop_model"
