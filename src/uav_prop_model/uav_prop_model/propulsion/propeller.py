"""Propeller model from measured UIUC wind-tunnel tables (Gong & Verstraete 2015, eqs. 12-13).

Math (n in rev/s = rpm/60, D diameter in m, rho air density in kg/m^3, V airspeed in m/s)::

    J   = V / (n D)                       advance ratio
    T   = CT rho n^2 D^4                  thrust, N
    Q   = CQ rho n^2 D^5,  CQ = CP/(2 pi) shaft torque, N m
    P   = CP rho n^3 D^5 = 2 pi n Q       shaft power, W
    eta = CT J / CP                       efficiency (0 when T <= 0 or P <= 0)

Data model (built once in :meth:`Propeller.from_uiuc_dir`; the measured runs are read, grouped
by rpm and joined by :mod:`.uiuc_data`, J = 0 included):

* **Smoothing and extrapolation in J**: one :class:`~.coefficient_curve.CoefficientCurve`
  per rpm group and coefficient (PCHIP on a uniform J grid; beyond the last measured J a line,
  then a power law: thrust and power finite and monotone as rpm -> 0).
* **RPM.** Linear between the group curves; outside the measured groups the nearest curve is
  held (Reynolds-number effect is weak) and ``rpm_extrapolated`` is flagged.
* **Vendor file.** ``PER3_11x7E.dat`` (APC, computed, not measured) is **not used** by this
  model. It was only read by hand as a sanity check of the "hold the coefficients" choice:
  between 6000 and 9000 rpm APC's CT at J = 0.5 changes by ~2 % and CP by ~1 %; it stops at
  zero thrust, so it says nothing about the windmill branch.

``solve_rpm_for_thrust`` is the hot path (called at sensor rate): pure-Python float arithmetic
on pre-tabulated lists (no numpy/scipy per call), an Illinois-modified regula falsi on the
bracket [rpm_min, rpm_max]. Run ``python -m uav_prop_model.propulsion.propeller`` for a benchmark.
"""
from __future__ import annotations

import math
import os
from bisect import bisect_right
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config import ConfigError, config_dir, data_dir, read_yaml
from ..params import Param, REQUIRED, validate_params
from .coefficient_curve import J_STEP, CoefficientCurve, switch_j
from .uiuc_data import load_uiuc_dir

__all__ = ["PropellerPoint", "Propeller", "PROPELLER_PARAMS"]

TWO_PI = 2.0 * math.pi

PROPELLER_PARAMS: dict[str, Param] = {
    "diameter_m": Param(REQUIRED, "propeller diameter D", "m", 0.05, 2.0),
    "rpm_min": Param(REQUIRED, "lowest allowed operating speed (ESC idle)", "rpm", 100.0, 50000.0),
    "rpm_max": Param(REQUIRED, "highest allowed operating speed", "rpm", 200.0, 50000.0),
}

@dataclass(frozen=True)
class PropellerPoint:
    """One operating point. Units: rpm rev/min, thrust N, torque N m, power W.

    ``regime``: 'measured' (inside the measured J and rpm ranges), 'rpm_extrapolated' (rpm
    outside the measured range, coefficients of the nearest measured rpm held),
    'j_extrapolated' (J beyond the last measured point), 'windmill' (shaft power <= 0, or the
    solve asked for less thrust than the windmilling propeller gives at rpm_min), 'saturated'
    (solve asked for more thrust than available at rpm_max). ``rpm_extrapolated`` and
    ``j_extrapolated`` are kept as separate flags too, since one regime string can hold only one.
    """

    rpm: float
    advance_ratio: float
    ct: float
    cp: float
    cq: float
    thrust_n: float
    torque_nm: float
    shaft_power_w: float
    efficiency: float
    saturated: bool
    regime: str
    rpm_extrapolated: bool = False
    j_extrapolated: bool = False


