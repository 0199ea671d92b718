"""How valid a run's estimates were, and why the others were not: one definition for ``uav_prop
offline`` (counted as the estimates are produced) and the report (from the bag).

* :func:`message_kind`: a status or diagnostic message without its numbers -- "converging
  (SOC sigma 0.063)" and "(SOC sigma 0.041)" are one kind, "it fits 3S, 4S" and "it fits 6S, 7S,
  8S, 9S" too -- the key that collapses repeated events and groups the reasons.
* :class:`ValidityTally`: an estimate is *valid* when it says so and its SOC is finite; the
  share of valid estimates, and the reasons (status texts) of the others by kind, most
  frequent first, each with the first text of its kind as published. The run *failed* when
  fewer than :data:`MIN_VALID_FRACTION` of the estimates after the start-up (the first
  :data:`STARTUP_S` from the first estimate, when the filter converges; the report's SOC
  errors start there too) are valid; a run no longer than the start-up is not judged.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

# a number, with its unit letters glued on ("6S", "2.00", "1e-3", "inf"); inf/nan only as words
_NUMBER = re.compile(r"[-+]?(\d+\.?\d*(e[-+]?\d+)?|(?<![a-z])(inf|nan)(?![a-z]))[a-z%]*", re.I)
_NUMBER_LIST = re.compile(r"#(\s*(,|and|or|-)\s*#)+")
MIN_VALID_FRACTION = 0.5        # below: the run is reported as failed (offline exit status 3)
STARTUP_S = 120.0               # the filter's start-up: not judged (report: SOC errors from it)


def message_kind(text: str) -> str:
    """``text`` with every number (and list of numbers) as ``#``: one kind per message."""
    return _NUMBER_LIST.sub("#", _NUMBER.sub("#", text or "")).strip()


@dataclass
class ValidityTally:
    """Valid estimates and the reasons of the others (module docstring)."""
    estimates: int = 0
    valid: int = 0
    reasons: dict[str, list] = field(default_factory=dict)   # kind -> [count, first text]
    judged: int = 0                 # estimates after the start-up
    judged_valid: int = 0
    first_s: float = math.nan

    def add(self, valid: bool, soc: float, status_text: str, t_s: float) -> None:
        """One estimate (``t_s``: its time [s], any origin)."""
        self.estimates += 1
        if not self.first_s <= t_s:
            self.first_s = t_s if math.isnan(self.first_s) else min(self.first_s, t_s)
        after = t_s >= self.first_s + STARTUP_S
        self.judged += after
        if valid and math.isfinite(soc):
            self.valid += 1
            self.judged_valid += after
            return
        text = status_text or "(no status text)"
        row = self.reasons.setdefault(message_kind(text), [0, text])
        row[0] += 1

    @property
    def valid_fraction(self) -> float:
        """Valid share of the estimates (NaN: no estimate)."""
        return self.valid / self.estimates if self.estimates else math.nan

    @property
    def invalid_fraction(self) -> float:
        return 1.0 - self.valid_fraction

    def main_reasons(self, n: int = 3) -> list[tuple[int, str]]:
        """The ``n`` most frequent reasons: [(count, first text of the kind)]."""
        rows = sorted(self.reasons.values(), key=lambda r: -r[0])
        return [(c, t) for c, t in rows[:n]]

    @property
    def judged_valid_fraction(self) -> float:
        """Valid share of the estimates after the start-up (NaN: none)."""
        return self.judged_valid / self.judged if self.judged else math.nan

    def failed(self) -> bool:
        """Fewer than :data:`MIN_VALID_FRACTION` of the estimates after the start-up valid (a
        run no longer than the start-up: not judged, not failed)."""
        return self.judged > 0 and self.judged_valid_fraction < MIN_VALID_FRACTION

    def lines(self) -> list[str]:
        """The terminal's / report's words: the valid share, then the main reason(s)."""
        if not self.estimates:
            return ["estimates: none published"]
        after = (f" (after the first {STARTUP_S:.0f} s: {self.judged_valid_fraction:.1%} "
                 "valid)" if self.judged else
                 f" (the run is within the estimator's {STARTUP_S:.0f} s start-up: not judged)")
        out = [f"estimates: {self.estimates}, valid {self.valid_fraction:.1%}, not valid "
               f"{self.invalid_fraction:.1%}" + after]
        for count, text in self.main_reasons():
            out.append(f"  not valid ({count}x, {count / self.estimates:.1%}): {text}")
        return out

    def as_dict(self) -> dict:
        return {"estimates": self.estimates, "valid": self.valid,
                "valid_fraction": self.valid_fraction if self.estimates else None,
                "valid_fraction_after_startup": self.judged_valid_fraction if self.judged
                else None, "startup_s": STARTUP_S,
                "invalid_reasons": [{"count": c, "text": t}
                                    for c, t in self.main_reasons(len(self.reasons))]}
