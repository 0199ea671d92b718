# MIT 16.821 "Solar Surfer" solar-electric seaplane, as its owner would describe it before any
# flight data (an aircraft file, uav_prop_model.aircraft_file): `aircraft:=solar_surfer`.
# `uav_prop calibrate LOG --aircraft solar_surfer --out FILE` writes this content plus an
# `identified:` block. Flight data and facts: ../shared/data/flights/solar_surfer (SOURCE.md).
name: solar_surfer
description: >-
  MIT 16.821 solar-electric RC seaplane (Solar Surfer): 4.3 m span, 1.499 m^2, 9.4 kg as
  flown, PX4, 4S LiPo; one overall propulsive efficiency (no propeller/motor data)
vehicle_type: fixed_wing
source: >-
  ../shared/data/flights/solar_surfer/SOURCE.md; wing area and avionics power from
  peterdsharpe/aircraft-polar-reconstruction-from-flight-test analysis.py
airframe:
  wingspan_m: 4.3               # SOURCE.md "about 4.3 m span"
  wing_area_m2: 1.499           # S = 1.499 in the author's analysis.py (not in SOURCE.md)
  aspect_ratio: 12.34           # b^2 / S (informational)
  empty_mass_kg: 9.4            # SOURCE.md "9.4 kg as flown" (battery included)
  payload_mass_kg: 0.0          # included in the 9.4 kg
  payload_power_w: 5.0          # avionics from the battery: the author's analysis.py (5 W)
  cd0: 0.05                     # a guess for a float/hull seaplane with solar panels
  k_induced: 0.0344             # 1 / (pi e AR), assumed Oswald e = 0.75, AR = 12.3
  cl_min_drag: 0.3              # cambered low-Reynolds wing, assumed (not fitted)
  cl_max: 1.3                   # stall flag only; assumed
propulsion:
  # battery power -> thrust power (propeller x motor x ESC) [-]: a typical RC value
  # (0.7 x 0.85 x 0.95 ~ 0.55), an owner's guess.
  efficiency: 0.55
  # The panels' power bypasses the battery's current sensor (SOURCE.md caveat); its size in
  # flight is not measured, so the owner's description leaves it at 0.
  solar_power_w: 0.0
# Prior 1-sigma of the terms calibrate may fit (the owner's confidence) [unit of the term].
uncertainty:
  cd0: 0.025
  k_induced: 0.017
  propulsive_efficiency: 0.15
battery: {file: ../battery.yaml}   # the characterised circuit the nameplate scales
pack:
  cells_series: 4               # SOURCE.md "a 4S pack (rests at about 16 V)"
  chemistry: lipo
  # ASSUMPTION: the capacity is stated nowhere (SOURCE.md: "capacity not stated"; the
  # author's repository README/analysis scripts do not give it). 10 Ah (~150 Wh, ~0.9 kg,
  # a tenth of the flying mass) is an owner's guess for a 4S pack in a 9.4 kg long-endurance
  # RC aircraft; the flight drew 0.85 Ah (PX4 discharged_mah 405 -> 1258), so it is not bound.
  capacity_ah: 10.0
# A described aircraft with a guessed efficiency and drag: its model power is +/-30 % (1 sigma).
power_rel_std: 0.30
