"""The README's figures, generated from the results the make targets write (one command, dated).

    python -m uav_prop_model.bench.figures [--run] [--check] [--readme README.md] [--out out]

Reads ``out/demo/summary.json`` (``make demo``), ``out/reproduce/summary.json`` (``make
reproduce``), ``out/realdata/results.json`` (``make realdata``) and ``out/bench/results.json``
(``make bench``); ``--run`` runs those four first (``make figures`` does; about 7 min on 2 quiet
cores). It rewrites the README between the ``<!-- figures:NAME begin -->`` / ``end`` markers:
the measured-figures table and the estimators table, each row with the date of the result it
came from and the noise of a rerun beside it, so nothing stands in the README that the current
code did not produce. ``--check`` (``make figures-check`` = ``--run --check``) rewrites nothing
and compares every number of those tables with the results, within the row's noise: exit 1 and
one line per figure that moved. A missing result file is an error naming the make target that
writes it.
"""
from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import re
import subprocess
import sys
from pathlib import Path

# (result, module, arguments): what --run runs, in this order (the make targets' commands)
RUNS = [
    ("demo", "uav_prop_model.cli.demo", ["--mission", "docile", "--speed", "0"]),
    ("reproduce", "uav_prop_model.bench.reproduce", []),
    ("realdata", "uav_prop_model.bench.realdata",
     ["--data", "../shared/data/flights/cmu_m100", "--jobs", "2"]),
    ("bench", "uav_prop_model.bench", ["--docs", "docs/bench.md"]),
]
RESULT_FILES = {"demo": "demo/summary.json", "reproduce": "reproduce/summary.json",
                "realdata": "realdata/results.json", "bench": "bench/results.json"}
# the bench rows the README shows (all 22 are in docs/bench.md)
BENCH_ROWS = [("docile_nominal", "docile nominal"), ("docile_soc_plus30", "docile initial SOC +30"),
              ("docile_capacity_fade10", "docile capacity -10 %"),
              ("docile_resistance_plus30", "docile resistance +30 %"),
              ("docile_sensor_noise_bias", "docile noise + bias"),
              ("docile_progpy_matched", "docile ProgPy matched"),
              ("docile_progpy_raw", "docile ProgPy raw (nameplate only)"),
              ("docile_real_pack", "docile real pack (3x R, 40 mV)"),
              ("dynamic_nominal", "dynamic nominal")]
BENCH_ESTIMATORS = ["uav_prop_ekf", "uav_prop_ekf_adaptive", "px4_style", "progpy_ukf"]


class MissingResult(SystemExit):
    pass


def load_results(out_dir: Path) -> dict[str, tuple[dict, str]]:
    """{name: (json, date 'YYYY-MM-DD HH:MM UTC' of the file)} for every result file."""
    res = {}
    for name, rel in RESULT_FILES.items():
        path = out_dir / rel
        if not path.is_file():
            raise MissingResult(f"figures: {path} is missing: run `make {name}` first "
                                f"(or `make figures`, which runs all four)")
        stamp = dt.datetime.fromtimestamp(path.stat().st_mtime, dt.timezone.utc)
        res[name] = (json.loads(path.read_text()), stamp.strftime("%Y-%m-%d %H:%M UTC"))
    return res


def _pct(x) -> str:
    return "n/a" if x is None else f"{100 * x:.1f} %"


def _pts(x) -> str:
    return "n/a" if x is None else f"{100 * x:.2f}"


# the noise stated beside each row: how far a rerun of the same code may move its numbers.
# "last digit +-N": seeded and deterministic up to float or scheduling order; "x/F": a speed,
# within a factor F on a machine of the same kind under a different load
SEEDED = "last digit ±1 (seeded)"
DDS = "last digit ±5 (DDS scheduling)"
SPEED = "x/2 (machine load)"


