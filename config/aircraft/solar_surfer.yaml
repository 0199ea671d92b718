# MIT "Solar Surfer" (16.821 solar-electric RC seaplane), described from public information,
# NOT fitted to its flight (../../../shared/data/flights/solar_surfer/SOURCE.md). Sources:
# [S] that SOURCE.md (about 4.3 m span, 9.4 kg as flown, PX4, 4S pack, capacity not stated);
# [PS] github.com/peterdsharpe/aircraft-polar-reconstruction-from-flight-test, analysis.py:
# the reference wing area S = 1.499 m^2 and an avionics power of 5 W (the author's stated
# assumptions, not fitted values; its fitted polar and efficiency are NOT used here).
# Everything else is an ASSUMPTION of a typical build of this size.
name: solar_surfer
description: >-
  MIT Solar Surfer solar-electric seaplane: 4.3 m span, 1.5 m^2 wing, 9.4 kg, one generic
  16x8 in propeller on a 500 Kv motor, 4S LiPo (solar charging not modelled)
vehicle_type: fixed_wing
source: ../../../shared/data/flights/solar_surfer/SOURCE.md; peterdsharpe/aircraft-polar-reconstruction-from-flight-test
airframe:
  wingspan_m: 4.3            # [S]
  wing_area_m2: 1.499        # [PS] reference area S
  aspect_ratio: 12.3         # 4.3^2 / 1.499 (informational)
  empty_mass_kg: 9.4         # [S] as flown, battery included
  payload_mass_kg: 0.0
  payload_power_w: 5.0       # [PS] avionics power assumption
  cd0: 0.035                 # ASSUMPTION: RC airframe with a seaplane hull/floats and solar panels
  k_induced: 0.032           # 1 / (pi e AR) with ASSUMPTION Oswald e = 0.8, AR 12.3
  cl_min_drag: 0.2           # ASSUMPTION: cambered low-Re wing
  cl_max: 1.3                # ASSUMPTION (stall flag only)
propeller:                   # ASSUMPTION: a 16x8 in propeller; no measured table (generic BEMT)
  diameter_m: 0.4064
  pitch_m: 0.2032
motor:                       # ASSUMPTION: a 500 Kv motor of ~600 W class on 4S
  kv_rpm_per_v: 500
  resistance_ohm: 0.05
  no_load_current_a: 1.0
esc:
  efficiency: 0.95           # ASSUMPTION
  max_current_a: 80          # ASSUMPTION (the flight reached 67 A [S])
battery: {file: ../battery.yaml}   # the paper's characterised pack, scaled to the nameplate
pack: {cells_series: 4, capacity_ah: 8.0, chemistry: lipo}   # [S] 4S; capacity ASSUMPTION (not stated)
# Described, not calibrated: polar, propeller and motor are assumptions: wide.
power_rel_std: 0.5
