"""-p NAME:=VALUE overrides (issue 10): every declaring node, validated like the YAML, unknown
names refused with the name; wired into bag_offline, the demo and bringup (no DDS here)."""
import math
from pathlib import Path

import pytest

pytest.importorskip("rclpy")

from uav_prop_model.ros import param_overrides as po  # noqa: E402
from uav_prop_model.ros.graph import NODES  # noqa: E402
from uav_prop_model.params import ParameterError  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SPECS = {n: s for n, (_, s) in NODES.items()}


def test_applied_to_every_node_that_declares_the_name_and_typed():
    out = po.apply_overrides(["initial_soc:=0.9", "gate_sigma:=4", "seed:=7"], SPECS)
    assert {n for n, v in out.items() if "initial_soc" in v} == {
        "estimator_node", "propulsion_node", "battery_sim"}
    assert out["estimator_node"]["gate_sigma"] == 4.0
    assert isinstance(out["estimator_node"]["gate_sigma"], float)     # int -> float param
    assert out["battery_sim"]["seed"] == 7 and "seed" not in out.get("estimator_node", {})
    assert math.isnan(po.apply_overrides(["initial_soc:=nan"],
                                         {"estimator_node": SPECS["estimator_node"]})
                      ["estimator_node"]["initial_soc"])
    s = po.apply_overrides(["frame_id:=123", "battery_file:="], SPECS)["estimator_node"]
    assert s["frame_id"] == "123" and s["battery_file"] == ""        # strings stay strings
    assert po.apply_overrides(["publish_current:=false"], SPECS)["battery_sim"][
        "publish_current"] is False


def test_later_items_win_over_earlier_ones_and_over_the_base():
    base = {"estimator_node": {"initial_soc": 0.5, "gate_sigma": 3.0}}
    out = po.apply_overrides(["initial_soc:=0.7", "initial_soc:=0.8"],
                             {"estimator_node": SPECS["estimator_node"]}, base)
    assert out["estimator_node"] == {"initial_soc": 0.8, "gate_sigma": 3.0}
    assert base["estimator_node"]["initial_soc"] == 0.5                # base not modified


@pytest.mark.parametrize("item, match", [
    ("gate_sigmaa:=4", r"unknown parameter 'gate_sigmaa'.*did you mean gate_sigma"),
    ("no_such_thing:=1", r"unknown parameter 'no_such_thing'"),
    ("gate_sigma=4", r"expected NAME:=VALUE"),
    (":=4", r"expected NAME:=VALUE"),
    ("initial_soc:=1.5", r"'initial_soc' = 1.5 is outside the allowed range \[0, 1\]"),
    ("gate_sigma:=abc", r"'gate_sigma' = 'abc' must be a float"),
    ("current_source:=battery", r"'current_source' = 'battery' is not allowed"),
    ("seed:=1.5", r"'seed' = 1.5 must be a int"),
])
def test_bad_items_refused_with_the_name(item, match):
    with pytest.raises(ParameterError, match=match):
        po.apply_overrides([item], SPECS)


def test_offline_runner_only_knows_its_own_nodes():
    from uav_prop_model.bags.offline import cli_nodes
    with pytest.raises(ParameterError, match=r"'seed'.*\(propulsion_node, estimator_node\)"):
        po.apply_overrides(["seed:=1"], cli_nodes())     # battery_sim's: not run offline


def test_offline_cli_applies_the_override_and_refuses_unknown(tmp_path, capsys):
    from uav_prop_model.bags.io import BagReader, deserialize
    from uav_prop_model.cli.offline import main

    bag = ROOT / "bags" / "docile"
    args = [str(bag), "--out", str(tmp_path / "o"), "--remap", "/mavros/battery:=/battery",
            "--duration", "5", "--no-report"]
    assert main(args + ["-p", "nope:=1"]) == 2
    assert "unknown parameter 'nope'" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
    assert main(args + ["-p", "initial_soc:=0.42", "--param", "output_period_s:=0.25"]) == 0
    assert "estimator_node.initial_soc=0.42" in capsys.readouterr().out
    with BagReader(tmp_path / "o") as r:
        ends = [deserialize(m.data, m.msgtype) for m in r.messages(["/uav_prop/endurance"])]
    assert ends[0].soc == pytest.approx(0.42, abs=2e-3)
    assert 17 <= len(ends) <= 22                       # 5 s at 0.25 s, not 0.5 s


def test_demo_and_bringup_parse_and_apply(tmp_path):
    from uav_prop_model.cli import bringup, demo

    a = demo.parse_args(["--initial-soc", "0.6", "-p", "voltage_noise_std_v:=0.04",
                         "-p", "mission:=dynamic"])
    o = demo.demo_overrides(a)
    assert o["battery_sim"]["voltage_noise_std_v"] == 0.04
    assert o["estimator_node"]["initial_soc"] == 0.6            # the demo's own flag kept
    assert o["mission_player"]["mission"] == "dynamic"          # -p wins over --mission
    with pytest.raises(ParameterError, match="voltage_noise_std_vv"):
        demo.demo_overrides(demo.parse_args(["-p", "voltage_noise_std_vv:=0.04"]))
    assert demo.main(["--out", str(tmp_path / "d"), "-p", "bad:=1"]) == 2

    b = bringup.parse_args(["--speed", "2", "-p", "gate_sigma:=4.5", "--set",
                            "estimator_node.reserve_soc=0.3"])
    o = bringup.overrides_from(b)
    assert o["estimator_node"] == {"reserve_soc": 0.3, "gate_sigma": 4.5}
    assert o["mission_player"]["speed"] == 2.0
    only = ("propulsion_node", "estimator_node")
    with pytest.raises(ParameterError, match="'seed'"):        # battery_sim not started
        bringup.overrides_from(bringup.parse_args(["-p", "seed:=3"]), only)
    assert bringup.main(["-p", "gate_sigma:=-1", "--only", "estimator_node"]) == 2