def figures_table(res: dict, commit: str) -> str:
    demo, demo_date = res["demo"]
    rep, rep_date = res["reproduce"]
    real, real_date = res["realdata"]
    bench, bench_date = res["bench"]
    speed = bench["speed"]
    med = {k: v["median"] for k, v in real["median"].items()}
    rows = [
        ("demo, docile through DDS: accuracy",
         f"final SOC true/est {demo['final_soc_true']:.4f} / {demo['final_soc_est']:.4f}; "
         f"SOC RMSE after 120 s {_pts(demo['soc_rmse_after_120s'])} points; endurance error "
         f"median {_pct(demo['endurance_err_median_frac'])}, p90 "
         f"{_pct(demo['endurance_err_p90_frac'])}; bounds contain the actual "
         f"{_pct(demo['endurance_bounds_cover_frac'])}", DDS, "`make demo`", demo_date),
        ("demo, docile through DDS: speed",
         f"{demo['sim_s']:.0f} s sim in {demo['wall_s']:.0f} s wall = "
         f"{demo['speed_x_real_time']:.1f}x real time", SPEED, "`make demo`", demo_date),
        ("the paper's UAV (docile / dynamic)",
         f"final SOC {_pct(rep['docile']['final_soc'])} / {_pct(rep['dynamic']['final_soc'])}"
         f" (paper 20 % / 22 %); docile final voltage {rep['docile']['final_voltage_v']:.2f} V",
         SEEDED, "`make reproduce`", rep_date),
        ("21 real DJI M100 flights, nameplate only (medians)",
         f"valid airborne {_pct(med['valid_frac_airborne'])}; SOC RMSE vs coulomb count "
         f"{_pts(med['soc_rmse_vs_coulomb'])} points; within 2 sigma "
         f"{_pct(med['soc_2sigma_coverage'])}; voltage RMSE "
         f"{med['voltage_rmse_airborne_v']:.3f} V; rest gap {med['soc_rest_gap']:+.3f}; "
         f"endurance slope {med['endurance_slope']:.2f} (target -1)", SEEDED,
         "`make realdata`", real_date),
        ("one operating-point solve / EKF step fixed / adaptive (default)",
         f"{speed['solve_us']:.1f} us / {speed['ekf_us']:.1f} us / "
         f"{speed['ekf_adaptive_us']:.1f} us (adaptive/fixed "
         f"{speed['ekf_adaptive_us'] / speed['ekf_us']:.2f}, side by side)", SPEED,
         "`make bench`", bench_date),
        ("a mission through the estimator's processor / the bare EKF step",
         f"{speed['mission_x_realtime']:.0f}x / {speed['mission_x_realtime_battery_ekf']:.0f}x "
         f"real time", SPEED, "`make bench`", bench_date),
    ]
    lines = [f"Generated by `make figures` (`python -m uav_prop_model.bench.figures`) from commit "
             f"{commit}; each row's date is that of the result it was read from, and its noise "
             f"how far a rerun may move it (`make figures-check` reruns and compares).", "",
             "| what | figure | noise | command | run |", "|---|---|---|---|---|"]
    lines += [f"| {' | '.join(r)} |" for r in rows]
    return "\n".join(lines)


def bench_table(res: dict) -> str:
    bench, date = res["bench"]
    results = bench["results"]
    lines = [f"SOC RMSE after 120 s in points; endurance = median |predicted - true remaining| / "
             f"true remaining from 5 min (`make bench`, run {date}; all "
             f"{len(results)} scenarios in [docs/bench.md](docs/bench.md)):", "",
             "| scenario | SOC: EKF / adaptive / PX4-style / ProgPy UKF "
             "| endurance %: EKF / adaptive / PX4-style / UKF | noise |", "|---|---|---|---|"]
    for key, label in BENCH_ROWS:
        row = results.get(key, {})
        soc = " / ".join(_pts(row.get(e, {}).get("soc_rmse")) for e in BENCH_ESTIMATORS)
        end = " / ".join(_pts(row.get(e, {}).get("endurance_err_median"))
                         for e in BENCH_ESTIMATORS)
        lines.append(f"| {label} | {soc} | {end} | {SEEDED} |")
    return "\n".join(lines)


def targets_table(res: dict) -> str:
    """The bench's targets: how many scenarios each filter meets, and the speed targets."""
    bench, date = res["bench"]
    tg, ass, sp = bench["targets"], bench["assessment"], bench["speed"]
    fixed, adaptive = ass.get("uav_prop_ekf", {}), ass.get("uav_prop_ekf_adaptive", {})

    def met(key: str) -> str:
        n = len(fixed)
        return (f"fixed {sum(bool(v.get(key)) for v in fixed.values())}/{n}, adaptive "
                f"{sum(bool(v.get(key)) for v in adaptive.values())}/{len(adaptive)}")

    yes = {True: "yes", False: "no"}
    rows = [
        (f"SOC RMSE <= {100 * tg['soc_rmse_max']:g} point", met("soc_rmse_ok"), SEEDED),
        (f"endurance median error <= {100 * tg['endurance_err_median_max']:g} %",
         met("endurance_median_ok"), SEEDED),
        (f">= {tg['endurance_vs_px4_factor_min']:g}x lower endurance error than PX4-style",
         met("endurance_vs_px4_ok"), SEEDED),
        (f">= {tg['cpu_vs_ukf_factor_min']:g}x less CPU than ProgPy's UKF at equal or better "
         f"SOC RMSE", met("cpu_vs_ukf_ok"), "last digit ±3 (CPU times)"),
        (f"`ekf_us` <= {tg['ekf_us_max']:g} (the default, adaptive filter)",
         f"adaptive {sp['ekf_adaptive_us']:.1f} us: {yes[bool(ass['speed']['ekf_us_ok'])]}; "
         f"fixed {sp['ekf_us']:.1f} us", SPEED),
        (f"`solve_us` <= {tg['solve_us_max']:g}",
         f"{sp['solve_us']:.1f} us: {yes[bool(ass['speed']['solve_us_ok'])]}", SPEED),
        (f"`mission_x_realtime` >= {tg['mission_x_realtime_min']:g}",
         f"{sp['mission_x_realtime']:.0f}x: {yes[bool(ass['speed']['mission_x_realtime_ok'])]}",
         SPEED),
    ]
    lines = [f"Targets (`make bench`, run {date}; for every miss how much and why: "
             f"[docs/bench.md](docs/bench.md)):", "", "| target | scenarios or figure met "
             "| noise |", "|---|---|---|"]
    return "\n".join(lines + [f"| {a} | {b} | {c} |" for a, b, c in rows])


