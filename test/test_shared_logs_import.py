"""Every real log in ../shared/data/ imports without an error, each with the topics it holds
(issue 24: "imports that say what they found"). Skipped where ../shared is absent."""
import importlib

import pytest

pytest.importorskip("rclpy")

from uav_prop_model.bags.importers import importer_for  # noqa: E402
from uav_prop_model.config import shared_data  # noqa: E402

BAT, FC, NAV, PLAN = "/battery", "/uav_prop/flight_condition", "/uav_prop/navigation", \
    "/uav_prop/mission_plan"


def shared_logs() -> list:
    """(path, topics it holds): the logs of autopilot/, ulog/, flights/."""
    logs = []
    for sub, pattern in (("autopilot", "*.ulg"), ("autopilot", "*.bin"), ("ulog", "*.ulg"),
                         ("flights/cmu_m100", "*.csv")):
        d = shared_data(*sub.split("/"))
        logs += sorted(d.glob(pattern)) if d.is_dir() else []
    ss = shared_data("flights", "solar_surfer")
    return logs + ([ss] if ss.is_dir() else [])


# what each kind of log holds: a quadrotor ULog has no airspeed; ArduCopter also its mission;
# the "local" quadrotor flew without a GNSS fix (vehicle_gps_position.fix_type 0 throughout,
# no vehicle_global_position): battery only
HOLDS = {"px4_quadrotor_local.ulg": {BAT}, "px4_sitl_sample_events.ulg": {BAT, NAV},
         "ardupilot_copter_2023-07-06_10-12-18.bin": {BAT, NAV, PLAN},
         "solar_surfer": {BAT, FC}}
LOGS = shared_logs()


@pytest.mark.skipif(not LOGS, reason="../shared/data is absent")
@pytest.mark.parametrize("log", LOGS, ids=[p.name for p in LOGS])
def test_real_log_imports_with_its_topics(log, tmp_path, capsys):
    module = importer_for(str(log))
    assert module is not None, f"{log}: no importer"
    res = importlib.import_module(module).convert(log, tmp_path / "bag")
    want = HOLDS.get(log.name, {BAT, FC})          # an M100 CSV: battery and anemometer
    with capsys.disabled():
        print(f"\n{log.name}: " + ", ".join(f"{t} {n}" for t, n in sorted(res.counts.items()))
              + "".join(f"\n  note: {n}" for n in res.notes))
    assert want <= set(res.counts), f"{log.name}: {res.counts}"
    assert all(n > 0 for n in res.counts.values())
    assert res.duration_s > 10.0
