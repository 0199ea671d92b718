"""ament_python package: the ROS-free model core, its data, and the ROS 2 nodes."""
from glob import glob
import os
import re

from setuptools import find_packages, setup

PACKAGE = "uav_prop_model"
HERE = os.path.dirname(os.path.abspath(__file__))
REPO_CONFIG = os.path.relpath(os.path.join(HERE, "..", "..", "config"), HERE)
# the version's one home is package.xml (`uav_prop --version` reads it too)
with open(os.path.join(HERE, "package.xml")) as f:
    VERSION = re.search(r"<version>\s*([^<\s]+)\s*</version>", f.read()).group(1)


def config_files():
    """Install the repository's config/ tree (parameter YAMLs, missions) into share/."""
    out = {}
    for path in glob(os.path.join(REPO_CONFIG, "**", "*.yaml"), recursive=True):
        rel_dir = os.path.relpath(os.path.dirname(path), REPO_CONFIG)
        dest = os.path.normpath(os.path.join("share", PACKAGE, "config", rel_dir))
        out.setdefault(dest, []).append(path)
    return sorted(out.items())


setup(
    name=PACKAGE,
    version=VERSION,
    packages=find_packages(exclude=["test"]),
    package_data={PACKAGE: ["data/propellers/*/*"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/launch", glob("launch/*.py")),
        # PATH hook for the executables in lib/uav_prop_model (listed in colcon.pkg)
        ("share/" + PACKAGE + "/hook", glob("hook/uav_prop_path.*")),
    ] + config_files(),
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="uav_prop maintainers",
    maintainer_email="maintainers@uav-prop.example.org",
    description="Dynamic propulsion model and battery endurance estimator for electric UAVs",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "propulsion_node = uav_prop_model.ros.entry_points:propulsion_node",
            "estimator_node = uav_prop_model.ros.entry_points:estimator_node",
            "mission_player = uav_prop_model.ros.entry_points:mission_player",
            "battery_sim = uav_prop_model.ros.entry_points:battery_sim",
            "bringup = uav_prop_model.cli.bringup:main",
            "bag_replay = uav_prop_model.bags.replay:main",
            "bag_record = uav_prop_model.bags.record:main",
            "bag_offline = uav_prop_model.cli.offline:main",
            "mavlink_bridge = uav_prop_model.ros.entry_points:mavlink_bridge",
            "uav_prop = uav_prop_model.cli.main:main",
        ],
    },
)
