"""bench/fault_table: two fault-case runs as the before -> after table of docs/hardening.md."""
import math

from uav_prop_model.bench.fault_table import table


def _row(case, valid, flag):
    return {"case": case, "valid_pct": valid, "beyond_2sigma_pct": 0.0, "ok_beyond_4sigma": 0,
            "confident_wrong": 0, "max_valid_error_pts": 1.25, "flagged_after_s": flag,
            "met": "yes"}


def test_before_after_new_and_never():
    out = table([_row("a", 50.0, math.nan)], [_row("a", 97.3, 3.5), _row("b", 99.9, math.nan)])
    lines = out.splitlines()
    assert lines[0].startswith("| case | valid %") and len(lines) == 4
    assert "| a | 50.0 -> 97.3 |" in lines[2] and "never -> 4" in lines[2]
    assert lines[3].startswith("| b | new: 99.9 |") and "new: never" in lines[3]
    assert lines[2].endswith("| yes |")
