"""`uav_prop offline` says how the run went: the valid share of the estimates, the main reason
of the others, exit status 3 below 50 % valid after the estimator's 120 s start-up (a 6S
configuration on the 3S docile bag: every estimate not valid, which used to exit 0 without a
word); the count is the report's too. A run within the start-up is said, not judged."""
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BAG = ROOT / "bags" / "docile"
ARGS = ["--remap", "/mavros/battery:=/battery"]


def test_message_kind_drops_numbers_and_lists_of_numbers():
    from uav_prop_model.bags.validity import message_kind
    a = ("rejected battery sample: pack misconfigured: 24.22 V is 8.07 V/cell for the "
         "configured 3S (plausible 2.5-4.45 V/cell); it fits 6S, 7S, 8S, 9S -- check "
         "pack_cells_series")
    b = a.replace("24.22", "22.48").replace("8.07", "7.49").replace("6S, 7S, 8S, 9S",
                                                                      "5S, 6S, 7S, 8S")
    assert message_kind(a) == message_kind(b.replace("5S, 6S, 7S, 8S", "6S, 7S"))
    assert message_kind(a) == message_kind(b)
    assert message_kind("converging (SOC sigma 0.063)") == \
        message_kind("converging (SOC sigma 0.350)")
    assert message_kind("information only") == "information only"    # no "inf" in words
    assert message_kind("ok") != message_kind("converging (SOC sigma 0.063)")


def test_tally_counts_valid_and_groups_the_reasons():
    from uav_prop_model.bags.validity import ValidityTally
    v = ValidityTally()
    for k in range(7):
        v.add(False, 0.5, f"converging (SOC sigma 0.{k:03d})", 1000.0 + 15.0 * k)
    v.add(True, float("nan"), "ok", 1200.0)          # "valid" without a SOC: not valid
    for _ in range(2):
        v.add(True, 0.5, "ok", 1200.0)
    assert (v.estimates, v.valid) == (10, 2) and v.valid_fraction == pytest.approx(0.2)
    assert not v.failed()                  # t 1000..1090: the start-up, 1 of 3 after it not valid
    v.add(False, 0.5, "stale", 1130.0)     # after it: 2 valid of 4
    assert (v.judged, v.judged_valid) == (4, 2) and not v.failed()
    v.add(False, 0.5, "stale", 1140.0)
    assert v.failed() and v.judged_valid_fraction == pytest.approx(0.4)
    assert v.main_reasons() == [(7, "converging (SOC sigma 0.000)"), (2, "stale"), (1, "ok")]
    assert "valid 16.7%" in v.lines()[0] and "after the first 120 s: 40.0% valid" in v.lines()[0]


def test_offline_below_half_valid_says_why_and_exits_3(tmp_path, capsys):
    from uav_prop_model.cli.offline import main
    rc = main([str(BAG), "--out", str(tmp_path / "o"), *ARGS, "--duration", "200",
               "-p", "pack_cells_series:=6", "--no-report"])
    out, err = capsys.readouterr()
    assert rc == 3
    assert "valid 0.0%, not valid 100.0%" in out
    assert "main reason" in err and "pack" in err
    assert re.search(r"configured (for 6 cells|6S)", err)       # what is wrong, with its figure
    assert (tmp_path / "o" / "metadata.yaml").is_file()       # the bag is written all the same


def test_offline_within_the_startup_is_said_not_judged(tmp_path, capsys):
    from uav_prop_model.cli.offline import main
    rc = main([str(BAG), "--out", str(tmp_path / "o"), *ARGS, "--duration", "20",
               "--no-report"])
    out = capsys.readouterr().out
    assert rc == 0 and "start-up: not judged" in out
    assert "initialised from this voltage" in out   # the first output: not yet an estimate


def test_offline_of_a_good_run_exits_0_and_its_count_is_the_reports(tmp_path, capsys):
    from uav_prop_model.cli.offline import main
    rep = tmp_path / "rep"
    rc = main([str(BAG), "--out", str(tmp_path / "o"), *ARGS, "--duration", "200",
               "--report", str(rep)])
    out = capsys.readouterr().out
    assert rc == 0
    import json
    s = json.loads((rep / "report.json").read_text())
    assert 0.5 < s["valid_fraction"] < 1.0          # the first output is not valid
    assert f"valid {s['valid_fraction']:.1%}" in out
    assert s["invalid_reasons"][0]["text"].startswith("initialised from this voltage")
