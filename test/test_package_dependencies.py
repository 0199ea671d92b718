"""package.xml declares every package the code imports (so rosdep + colcon work on apt Jazzy)."""
import ast
import sys
from pathlib import Path

from catkin_pkg.package import parse_package

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "src" / "uav_prop_model"

# import name -> rosdep key (ROS packages are their own key)
ROSDEP_KEY = {"numpy": "python3-numpy", "scipy": "python3-scipy", "yaml": "python3-yaml",
              "matplotlib": "python3-matplotlib", "filterpy": "python3-filterpy-pip",
              "rosbags": "python3-rosbags-pip", "pytest": "python3-pytest",
              "hypothesis": "python3-hypothesis", "mcap": "python3-mcap-pip",
              "mcap_ros2": "python3-mcap-pip", "progpy": "python3-progpy-pip",
              "pymavlink": "python3-pymavlink-pip", "pyulog": "python3-pyulog-pip",
              "rich": "python3-rich-pip", "pyarrow": "python3-pyarrow-pip",
              "dask": "python3-dask-pip", "distributed": "python3-dask-pip",
              "duckdb": "python3-duckdb-pip",
              "catkin_pkg": "python3-catkin-pkg"}
TEST_ONLY = {"pytest", "hypothesis", "mcap", "mcap_ros2", "catkin_pkg", "duckdb"}


def _imports(paths):
    names = set()
    for path in paths:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names.add(node.module.split(".")[0])
    return {n for n in names if n not in sys.stdlib_module_names and n != "uav_prop_model"}


def test_every_import_is_declared():
    pkg = parse_package(str(PKG))
    run = {d.name for d in pkg.exec_depends + pkg.build_export_depends}
    test = {d.name for d in pkg.test_depends}
    code = _imports(list((PKG / "uav_prop_model").rglob("*.py")) + list((PKG / "launch").glob("*.py")))
    tests = {n for n in _imports((ROOT / "test").glob("*.py"))
             if not n.startswith("test_") and n != "conftest"}   # local test helpers
    missing = []
    for name in sorted(code):
        key = ROSDEP_KEY.get(name, name)
        if key not in run and not (name == "progpy" and key in test):  # progpy: bench only
            missing.append(f"exec_depend {key} (imported as {name})")
    for name in sorted(tests - code):
        key = ROSDEP_KEY.get(name, name)
        if key not in run | test:
            missing.append(f"test_depend {key} (imported as {name} by the tests)")
    assert not missing, missing
    assert not (TEST_ONLY & code), "test-only packages must not be needed by the nodes"
