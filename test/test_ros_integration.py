"""The whole graph over DDS (rclpy in process, isolated context and domain): a short docile
run with the estimator started 30 SOC points wrong."""
import math
import os
import time

import numpy as np
import pytest
import yaml

rclpy = pytest.importorskip("rclpy")

from uav_prop_model.battery.endurance import forward_endurance  # noqa: E402
from uav_prop_model.ros import msg_yaml
from uav_prop_model.cli.demo import Recorder  # noqa: E402
from uav_prop_model.ros.graph import Graph  # noqa: E402

T0, T1 = 240.0, 540.0          # mission window [s]: end of the climb, then cruise
TRUE_SOC0, EST_SOC0 = 1.0, 0.7  # 30 points wrong
DOMAIN_ID = 20 + (os.getpid() % 45) * 2   # private per run: parallel test runs cannot cross-talk


class LastOfEach(Recorder):
    """The demo's recorder plus the last message of every type (for the YAML test); for a
    message with a ``valid`` flag the last valid one (once the mission stops, the nodes say
    so on the steady clock with invalid, NaN-filled outputs -- as they must)."""

    def __init__(self, **kw):
        super().__init__(**kw)
        self.last = {}
        for sub in list(self.subscriptions):
            topic, cb = sub.topic_name, sub.callback
            sub.callback = (lambda f, t: (lambda m: (self._keep(t, m), f(m))))(cb, topic)

    def _keep(self, topic, msg):
        if getattr(msg, "valid", True) or topic not in self.last:
            self.last[topic] = msg


@pytest.fixture(scope="module")
def run():
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=DOMAIN_ID)
    graph = None
    try:
        rec = LastOfEach(context=ctx)
        graph = Graph(ctx, extra_nodes=[rec], overrides={
            "mission_player": {"mission": "docile", "start_time_s": T0, "end_time_s": T1},
            "battery_sim": {"initial_soc": TRUE_SOC0},
            "estimator_node": {"initial_soc": EST_SOC0}})
        assert graph.wait_for_discovery(15.0)
        t_wall = time.monotonic()
        graph.start()
        assert graph.spin_until(lambda: graph.mission_player.done, timeout_s=90.0)
        graph.spin_until(lambda: False, timeout_s=0.5)   # drain
        wall = time.monotonic() - t_wall
        sim = graph.battery_sim.proc
        yield {"rec": rec, "graph": graph, "wall": wall, "sim_circuit": sim.circuit,
               "sim_x": sim.x, "sim_t": sim.t}
    finally:
        if graph is not None:
            graph.shutdown()
        rclpy.shutdown(context=ctx)


def test_message_rates(run):
    rec = run["rec"]
    span = T1 - T0
    expect = {"uav_prop/propulsion_state": 20.0, "battery": 10.0, "sim/battery_truth": 10.0,
              "uav_prop/estimator_state": 10.0, "uav_prop/endurance": 2.0,
              "uav_prop/battery_estimate": 2.0}
    for topic, hz in expect.items():
        n = rec.counts.get(topic, 0)
        assert abs(n - hz * span) <= 0.02 * hz * span + 2, (topic, n, hz * span)
    assert run["graph"].mission_player.proc.timeouts == 0


def test_estimator_converges_from_30_points_off(run):
    truth, end = run["rec"].truth.numpy(), run["rec"].end.numpy()
    end = end[np.isfinite(end[:, 1])]              # outputs before the first sample are NaN
    err = end[:, 1] - np.interp(end[:, 0], truth[:, 0], truth[:, 1])
    assert end[0, 0] - T0 <= 5.0, end[0, 0] - T0   # an estimate comes out right away
    assert abs(err[0]) > 0.25                      # really started wrong
    ok = np.abs(err) <= 0.02
    first = np.argmax(ok)
    assert ok.any() and end[first, 0] - T0 <= 120.0, end[first, 0] - T0
    assert np.all(np.abs(err[end[:, 0] >= T0 + 120.0]) <= 0.02)


