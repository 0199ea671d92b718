"""bags/: open with rosbags and with an mcap reader, topics/types/counts as documented,
autopilot conventions; make_bags reproducible; atomic writer; clear errors on bad bags."""
import math
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
BAGS = ROOT / "bags"
DOC = ROOT / "docs" / "bags.md"
MISSIONS = ("docile", "dynamic")


def documented_counts() -> dict[str, dict[str, tuple[str, int]]]:
    """Rows ``| topic | type | docile count | dynamic count | ...`` of the table in docs/bags.md."""
    out: dict[str, dict[str, tuple[str, int]]] = {m: {} for m in MISSIONS}
    for line in DOC.read_text().splitlines():
        m = re.match(r"\|\s*`(/[^`]+)`\s*\|\s*`([^`]+)`\s*\|\s*([\d,]+)\s*\|\s*([\d,]+)\s*\|",
                     line)
        if m:
            for mission, n in zip(MISSIONS, (m.group(3), m.group(4))):
                out[mission][m.group(1)] = (m.group(2), int(n.replace(",", "")))
    return out


@pytest.mark.parametrize("mission", MISSIONS)
def test_bag_opens_with_rosbags_as_documented(mission):
    from rosbags.rosbag2 import Reader

    bag = BAGS / mission
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["relative_file_paths"] == [f"{mission}.mcap"]
    size = sum(f.stat().st_size for f in bag.iterdir())
    assert size < 5e6, f"{bag} is {size / 1e6:.2f} MB"
    doc = documented_counts()[mission]
    assert doc, "docs/bags.md has no topic table"
    with Reader(bag) as r:
        got = {c.topic: (c.msgtype, c.msgcount) for c in r.connections}
        assert got == doc
        assert r.message_count == sum(n for _, n in doc.values())
    counts_meta = {t["topic_metadata"]["name"]: t["message_count"]
                   for t in meta["topics_with_message_count"]}
    assert counts_meta == {t: n for t, (_, n) in doc.items()}


@pytest.mark.parametrize("mission", MISSIONS)
def test_bag_opens_with_mcap_reader_and_schemas(mission):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    path = BAGS / mission / f"{mission}.mcap"
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert reader.get_header().profile == "ros2"
        schemas = {s.name: s for s in summary.schemas.values()}
        assert schemas["uav_prop_msgs/msg/FlightCondition"].encoding == "ros2msg"
        assert b"float64 airspeed_mps" in schemas["uav_prop_msgs/msg/FlightCondition"].data
        assert all(c.message_encoding == "cdr" for c in summary.channels.values())
        # decode from the embedded schema text only (what Foxglove / PlotJuggler do)
        seen = {}
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            seen.setdefault(channel.topic, decoded)
            if len(seen) == 3:
                break
    fc = seen["/uav_prop/flight_condition"]
    assert 10.0 < fc.airspeed_mps < 30.0 and math.isnan(fc.air_density_kgpm3)
    bat = seen["/mavros/battery"]
    assert 9.0 < bat.voltage < 12.7 and len(bat.cell_voltage) == 3


def test_mavros_conventions_and_noise():
    """Current negative while discharging, autopilot percentage, cells, 10 mV noise."""
    from uav_prop_model.bags.io import BagReader, deserialize

    meas, truth = {}, {}
    with BagReader(BAGS / "docile") as r:
        for m in r.messages(["/mavros/battery", "/sim/battery_truth"]):
            msg = deserialize(m.data, m.msgtype)
            t = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            (meas if m.topic == "/mavros/battery" else truth)[t] = msg
    common = sorted(set(meas) & set(truth))
    assert len(common) == len(truth) > 2000
    cur = np.array([meas[t].current for t in common])
    assert np.median(cur) < -3.0                           # discharging = negative
    pct = np.array([meas[t].percentage for t in common])
    assert np.all((pct >= 0) & (pct <= 1)) and pct[0] > 0.95 and pct[-1] < pct[0] - 0.3
    assert np.allclose(np.round(pct * 100), pct * 100, atol=1e-4)   # whole per cent
    dv = np.array([meas[t].voltage - truth[t].voltage for t in common])
    assert 0.007 < np.std(dv) < 0.013 and abs(np.mean(dv)) < 0.002
    di = np.array([-meas[t].current - (-truth[t].current) for t in common])
    assert 0.07 < np.std(di) < 0.13
    m = meas[common[100]]
    assert abs(sum(m.cell_voltage) - m.voltage) < 0.02
    soc = np.array([truth[t].percentage for t in common])
    assert np.all(np.diff(soc) <= 1e-9) and 0.1 < soc[-1] < soc[0] <= 1.0


