"""The sample a filter is initialised from is its first measurement too (issue 27, item 2;
estimation/pack_filter.PackFilter.initialize): a take-off right after power-on with a pack of
5x the configured resistance read the sag as 23 points of SOC (P still held the 0.35 prior
when the loaded voltages came), and then 6 points low at 3 sigma after the climb."""
from uav_prop_model.bench.fault_cases import Run


def test_a_5x_pack_taking_off_at_power_on_is_covered_from_its_first_valid_output():
    r = Run(sim_params={"resistance_scale": 5.0}).fly(150.0)
    valid = [row for row in r.rows if row.valid]
    assert len(valid) > 100
    beyond = [row for row in valid if abs(row.soc - row.truth) > 2.0 * row.soc_std]
    assert not beyond, (len(beyond), beyond[0])
    assert not r.rows[0].valid and "initialised from this voltage" in r.rows[0].text
