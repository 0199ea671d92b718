"""Bags with faults (issue 12): one corrupt message is skipped, counted and said (the run
goes on); topics of types unknown here (e.g. mavros_msgs) are skipped with a note."""
from pathlib import Path

import pytest

pytest.importorskip("rclpy")

ROOT = Path(__file__).resolve().parents[1]
BAG = ROOT / "bags" / "docile"
MAVROS_STATE = "mavros_msgs/msg/State"


def _faulty_bag(out: Path, seconds: float = 30.0, corrupt_index: int = 100) -> int:
    """The docile bag's first ``seconds`` with the ``corrupt_index``-th battery message
    truncated and a mavros_msgs/State topic added; returns the battery message count."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore, get_types_from_msg

    from uav_prop_model.bags.io import BagReader, _custom_msg_dir

    store = get_typestore(Stores.ROS2_JAZZY)          # a private store: mavros type only here
    types = {}
    for f in sorted(_custom_msg_dir().glob("*.msg")):
        types.update(get_types_from_msg(f.read_text(), f"uav_prop_msgs/msg/{f.stem}"))
    types.update(get_types_from_msg("bool connected\nstring mode\n", MAVROS_STATE))
    store.register(types)
    n_bat = 0
    with BagReader(BAG) as r, Writer(out, version=8, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {t: w.add_connection(t, i.msgtype, typestore=store)
                 for t, i in r.info.topics.items()}
        state = w.add_connection("/mavros/state", MAVROS_STATE, typestore=store)
        msg_cls = store.types[MAVROS_STATE]
        t_end = r.info.start_ns + int(seconds * 1e9)
        for m in r.messages():
            if m.log_time_ns > t_end:
                break
            data = m.data
            if m.topic == "/mavros/battery":
                n_bat += 1
                if n_bat == corrupt_index:
                    data = data[:12]                  # truncated CDR
            w.write(conns[m.topic], m.log_time_ns, data)
            if m.topic == "/mavros/battery" and n_bat % 10 == 0:
                w.write(state, m.log_time_ns, store.serialize_cdr(
                    msg_cls(connected=True, mode="AUTO.MISSION"), MAVROS_STATE))
    return n_bat


def test_corrupt_message_skipped_and_unknown_topic_skipped_with_note(tmp_path):
    from uav_prop_model.bags.offline import run_offline

    bag = tmp_path / "faulty"
    n_bat = _faulty_bag(bag)
    res = run_offline(bag, tmp_path / "o", remaps={"/mavros/battery": "/battery"})
    assert res.corrupt_messages == 1
    notes = " ".join(res.notes)
    assert "corrupt message skipped: /mavros/battery" in notes
    assert "/mavros/state [mavros_msgs/msg/State]" in notes
    # every other battery message went through the estimator
    assert res.counts["/uav_prop/estimator_state"] == n_bat - 1
    assert "/mavros/state" not in res.counts


def test_cli_says_what_was_skipped(tmp_path, capsys):
    from uav_prop_model.cli.offline import main

    bag = tmp_path / "faulty"
    _faulty_bag(bag, seconds=10.0, corrupt_index=20)
    rc = main([str(bag), "--out", str(tmp_path / "o"), "--remap", "/mavros/battery:=/battery",
               "--no-report"])
    out = capsys.readouterr().out
    assert rc == 0
    assert "note: corrupt message skipped" in out and "1 corrupt skipped" in out
    assert "note: skipped topic(s) of types unknown here" in out


def test_replay_plays_the_rest_of_a_bag_with_an_unknown_type_and_says_so(tmp_path,
                                                                        rclpy_context):
    """Issue 27: replay refused a bag with one topic of a type unknown here; it now skips
    that topic with a note, as offline does (asked for by name it is still an error)."""
    import rclpy
    from uav_prop_model.bags.io import BagError
    from uav_prop_model.bags.replay import BagPlayer

    bag = tmp_path / "faulty"
    _faulty_bag(bag, seconds=3.0)
    node = rclpy.create_node("replay_unknown", context=rclpy_context)
    try:
        player = BagPlayer(node, bag, fast=True)
        assert player.skipped == {"/mavros/state": MAVROS_STATE}
        st = player.play()
        assert "/mavros/state" not in st.published and st.published["/mavros/battery"] > 0
        with pytest.raises(BagError, match="mavros_msgs/msg/State"):
            BagPlayer(node, bag, fast=True, topics=["/mavros/state"])
    finally:
        node.destroy_node()
