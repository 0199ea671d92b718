# A generic ~5 kg quadplane VTOL (four lift rotors + one pusher propeller, 6S): an aircraft
# described from what an owner knows; every value is an ASSUMPTION of a typical build.
# Hover phase: the multirotor section; cruise phase: airframe/propeller/motor/esc; the phase
# from the autopilot when given, else the airspeed (vtol.transition_airspeed_mps).
name: generic_vtol
description: >-
  Generic 5 kg quadplane: 2.2 m span, four 15x5 in lift rotors on 400 Kv motors, a 12x8 in
  pusher on a 700 Kv motor, 6S 10 Ah LiPo
vehicle_type: vtol
airframe:                    # the fixed wing (cruise), and the mass and payload power of both phases
  wingspan_m: 2.2
  wing_area_m2: 0.6
  aspect_ratio: 8.1
  empty_mass_kg: 5.0         # take-off mass, battery included
  payload_mass_kg: 0.0
  payload_power_w: 10.0
  cd0: 0.045                 # stopped lift rotors and booms in the polar
  k_induced: 0.052           # 1 / (pi 0.75 8.1)
  cl_min_drag: 0.15
  cl_max: 1.3
propeller: {diameter_m: 0.3048, pitch_m: 0.2032}     # 12x8 pusher, generic BEMT
motor: {kv_rpm_per_v: 700, resistance_ohm: 0.04, no_load_current_a: 1.0}
esc: {efficiency: 0.95, max_current_a: 60}
multirotor:                  # the lift system (hover phase)
  rotor_count: 4
  figure_of_merit: 0         # the lift propeller's static FM
  drag_area_m2: 0.10         # airframe with the wing, low speed
  propeller: {diameter_m: 0.381, pitch_m: 0.127}     # 15x5, generic BEMT
  motor: {kv_rpm_per_v: 400, resistance_ohm: 0.08, no_load_current_a: 0.6}
  esc: {efficiency: 0.95, max_current_a: 40}
vtol:
  transition_airspeed_mps: 0   # 0 = 1.3 x the wing's stall speed at ISA sea level
battery: {file: ../battery.yaml}
pack: {cells_series: 6, capacity_ah: 10.0, chemistry: lipo}
power_rel_std: 0.4