def bag_content(bag) -> list[tuple[str, int, str]]:
    """(topic, log time, full message text) of every message: message-identical check.

    Not the raw bytes: Fast-CDR leaves alignment padding uninitialised, so two serialisations
    of the same message may differ in padding bytes only."""
    from uav_prop_model.bags.io import BagReader, deserialize
    from uav_prop_model.ros.msg_yaml import to_yaml

    with BagReader(bag) as r:
        return [(m.topic, m.log_time_ns, to_yaml(deserialize(m.data, m.msgtype)))
                for m in r.messages()]


def test_make_bags_reproducible(tmp_path):
    from uav_prop_model.bags.make_bags import write_flight_bag

    for name, seed in (("a", 3), ("b", 3), ("c", 4)):
        write_flight_bag(tmp_path / name, "dynamic", seed, end_time_s=20.0)
    a, b, c = (bag_content(tmp_path / n) for n in "abc")
    assert len(a) == 20 * 20 + 1 + 20 * 10 + 1 + 21
    assert a == b, "same seed must give message-identical bags"
    assert a != c, "another seed must give other noise"
    ma = (tmp_path / "a" / "metadata.yaml").read_text()
    assert ma == (tmp_path / "b" / "metadata.yaml").read_text().replace("b.mcap", "a.mcap")


def test_atomic_writer_leaves_nothing_on_error(tmp_path):
    from uav_prop_model.bags.io import BagError, BagReader, BagWriter
    from uav_prop_model.ros.conversions import make_battery_state

    out = tmp_path / "rec"
    with pytest.raises(RuntimeError):
        with BagWriter(out) as w:
            w.write("/battery", 1, make_battery_state(0.001, 12.0, 3.0))
            assert not out.exists()                 # only the hidden partial dir exists
            raise RuntimeError("crash mid-record")
    assert not out.exists() and list(tmp_path.iterdir()) == []
    # a killed record leaves a directory without metadata.yaml: refused clearly
    (tmp_path / "killed").mkdir()
    (tmp_path / "killed" / "killed.mcap").write_bytes(b"\x89MCAP0\r\n")
    with pytest.raises(BagError, match="no metadata.yaml"):
        BagReader(tmp_path / "killed")
    with BagWriter(out) as w:
        w.write("/battery", 5, make_battery_state(0.005, 12.0, 3.0))
    with BagReader(out) as r:
        assert r.info.topics["/battery"].count == 1
    with pytest.raises(BagError, match="exists already"):
        BagWriter(out)


def _damaged(tmp_path, how: str) -> Path:
    src = BAGS / "dynamic"
    dst = tmp_path / f"dyn_{how}"
    shutil.copytree(src, dst)
    f = dst / "dynamic.mcap"
    data = bytearray(f.read_bytes())
    if how == "truncated":
        f.write_bytes(bytes(data[: len(data) // 2]))
    elif how == "corrupt":     # same length, garbage summary/footer (e.g. a bad sector)
        for i in range(len(data) - 600, len(data)):
            data[i] ^= 0x5A
        f.write_bytes(bytes(data))
    elif how == "no_mcap":
        f.unlink()
    return dst


@pytest.mark.parametrize("how,pattern", [
    ("truncated", "truncated or corrupt"),
    ("corrupt", "corrupt"),
    ("no_mcap", "storage file 'dynamic.mcap' listed in metadata.yaml is missing"),
])
def test_damaged_bags_fail_clearly(tmp_path, how, pattern):
    from uav_prop_model.bags.io import BagError, BagReader

    bag = _damaged(tmp_path, how)
    with pytest.raises(BagError, match=pattern):
        with BagReader(bag) as r:
            for _ in r.messages():
                pass


def _cli(*args, timeout=120):
    env = dict(os.environ, ROS_DOMAIN_ID=str(150 + os.getpid() % 50))
    return subprocess.run([sys.executable, "-m", *args], capture_output=True, text=True,
                          timeout=timeout, env=env, cwd=ROOT)


def test_cli_bad_inputs_exit_nonzero_without_traceback(tmp_path):
    cases = [
        (["uav_prop_model.cli.offline", str(tmp_path / "nope"), "--out",
          str(tmp_path / "o1")], "does not exist"),
        (["uav_prop_model.cli.offline", str(_damaged(tmp_path, "truncated")), "--out",
          str(tmp_path / "o2"), "--remap", "/mavros/battery:=/battery"], "truncated or corrupt"),
        (["uav_prop_model.cli.offline", str(BAGS / "docile"), "--out",
          str(tmp_path / "o3")], "missing /battery"),                  # no remap given
        (["uav_prop_model.bags.replay", str(_damaged(tmp_path, "corrupt")), "--fast"],
         "corrupt"),
        (["uav_prop_model.bags.replay", str(tmp_path), "--fast"], "no metadata.yaml"),
    ]
    for args, pattern in cases:
        r = _cli(*args)
        assert r.returncode == 2, (args, r.stderr)
        assert "Traceback" not in r.stderr, r.stderr
        assert pattern in r.stderr, (pattern, r.stderr)
    leftovers = [p.name for p in tmp_path.iterdir() if p.name.startswith(("o", ".o"))]
    assert leftovers == []
