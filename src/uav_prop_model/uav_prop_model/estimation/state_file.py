"""Persistence of the estimator state across restarts (ROS-free).

A snapshot is a small JSON document::

    {"format": "uav_prop_estimator_state", "version": 2, "config_hash": "<sha256>",
     "saved_wall_s": <unix time>, "stamp_s": <sim/ROS time of the state>,
     "soc": ..., "x": [...], "P": [[...]], "adapted": {...}, "extra": {...}}

x/P: the fixed EKF's [q_b, q_cp, q_cs] and 3x3, or the adaptive filter's
[u, q_cp, q_cs, k_c, k_r, b_v, k_s] and 7x7 (N_STATES of the filter). ``adapted``: the
parameters in use -- ``capacity_ah``, ``capacity_scale``, ``resistance_scale`` (1 without
adaptation).
Version 2 (adapted parameters, adaptive state); version-1 files are ignored with a warning.

* :func:`save_state` writes it atomically: a temporary file in the same directory, flush,
  ``os.fsync``, ``os.replace`` over the target, then fsync of the directory; a crash at
  any point leaves either the old or the new file, never a torn one.
* :func:`load_state` returns ``(snapshot, "")`` or ``(None, reason)``: missing file,
  unreadable/corrupt JSON, wrong format/version, a different pack configuration
  (``config_hash`` of the battery parameters and EKF tuning), older than ``max_age_s``
  (wall time), or implausible contents (non-finite, SOC outside [0, 1], covariance not
  symmetric positive definite). The caller logs the reason as a warning and starts fresh.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

__all__ = ["STATE_FORMAT", "STATE_VERSION", "Snapshot", "config_hash", "save_state",
           "load_state"]

STATE_FORMAT = "uav_prop_estimator_state"
STATE_VERSION = 2
ADAPTED_KEYS = ("capacity_ah", "capacity_scale", "resistance_scale")


def config_hash(*parts: Mapping[str, Any]) -> str:
    """sha256 of the canonical JSON of the given mappings (pack parameters, EKF tuning)."""
    blob = json.dumps([dict(p) for p in parts], sort_keys=True, default=repr,
                      separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()


@dataclass
class Snapshot:
    config_hash: str
    stamp_s: float
    soc: float
    x: list[float]
    P: list[list[float]]
    saved_wall_s: float = 0.0
    adapted: dict[str, float] = field(default_factory=dict)   # e.g. capacity/resistance scale
    extra: dict[str, Any] = field(default_factory=dict)       # e.g. filtered power
    format: str = STATE_FORMAT
    version: int = STATE_VERSION


def save_state(path: str | os.PathLike, snap: Snapshot, now_wall_s: float | None = None
               ) -> None:
    """Write ``snap`` atomically to ``path`` (temp + fsync + os.replace + dir fsync)."""
    path = Path(path)
    snap.saved_wall_s = time.time() if now_wall_s is None else float(now_wall_s)
    data = json.dumps(asdict(snap), allow_nan=True, indent=1)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    try:
        dfd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)
    except OSError:  # some filesystems do not allow a directory fsync
        pass


def saved_section(path: str | os.PathLike, key: str) -> dict:
    """``extra[key]`` of a state file whatever its age and pack (what outlives a flight:
    the aircraft's terms, :mod:`.aircraft_terms`); {} when there is none or it is unreadable
    (:func:`load_state` says why about the same file)."""
    try:
        raw = json.loads(Path(path).read_text())
        section = raw["extra"][key] if raw.get("format") == STATE_FORMAT else {}
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError):
        return {}
    return section if isinstance(section, dict) else {}


def load_state(path: str | os.PathLike, expected_hash: str, max_age_s: float,
               now_wall_s: float | None = None) -> tuple[Snapshot | None, str]:
    """(snapshot, "") if ``path`` holds a usable state, else (None, why not)."""
    path = Path(path)
    now = time.time() if now_wall_s is None else float(now_wall_s)
    if not path.exists():
        return None, f"state file {path} does not exist: starting fresh"
    try:
        raw = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        return None, f"state file {path} is corrupt ({type(exc).__name__}: {exc}): ignored"
    if not isinstance(raw, dict):
        return None, f"state file {path} is corrupt (not a JSON object): ignored"
    if raw.get("format") != STATE_FORMAT or raw.get("version") != STATE_VERSION:
        return None, (f"state file {path} has format {raw.get('format')!r} version "
                      f"{raw.get('version')!r}, expected {STATE_FORMAT!r} version "
                      f"{STATE_VERSION}: ignored")
    if raw.get("config_hash") != expected_hash:
        return None, (f"state file {path} was saved for a different pack/estimator "
                      f"configuration (hash {str(raw.get('config_hash'))[:12]} != "
                      f"{expected_hash[:12]}): ignored")
    try:
        snap = Snapshot(**{k: raw[k] for k in Snapshot.__dataclass_fields__ if k in raw})
        x = np.asarray(snap.x, dtype=float)
        P = np.asarray(snap.P, dtype=float)
        soc = float(snap.soc)
        saved = float(snap.saved_wall_s)
        float(snap.stamp_s)
    except (TypeError, ValueError, KeyError) as exc:
        return None, f"state file {path} is corrupt ({exc}): ignored"
    age = now - saved
    if not math.isfinite(age) or age > max_age_s:
        return None, f"state file {path} is {age:.0f} s old (max {max_age_s:g} s): ignored"
    if age < -60.0:
        return None, f"state file {path} was saved {-age:.0f} s in the future: ignored"
    if x.ndim != 1 or P.shape != (len(x), len(x)):     # the filter checks its N_STATES
        return None, f"state file {path}: x/P have shapes {x.shape}/{P.shape}: ignored"
    ad = snap.adapted if isinstance(snap.adapted, dict) else None
    if ad is None or any(not isinstance(ad[k], (int, float)) or isinstance(ad[k], bool)
                         or not math.isfinite(ad[k]) or ad[k] <= 0.0
                         for k in ADAPTED_KEYS if k in ad):
        return None, (f"state file {path}: adapted parameters {ad!r} not finite and "
                      "positive: ignored")
    if not isinstance(snap.extra, dict):
        return None, f"state file {path}: 'extra' is {snap.extra!r}, not a mapping: ignored"
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(P)) and 0.0 <= soc <= 1.0):
        return None, f"state file {path}: non-finite state or SOC {soc!r} outside [0, 1]: ignored"
    if not np.allclose(P, P.T, rtol=1e-9, atol=1e-12 * max(1.0, float(np.abs(P).max()))):
        return None, f"state file {path}: covariance not symmetric: ignored"
    if float(np.linalg.eigvalsh(P).min()) <= 0.0:
        return None, f"state file {path}: covariance not positive definite: ignored"
    return snap, ""
