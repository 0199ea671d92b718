"""Configuration typos are refused at start with the file and key (issue 12): node params
files (rclpy ignores undeclared names silently), config/*.yaml sections, a broken aircraft
file given to the estimator; set_parameters with an unknown name names it."""
import os
import shutil
import time

import pytest
import yaml

rclpy = pytest.importorskip("rclpy")
from rcl_interfaces.msg import Parameter as ParameterMsg  # noqa: E402
from rcl_interfaces.msg import ParameterType, ParameterValue  # noqa: E402
from rcl_interfaces.srv import SetParameters  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402

from uav_prop_model.battery.chemistry import BatteryParams  # noqa: E402
from uav_prop_model.filters.fixed import EstimatorConfig  # noqa: E402
from uav_prop_model.config import ConfigError, config_dir  # noqa: E402
from uav_prop_model.ros.estimator_node import EstimatorNode, EstimatorMsgProcessor  # noqa: E402
from uav_prop_model.params import ParameterError  # noqa: E402
from uav_prop_model.ros.params import check_overrides  # noqa: E402

DOMAIN_ID = 113 + (os.getpid() % 45) * 2   # private (odd: apart from test_clocks)


def _ctx(args):
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, args=args, domain_id=DOMAIN_ID)
    return ctx


def test_unknown_key_in_node_params_file_refused_with_file_and_key(tmp_path):
    path = tmp_path / "est.yaml"
    path.write_text(yaml.safe_dump({"estimator_node": {"ros__parameters": {
        "reserve_soc": 0.25, "reserve_sco": 0.3}}}))
    argv = ["estimator_node", "--ros-args", "--params-file", str(path)]
    ctx = _ctx(argv)
    try:
        with pytest.raises(ParameterError) as exc:
            node = rclpy.create_node("estimator_node", context=ctx)
            check_overrides(node, {"reserve_soc": None}, argv)
        text = str(exc.value)
        assert "'reserve_sco'" in text and str(path) in text and "estimator_node" in text
        # the real node refuses it too (argv from sys.argv as a console script would have)
        old = list(os.sys.argv)
        os.sys.argv[:] = argv
        try:
            with pytest.raises(ParameterError, match="reserve_sco"):
                EstimatorNode(context=ctx)
        finally:
            os.sys.argv[:] = old
    finally:
        rclpy.shutdown(context=ctx)


def test_unknown_key_in_a_shared_section_only_warned(tmp_path):
    path = tmp_path / "all.yaml"
    path.write_text(yaml.safe_dump({"/**": {"ros__parameters": {"other_nodes_key": 1}}}))
    argv = ["x", "--ros-args", "--params-file", str(path)]
    ctx = _ctx(argv)
    try:
        node = rclpy.create_node("n", context=ctx)
        check_overrides(node, {}, argv)         # no exception: another node's key
    finally:
        rclpy.shutdown(context=ctx)


def test_misspelt_section_of_config_yaml_refused(tmp_path):
    src = config_dir()
    bad = tmp_path / "battery.yaml"
    data = yaml.safe_load((src / "battery.yaml").read_text())
    bad.write_text(yaml.safe_dump({**data, "batery_extra": {"x": 1}}))
    with pytest.raises(ConfigError, match=r"batery_extra"):
        BatteryParams.from_yaml(bad)
    est = tmp_path / "estimator.yaml"
    est.write_text(yaml.safe_dump({**yaml.safe_load((src / "estimator.yaml").read_text()),
                                   "estimatr": {}}))
    with pytest.raises(ConfigError, match=r"estimator.yaml.*estimatr"):
        EstimatorConfig.from_yaml(est)


def test_broken_aircraft_file_refuses_the_estimator(tmp_path):
    d = tmp_path / "cfg"
    shutil.copytree(config_dir(), d)
    data = yaml.safe_load((d / "aircraft.yaml").read_text())
    key = next(k for k, v in data.items() if isinstance(v, (int, float)))
    data["wing_aera_m2"] = data[key]                      # a typo
    (d / "aircraft.yaml").write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r"aircraft.yaml.*wing_aera_m2"):
        EstimatorMsgProcessor({"config_dir": str(d)})
    # no aircraft files at all: endurance from the measured power, said
    empty = tmp_path / "empty"
    empty.mkdir()
    shutil.copy(config_dir() / "battery.yaml", empty / "battery.yaml")
    e = EstimatorMsgProcessor({"config_dir": str(empty)})
    assert e.core.outputs.power is not None and "aircraft.yaml" in e.core.powertrain_message


def test_set_parameters_with_an_unknown_name_names_it():
    ctx = _ctx(["x"])
    try:
        node = EstimatorNode(context=ctx, namespace="/typo")
        cli = rclpy.create_node("cli", namespace="/typo", context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        ex.add_node(cli)
        client = cli.create_client(SetParameters, "/typo/estimator_node/set_parameters")
        end = time.monotonic() + 10.0
        while not client.service_is_ready() and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
        req = SetParameters.Request(parameters=[ParameterMsg(
            name="reserve_sco", value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                     double_value=0.3))])
        fut = client.call_async(req)
        ex.spin_until_future_complete(fut, timeout_sec=10.0)
        res = fut.result().results[0]
        assert not res.successful and "reserve_sco" in res.reason
        node.destroy_node()
        cli.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
