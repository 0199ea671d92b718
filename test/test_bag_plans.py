"""Plans and navigation everywhere a bag goes: offline feeds the plan to the estimator and
writes plan forecasts; replay keeps each topic's QoS (a latched plan reaches an estimator
started after the replay); imports and offline outputs record the plan latched."""
import os
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BAG = ROOT / "bags" / "docile"
PLAN = "/uav_prop/mission_plan"
FORECAST = "/uav_prop/plan_forecast"


def _plan_msg(t_s: float):
    from uav_prop_msgs.msg import MissionLeg, MissionPlan
    from uav_prop_model.ros import conversions as cv
    m = MissionPlan(name="test_plan", active_leg=0, active_leg_elapsed_s=0.0,
                    reserve_soc=float("nan"))
    m.header.stamp = cv.s_to_stamp(t_s)
    nan = float("nan")
    for kind, dur in ((MissionLeg.KIND_CRUISE, 1500.0), (MissionLeg.KIND_LAND, 60.0)):
        m.legs.append(MissionLeg(kind=kind, airspeed_mps=nan, target_altitude_m=nan,
                                 climb_rate_mps=nan, length_m=nan, duration_s=dur,
                                 wind_north_mps=nan, wind_east_mps=nan, payload_power_w=0.0,
                                 latitude_deg=nan, longitude_deg=nan, autopilot_item_index=-1))
    return m


def _slice(out: Path, seconds: float, plan: bool) -> Path:
    """The first ``seconds`` of bags/docile (battery renamed /battery), with a plan at 1 s."""
    from uav_prop_model.bags.io import NS_PER_S, BagReader, BagWriter
    from uav_prop_model.bags.qos import topic_qos
    names = {"/mavros/battery": "/battery"}
    with BagReader(BAG) as r, BagWriter(out) as w:
        for t, i in r.info.topics.items():
            w.add_topic(names.get(t, t), i.msgtype, topic_qos(t))
        if plan:
            w.add_topic(PLAN, "uav_prop_msgs/msg/MissionPlan", topic_qos(PLAN))
        t_plan = r.info.start_ns + NS_PER_S
        for m in r.messages():
            if m.log_time_ns > r.info.start_ns + seconds * NS_PER_S:
                break
            if plan and m.log_time_ns >= t_plan:
                w.write(PLAN, t_plan, _plan_msg(t_plan / NS_PER_S))
                plan, t_plan = False, None
            w.write(names.get(m.topic, m.topic), m.log_time_ns, m.data)
    return out


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    d = tmp_path_factory.mktemp("plans")
    return _slice(d / "with_plan", 90.0, True), _slice(d / "no_plan", 90.0, False)


def _forecasts(bag):
    from uav_prop_model.bags.io import BagReader, deserialize
    with BagReader(bag) as r:
        return [deserialize(m.data, m.msgtype) for m in r.messages([FORECAST])]


def test_offline_feeds_the_plan_and_writes_plan_forecasts(bags, tmp_path):
    from test_bag_io import bag_content
    from uav_prop_model.bags.offline import run_offline
    with_plan, no_plan = bags
    a = run_offline(with_plan, tmp_path / "a")
    b = run_offline(no_plan, tmp_path / "b")
    fs = _forecasts(a.out)
    assert a.counts.get(FORECAST, 0) == len(fs) > 60     # 1 Hz
    valid = [f for f in fs if f.valid]     # once the estimate has converged (~25 s)
    assert len(valid) > 40 and all(f.valid for f in fs[30:])
    assert all(f.plan_name == "test_plan" for f in valid)
    assert all(0.0 < f.landing_soc_lower <= f.landing_soc <= f.landing_soc_upper < 1.0
               for f in valid)
    assert FORECAST not in b.counts        # no plan nor navigation: no forecast topic
    assert bag_content(a.out) != bag_content(b.out)


