"""The model core imports without ROS: a researcher can use it with numpy/scipy alone."""
import pkgutil
import subprocess
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "uav_prop_model"


def core_modules():
    import uav_prop_model
    # every module of the core: the layers below ros/ (test_layout.LAYERS); ros/ and above are
    # the ROS side
    from test_layout import LAYERS, folder_of
    core = LAYERS[:LAYERS.index("ros")]
    return sorted(m.name for m in pkgutil.walk_packages(uav_prop_model.__path__, "uav_prop_model.")
                  if folder_of(m.name) in core)


def test_core_modules_do_not_import_rclpy():
    mods = core_modules()
    assert {"uav_prop_model.battery.circuit", "uav_prop_model.propulsion.propeller", "uav_prop_model.config"} <= set(mods)
    code = ("import sys, importlib\n"
            f"sys.path.insert(0, {str(SRC)!r})\n"
            f"for m in {mods!r}: importlib.import_module(m)\n"
            "bad = sorted(k for k in sys.modules if k.split('.')[0] in ('rclpy', 'rosidl_runtime_py', 'uav_prop_msgs'))\n"
            "print(','.join(bad))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1:] in ([], [""]), f"ROS imported by the core: {out.stdout}"
