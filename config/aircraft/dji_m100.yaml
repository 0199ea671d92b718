# DJI Matrice 100 quadcopter (the airframe of the CMU package-delivery flights,
# ../../../shared/data/flights/cmu_m100/SOURCE.md), described from its public specification;
# NOT fitted to those flights. Sources: [S] the dataset's SOURCE.md (6S TB47D-class pack,
# 22.2 V, 4500 mAh; payload 0-750 g); [DJI] DJI's published M100 specification (as quoted in
# the issue brief, not re-read here: 650 mm diagonal wheelbase, DJI E800 / 3510 motors 350 Kv,
# 13x4.5 in propellers (DJI 1345), take-off weight 2355 g with the TB47D, max 3600 g, hovering
# time ~22 min with the TB47D and no payload). Everything else is an ASSUMPTION.
name: dji_m100
description: >-
  DJI Matrice 100: 4 x DJI 3510 350 Kv motors with 13x4.5 in propellers, 6S 4.5 Ah TB47D,
  2.4 kg take-off mass (no payload)
vehicle_type: multirotor
source: DJI Matrice 100 specification; ../../../shared/data/flights/cmu_m100/SOURCE.md
airframe:
  mass_kg: 2.4               # [DJI] 2355 g take-off weight with the TB47D, rounded; add the payload flown
  payload_power_w: 15.0      # ASSUMPTION: N1 flight controller, radio, GPS and the logging sensors
  rotor_count: 4             # [DJI]
  figure_of_merit: 0         # 0 = the propeller's static FM (generic BEMT of a 13x4.5)
  drag_area_m2: 0.04         # ASSUMPTION: body, arms, battery bay and landing gear of a 650 mm frame
propeller:                   # [DJI] 1345: 13 in diameter, 4.5 in pitch; no measured table
  diameter_m: 0.3302
  pitch_m: 0.1143
motor:                       # [DJI] 3510, 350 Kv; resistance and no-load current ASSUMPTION
  kv_rpm_per_v: 350          #   (typical of 3510-size 350-380 Kv motors' datasheets)
  resistance_ohm: 0.15
  no_load_current_a: 0.4
esc:
  efficiency: 0.95           # ASSUMPTION: the E800 ESCs' efficiency is not published
  max_current_a: 20          # ASSUMPTION: 20 A-class ESC
battery: {file: ../battery.yaml}   # the paper's characterised pack, scaled to the nameplate
pack: {cells_series: 6, capacity_ah: 4.5, chemistry: lipo}   # [S] TB47D: 6S, 22.2 V, 4500 mAh
# Described, not calibrated: generic propeller, assumed drag area and motor constants.
# The owner's 1-sigma of the terms `uav_prop calibrate` fits (its prior), wide: the FM of a
# generic BEMT propeller in hover is known to +/-0.15 at best; the drag area is a guess (about
# +/-75 %); the avionics power a guess too.
uncertainty:
  figure_of_merit: 0.15
  drag_area_m2: 0.03
  payload_power_w: 10.0
power_rel_std: 0.35
