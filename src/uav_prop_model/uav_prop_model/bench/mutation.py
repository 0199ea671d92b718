"""Mutation check: do the tests (and the soak) catch the bugs they claim to catch?

    python -m uav_prop_model.bench.mutation [--root .] [--only NAME] [--no-soak] [--json F]

Each mutant is one textual change of the *source* in a temporary copy of the tree (the
working tree is never touched; no monkeypatching): the bugs issue 12 found passing the old
fuzz and soak, a sign flip in the current conversion, and the three issue 27 found passing the
soak and the fuzz (published sigma / 3, swap detection removed, full-charge offset detection
removed). For each, the selected tests run on the copy (``pytest -x``: the first failure kills
the mutant) and, unless ``--no-soak``, a short soak (``uav_prop_model.bench.soak``, exit
status 1 = killed). First the unmutated copy must pass both (at most 3 tests failing unmutated
are reported and deselected for the mutants; more, or a failing soak, and nothing is
concluded). Prints killed/survived per mutant; a mutant survives if neither the tests nor the
soak (when run) kill it; exit 1 if any survives. ``make mutation`` runs it (not part of
``make test``). ``test/test_mutation_list.py`` checks that every mutation point is still in
the tree, exactly once.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

PKG = "src/uav_prop_model/uav_prop_model"
TESTS = ["test/test_fault_injection.py", "test/test_fuzz_processors.py", "test/test_faults.py",
         "test/test_discharge_hold.py",
         "test/test_clocks.py::test_processor_staleness_on_arrival_with_stamps_far_from_the_"
         "node_clock"]
SOAK = ["--fuzz-messages", "3000", "--hours", "0.6"]


@dataclass(frozen=True)
class Mutant:
    name: str
    path: str          # relative to the root
    old: str           # must occur exactly once (else the mutation point moved: an error)
    new: str


MUTANTS = [
    Mutant("internal exceptions in 3 % of battery samples", f"{PKG}/estimation/estimator.py",
           "    def _on_battery(self, msg: BatterySample, t_s: float) -> Outputs:\n"
           "        self.samples += 1\n",
           "    def _on_battery(self, msg: BatterySample, t_s: float) -> Outputs:\n"
           "        self.samples += 1\n"
           "        if (self.samples * 2654435761) % 100 < 3:\n"
           "            raise RuntimeError('mutant: injected internal error')\n"),
    Mutant("published SOC +30 points", f"{PKG}/estimation/outputs.py",
           "            f.ekf.soc, f.soc_sigma(), t, discharging",
           "            min(f.ekf.soc + 0.3, 1.0), f.soc_sigma(), t, discharging"),
    Mutant("staleness detection removed", f"{PKG}/estimation/input_checks.py",
           "        return self.silence_s(now_s) > self.stale_after_s\n",
           "        return False\n"),
    Mutant("current sign flipped in the BatteryState conversion", f"{PKG}/estimation/input_checks.py",
           "        i = -i_ros\n",
           "        i = i_ros\n"),
    # issue 27: these passed the soak and the fuzz (the soak's errors were 0.3 sigma at most)
    Mutant("published SOC sigma / 3 (issue 27)", f"{PKG}/estimation/outputs.py",
           "            f.ekf.soc, f.soc_sigma(), t, discharging",
           "            f.ekf.soc, f.soc_sigma() / 3, t, discharging"),
    Mutant("swap detection removed (issue 27)", f"{PKG}/estimation/fault_checks.py",
           "        why = self._present_or_serial(present, serial)\n",
           '        return ""\n'),
    # issue 24: the SOC shown under a discharge current never rises
    Mutant("the SOC shown under discharge may rise (issue 24)",
           f"{PKG}/estimation/discharge_hold.py",
           "        if not (soc > carried):                 # the filter's is lower (or none held yet)\n",
           "        if True:\n"),
    Mutant("full-charge voltage offset detection removed (issue 27)",
           f"{PKG}/estimation/fault_detector.py",
           "        if off > 0.0:\n",
           "        if False:\n"),
]


def copy_tree(root: Path, dest: Path) -> None:
    """src/, test/, config/ and pytest.ini of ``root`` into ``dest`` (no caches)."""
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", ".pytest_cache")
    for d in ("src", "test", "config"):
        shutil.copytree(root / d, dest / d, ignore=ignore)
    if (root / "pytest.ini").exists():
        shutil.copy(root / "pytest.ini", dest / "pytest.ini")


def apply(dest: Path, m: Mutant) -> None:
    p = dest / m.path
    text = p.read_text()
    n = text.count(m.old)
    if n != 1:
        raise SystemExit(f"mutation point of {m.name!r} found {n} times in {m.path}: the "
                         "code changed; update bench/mutation.py")
    p.write_text(text.replace(m.old, m.new))


def _env(dest: Path) -> dict:
    env = dict(os.environ, UAV_PROP_CONFIG_DIR=str(dest / "config"), UAV_PROP_QUIET="1",
               PYTHONDONTWRITEBYTECODE="1")
    # the copy's sources first (conftest does the same for pytest; the soak needs it here)
    env["PYTHONPATH"] = str(dest / "src" / "uav_prop_model") + os.pathsep + \
        env.get("PYTHONPATH", "")
    return env


def run_tests(dest: Path, tests: list[str], deselect=(), stop_first: bool = True
              ) -> tuple[bool, list[str], float]:
    """(passed, failing tests, wall s)."""
    t0 = time.monotonic()
    args = [a for d in deselect for a in ("--deselect", d)]
    r = subprocess.run([sys.executable, "-m", "pytest", *tests, *args, "-q", "-rf",
                        "-p", "no:cacheprovider"] + (["-x"] if stop_first else []),
                       cwd=dest, env=_env(dest), capture_output=True, text=True)
    failed = [ln.split()[1] for ln in r.stdout.splitlines() if ln.startswith("FAILED")]
    if r.returncode != 0 and not failed:
        failed = [(r.stdout.strip().splitlines() or ["?"])[-1]]
    return r.returncode == 0, failed, time.monotonic() - t0


def run_soak(dest: Path) -> tuple[bool, str, float]:
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "uav_prop_model.bench.soak", *SOAK], cwd=dest,
                       env=_env(dest), capture_output=True, text=True)
    last = next((ln for ln in reversed(r.stdout.splitlines()) if ln.startswith("SOAK")),
                r.stderr.strip().splitlines()[-1] if r.stderr.strip() else "?")
    return r.returncode == 0, last, time.monotonic() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m uav_prop_model.bench.mutation",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--root", default=".", help="project root (src/, test/, config/)")
    ap.add_argument("--only", default="", help="run only mutants whose name contains this")
    ap.add_argument("--no-soak", action="store_true", help="tests only")
    ap.add_argument("--json", default="", help="also write the results here")
    a = ap.parse_args(argv)
    root = Path(a.root).resolve()
    mutants = [m for m in MUTANTS if a.only.lower() in m.name.lower()]
    rows = []
    with tempfile.TemporaryDirectory(prefix="uav_prop_mutation_") as tmp:
        base = Path(tmp) / "base"
        copy_tree(root, base)
        ok, broken, wall = run_tests(base, TESTS, stop_first=False)
        print(f"unmutated: tests {'pass' if ok else 'FAIL ' + ', '.join(broken)} ({wall:.0f} s)",
              flush=True)
        if not ok:   # failing without any mutation: says nothing about the mutants
            if len(broken) > 3:
                return 2
            print(f"  deselected for the mutants (they fail unmutated): {broken}", flush=True)
        deselect = [] if ok else broken
        if not a.no_soak:
            ok, why, wall = run_soak(base)
            print(f"unmutated: soak {'pass' if ok else why} ({wall:.0f} s)", flush=True)
            if not ok:
                return 2
        for k, m in enumerate(mutants):
            dest = Path(tmp) / f"m{k}"
            copy_tree(root, dest)
            apply(dest, m)
            t_ok, t_failed, t_wall = run_tests(dest, TESTS, deselect)
            t_why = t_failed[0] if t_failed else ""
            row = {"mutant": m.name, "tests": "survived" if t_ok else "killed",
                   "killed_by": t_why, "tests_s": round(t_wall, 1)}
            if not a.no_soak:
                s_ok, s_why, s_wall = run_soak(dest)
                row.update(soak="survived" if s_ok else "killed", soak_says=s_why,
                           soak_s=round(s_wall, 1))
            rows.append(row)
            print(f"{m.name}: tests {row['tests']}"
                  + (f" by {t_why}" if t_why else "")
                  + (f"; soak {row['soak']} ({row['soak_says']})" if "soak" in row else ""),
                  flush=True)
            shutil.rmtree(dest, ignore_errors=True)
    survived = [r["mutant"] for r in rows if r["tests"] == "survived"
                and r.get("soak", "survived") == "survived"]
    by_soak = sum(r.get("soak") == "killed" for r in rows)
    print(f"mutation: {len(rows) - len(survived)}/{len(rows)} killed "
          f"({sum(r['tests'] == 'killed' for r in rows)} by the tests"
          + (f", {by_soak} by the soak)" if not a.no_soak else ")")
          + (f"; survivors: {survived}" if survived else ""))
    if a.json:
        Path(a.json).write_text(json.dumps(rows, indent=1))
    return 1 if survived else 0


if __name__ == "__main__":
    sys.exit(main())
