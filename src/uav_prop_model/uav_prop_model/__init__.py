"""uav_prop_model: ROS-free dynamic propulsion model of an electric UAV (Gong & Verstraete 2015).

The modules at this level import no ROS; the ROS 2 nodes live in ``uav_prop_model.ros``.
Sign convention in the model core: battery current is positive while discharging (as the paper).
"""