class Propeller:
    """Measured-table propeller: coefficients CT(J, rpm), CP(J, rpm) and the rpm-for-thrust solve.

    Attributes: ``name``; ``diameter_m`` (m); ``rpm_min``/``rpm_max`` (rev/min) the allowed
    operating range used by the solve; ``measured_rpm_range`` (rev/min) lowest and highest
    measured run rpm; ``group_rpms`` the rpm of each joined curve.
    """

    def __init__(self, name: str, diameter_m: float, rpm_min: float, rpm_max: float,
                 group_rpms: list[float], nodes_ct: list[tuple[np.ndarray, np.ndarray]],
                 nodes_cp: list[tuple[np.ndarray, np.ndarray]],
                 measured_rpm_range: tuple[float, float]):
        if not (diameter_m > 0 and math.isfinite(diameter_m)):
            raise ConfigError(f"propeller {name}: diameter_m must be > 0, got {diameter_m!r}")
        if not (0 < rpm_min < rpm_max and math.isfinite(rpm_max)):
            raise ConfigError(f"propeller {name}: need 0 < rpm_min < rpm_max, "
                              f"got rpm_min={rpm_min!r}, rpm_max={rpm_max!r}")
        self.name = name
        self.diameter_m = float(diameter_m)
        self.rpm_min = float(rpm_min)
        self.rpm_max = float(rpm_max)
        self.measured_rpm_range = (float(measured_rpm_range[0]), float(measured_rpm_range[1]))
        self.group_rpms = [float(r) for r in group_rpms]
        self.group_nodes = list(zip(nodes_ct, nodes_cp))  # raw joined nodes, for inspection
        # grid long enough to hold every curve's linear-extrapolation part
        j_end = max(max(switch_j(jn, yn, 2), switch_j(jp, yp, 3))
                    for (jn, yn), (jp, yp) in zip(nodes_ct, nodes_cp))
        self._n_grid = int(math.ceil(min(j_end, 50.0) / J_STEP)) + 2
        self._ct = [CoefficientCurve(jn, yn, 2, self._n_grid) for jn, yn in nodes_ct]
        self._cp = [CoefficientCurve(jp, yp, 3, self._n_grid) for jp, yp in nodes_cp]
        self._ct_grids = [c.grid for c in self._ct]
        self._cp_grids = [c.grid for c in self._cp]
        self._j_last = [c.j_last for c in self._ct]
        self._inv_dj = 1.0 / J_STEP
        d = self.diameter_m
        self._d4 = d ** 4
        self._d5 = d ** 5

    # ------------------------------------------------------------------------ constructors
    @classmethod
    def from_uiuc_dir(cls, directory, diameter_m: float, name: str | None = None,
                      rpm_min: float = 1000.0, rpm_max: float = 9000.0) -> "Propeller":
        """Load a UIUC-format directory (``<name>_<run>_<rpm>.txt`` + ``<name>_static_<run>.txt``).

        Other files (geometry, vendor ``.dat``) are ignored. Raises ConfigError naming the file
        when a table is missing, unreadable or malformed.
        """
        d = load_uiuc_dir(directory, name)
        return cls(d.name, diameter_m, rpm_min, rpm_max, d.group_rpms, d.nodes_ct, d.nodes_cp,
                   d.measured_rpm_range)

    @classmethod
    def from_yaml(cls, path=None) -> "Propeller":
        """Build from a YAML file (default ``config_dir()/propeller.yaml``).

        Keys: ``data_dir`` (path, relative to :func:`uav_prop_model.config.data_dir` or
        absolute), optional ``name``, and the numeric keys of :data:`PROPELLER_PARAMS`.
        """
        path = Path(path) if path is not None else config_dir() / "propeller.yaml"
        return cls.from_mapping(read_yaml(path), str(path))

    @classmethod
    def from_mapping(cls, values: dict, path: str = "<propeller>") -> "Propeller":
        """Build from the keys of a propeller file or an aircraft file's ``propeller``
        section (:meth:`from_yaml`); ``path`` names it in errors."""
        raw = dict(values)
        ddir = raw.pop("data_dir", None)
        name = raw.pop("name", None)
        if not isinstance(ddir, str) or not ddir.strip():
            raise ConfigError(f"{path}: missing required key 'data_dir' (UIUC propeller data "
                              f"directory, relative to {data_dir()} or absolute)")
        if name is not None and not isinstance(name, str):
            raise ConfigError(f"{path}: key 'name' must be a string, got {name!r}")
        p = validate_params(raw, PROPELLER_PARAMS, str(path))
        if p["rpm_min"] >= p["rpm_max"]:
            raise ConfigError(f"{path}: rpm_min ({p['rpm_min']:g}) must be below "
                              f"rpm_max ({p['rpm_max']:g})")
        directory = Path(os.path.expanduser(ddir))
        if not directory.is_absolute():
            directory = data_dir() / directory
        return cls.from_uiuc_dir(directory, p["diameter_m"], name=name,
                                 rpm_min=p["rpm_min"], rpm_max=p["rpm_max"])

    # ------------------------------------------------------------------------ evaluation
    def _rpm_weights(self, rpm: float) -> tuple[int, float]:
        """Index i and weight w so that y(rpm) = (1-w) y_i + w y_{i+1} (held at the ends)."""
        r = self.group_rpms
        if rpm <= r[0] or len(r) == 1:
            return 0, 0.0
        if rpm >= r[-1]:
            return len(r) - 2, 1.0
        i = bisect_right(r, rpm) - 1
        return i, (rpm - r[i]) / (r[i + 1] - r[i])

    def _grid_value(self, curves, grids, i: int, j: float) -> float:
        x = j * self._inv_dj
        if x < self._n_grid - 1:
            k = int(x)
            f = x - k
            g = grids[i]
            return g[k] + (g[k + 1] - g[k]) * f
        return curves[i].scalar_tail(j)

    def _coeff(self, curves, grids, j: float, rpm: float) -> float:
        i, w = self._rpm_weights(rpm)
        a = self._grid_value(curves, grids, i, j)
        if w == 0.0:
            return a
        b = self._grid_value(curves, grids, i + 1, j)
        return a + (b - a) * w

    def coefficients(self, advance_ratio, rpm):
        """(CT, CP) at advance ratio J (>= 0; negative is clipped to 0) and rpm (rev/min).

        Accepts floats (returns floats) or numpy arrays (broadcast, returns arrays)."""
        if np.ndim(advance_ratio) == 0 and np.ndim(rpm) == 0:
            j = max(float(advance_ratio), 0.0)
            r = float(rpm)
            if not (math.isfinite(j) and math.isfinite(r)):
                raise ValueError(f"coefficients: non-finite input J={advance_ratio!r}, rpm={rpm!r}")
            return (self._coeff(self._ct, self._ct_grids, j, r),
                    self._coeff(self._cp, self._cp_grids, j, r))
        j, r = np.broadcast_arrays(np.asarray(advance_ratio, float), np.asarray(rpm, float))
        if not (np.all(np.isfinite(j)) and np.all(np.isfinite(r))):
            raise ValueError("coefficients: non-finite input")
        j = np.maximum(j, 0.0)
        out = []
        for curves in (self._ct, self._cp):
            vals = np.stack([self._curve_array(c, j) for c in curves])  # (groups, ...)
            if len(self.group_rpms) == 1:
                out.append(vals[0])
                continue
            rr = np.clip(r, self.group_rpms[0], self.group_rpms[-1])
            i = np.clip(np.searchsorted(self.group_rpms, rr, side="right") - 1,
                        0, len(self.group_rpms) - 2)
            g = np.asarray(self.group_rpms)
            w = (rr - g[i]) / (g[i + 1] - g[i])
            a = np.take_along_axis(vals, i[None, ...], 0)[0]
            b = np.take_along_axis(vals, (i + 1)[None, ...], 0)[0]
            out.append(a + (b - a) * w)
        return out[0], out[1]

    def _curve_array(self, curve: CoefficientCurve, j: np.ndarray) -> np.ndarray:
        grid = np.asarray(curve.grid)
        x = j * self._inv_dj
        inside = x < self._n_grid - 1
        k = np.where(inside, x, 0.0).astype(int)
        f = np.where(inside, x, 0.0) - k
        k1 = np.minimum(k + 1, self._n_grid - 1)
        vals = grid[k] + (grid[k1] - grid[k]) * f
        return np.where(inside, vals, curve.analytic(j))

    def _thrust(self, n: float, v: float, rho: float) -> float:
        """T(n) = CT(V/(nD), 60 n) rho n^2 D^4 (pure floats, hot path)."""
        j = v / (n * self.diameter_m)
        return self._coeff(self._ct, self._ct_grids, j, 60.0 * n) * rho * n * n * self._d4

    def evaluate(self, rpm: float, airspeed_mps: float, density_kgpm3: float) -> PropellerPoint:
        """Operating point at ``rpm`` (rev/min, > 0), airspeed (m/s; negative clipped to 0)
        and air density (kg/m^3, > 0). Never returns NaN: bad inputs raise ValueError."""
        rpm = float(rpm)
        v = max(float(airspeed_mps), 0.0)
        rho = float(density_kgpm3)
        if not (math.isfinite(rpm) and rpm > 0.0):
            raise ValueError(f"evaluate: rpm must be finite and > 0, got {rpm!r}")
        if not math.isfinite(v):
            raise ValueError(f"evaluate: airspeed must be finite, got {airspeed_mps!r}")
        if not (math.isfinite(rho) and rho > 0.0):
            raise ValueError(f"evaluate: density must be finite and > 0, got {density_kgpm3!r}")
        return self._point(rpm, v, rho, False, None)

    def _point(self, rpm: float, v: float, rho: float, saturated: bool,
               regime: str | None) -> PropellerPoint:
        n = rpm / 60.0
        j = v / (n * self.diameter_m)
        ct = self._coeff(self._ct, self._ct_grids, j, rpm)
        cp = self._coeff(self._cp, self._cp_grids, j, rpm)
        qn = rho * n * n
        thrust = ct * qn * self._d4
        power = cp * qn * n * self._d5
        cq = cp / TWO_PI
        torque = cq * qn * self._d5
        eff = ct * j / cp if (thrust > 0.0 and power > 0.0) else 0.0
        lo, hi = self.measured_rpm_range
        rpm_x = rpm < lo or rpm > hi
        i, w = self._rpm_weights(rpm)
        jl = self._j_last[i] if w == 0.0 else (
            self._j_last[i] + (self._j_last[i + 1] - self._j_last[i]) * w)
        j_x = j > jl + 1e-12
        if regime is None:
            if power <= 0.0:
                regime = "windmill"
            elif j_x:
                regime = "j_extrapolated"
            elif rpm_x:
                regime = "rpm_extrapolated"
            else:
                regime = "measured"
        return PropellerPoint(rpm, j, ct, cp, cq, thrust, torque, power, eff, saturated,
                              regime, rpm_x, j_x)

    def solve_rpm_for_thrust(self, thrust_n: float, airspeed_mps: float,
                             density_kgpm3: float) -> PropellerPoint:
        """rpm in [rpm_min, rpm_max] with T(rpm) = thrust_n at the given airspeed/density.

        T(n) = CT(V/(nD), rpm) rho n^2 D^4 is non-decreasing in n by construction of the
        extrapolation (up to a few mN above ~20 m/s, where the windmill-drag level of the
        curves differs slightly with rpm), so the root is bracketed by [rpm_min, rpm_max] and
        found by regula falsi with the Illinois modification (|T error| <= 1e-9 max(1, |T|) N,
        typically 4-8 evaluations).

        * thrust_n <= T(rpm_min): regime 'windmill' - the point at rpm_min (ESC idle) is
          returned with the thrust it actually gives (negative in a fast descent).
        * thrust_n >= T(rpm_max): ``saturated=True``, regime 'saturated', rpm = rpm_max and the
          achievable thrust, not the requested one.
        Non-finite inputs or density <= 0 raise ValueError; negative airspeed is clipped to 0.
        """
        t_req = float(thrust_n)
        v = max(float(airspeed_mps), 0.0)
        rho = float(density_kgpm3)
        if not (math.isfinite(t_req) and math.isfinite(v) and math.isfinite(rho) and rho > 0.0):
            raise ValueError(f"solve_rpm_for_thrust: bad input thrust={thrust_n!r}, "
                             f"airspeed={airspeed_mps!r}, density={density_kgpm3!r}")
        a = self.rpm_min / 60.0
        b = self.rpm_max / 60.0
        tol_f = 1e-9 * max(1.0, abs(t_req))
        fb = self._thrust(b, v, rho) - t_req
        if fb <= tol_f:
            sat = fb < -tol_f
            return self._point(self.rpm_max, v, rho, sat, "saturated" if sat else None)
        fa = self._thrust(a, v, rho) - t_req
        if fa >= -tol_f:
            return self._point(self.rpm_min, v, rho, False, "windmill")
        tol_n = 1e-10 * b
        side = 0
        n = a
        for _ in range(60):
            n = (a * fb - b * fa) / (fb - fa)
            fn = self._thrust(n, v, rho) - t_req
            if abs(fn) <= tol_f or (b - a) <= tol_n:
                break
            if fn < 0.0:
                a, fa = n, fn
                if side == -1:
                    fb *= 0.5
                side = -1
            else:
                b, fb = n, fn
                if side == 1:
                    fa *= 0.5
                side = 1
        return self._point(60.0 * n, v, rho, False, None)

    def __repr__(self) -> str:
        return (f"Propeller({self.name!r}, D={self.diameter_m:g} m, rpm {self.rpm_min:g}-"
                f"{self.rpm_max:g}, measured {self.measured_rpm_range}, "
                f"curves at {[round(r, 1) for r in self.group_rpms]} rpm)")


