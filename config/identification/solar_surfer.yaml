# MIT 16.821 "Solar Surfer" solar-electric seaplane, as its owner would describe it before any
# flight data (read by uav_prop_model.identification.fixed_wing; `uav_prop calibrate` adds an
# `identified:` block). Flight data: ../shared/data/flights/solar_surfer (SOURCE.md).
vehicle_type: fixed_wing
name: solar_surfer
# Flying mass [kg]: SOURCE.md "9.4 kg as flown".
mass_kg: 9.4
# Avionics power from the battery [W]: the 5 W avionics power of the flight-test analysis
# (peterdsharpe/aircraft-polar-reconstruction-from-flight-test, analysis.py).
payload_power_w: 5.0
# Battery power -> thrust power (propeller x motor x ESC) [-]: a typical RC value
# (0.7 x 0.85 x 0.95 ~ 0.55), an owner's guess.
propulsive_efficiency: 0.55
# solar_power_w (panel power that bypasses the battery current sensor, SOURCE.md caveat) is
# left at its default 0: its size is unknown to the owner (see bench/solar_surfer_check.py).
fixed_wing:
  # Reference wing area [m^2]: S = 1.499 in the same repository's analysis.py (not in
  # SOURCE.md); with the 4.3 m span of SOURCE.md, aspect ratio 12.3.
  wing_area_m2: 1.499
  wingspan_m: 4.3
  # Minimum drag coefficient [-]: a guess for a float/hull seaplane with solar panels.
  cd0: 0.05
  # k = 1 / (pi e AR) with an assumed Oswald factor e = 0.75 and AR = 12.3 [-].
  k_induced: 0.0344
  # Lift coefficient of minimum drag [-]: a cambered low-Reynolds wing, assumed (not fitted).
  cl_min_drag: 0.3
# Prior sigma of the terms calibrate may fit (the owner's confidence) [unit of the term].
uncertainty:
  cd0: 0.025
  k_induced: 0.017
  propulsive_efficiency: 0.15