def test_bounds_ordered_and_contain_true_remaining(run):
    end = run["rec"].end.numpy()
    t, est, lo, hi, valid = end[:, 0], end[:, 3], end[:, 4], end[:, 5], end[:, 8]
    fin = np.isfinite(est)
    assert np.all(lo[fin] <= est[fin] + 1e-9) and np.all(est[fin] <= hi[fin] + 1e-9)
    # true remaining: time until the TRUE pack reaches the reserve, continuing the truth
    # circuit from its final state at the cruise power of the window's end
    prop = run["rec"].prop.numpy()
    p_end = float(np.mean(prop[(prop[:, 0] > T1 - 30.0) & (prop[:, 7] > 0.5), 6]))
    res = forward_endurance(run["sim_circuit"], run["sim_x"], p_end, 0.2)
    actual = run["sim_t"] + res.endurance_s - t
    flying = t <= T1                                   # after T1 the inputs have stopped
    after = (t >= T0 + 120.0) & (valid > 0.5) & flying
    assert after.sum() > 100
    inside = (lo[after] <= actual[after]) & (actual[after] <= hi[after])
    assert inside.mean() >= 0.8, inside.mean()
    assert np.all(valid[(t >= T0 + 120.0) & flying] > 0.5)


def _floats(d, prefix=""):
    if isinstance(d, dict):
        for k, v in d.items():
            yield from _floats(v, f"{prefix}{k}.")
    elif isinstance(d, list):
        for i, v in enumerate(d):
            yield from _floats(v, f"{prefix}{i}.")
    elif isinstance(d, float):
        yield prefix[:-1], d


# fields that are NaN by design (unknown), per topic
NAN_OK = {
    "battery": ("temperature", "cell_", "charge", "capacity", "percentage"),
    "sim/battery_truth": ("temperature", "cell_"),
    "uav_prop/battery_estimate": ("temperature", "cell_"),
    "uav_prop/propulsion_state": ("flight.air_density", "flight.ground_speed",
                                  "battery.qb", "battery.qc", "battery.soc",
                                  "battery.open_circuit", "battery.vc"),
    "uav_prop/estimator_state": (), "uav_prop/endurance": (),
    # a mission without ground tracks gives no position: no way home (NaN, as documented)
    "uav_prop/plan_forecast": ("home_distance_m", "return_airspeed_mps", "return_time_s",
                               "return_energy_j", "point_of_no_return"),
}


def test_one_of_each_message_as_yaml_is_finite_and_si(run, capsys):
    last = run["rec"].last
    assert set(NAN_OK) <= {t.lstrip("/") for t in last}, last.keys()
    for topic, msg in sorted(last.items()):
        text = msg_yaml.to_yaml(msg)
        with capsys.disabled():
            print(f"\n--- {topic} ({type(msg).__name__})\n{text}", end="")
        data = yaml.safe_load(text)
        assert data["header"]["stamp"]["sec"] >= int(T0)
        ok = NAN_OK[topic.lstrip("/")]
        for name, val in _floats(data):
            if not name.startswith(ok):
                assert math.isfinite(val), (topic, name, val)
    ps = last["/uav_prop/propulsion_state"]
    assert ps.valid and ps.battery_measured
    assert 9.0 < ps.esc.input_voltage_v < 12.7 and 1000 < ps.propeller.rpm < 9000
    for eff in (ps.propeller.efficiency, ps.motor.efficiency, ps.esc.efficiency):
        assert 0.0 < eff < 1.0
    assert ps.flight.airspeed_mps == pytest.approx(14.0)
    assert ps.predicted_discharge_current_a > 0.0
    b = last["/battery"]
    assert b.current < 0.0                          # ROS sign: negative while discharging
    e = last["/uav_prop/endurance"]
    assert 0.0 <= e.soc <= 1.0 and e.endurance_s > 600.0 and e.range_m > 1e4
    assert e.range_m == pytest.approx(e.endurance_s * e.speed_mps)
    be = last["/uav_prop/battery_estimate"]
    assert be.power_supply_status == be.POWER_SUPPLY_STATUS_DISCHARGING
    assert be.charge == pytest.approx(be.percentage * be.capacity)
