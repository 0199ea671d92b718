# Battery equivalent-circuit state (Fig. 1, eqs. 2-5).
# Current here is positive while DISCHARGING (the paper's convention); sensor_msgs/BatteryState
# uses the opposite sign.
float64 terminal_voltage_v      # terminal voltage [V]
float64 discharge_current_a     # current drawn from the pack, positive discharging [A]
float64 power_w                 # electrical power drawn [W]
float64 soc                     # state of charge, eq. 5 [0..1]
float64 open_circuit_voltage_v  # Vb = qb / Cb(SOC) [V]
float64 qb_c                    # charge on the storage capacitance Cb [C]
float64 qcp_c                   # charge on the Ccp branch [C]
float64 qcs_c                   # charge on the Cs branch [C]
float64 vcp_v                   # voltage across the Rcp||Ccp pair [V]
float64 vcs_v                   # voltage across the Rs||Cs pair [V]
