"""Measured UIUC propeller tables -> per-rpm (J, CT, CP) node sets (Propeller's data model).

The UIUC propeller database (Brandt & Selig) stores each wind-tunnel sweep as text tables; this
module reads a propeller's directory and returns, per rpm group, the joined nodes that
:class:`.propeller.Propeller` smooths and evaluates:

* **Runs.** Every ``<name>_<runid>_<rpm>.txt`` file (header ``J CT CP eta``) is one run at its
  nominal rpm (from the file name). Runs whose rpm lie within 2 % of each other are one
  *group* (UIUC splits each sweep into a low-J and a high-J run); the group rpm is the mean.
* **Joining.** Inside a group, the nodes are the union of all runs' J values. At a node covered
  by a single run the measured value is kept exactly; where runs overlap, each covering run is
  linearly interpolated and the results are averaged with weight = distance of J from that
  run's nearer end. The weight of a run goes to zero at its own end, so the joined curve is
  continuous and does not zig-zag between the interleaved points of two runs.
* **Static point.** J = 0 comes from ``<name>_static_<runid>.txt`` (``RPM CT CP``), linearly
  interpolated at the group rpm (held at the ends of the static table). Without a static file
  the first two points are extrapolated linearly to J = 0.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config import ConfigError

__all__ = ["UiucNodes", "load_uiuc_dir", "RPM_GROUP_TOLERANCE"]

RPM_GROUP_TOLERANCE = 0.02    # runs whose nominal rpm differ by < 2 % are one sweep
_DYN_RE = re.compile(r"^(?P<name>.+)_(?P<run>[A-Za-z0-9]+)_(?P<rpm>\d+(?:\.\d+)?)\.txt$")
_STATIC_RE = re.compile(r"^(?P<name>.+)_static_(?P<run>[A-Za-z0-9]+)\.txt$")


@dataclass(frozen=True)
class UiucNodes:
    """One propeller's measured data: per rpm group [rpm] the (J, CT) and (J, CP) nodes, J = 0
    first; ``measured_rpm_range`` = (lowest, highest) nominal run rpm."""

    name: str
    group_rpms: list
    nodes_ct: list
    nodes_cp: list
    measured_rpm_range: tuple


def load_uiuc_dir(directory, name: str | None = None) -> UiucNodes:
    """Load a UIUC-format directory (``<name>_<run>_<rpm>.txt`` + ``<name>_static_<run>.txt``).

    Other files (geometry, vendor ``.dat``) are ignored. Raises ConfigError naming the file
    when a table is missing, unreadable or malformed.
    """
    directory = Path(directory)
    if not directory.is_dir():
        raise ConfigError(f"{directory}: propeller data directory not found")
    runs: list[tuple[float, Path, np.ndarray]] = []
    static_rows: list[np.ndarray] = []
    prefixes = set()
    for path in sorted(directory.iterdir()):
        if not path.is_file():
            continue
        m = _STATIC_RE.match(path.name)
        if m:
            prefixes.add(m.group("name"))
            static_rows.append(_read_table(path, ("rpm", "ct", "cp")))
            continue
        m = _DYN_RE.match(path.name)
        if m:
            prefixes.add(m.group("name"))
            rpm = float(m.group("rpm"))
            if rpm <= 0:
                raise ConfigError(f"{path}: rpm in the file name must be > 0")
            runs.append((rpm, path, _read_table(path, ("j", "ct", "cp"))))
    if not runs:
        raise ConfigError(f"{directory}: no UIUC run files '<name>_<runid>_<rpm>.txt' found")
    if len(prefixes) > 1:
        raise ConfigError(f"{directory}: files of several propellers mixed: {sorted(prefixes)}")
    if name is None:
        name = prefixes.pop() if prefixes else directory.name

    static = None
    if static_rows:
        static = np.concatenate(static_rows)
        static = static[np.argsort(static[:, 0], kind="stable")]

    # group runs by nominal rpm (within RPM_GROUP_TOLERANCE of the group's first run)
    runs.sort(key=lambda r: r[0])
    groups: list[list[tuple[float, Path, np.ndarray]]] = []
    for run in runs:
        if groups and run[0] <= groups[-1][0][0] * (1.0 + RPM_GROUP_TOLERANCE):
            groups[-1].append(run)
        else:
            groups.append([run])

    group_rpms, nodes_ct, nodes_cp = [], [], []
    for grp in groups:
        rpm_g = float(np.mean([r[0] for r in grp]))
        j, ct, cp = _join_runs([r[2] for r in grp])
        if static is not None:
            ct0 = float(np.interp(rpm_g, static[:, 0], static[:, 1]))
            cp0 = float(np.interp(rpm_g, static[:, 0], static[:, 2]))
        else:
            ct0 = float(ct[0] - (ct[1] - ct[0]) / (j[1] - j[0]) * j[0])
            cp0 = float(cp[0] - (cp[1] - cp[0]) / (j[1] - j[0]) * j[0])
        if j[0] > 0.0:
            j = np.concatenate(([0.0], j))
            ct = np.concatenate(([ct0], ct))
            cp = np.concatenate(([cp0], cp))
        group_rpms.append(rpm_g)
        nodes_ct.append((j, ct))
        nodes_cp.append((j, cp))
    measured = (min(r[0] for r in runs), max(r[0] for r in runs))
    return UiucNodes(name, group_rpms, nodes_ct, nodes_cp, measured)


def _read_table(path: Path, header: tuple[str, ...]) -> np.ndarray:
    """Read a whitespace table whose first line starts with ``header``; ConfigError if bad."""
    try:
        lines = path.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read propeller data file ({exc})") from None
    lines = [ln for ln in lines if ln.strip()]
    if not lines:
        raise ConfigError(f"{path}: empty propeller data file")
    got = tuple(t.lower() for t in lines[0].split())
    if got[:len(header)] != header:
        raise ConfigError(f"{path}: expected header starting with {' '.join(header)!r}, "
                          f"got {lines[0].strip()!r}")
    rows = []
    for k, ln in enumerate(lines[1:], start=2):
        tok = ln.split()
        try:
            vals = [float(t) for t in tok[:len(header)]]
        except ValueError:
            raise ConfigError(f"{path}: line {k}: not numeric: {ln.strip()!r}") from None
        if len(vals) < len(header) or not all(math.isfinite(v) for v in vals):
            raise ConfigError(f"{path}: line {k}: expected {len(header)} finite numbers, "
                              f"got {ln.strip()!r}")
        rows.append(vals)
    if len(rows) < 2:
        raise ConfigError(f"{path}: needs at least 2 data rows, found {len(rows)}")
    arr = np.array(rows, dtype=float)
    arr = arr[np.argsort(arr[:, 0], kind="stable")]
    if np.any(np.diff(arr[:, 0]) <= 0.0):
        raise ConfigError(f"{path}: repeated {header[0]} value in column 1")
    if np.any(arr[:, 0] < 0.0):
        raise ConfigError(f"{path}: negative {header[0]} value")
    return arr


def _join_runs(tables: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Join the runs of one rpm group into one (J, CT, CP) node set (see module docstring)."""
    if len(tables) == 1:
        t = tables[0]
        return t[:, 0].copy(), t[:, 1].copy(), t[:, 2].copy()
    j_all = np.unique(np.round(np.concatenate([t[:, 0] for t in tables]), 9))
    ct = np.zeros_like(j_all)
    cp = np.zeros_like(j_all)
    wsum = np.zeros_like(j_all)
    for t in tables:
        lo, hi = t[0, 0], t[-1, 0]
        cover = (j_all >= lo - 1e-12) & (j_all <= hi + 1e-12)
        w = np.where(cover, np.minimum(j_all - lo, hi - j_all), 0.0)
        w = np.where(cover, np.maximum(w, 0.0) + 1e-12, 0.0)
        ct += w * np.interp(j_all, t[:, 0], t[:, 1])
        cp += w * np.interp(j_all, t[:, 0], t[:, 2])
        wsum += w
    if np.any(wsum == 0.0):
        # a gap between the runs: nodes there are not covered by any run (cannot happen,
        # j_all only holds run nodes); kept as a guard
        raise ConfigError("propeller runs of one rpm group do not cover their own nodes")
    return j_all, ct / wsum, cp / wsum
