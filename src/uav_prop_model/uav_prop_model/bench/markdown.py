"""What the bench's markdown sections share: one figure of a run's results, formatted."""
from __future__ import annotations

import math


def figure(res: dict, scenario: str, estimator: str, key: str) -> float:
    """``res[scenario][estimator][key]``, NaN where the run has none."""
    return res.get(scenario, {}).get(estimator, {}).get(key, math.nan)


def fmt(v, f: str = ".2f") -> str:
    """``v`` formatted; "nan" for a figure that does not exist."""
    return "nan" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, f)


def percent(v, scale: float = 100.0, f: str = ".1f") -> str:
    """``scale`` x ``v`` formatted; "n/a" for a figure that is not finite."""
    return "n/a" if v is None or (isinstance(v, float) and not math.isfinite(v)) \
        else format(scale * v, f)
