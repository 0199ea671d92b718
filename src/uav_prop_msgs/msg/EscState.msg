# Electronic speed controller operating point (eq. 11).
float64 power_setting     # PWS, ratio of actual to full power [-]
float64 efficiency        # ESC efficiency [-]
float64 input_voltage_v   # ESC input (battery terminal) voltage [V]
float64 input_current_a   # ESC input current, positive drawn from the battery [A]
float64 input_power_w     # ESC input power [W]
