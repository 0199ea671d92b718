"""The fault cases' figures of two runs side by side, as the markdown table of
docs/hardening.md ("before -> after" per column)::

    python -m uav_prop_model.bench.fault_cases --json AFTER.json
    python -m uav_prop_model.bench.fault_table BEFORE.json AFTER.json

A case only in AFTER is "new: x"; the ``met`` column is AFTER's (its targets:
:func:`.fault_cases.targets_met`)."""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

COLUMNS = (("valid %", "valid_pct", "{:.1f}"), ("> 2 sigma %", "beyond_2sigma_pct", "{:.1f}"),
           ("OK > 4 sigma", "ok_beyond_4sigma", "{:d}"), ("confident wrong", "confident_wrong",
                                                          "{:d}"),
           ("max err pts", "max_valid_error_pts", "{:.1f}"), ("flagged after s",
                                                              "flagged_after_s", "{:.0f}"))


def _cell(fmt: str, value) -> str:
    if isinstance(value, float) and math.isnan(value):
        return "never"
    return fmt.format(value)


def table(before: list[dict], after: list[dict]) -> str:
    """The markdown table of ``after``'s cases, each column ``before -> after``."""
    old = {r["case"]: r for r in before}
    lines = ["| case | " + " | ".join(c[0] for c in COLUMNS) + " | met |",
             "|---|" + "---|" * (len(COLUMNS) + 1)]
    for r in after:
        o = old.get(r["case"])
        cells = [(f"{_cell(f, o[k])} -> " if o else "new: ") + _cell(f, r[k])
                 for _, k, f in COLUMNS]
        lines.append(f"| {r['case']} | " + " | ".join(cells) + f" | {r.get('met', '')} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m uav_prop_model.bench.fault_table",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("before", help="fault_cases --json of the earlier run")
    ap.add_argument("after", help="fault_cases --json of the later run")
    a = ap.parse_args(argv)
    print(table(*(json.loads(Path(p).read_text()) for p in (a.before, a.after))))
    return 0


if __name__ == "__main__":
    sys.exit(main())
