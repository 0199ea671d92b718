# Electronic speed controller, empirical loss model of paper eq. 11 (ref. [7], Kontronik Jive 80 A):
#   eta_esc = [V - Ri_esc * I_motor - PTF (1 - PWS)] / V,   PWS = P_motor / (V * max_current_a)
# (reading of eq. 11 argued in uav_prop_model/propulsion/esc.py)

# ESC internal resistance Ri,ESC [ohm]. Source: paper text (0.0035 ohm, Jive 80 A, refs [7,8]).
ri_esc_ohm: 0.0035
# Part-throttle factor PTF [V] (a voltage: it is subtracted from V in eq. 11). Source: paper text (2.1).
ptf_v: 2.1
# Rated (full-power) current [A] defining full power = V * max_current_a for the power setting PWS,
# and the current above which the ESC is flagged saturated. Source: ESC model name "Jive 80 A"
# (paper text); using it as the PWS reference is our reading of eq. 11 (see esc.py).
max_current_a: 80.0
# Maximum output/input voltage ratio (duty) the ESC can apply [-]. ASSUMPTION (not in paper):
# 1.0 = the motor voltage cannot exceed the battery voltage; above it the point is flagged saturated.
max_duty: 1.0
