# The notional electric fixed-wing UAV of Gong & Verstraete (2015): the built-in default.
# An aircraft file (uav_prop_model.aircraft_file): select it with `aircraft:=paper_uav` (or a
# path). The paper's components keep their own annotated files (one home per value); the
# sections below refer to them.
name: paper_uav
description: >-
  Gong & Verstraete (2015) notional fixed-wing: 2.3 m span, 3.55 kg, APC 11x7 on a
  Plettenberg Orbit 10-18, Jive 80 A ESC, 3S 6.6 Ah LiPo, 20 W payload
vehicle_type: fixed_wing
source: ../shared/reference/gong-verstraete-2015-dynamic-propulsion-model.txt (Tables 1-3, eqs. 1-13)
airframe: {file: ../aircraft.yaml}      # drag polar, mass, wing (Table 1, eq. 1)
propeller: {file: ../propeller.yaml}    # APC 11x7 UIUC tables
motor: {file: ../motor.yaml}            # Orbit 10-18 fit (Table 3)
esc: {file: ../esc.yaml}                # eq. 11
battery: {file: ../battery.yaml}        # the paper's pack (Table 2); its nameplate: 3S 6.6 Ah
pack: {}                                # nameplate = the battery file's
# Stated 1-sigma relative uncertainty of the model's battery power: the paper's own model,
# validated in the paper against its flight data within a few per cent (Figs. 20-22).
power_rel_std: 0.10