def sections(res: dict, commit: str) -> dict[str, str]:
    """{marker name: generated body} of every README section this module writes."""
    return {"measured": figures_table(res, commit),
            "bench": bench_table(res) + "\n\n" + targets_table(res)}


_NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?")


def _rows(body: str) -> dict[str, tuple[list[str], str]]:
    """{first cell: (the numbers of the other cells but the noise and the date, noise)} of
    every table row of a generated section."""
    out = {}
    for line in body.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) < 3 or set(cells[1]) <= set("-"):
            continue
        noise = next((c for c in cells if c.startswith(("last digit", "x/"))), None)
        if noise is None:
            continue        # the header row
        i = cells.index(noise)
        out[cells[0]] = ([n for c in cells[1:i] for n in _NUMBER.findall(c)], noise)
    return out


def _within(old: str, new: str, noise: str) -> bool:
    a, b = float(old), float(new)
    m = re.match(r"x/(\d+(?:\.\d+)?)", noise)
    if m:
        f = float(m.group(1))
        return (a == b == 0.0) or (a > 0 and b > 0 and 1 / f <= b / a <= f)
    digits = len(old.split(".")[1]) if "." in old else 0
    n = int(re.search(r"±(\d+)", noise).group(1))
    return abs(a - b) <= n * 10.0 ** -digits + 1e-12


def check(readme_text: str, fresh: dict[str, str]) -> list[str]:
    """The README's figures against freshly generated sections: one line per row whose
    numbers moved beyond the noise stated beside them, or that is missing on either side."""
    bad = []
    for name, body in fresh.items():
        pat = re.compile(rf"<!-- figures:{name} begin -->\n(.*?)<!-- figures:{name} end -->",
                         re.S)
        m = pat.search(readme_text)
        if m is None:
            bad.append(f"{name}: no section in the README")
            continue
        have, now = _rows(m.group(1)), _rows(body)
        for row, (nums, noise) in now.items():
            if row not in have:
                bad.append(f"{name}: row '{row}' is not in the README")
            elif len(have[row][0]) != len(nums):
                bad.append(f"{name}: '{row}': README {have[row][0]}, now {nums}")
            else:
                moved = [f"{a} -> {b}" for a, b in zip(have[row][0], nums)
                         if not _within(a, b, noise)]
                if moved:
                    bad.append(f"{name}: '{row}' ({noise}): " + ", ".join(moved))
        bad += [f"{name}: README row '{r}' is no longer generated" for r in have if r not in now]
    return bad


def replace_section(text: str, name: str, body: str) -> str:
    pat = re.compile(rf"(<!-- figures:{name} begin -->\n).*?(<!-- figures:{name} end -->)", re.S)
    if not pat.search(text):
        raise SystemExit(f"figures: the README has no '<!-- figures:{name} begin/end -->' "
                         f"markers")
    return pat.sub(lambda m: m.group(1) + body + "\n" + m.group(2), text)


def run_all(out_dir: Path, write_docs: bool = True) -> None:
    """Run the four make targets' commands into ``out_dir`` (``write_docs`` False: the bench
    does not rewrite docs/bench.md, for a check that changes nothing in the tree)."""
    for name, module, args in RUNS:
        if not write_docs and "--docs" in args:
            args = args[:args.index("--docs")] + args[args.index("--docs") + 2:]
        cmd = [sys.executable, "-m", module, *args, "--out", str(out_dir / name)]
        print("figures: running", " ".join(cmd[1:]), flush=True)
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)


def git_commit(root: Path) -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, text=True,
                              capture_output=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m uav_prop_model.bench.figures",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--readme", default="README.md", help="README to rewrite (default README.md)")
    ap.add_argument("--out", default="out", help="where the make targets wrote their results")
    ap.add_argument("--run", action="store_true", help="run demo, reproduce, realdata, bench first")
    ap.add_argument("--check", action="store_true",
                    help="do not rewrite: compare the README's figures with the results "
                         "(after --run: with a rerun) within the noise stated beside each; "
                         "exit 1 on any figure that moved beyond it")
    a = ap.parse_args(argv)
    out_dir, readme = Path(a.out), Path(a.readme)
    if a.run:
        run_all(out_dir, write_docs=not a.check)
    res = load_results(out_dir)
    text = readme.read_text()
    fresh = sections(res, git_commit(readme.parent))
    if a.check:
        bad = check(text, fresh)
        for line in bad:
            print("figures: MOVED", line)
        print(f"figures: {readme} " + (f"{len(bad)} figure row(s) moved beyond their noise"
                                       if bad else "matches the results within the noise"))
        return 1 if bad else 0
    for name, body in fresh.items():
        text = replace_section(text, name, body)
    tmp = readme.with_suffix(".tmp")
    tmp.write_text(text)
    os.replace(tmp, readme)
    print(f"figures: {readme} updated from {out_dir}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
