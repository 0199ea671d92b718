# A generic ~1.5 kg quadcopter on a 4S pack (450-class frame, 10x4.5 props, 920 Kv motors):
# an aircraft described from what an owner knows, not calibrated. Every value is an
# ASSUMPTION of a typical build unless a source is given. Select it with aircraft:=generic_quad.
name: generic_quad
description: >-
  Generic 1.5 kg 4S quadcopter: 450 mm frame, four 10x4.5 in propellers on 920 Kv motors,
  constant-efficiency ESCs, 4S 5 Ah LiPo
vehicle_type: multirotor
airframe:
  mass_kg: 1.5               # ASSUMPTION: take-off mass, battery included
  payload_power_w: 5.0       # ASSUMPTION: flight controller, receiver, GPS, telemetry
  rotor_count: 4
  figure_of_merit: 0         # 0 = the propeller's static CT^1.5/(CP sqrt(pi/2)) (generic BEMT)
  drag_area_m2: 0.02         # ASSUMPTION: flat-plate drag area of a 450 frame with battery
propeller:                   # no measured table: generic BEMT propeller (generic_propeller.py)
  diameter_m: 0.254          # 10 in
  pitch_m: 0.1143            # 4.5 in
motor:                       # ASSUMPTION: a 2212-class 920 Kv motor's datasheet values
  kv_rpm_per_v: 920
  resistance_ohm: 0.10
  no_load_current_a: 0.5
esc:
  efficiency: 0.95           # ASSUMPTION: typical 20-30 A hobby ESC
  max_current_a: 30
battery: {file: ../battery.yaml}   # the paper's characterised pack, scaled to the nameplate
pack: {cells_series: 4, capacity_ah: 5.0, chemistry: lipo}   # ASSUMPTION: a 4S 5000 mAh LiPo
# Described, not calibrated: the generic propeller (+/-20-30 % on power), an assumed drag
# area and motor constants.
# The owner's 1-sigma of the terms `uav_prop calibrate` fits (its prior), wide: the FM of a
# generic BEMT propeller in hover is known to +/-0.15 at best; the drag area is a guess (about
# +/-75 %); the avionics power a guess too.
uncertainty:
  figure_of_merit: 0.15
  drag_area_m2: 0.015
  payload_power_w: 5.0
power_rel_std: 0.35
