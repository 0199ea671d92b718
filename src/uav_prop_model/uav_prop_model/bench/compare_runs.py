"""Did a change alter any figure? Compare two runs value by value (a refactor's check).

    python -m uav_prop_model.bench.compare_runs OUT_BEFORE OUT_AFTER
    python -m uav_prop_model.bench.compare_runs --bags BAG_BEFORE BAG_AFTER

The first form compares the result files the make targets write (``demo/summary.json``,
``reproduce/summary.json``, ``realdata/results.json``, ``bench/results.json`` under each
``out/``): every number and string, except the fields that are wall time, speed, paths or
run ids (:data:`SKIP`). The second compares two output bags of ``uav_prop offline`` message by
message, every numeric field of every topic (stamps excluded). Both print, per file or topic,
how many values were compared, how many differ and the largest relative difference, and exit
1 if anything differs beyond ``--rel-tol`` (default 0: bit-identical).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

RESULT_FILES = ("demo/summary.json", "reproduce/summary.json", "realdata/results.json",
                "bench/results.json")
# fields that are not figures of the estimate: time, speed, where and which run
SKIP = ("wall", "speed", "cpu_us", "_us", "ms_median", "x_realtime", "realtime", "x_real_time",
        "cpu_vs_ukf", "figures", "domain_id", "python", "messages_by_topic",
        "messages_published", "jobs", "executor", "html", "report", "path", "plots", "bag",
        "out", "equivalent_command", "definitions", "data")


def _rel_diff(a, b) -> float:
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        if math.isnan(a) and math.isnan(b):
            return 0.0
        if a == b:
            return 0.0
        return abs(a - b) / max(abs(a), abs(b)) if math.isfinite(a - b) else math.inf
    return 0.0 if a == b else math.inf


def compare_values(a, b, path: str = "") -> tuple[int, list[tuple[float, str]]]:
    """(values compared, [(relative difference, 'path: a -> b')]) of two JSON-like trees."""
    if path and any(s in path.rsplit(".", 1)[-1] for s in SKIP):
        return 0, []
    if isinstance(a, dict) and isinstance(b, dict):
        n, diffs = 0, []
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                diffs.append((math.inf, f"{path}.{k}: only in {'after' if k in b else 'before'}"))
                continue
            m, d = compare_values(a[k], b[k], f"{path}.{k}")
            n, diffs = n + m, diffs + d
        return n, diffs
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return 0, [(math.inf, f"{path}: {len(a)} items before, {len(b)} after")]
        n, diffs = 0, []
        for i, (x, y) in enumerate(zip(a, b)):
            m, d = compare_values(x, y, f"{path}[{i}]")
            n, diffs = n + m, diffs + d
        return n, diffs
    d = _rel_diff(a, b)
    return 1, ([(d, f"{path}: {a!r} -> {b!r}")] if d > 0.0 else [])


def _bag_values(bag: Path) -> dict[str, list[dict]]:
    """{topic: [{field: value}]} of every message's numeric fields (header stamps left out)."""
    from ..bags.io import BagReader, deserialize
    from ..ros.msg_yaml import to_dict

    out: dict[str, list[dict]] = {}
    with BagReader(bag) as r:
        for m in r.messages():
            plain = to_dict(deserialize(m.data, m.msgtype))
            plain.pop("header", None)
            out.setdefault(m.topic, []).append(plain)
    return out


def _report(name: str, n: int, diffs: list, rel_tol: float) -> bool:
    diffs.sort(key=lambda d: -d[0])
    worst = diffs[0][0] if diffs else 0.0
    print(f"{name}: {n} values compared, {len(diffs)} differ, largest relative difference "
          f"{worst:.2g}")
    for _, text in diffs[:6]:
        print("   ", text)
    return worst <= rel_tol


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m uav_prop_model.bench.compare_runs",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("before", help="out/ folder (or, with --bags, output bag) before the change")
    ap.add_argument("after", help="the same after the change")
    ap.add_argument("--bags", action="store_true", help="compare two output bags")
    ap.add_argument("--rel-tol", type=float, default=0.0,
                    help="largest relative difference that still counts as the same (default 0)")
    a = ap.parse_args(argv)
    ok = True
    if a.bags:
        before, after = _bag_values(Path(a.before)), _bag_values(Path(a.after))
        for topic in sorted(set(before) | set(after)):
            n, diffs = compare_values(before.get(topic, []), after.get(topic, []), topic)
            ok &= _report(topic, n, diffs, a.rel_tol)
        return 0 if ok else 1
    for rel in RESULT_FILES:
        fa, fb = Path(a.before) / rel, Path(a.after) / rel
        if not (fa.is_file() and fb.is_file()):
            print(f"{rel}: not in both folders (before {fa.is_file()}, after {fb.is_file()})")
            continue
        n, diffs = compare_values(json.loads(fa.read_text()), json.loads(fb.read_text()), rel)
        ok &= _report(rel, n, diffs, a.rel_tol)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
