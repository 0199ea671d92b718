"""Issue 11 item 5 (tooling): battery-only bags through the offline runner and its report;
no plot or summary crashes on inf/NaN endurance."""
import json
import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy")

from uav_prop_model.ros import conversions as cv  # noqa: E402
from uav_prop_model.bags.io import NS_PER_S, BagWriter  # noqa: E402
from uav_prop_model.bags.qos import qos_profile  # noqa: E402


def _battery_bag(path, n=600, dt=0.2, topic="/battery"):
    """A 3S pack: 30 s at rest, then 10 A; MAVROS/ROS sign (current < 0 discharging)."""
    with BagWriter(path) as w:
        w.add_topic(topic, "sensor_msgs/msg/BatteryState", [qos_profile(False, 10)])
        for k in range(n):
            t = 100.0 + k * dt
            i = 0.0 if k * dt < 30.0 else 10.0
            v = 12.3 - 0.03 * i - 2e-4 * max(0.0, k * dt - 30.0)
            w.write(topic, int(round(t * NS_PER_S)), cv.make_battery_state(t, v, i))
    return path


def test_battery_only_bag_runs_the_estimator_alone(tmp_path):
    from uav_prop_model.bags.offline import run_offline
    from uav_prop_model.report.html import write_report

    bag = _battery_bag(tmp_path / "in", topic="/mavros/battery")
    res = run_offline(bag, tmp_path / "out", remaps={"/mavros/battery": "/battery"})
    write_report(res.out, tmp_path / "rep", log=lambda text: None)
    c = res.counts
    assert c["/battery"] == 600 and c["/uav_prop/estimator_state"] == 600
    assert c["/uav_prop/propulsion_state"] == 0 and c["/uav_prop/endurance"] >= 100
    summary = json.loads((tmp_path / "rep" / "report.json").read_text())
    assert summary["final_soc"] is not None and 0.0 < summary["final_soc"] <= 1.0
    assert "Efficiencies" in summary["not_available"]          # no PropulsionState
    for png in ("soc.png", "endurance.png", "voltage.png", "power.png"):
        assert (tmp_path / "rep" / png).stat().st_size > 1000


def test_report_survives_inf_and_nan(tmp_path):
    from uav_prop_msgs.msg import EnduranceEstimate, EstimatorState

    from uav_prop_model.report.html import write_report

    bag = tmp_path / "outs"
    with BagWriter(bag) as w:
        for k in range(60):
            t = 10.0 + 0.5 * k
            e = cv.nan_fill(EnduranceEstimate())
            e.header.stamp = cv.s_to_stamp(t)
            e.soc, e.soc_std, e.reserve_soc, e.bound_sigma = 0.8, 0.01, 0.2, 2.0
            e.valid = True
            e.power_draw_w = 0.0 if k < 20 else 100.0
            if k < 20:                                   # at rest: unbounded endurance
                e.endurance_s = e.endurance_lower_s = e.endurance_upper_s = math.inf
            elif k < 30:                                 # nothing known
                e.soc = e.soc_std = math.nan
            else:
                e.endurance_s, e.endurance_lower_s, e.endurance_upper_s = 900.0, 800.0, 1e3
            w.write("/uav_prop/endurance", int(t * NS_PER_S), e)
            s = cv.nan_fill(EstimatorState())
            s.header.stamp = cv.s_to_stamp(t)
            s.measured_voltage_v = 12.0
            w.write("/uav_prop/estimator_state", int(t * NS_PER_S), s)
    summary = write_report(bag, tmp_path / "rep", log=lambda text: None)
    assert {Path(f).name for f in summary["figures"]} >= {"soc.png", "endurance.png"}
    assert json.loads((tmp_path / "rep" / "report.json").read_text())["final_soc"] == 0.8
    assert summary["unbounded_endurance_estimates"] == 20
    assert np.isfinite(summary["final_soc"])
