"""bench.m100_check: the multirotor identification on real M100 flights, checked on held-out
flights (skipped without the cmu_m100 data). No figure is pinned: the calibrated model must
beat the description on flights it did not see, and its terms must have a finite sigma."""
import math

import pytest

from uav_prop_model.bench import m100_check
from uav_prop_model.identification.segments import SegmentCriteria

needs_data = pytest.mark.skipif(not m100_check.default_data_dir().is_dir(),
                                reason="no cmu_m100 data")


@needs_data
def test_calibrated_beats_described_on_held_out_flights():
    out = m100_check.run()
    assert not set(out["fit_flights"]) & set(out["check_flights"])
    assert {s.log for s in out["train"]}.isdisjoint({w.log for w in out["check"]})
    assert (out["calibrated"]["mean_abs_relative"]
            < out["described"]["mean_abs_relative"])
    assert all(math.isfinite(s) and s > 0 for s in out["fit"].sigma.values())
    # segments slower than a fixed-wing's airborne minimum are kept (hover, slow legs)
    assert min(s.airspeed_mps for s in out["train"]) < SegmentCriteria().min_airspeed_mps
    text = m100_check.render(out)
    assert "figure_of_merit" in text and "held-out" in text