def test_offline_output_keeps_the_plan_latched(bags, tmp_path):
    from uav_prop_model.bags.io import bag_info
    from uav_prop_model.bags.offline import run_offline
    from uav_prop_model.bags.qos import is_transient_local
    run_offline(bags[0], tmp_path / "a")
    q = bag_info(tmp_path / "a").topics[PLAN].qos
    assert q and is_transient_local(q[0]) and q[0].depth == 1



def _ap_log():
    from uav_prop_model.config import shared_data
    return shared_data("autopilot", "ardupilot_copter_2023-07-06_10-12-18.bin")


@pytest.mark.skipif(not _ap_log().is_file(), reason="shared ArduCopter log absent")
def test_offline_on_an_imported_arducopter_log_forecasts_the_plan_of_its_modes(tmp_path):
    """The log flies LOITER, then RTL, then disarms (MODE / ARM records): no plan is flown in
    LOITER (the forecasts without one, and they say why), the way home from where RTL began
    in RTL, and the mission again once disarmed (the pre-flight view). Before the flight
    modes were read, the mission's one LAND leg was forecast as flown all along."""
    from uav_prop_model.bags.mavlog import convert
    from uav_prop_model.bags.offline import run_offline
    from uav_prop_model.report.html import write_report
    convert(_ap_log(), tmp_path / "ap")
    res = run_offline(tmp_path / "ap", tmp_path / "off",
                      estimator_params={"aircraft": "generic_quad"},
                      propulsion_params={"aircraft": "generic_quad"})
    fs = _forecasts(res.out)
    valid = [f for f in fs if f.valid]
    assert len(fs) > 50 and len(valid) >= 0.9 * len(fs)
    names = [f.plan_name for f in valid]
    assert [n for k, n in enumerate(names) if k == 0 or n != names[k - 1]] == \
        ["", "autopilot RTL", "autopilot"]
    assert all(f.status_text.startswith("no plan flown (autopilot LOITER)")
               for f in valid if not f.plan_name)
    rtl = [f for f in valid if f.plan_name == "autopilot RTL"]
    assert len(rtl) > 30 and all(f.active_leg in (0, 1) for f in rtl)
    lines = []
    write_report(res.out, tmp_path / "rep", log=lines.append)
    html = (tmp_path / "rep" / "report.html").read_text()
    assert "no plan forecast in the bag" not in html
    assert (tmp_path / "rep" / "forecast.png").stat().st_size > 1000
    # the landing SOC is drawn against what happened: the coulomb count at the flight's end
    from uav_prop_model.report.data import load
    from uav_prop_model.report.metrics import coulomb_count, soc_at_landing
    d = load(res.out)
    d.coulomb = coulomb_count(d, 5.2)
    soc, what = soc_at_landing(d)
    end = d.coulomb["soc"][-1]
    assert what.startswith("coulomb count at the end of the flight")
    assert 0.0 < soc < 1.0 and soc >= end - 1e-9       # the flight ends before the log does


def _domain() -> int:
    return 120 + (os.getpid() * 3 + 7) % 100


def test_replayed_plan_reaches_an_estimator_started_after_it(bags):
    """The plan is published (latched) before the estimator exists: it still gets it."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from uav_prop_model.bags.replay import BagPlayer
    from uav_prop_model.ros.estimator_node import EstimatorNode

    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=_domain())
    try:
        pn = rclpy.create_node("bag_replay", context=ctx)
        player = BagPlayer(pn, bags[0], fast=True, topics=[PLAN])
        assert player.play().published[PLAN] == 1
        est = EstimatorNode(context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(est)
        t_end = time.monotonic() + 15.0
        while est.proc.forecast._plan_in is None and time.monotonic() < t_end:
            ex.spin_once(timeout_sec=0.05)
        got = est.proc.forecast._plan_in
        est.destroy_node()
        pn.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
    assert got is not None and got.plan.name == "test_plan"
