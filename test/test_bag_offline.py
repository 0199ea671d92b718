"""Offline pipeline over a bag: deterministic, live-record topics, report, clear errors."""
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BAG = ROOT / "bags" / "docile"
REMAP = {"/mavros/battery": "/battery"}


def test_offline_is_deterministic_and_has_live_record_topics(tmp_path):
    from test_bag_io import bag_content
    from uav_prop_model.bags.io import bag_info
    from uav_prop_model.bags.offline import run_offline
    from uav_prop_model.bags.record import DEFAULT_TOPICS
    from uav_prop_model.report.html import write_report

    r1 = run_offline(BAG, tmp_path / "o1", remaps=REMAP, duration_s=60.0)
    r2 = run_offline(BAG, tmp_path / "o2", remaps=REMAP, duration_s=60.0)
    assert r1.counts == r2.counts
    assert bag_content(tmp_path / "o1") == bag_content(tmp_path / "o2")
    info = bag_info(tmp_path / "o1")
    # the live record's topics but the plan's (docile has none) and /diagnostics (the
    # offline runner publishes none)
    assert {t: i.msgtype for t, i in info.topics.items()} == {
        t: v for t, v in DEFAULT_TOPICS.items()
        if "plan" not in t and "navigation" not in t and t != "/diagnostics"}
    n_fc, n_bat = r1.counts["/uav_prop/flight_condition"], r1.counts["/battery"]
    assert 1199 <= n_fc <= 1201 and 599 <= n_bat <= 601   # log times carry latency
    assert r1.counts["/uav_prop/propulsion_state"] == n_fc
    assert r1.counts["/uav_prop/estimator_state"] == n_bat
    assert r1.counts["/uav_prop/endurance"] >= 100
    report = write_report(r1.out, tmp_path / "rep", log=lambda text: None)
    for name in ("report.html", "report.json", "soc.png", "endurance.png", "voltage.png",
                 "efficiency.png"):
        assert (tmp_path / "rep" / name).stat().st_size > 1000
    err = report["soc_error"]
    assert err is not None and err["rms"] < 0.02 and abs(err["final"]) < 0.02


def test_offline_outputs_stamped_with_input_log_time(tmp_path):
    from uav_prop_model.bags.io import BagReader, deserialize
    from uav_prop_model.bags.offline import run_offline

    run_offline(BAG, tmp_path / "o", remaps=REMAP, duration_s=10.0)
    with BagReader(tmp_path / "o") as r:
        last_in = {}
        for m in r.messages():
            if m.topic in ("/uav_prop/flight_condition", "/battery"):
                last_in[m.topic] = m.log_time_ns
            elif m.topic == "/uav_prop/propulsion_state":
                assert m.log_time_ns == last_in["/uav_prop/flight_condition"]
                ps = deserialize(m.data, m.msgtype)
                assert ps.valid, ps.status
            elif m.topic == "/uav_prop/estimator_state":
                assert m.log_time_ns == last_in["/battery"]


def test_offline_missing_topics_clear_error_no_output(tmp_path):
    from uav_prop_model.bags.io import BagError
    from uav_prop_model.bags.offline import run_offline

    with pytest.raises(BagError, match=r"missing /battery.*--remap /mavros/battery:=/battery"):
        run_offline(BAG, tmp_path / "o")
    with pytest.raises(BagError, match="remap source"):
        run_offline(BAG, tmp_path / "o", remaps={"/nope": "/battery"})
    with pytest.raises(BagError, match="does not exist"):
        run_offline(tmp_path / "missing", tmp_path / "o")
    assert list(tmp_path.iterdir()) == []
