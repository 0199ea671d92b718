"""state_store: atomic save, resume, and every reason a state file is ignored."""
import json
import os

import numpy as np

from uav_prop_model.estimation.state_file import (Snapshot, config_hash, load_state,
                                        save_state)

H = config_hash({"pack": "3S 6.6 Ah"}, {"gate_sigma": 5.0})
P = [[1e4, 1.0, 0.0], [1.0, 50.0, 0.0], [0.0, 0.0, 20.0]]


def snap(**kw):
    d = dict(config_hash=H, stamp_s=123.0, soc=0.7, x=[1e4, 5.0, 3.0], P=P)
    d.update(kw)
    return Snapshot(**d)


def test_roundtrip_atomic_no_temp_left(tmp_path):
    path = tmp_path / "sub" / "state.json"
    save_state(path, snap(), now_wall_s=1000.0)
    save_state(path, snap(soc=0.69), now_wall_s=1001.0)
    assert sorted(os.listdir(path.parent)) == ["state.json"]
    s, why = load_state(path, H, max_age_s=60.0, now_wall_s=1010.0)
    assert why == "" and s.soc == 0.69 and np.allclose(s.P, P)


def test_config_hash_changes_with_config():
    assert config_hash({"a": 1}) == config_hash({"a": 1})
    assert config_hash({"a": 1}) != config_hash({"a": 2})


def test_rejections(tmp_path):
    path = tmp_path / "state.json"
    assert "does not exist" in load_state(path, H, 60.0, 0.0)[1]
    path.write_bytes(b"\x00\xff garbage")
    assert "corrupt" in load_state(path, H, 60.0, 0.0)[1]
    path.write_text("[1, 2]")
    assert "corrupt" in load_state(path, H, 60.0, 0.0)[1]
    save_state(path, snap(), now_wall_s=1000.0)
    assert "different pack" in load_state(path, "f" * 64, 60.0, 1000.0)[1]
    assert "old" in load_state(path, H, 60.0, 2000.0)[1]
    assert "future" in load_state(path, H, 60.0, 800.0)[1]
    for bad, word in ((dict(soc=1.5), "SOC"), (dict(x=[float("nan"), 0, 0]), "non-finite"),
                      (dict(P=[[1, 2, 0], [0, 1, 0], [0, 0, 1]]), "symmetric"),
                      (dict(P=[[1, 0, 0], [0, -1, 0], [0, 0, 1]]), "positive definite"),
                      (dict(x=[1, 2]), "shapes")):
        save_state(path, snap(**bad), now_wall_s=1000.0)
        s, why = load_state(path, H, 60.0, 1000.0)
        assert s is None and word in why, (bad, why)
    d = json.loads(json.dumps({"format": "other", "version": 1}))
    path.write_text(json.dumps(d))
    assert "format" in load_state(path, H, 60.0, 0.0)[1]


def test_v2_adaptive_state_and_adapted_parameters_round_trip(tmp_path):
    path = tmp_path / "state.json"
    P5 = np.diag([1e4, 50.0, 20.0, 1e-4, 1e-3, 1e-4]).tolist()   # the 6-state adaptive EKF
    ad = {"capacity_ah": 6.6, "capacity_scale": 0.9, "resistance_scale": 1.3}
    save_state(path, snap(x=[1e4, 5.0, 3.0, 0.9, 1.3, 0.01], P=P5, adapted=ad), now_wall_s=1000.0)
    s, why = load_state(path, H, 60.0, 1001.0)
    assert why == "" and s.adapted == ad and len(s.x) == 6 and np.allclose(s.P, P5)
    for bad in ({**ad, "capacity_scale": float("nan")}, {**ad, "resistance_scale": -1.0}):
        save_state(path, snap(x=[1e4, 5.0, 3.0, 0.9, 1.3, 0.01], P=P5, adapted=bad), now_wall_s=1000.0)
        s, why = load_state(path, H, 60.0, 1001.0)
        assert s is None and "adapted" in why
    save_state(path, snap(x=[1e4, 5.0, 3.0, 0.9, 1.3, 0.01], P=P), now_wall_s=1000.0)
    assert "shapes" in load_state(path, H, 60.0, 1001.0)[1]      # 5-state with a 3x3 P
    d = json.loads(path.read_text())
    d["version"] = 1                                              # the old format
    path.write_text(json.dumps(d))
    s, why = load_state(path, H, 60.0, 1001.0)
    assert s is None and "version" in why
