"""The estimation package runs without ROS: imported with rclpy and every message package
blocked, it estimates a simulated discharge from plain samples and the propulsion model
answers a flight condition (issue 10)."""
import ast
import json
import subprocess
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "uav_prop_model"
ESTIMATION = SRC / "uav_prop_model" / "estimation"
BLOCKED = ("rclpy", "sensor_msgs", "std_msgs", "uav_prop_msgs", "builtin_interfaces",
           "rcl_interfaces", "diagnostic_msgs", "rosgraph_msgs", "rosidl_runtime_py",
           "rosbag2_py")

# in a fresh interpreter: a finder that refuses the ROS packages (an import of any of them,
# at module level or in a function, raises), then every estimation module, then a flight
CHILD = f"""
import importlib, importlib.abc, json, pkgutil, sys
sys.path.insert(0, {str(SRC)!r})
BLOCKED = {BLOCKED!r}

class Refuse(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in BLOCKED:
            raise ImportError('blocked for this test: ' + name)
        return None

sys.meta_path.insert(0, Refuse())
for k in list(sys.modules):
    if k.split('.')[0] in BLOCKED:
        del sys.modules[k]
import uav_prop_model.estimation as est
mods = sorted(m.name for m in pkgutil.walk_packages(est.__path__, 'uav_prop_model.estimation.'))
for m in mods:
    importlib.import_module(m)

from uav_prop_model.battery.circuit import BatteryCircuit
from uav_prop_model.battery.chemistry import BatteryParams
truth = BatteryCircuit(BatteryParams.from_yaml())
x = truth.initial_state(0.95)
proc = est.EstimatorProcessor({{"initial_soc_sigma": 0.05}})
worst = 0.0
last = None
for k in range(3000):                       # 300 s at 10 Hz, 12 A then 4 A
    t = 0.1 * k
    i = 12.0 if t < 200.0 else 4.0
    x = truth.step(x, i, 0.1) if k else x
    out = proc.on_battery(est.BatterySample.discharging(t, truth.terminal_voltage_v(x, i), i), t)
    if out.endurance is not None and out.endurance.valid:
        e = out.endurance
        worst = max(worst, abs(e.soc - truth.soc(x)) / e.soc_std)
        last = (e.soc, e.soc_std, truth.soc(x), e.endurance_s, e.status)
from uav_prop_model.estimation.propulsion_processor import PropulsionProcessor
from uav_prop_model.estimation.samples import FlightConditionSample
pp = PropulsionProcessor()
pr = pp.on_flight_condition(FlightConditionSample(1.0, 14.0, 0.0, 300.0), 1.0)
bad = pp.on_flight_condition(FlightConditionSample(2.0, float('nan'), 0.0, 300.0), 2.0)
prop = (pr.valid, pr.op.battery_power_w, pr.status, bad.valid, bad.status)
print(json.dumps({{"modules": mods, "worst_z": worst, "last": last, "prop": prop,
                  "ros": sorted(k for k in sys.modules if k.split('.')[0] in BLOCKED),
                  "state": type(out.estimator_state).__name__}}))
"""


def _child():
    r = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_estimation_imports_and_estimates_with_ros_blocked():
    res = _child()
    assert "uav_prop_model.estimation.estimator" in res["modules"]
    assert "uav_prop_model.estimation.forecast_hook" in res["modules"]
    assert "uav_prop_model.estimation.propulsion_processor" in res["modules"]
    assert res["ros"] == []
    assert res["state"] == "FilterState"
    soc, soc_std, soc_true, endurance_s, status = res["last"]
    assert abs(soc - soc_true) < 0.02 and 0.0 < soc_std < 0.05
    assert endurance_s > 0.0 and status in (0, 2)        # OK or DEGRADED, valid
    assert res["worst_z"] < 3.0                           # the sigma covers the error
    ok, power_w, status, bad_ok, bad_status = res["prop"]  # the propulsion model, too
    assert ok and 20.0 < power_w < 2000.0 and status == "ok"
    assert not bad_ok and bad_status.startswith("invalid: non-finite")


def test_no_ros_import_statement_in_estimation():
    """Also imports inside functions (the subprocess test only sees those that run)."""
    bad = []
    for path in sorted(ESTIMATION.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) and not node.level \
                else []
            bad += [f"{path.name}: {n}" for n in names if n.split(".")[0] in BLOCKED]
    assert not bad, bad
