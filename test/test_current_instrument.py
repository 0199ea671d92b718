"""The resistance scale is not biased by the current sensor's noise (filters/current_instrument.py,
errors in variables): the simulated pack (true k_r 1.10, k_c 0.97, current noise 0.1 A) flown
through the whole estimator for 20 minutes of the docile mission. Before the instrument k_r
walked 1.10 -> 0.75 and the SOC drifted a point low; without current noise it stayed."""
import pytest

from uav_prop_model.filters.current_instrument import STEP_SIGMAS, CurrentInstrument


def test_the_instrument_is_the_previous_current_unless_the_current_stepped():
    inst = CurrentInstrument(0.1 ** 2)
    assert inst(6.0) == 6.0                      # first sample: itself
    assert inst(6.1) == 6.0                      # noise-sized change: the previous sample
    assert inst(6.2) == 6.1
    step = 6.2 + STEP_SIGMAS * 0.1 + 0.05
    assert inst(step) == step                    # a true step: the present current
    inst.reset()
    assert inst(3.0) == 3.0


@pytest.fixture(scope="module")
def flight():
    from uav_prop_model.bench.fault_cases import Run
    return Run().fly(1200.0)


def test_resistance_scale_not_walked_down_by_the_current_noise(flight):
    e = flight.est.core.filter.ekf
    assert e.resistance_scale == pytest.approx(1.10, abs=0.08), e.resistance_scale
    assert e.capacity_scale == pytest.approx(0.97, abs=0.02)
    assert abs(e.soc - flight.sim.soc) < 0.004, (e.soc, flight.sim.soc)
