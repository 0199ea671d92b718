"""The README's figures, generated from the results the make targets write (one command, dated).

    python -m uav_prop_model.bench.figures [--run] [--readme README.md] [--out out]

Reads ``out/demo/summary.json`` (``make demo``), ``out/reproduce/summary.json`` (``make
reproduce``), ``out/realdata/results.json`` (``make realdata``) and ``out/bench/results.json``
(``make bench``); ``--run`` runs those four first (``make figures`` does; about 7 min on 2 quiet
cores). It rewrites the README between the ``<!-- figures:NAME begin -->`` / ``end`` markers:
the measured-figures table and the estimators table, each row with the date of the result it
came from, so nothing stands in the README that the current code did not produce. A missing
result file is an error naming the make target that writes it.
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


def figures_table(res: dict, commit: str) -> str:
    demo, demo_date = res["demo"]
    rep, rep_date = res["reproduce"]
    real, real_date = res["realdata"]
    bench, bench_date = res["bench"]
    speed = bench["speed"]
    med = {k: v["median"] for k, v in real["median"].items()}
    rows = [
        ("demo, docile through DDS",
         f"{demo['sim_s']:.0f} s sim in {demo['wall_s']:.0f} s wall = "
         f"{demo['speed_x_real_time']:.1f}x real time; final SOC true/est "
         f"{demo['final_soc_true']:.4f} / {demo['final_soc_est']:.4f}; SOC RMSE after 120 s "
         f"{_pts(demo['soc_rmse_after_120s'])} points; endurance error median "
         f"{_pct(demo['endurance_err_median_frac'])}, p90 {_pct(demo['endurance_err_p90_frac'])};"
         f" bounds contain the actual {_pct(demo['endurance_bounds_cover_frac'])}; "
         f"{demo['messages_published']} messages, lockstep timeouts "
         f"{demo['lockstep_timeouts']}", "`make demo`", demo_date),
        ("the paper's UAV (docile / dynamic)",
         f"final SOC {_pct(rep['docile']['final_soc'])} / {_pct(rep['dynamic']['final_soc'])}"
         f" (paper 20 % / 22 %); docile final voltage {rep['docile']['final_voltage_v']:.2f} V",
         "`make reproduce`", rep_date),
        ("21 real DJI M100 flights, nameplate only (medians)",
         f"valid airborne {_pct(med['valid_frac_airborne'])}; SOC RMSE vs coulomb count "
         f"{_pts(med['soc_rmse_vs_coulomb'])} points; within 2 sigma "
         f"{_pct(med['soc_2sigma_coverage'])}; voltage RMSE "
         f"{med['voltage_rmse_airborne_v']:.3f} V; rest gap {med['soc_rest_gap']:+.3f}; "
         f"endurance slope {med['endurance_slope']:.2f} (target -1); "
         f"{real['wall_s']:.0f} s on {real['jobs']} jobs", "`make realdata`", real_date),
        ("one operating-point solve / EKF step fixed / adaptive (default)",
         f"{speed['solve_us']:.1f} us / {speed['ekf_us']:.1f} us / "
         f"{speed['ekf_adaptive_us']:.1f} us (adaptive/fixed "
         f"{speed['ekf_adaptive_us'] / speed['ekf_us']:.2f}, side by side)", "`make bench`",
         bench_date),
        ("a mission through the estimator's processor / the bare EKF step",
         f"{speed['mission_x_realtime']:.0f}x / {speed['mission_x_realtime_battery_ekf']:.0f}x "
         f"real time", "`make bench`", bench_date),
    ]
    lines = [f"Generated by `make figures` (`python -m uav_prop_model.bench.figures`) from commit "
             f"{commit}; each row's date is that of the result it was read from.", "",
             "| what | figure | command | run |", "|---|---|---|---|"]
    lines += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in rows]
    return "\n".join(lines)


def bench_table(res: dict) -> str:
    bench, date = res["bench"]
    results = bench["results"]
    lines = [f"SOC RMSE after 120 s in points; endurance = median |predicted - true remaining| / "
             f"true remaining from 5 min (`make bench`, run {date}; all "
             f"{len(results)} scenarios in [docs/bench.md](docs/bench.md)):", "",
             "| scenario | SOC: EKF / adaptive / PX4-style / ProgPy UKF "
             "| endurance %: EKF / adaptive / PX4-style / UKF |", "|---|---|---|"]
    for key, label in BENCH_ROWS:
        row = results.get(key, {})
        soc = " / ".join(_pts(row.get(e, {}).get("soc_rmse")) for e in BENCH_ESTIMATORS)
        end = " / ".join(_pts(row.get(e, {}).get("endurance_err_median"))
                         for e in BENCH_ESTIMATORS)
        lines.append(f"| {label} | {soc} | {end} |")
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
        (f"SOC RMSE <= {100 * tg['soc_rmse_max']:g} point", met("soc_rmse_ok")),
        (f"endurance median error <= {100 * tg['endurance_err_median_max']:g} %",
         met("endurance_median_ok")),
        (f">= {tg['endurance_vs_px4_factor_min']:g}x lower endurance error than PX4-style",
         met("endurance_vs_px4_ok")),
        (f">= {tg['cpu_vs_ukf_factor_min']:g}x less CPU than ProgPy's UKF at equal or better "
         f"SOC RMSE", met("cpu_vs_ukf_ok")),
        (f"`ekf_us` <= {tg['ekf_us_max']:g}", f"fixed {sp['ekf_us']:.1f} us, adaptive "
         f"{sp['ekf_adaptive_us']:.1f} us: {yes[bool(ass['speed']['ekf_us_ok'])]}"),
        (f"`solve_us` <= {tg['solve_us_max']:g}",
         f"{sp['solve_us']:.1f} us: {yes[bool(ass['speed']['solve_us_ok'])]}"),
        (f"`mission_x_realtime` >= {tg['mission_x_realtime_min']:g}",
         f"{sp['mission_x_realtime']:.0f}x: {yes[bool(ass['speed']['mission_x_realtime_ok'])]}"),
    ]
    lines = [f"Targets (`make bench`, run {date}; for every miss how much and why: "
             f"[docs/bench.md](docs/bench.md)):", "", "| target | scenarios or figure met |",
             "|---|---|"]
    return "\n".join(lines + [f"| {a} | {b} |" for a, b in rows])


def replace_section(text: str, name: str, body: str) -> str:
    pat = re.compile(rf"(<!-- figures:{name} begin -->\n).*?(<!-- figures:{name} end -->)", re.S)
    if not pat.search(text):
        raise SystemExit(f"figures: the README has no '<!-- figures:{name} begin/end -->' "
                         f"markers")
    return pat.sub(lambda m: m.group(1) + body + "\n" + m.group(2), text)


def run_all(out_dir: Path) -> None:
    for name, module, args in RUNS:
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
    a = ap.parse_args(argv)
    out_dir, readme = Path(a.out), Path(a.readme)
    if a.run:
        run_all(out_dir)
    res = load_results(out_dir)
    text = readme.read_text()
    text = replace_section(text, "measured", figures_table(res, git_commit(readme.parent)))
    text = replace_section(text, "bench", bench_table(res) + "\n\n" + targets_table(res))
    tmp = readme.with_suffix(".tmp")
    tmp.write_text(text)
    os.replace(tmp, readme)
    print(f"figures: {readme} updated from {out_dir}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
