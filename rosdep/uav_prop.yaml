# rosdep rules for the pip-only dependencies of uav_prop (not in rosdistro's python.yaml).
# Use:  echo "yaml file://$PWD/rosdep/uav_prop.yaml" | sudo tee /etc/ros/rosdep/sources.list.d/10-uav-prop.list
#       rosdep update && rosdep install --from-paths src --ignore-src -y
python3-filterpy-pip:
  debian:
    pip:
      packages: [filterpy]
  ubuntu:
    pip:
      packages: [filterpy]
python3-rosbags-pip:
  debian:
    pip:
      packages: [rosbags]
  ubuntu:
    pip:
      packages: [rosbags]
python3-mcap-pip:
  debian:
    pip:
      packages: [mcap, mcap-ros2-support]
  ubuntu:
    pip:
      packages: [mcap, mcap-ros2-support]
python3-progpy-pip:
  debian:
    pip:
      packages: [progpy]
  ubuntu:
    pip:
      packages: [progpy]
python3-pymavlink-pip:
  debian:
    pip:
      packages: [pymavlink]
  ubuntu:
    pip:
      packages: [pymavlink]
python3-pyulog-pip:
  debian:
    pip:
      packages: [pyulog]
  ubuntu:
    pip:
      packages: [pyulog]
python3-rich-pip:
  debian:
    pip:
      packages: [rich]
  ubuntu:
    pip:
      packages: [rich]
python3-pyarrow-pip:
  debian:
    pip:
      packages: [pyarrow]
  ubuntu:
    pip:
      packages: [pyarrow]
python3-dask-pip:
  debian:
    pip:
      packages: [dask, distributed]
  ubuntu:
    pip:
      packages: [dask, distributed]
python3-duckdb-pip:
  debian:
    pip:
      packages: [duckdb]
  ubuntu:
    pip:
      packages: [duckdb]
