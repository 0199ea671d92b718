# Plettenberg Orbit 10-18 BLDC motor fit, Gong & Verstraete (2015) Table 3, eqs. 6-7:
#   Vm = v1 n + v2 Q + v3      Im = i1 n + i2 Q + i3
# UNITS (not printed in the paper; determined in uav_prop_model/propulsion/motor.py docstring):
#   n in rev/min (RPM), Q in N*cm (NOT N*m). With Q in N*m the fit gives 8 W in for 35 W out
#   (efficiency 420 %); with Q in N*cm it gives 43 W in, 81 % at 5000 rpm / 35 W shaft, as in
#   the paper's Fig. 11 (73-81 %). The values below are exactly Table 3.

# Voltage per speed [V/rpm]. Source: Table 3. (1/v1 = 1306 rpm/V, the motor's Kv.)
v1_v_per_rpm: 7.656e-4
# Voltage per torque [V/(N*cm)]. Source: Table 3. (v2/i2 = 0.0548 ohm winding resistance.)
v2_v_per_ncm: 0.0789
# Voltage offset [V]. Source: Table 3.
v3_v: -0.854
# Current per speed [A/rpm]. Source: Table 3.
i1_a_per_rpm: -4.801e-5
# Current per torque [A/(N*cm)]. Source: Table 3. (1/i2 = 0.694 N*cm/A = Kt 0.00694 N*m/A,
# i.e. 1375 rpm/V, consistent with 1/v1 = 1306 rpm/V within 5 %.)
i2_a_per_ncm: 1.440
# Current offset [A] (no-load current ~ i3 + i1 n, 2.7 A at 5000 rpm). Source: Table 3.
i3_a: 2.931
