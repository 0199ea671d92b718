"""The bench's own settings (config/bench.yaml): evaluation points, the adaptive filter's
and the ProgPy UKF's settings."""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path

from ..config import ConfigError, config_dir, read_yaml
from ..filters import AdaptiveConfig
from .estimators import UkfSettings
from .scenarios import DT_S


@dataclass(frozen=True)
class BenchSettings:
    eval_period_s: float = 10.0
    eval_start_s: float = 300.0
    min_true_remaining_s: float = 60.0
    soc_rmse_start_s: float = 120.0
    tuning_scenario: str = "docile_nominal"

    def eval_points(self, t_s, t_reserve_s: float) -> list[int]:
        """Sample indices of the endurance evaluation: every ``eval_period_s`` (block ends)
        from ``eval_start_s`` while at least ``min_true_remaining_s`` remain until the
        truth's reserve at ``t_reserve_s``."""
        block = int(round(self.eval_period_s / DT_S))
        return [k for k in range(block - 1, len(t_s), block)
                if t_s[k] >= self.eval_start_s and math.isfinite(t_reserve_s)
                and t_reserve_s - t_s[k] >= self.min_true_remaining_s]


def load_bench_config(path: Path | None = None):
    """config/bench.yaml -> (BenchSettings, AdaptiveConfig, UkfSettings)."""
    path = path or (config_dir() / "bench.yaml")
    if not path.exists():
        return BenchSettings(), AdaptiveConfig(), UkfSettings()
    data = read_yaml(path)

    def sub(name, cls):
        vals = data.get(name) or {}
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(vals) - names)
        if unknown:
            raise ConfigError(f"{path} [{name}]: unknown key(s) {unknown}")
        return cls(**vals)

    adaptive = AdaptiveConfig.from_mapping(data.get("adaptive_estimator") or {},
                                           f"{path} [adaptive_estimator]")
    return sub("bench", BenchSettings), adaptive, sub("progpy_ukf", UkfSettings)
