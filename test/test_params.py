"""The one parameter declaration (uav_prop_model.params.Param) and what comes from it:
frozen typed settings, the runtime-changeable flag, settings-dataclass fields."""
import math
import pickle
from dataclasses import dataclass

import pytest

from uav_prop_model.params import (Param, ParameterError, Settings, params_of,
                                   read_only_at_runtime, setting, validate_all)

SPECS = {
    "max_dt_s": Param(1.0, "largest step", "s", 0.001, 60.0, runtime_changeable=True),
    "cells": Param(0, "cells in series", "-", 0, 24),
    "mode": Param("auto", "source", choices=("auto", "model")),
    "soc": Param(math.nan, "initial SOC", "-", 0.0, 1.0, allow_nan=True),
}


def test_settings_are_frozen_and_typed_with_attribute_and_item_access():
    s = validate_all("node", SPECS, {"max_dt_s": 2, "cells": 3})
    assert isinstance(s, Settings)
    assert s.max_dt_s == 2.0 and type(s.max_dt_s) is float     # int -> float by the Param
    assert s["cells"] == 3 and s.mode == "auto" and math.isnan(s.soc)
    with pytest.raises(AttributeError):
        s.max_dt_s = 3.0
    with pytest.raises(AttributeError, match="no parameter 'max_dt'"):
        s.max_dt
    assert dict(s)["cells"] == 3 and s.replace(cells=4).cells == 4 and s.cells == 3
    assert pickle.loads(pickle.dumps(s)).replace(soc=0.5) == s.replace(soc=0.5)


def test_the_declaration_checks_type_range_and_choices():
    with pytest.raises(ParameterError, match=r"outside the allowed range \[0, 24\]"):
        validate_all("node", SPECS, {"cells": 25})
    with pytest.raises(ParameterError, match="must be a int"):
        validate_all("node", SPECS, {"cells": 2.5})
    with pytest.raises(ParameterError, match="one of 'auto', 'model'"):
        validate_all("node", SPECS, {"mode": "x"})
    with pytest.raises(ParameterError, match="unknown parameter"):
        validate_all("node", SPECS, {"max_dt": 1.0})


def test_one_runtime_flag_decides_what_may_change_on_a_running_node():
    assert read_only_at_runtime(SPECS, ["max_dt_s", "cells", "typo"]) == ["cells", "typo"]
    from uav_prop_model.filters import ESTIMATOR_PARAMS
    assert [k for k, p in ESTIMATOR_PARAMS.items() if p.runtime_changeable] == [
        "gate_sigma", "reserve_soc", "bounds_k_sigma"]


def test_a_settings_field_is_declared_once():
    @dataclass(frozen=True)
    class Tuning:
        tau_s: float = setting(2.0, "time constant", "s", 0.0, 10.0)
        n: int = 3                               # not a parameter

    assert Tuning().tau_s == 2.0
    assert list(params_of(Tuning)) == ["tau_s"]
    assert params_of(Tuning)["tau_s"].range_text() == "[0, 10] s"
