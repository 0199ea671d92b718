# Brushless DC motor operating point (Orbit 10-18 fit, eqs. 6-10).
float64 voltage_v       # motor (phase-equivalent DC) voltage [V]
float64 current_a       # motor current [A]
float64 power_in_w      # electrical power in [W]
float64 power_out_w     # shaft power out [W]
float64 efficiency      # power_out / power_in [-]
