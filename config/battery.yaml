# Battery equivalent-circuit parameters (uav_prop_model.battery.chemistry.BatteryParams).
#
# Source: Gong & Verstraete (2015), "Development of a dynamic propulsion model for electric
# UAVs", Fig. 1 and eqs. 2-5, Table 2: a 2200 mAh 3S 25C Turnigy NanoTech LiPo fit,
# linearly scaled by the authors to a 6600 mAh 3S 25C pack. Values are Table 2 as printed
# except r_cp0_ohm (see the note there). SI units throughout. The circuit's equations (one
# method each: uav_prop_model.battery.circuit; the step and its Jacobians:
# uav_prop_model.battery.kernel):
#
#   SOC  = 1 - (q_max - q_b)/C_max                         (eq. 5)
#   C_b  = c_b0 + c_b1*SOC + c_b2*SOC^2 + c_b3*SOC^3        (eq. 2)
#   C_cp = c_cp0 + c_cp1*exp(c_cp2*SOC)                     (eq. 3)
#   R_cp = r_cp0 + r_cp1*exp(r_cp2*SOC)                     (eq. 4; SOC, not 1-SOC: with
#          r_cp2 < 0 the resistance rises toward empty, as in ProgPy's (1-SOC), r_cp2 > 0 form)
#   V_t  = q_b/C_b - q_cp/C_cp - q_cs/C_s - I*R_i           (I > 0 discharging)
#
# Every key is required except v_cutoff_per_cell_v; a missing or out-of-range key fails at
# load with the file, key and allowed range. Other packs: the nodes' pack_cells_series,
# pack_capacity_ah, pack_chemistry and pack_resistance_ohm scale this pack to their nameplate
# (uav_prop_model.battery.pack; BatteryParams.scaled in code) rather than editing the numbers.
# YAML note: write exponents with a sign (2.64e+4, not 2.64e4) -- PyYAML reads 2.64e4 as a
# string, which the loader rejects.
battery:
  # Pack these numbers describe (reference for scaling).
  cells_series: 3            # [-]  cells in series (3S)                              (paper)
  capacity_ah: 6.6           # [Ah] nameplate capacity, 6600 mAh                       (paper)

  # Rs || Cs pair: the slow polarisation, tau_s = Rs*Cs = 25.5 s.
  r_s_ohm: 0.0077            # [ohm] Rs                                                (Table 2)
  c_s_f: 3.315e+3             # [F]   Cs                                                (Table 2)

  # Parasitic (self-discharge) resistance across the cell stack: ~15 uA at 12.6 V.
  r_p_ohm: 8.652e+5           # [ohm] Rp                                                (Table 2)

  # Ccp(SOC) = c_cp0 + c_cp1*exp(c_cp2*SOC): 10.5 kF at SOC 1, 8.1 kF at SOC 0.2.
  c_cp0_f: 1.668e+4           # [F]   Ccp0                                              (Table 2)
  c_cp1_f: -9.334e+3          # [F]   Ccp1                                              (Table 2)
  c_cp2: -0.418              # [-]   Ccp2, per unit SOC                                 (Table 2)

  # Charge bookkeeping. NB: 2.64e4 C = 7.33 Ah, not 6.6 Ah (23 760 C); kept as printed.
  q_max_c: 2.64e+4            # [C]   qmax, charge on Cb when full (SOC 1)               (Table 2)
  c_max_c: 2.64e+4            # [C]   Cmax, usable capacity in eq. 5                     (Table 2)

  # Internal series resistance between the cell stack and the terminals.
  r_i_ohm: 0.0095            # [ohm] Ri                                                (Table 2)

  # Rcp(SOC) = r_cp0 + r_cp1*exp(r_cp2*SOC): 3.3e-4 ohm at SOC 1, 8.0e-4 ohm at SOC 0.2,
  # tau_cp = Rcp*Ccp = 3.5 s ... 6.4 s.
  # CORRECTION: Table 2 prints Rcp0 = 3.298e4 ohm. That makes tau_cp ~ 3.5e8 s, so the Ccp
  # branch never relaxes and charges to ~2.5 V by SOC 0.22 (terminal 8.5 V). Swapping
  # Rcp0/Rcp1 gives 12 ohm at SOC 0.5 and again ~2.1 V on Ccp (terminal 8.9 V). With
  # 3.298e-4 ohm (lost minus sign) the model gives 11.05 V at SOC 0.22 and 5 A, matching
  # the paper's dynamic-mission "22 % at 11.05 V" and its 0.059 V RMSE (Fig. 22).
  r_cp0_ohm: 3.298e-4        # [ohm] Rcp0   (Table 2 prints 3.298e4; corrected, see above)
  r_cp1_ohm: 0.0110          # [ohm] Rcp1                                              (Table 2)
  r_cp2: -15.81              # [-]   Rcp2, per unit SOC                                 (Table 2)

  # Cb(SOC) cubic: open-circuit voltage q_b/C_b = 12.607 / 11.486 / 11.086 V at
  # SOC 1.0 / 0.5 / 0.2 (4.20 / 3.83 / 3.70 V per cell). Must stay > 0 and give a monotone
  # OCV on SOC [0, 1] (checked at load).
  c_b0_f: 30.01              # [F]   CCb0                                              (Table 2)
  c_b1_f: 2.18e+3             # [F]   Ccb1                                              (Table 2)
  c_b2_f: 349.8              # [F]   CCb2                                              (Table 2)
  c_b3_f: -465.8             # [F]   CCb3                                              (Table 2)

  # Not from the paper: terminal-voltage floor used by the forward endurance simulation.
  v_cutoff_per_cell_v: 3.0   # [V]   cut-off per cell (9.0 V for 3S)            (LiPo practice)
