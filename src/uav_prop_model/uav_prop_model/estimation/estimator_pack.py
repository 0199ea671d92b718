"""The pack the estimator uses: configured from the nameplate, its cell count detected at
the first rest voltage, and the level-flight powertrain built on the same pack.

A part of :class:`~uav_prop_model.estimation.estimator.EstimatorProcessor` (a mixin: it uses
the processor's filter, parameters and inputs); tested through the processor.
"""
from __future__ import annotations

from pathlib import Path

from ..battery.circuit import BatteryCircuit
from ..filters.fixed import ESTIMATOR_PARAMS
from ..config import ConfigError, config_dir
from ..forecast.endurance_power import EndurancePower
from .faults import SwapDetector
from .input_checks import Limits, finite
from ..battery.pack import PackError, detect_cells
from ..propulsion.powertrain import Powertrain
from .state_file import config_hash
from ..battery.pack_params import node_pack
from .samples import BatterySample

POWERTRAIN_FILES = ("aircraft.yaml", "propeller.yaml", "motor.yaml", "esc.yaml")

class EstimatorPack:
    """The pack (nameplate, detected cells) and the level-flight powertrain on it."""

    def _configure_pack(self, cells_series: int | None) -> None:
        """Everything that depends on the pack: the nameplate's circuit (``cells_series``
        overrides a nameplate count of 0, once detected), the plausibility limits, the swap
        detector, the level-flight powertrain on the same pack, the state-file hash."""
        self.params = node_pack(self.p, self.p["battery_file"], cells_series)
        self.circuit = BatteryCircuit(self.params)
        self._capacity_nominal_ah = self.params.c_max_c / 3600.0
        self.limits = Limits(self.params.cells_series, self.p["min_cell_voltage_v"],
                             self.p["max_cell_voltage_v"], self.p["max_abs_current_a"])
        self.swap = SwapDetector(self.params.cells_series, self.cfg.rest_current_threshold_a,
                                 self.p["swap_step_v_per_cell"])
        self.power = EndurancePower(self._powertrain(), self.p["endurance_power_tau_s"])
        self._cfg_hash = config_hash(self.params.as_dict(),
                                     {k: self.p[k] for k in ESTIMATOR_PARAMS
                                      if not ESTIMATOR_PARAMS[k].runtime_changeable},
                                     {"adapt_parameters": self.adaptive,
                                      **(self.acfg.as_dict() if self.adaptive else {})})

    def _powertrain(self) -> Powertrain | None:
        """The level-flight powertrain on this pack; None (endurance from the filtered
        measured power, said in powertrain_message) only when the aircraft files are not
        there at all. A file that is there but broken refuses the start (ConfigError with
        the file and key): a typo must not silently turn the model off."""
        try:
            d = Path(self.p["config_dir"]) if self.p["config_dir"] else config_dir()
        except ConfigError as exc:
            self.powertrain_message = f"no aircraft configuration ({exc})"
            return None
        missing = [f for f in POWERTRAIN_FILES if not (d / f).is_file()]
        if missing:
            self.powertrain_message = (f"no {', '.join(missing)} in {d}: endurance from the "
                                       "filtered measured power")
            return None
        self.powertrain_message = ""
        return Powertrain.from_config(d, battery=self.params)

    def _detect_cells(self, msg: BatterySample) -> bool:
        """pack_cells_series 0: the cell count from the first voltage, at rest (|current| below
        rest_current_threshold_a, or not measured) as it is, under load compensated by
        |I| R_DC of the nameplate pack of that count; True once known. Until then every
        sample is held back with the reason."""
        v, i = float(msg.voltage_v), float(msg.current_a)
        if not finite(v):
            self._notes.append("waiting for a voltage to detect the cell count "
                               "(pack_cells_series 0)")
            return False
        measured = finite(i) and i != self.limits.ros_current_sentinel_a
        try:
            cells = detect_cells(v, self.p["pack_chemistry"])
            if measured and abs(i) >= self.cfg.rest_current_threshold_a:
                r_dc = BatteryCircuit(node_pack(self.p, self.p["battery_file"],
                                                cells)).dc_resistance_ohm()
                cells = detect_cells(v + abs(i) * r_dc, self.p["pack_chemistry"])
        except PackError as exc:
            self._notes.append(f"pack misconfigured: {exc}")
            return False
        self._cells_pending = False
        self.pack_message = f"detected {cells}S from a rest voltage of {v:.2f} V"
        if self.resumed and self._resume_pending is not None and \
                cells == self.params.cells_series:
            return True     # the resumed state's pack: keep it (the gate checks the sample)
        if self.resumed:
            self.resumed, self._resume_pending = False, None
            self.state_message += f"; dropped: the pack is {cells}S"
        self._configure_pack(cells)
        self._fresh_state()
        return True