def _benchmark() -> None:
    import timeit

    try:
        prop = Propeller.from_yaml()
    except ConfigError:  # source checkout whose config/ is not yet found by config_dir()
        prop = Propeller.from_yaml(Path(__file__).resolve().parents[4] / "config"
                                   / "propeller.yaml")
    print(prop)
    cases = [(3.5, 14.0, 1.19), (8.0, 14.0, 1.19), (1.0, 22.0, 1.19), (-1.0, 18.0, 1.2),
             (50.0, 10.0, 1.2)]
    for t, v, rho in cases:
        p = prop.solve_rpm_for_thrust(t, v, rho)
        print(f"T={t:6.2f} N V={v:5.1f} m/s -> rpm {p.rpm:7.1f} J {p.advance_ratio:.3f} "
              f"thrust {p.thrust_n:7.3f} N P {p.shaft_power_w:7.2f} W eta {p.efficiency:.3f} "
              f"{p.regime}{' SAT' if p.saturated else ''}")
    number = 2000
    for t, v, rho in cases[:3]:
        times = timeit.repeat(lambda: prop.solve_rpm_for_thrust(t, v, rho), number=number,
                              repeat=7)
        med = sorted(times)[len(times) // 2] / number * 1e6
        print(f"solve_rpm_for_thrust({t}, {v}, {rho}): median {med:.1f} us per solve")
    times = timeit.repeat(lambda: prop.evaluate(5500.0, 14.0, 1.19), number=number, repeat=7)
    print(f"evaluate: median {sorted(times)[3] / number * 1e6:.1f} us per call")


if __name__ == "__main__":
    _benchmark()
