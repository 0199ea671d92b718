# Notional electric fixed-wing UAV of Gong & Verstraete (2015), Table 1 and eq. 1.
# Loaded by uav_prop_model.propulsion.aerodynamics.Aircraft.from_yaml (validated: missing/out-of-range keys fail).

# Wingspan [m]. Source: paper Table 1 (2.3 m; the Kahu UAV it resembles has 2.29 m).
wingspan_m: 2.3
# Reference wing area S [m^2]. Source: paper Table 1.
wing_area_m2: 0.5
# Aspect ratio b^2/S [-]. Source: paper Table 1 (11). Informational only: the drag polar
# below already contains the induced drag; note 2.3^2/0.5 = 10.58, the paper rounds to 11.
aspect_ratio: 11.0
# Empty mass [kg]. Source: paper Table 1 "empty weight 3.05 kg".
# ASSUMPTION: this INCLUDES the battery (6600 mAh 3S LiPo, ~0.55 kg). For an electric UAV the
# battery is a fixed part of the flying mass (nothing burns off) and the paper's sizing tool [1]
# reports only empty weight + payload; the paper never adds a battery mass anywhere.
empty_mass_kg: 3.05
# Extra battery mass added on top of empty_mass_kg [kg]. 0 because the battery is assumed to be
# inside the 3.05 kg (see above). Set to ~0.55 to fly the other reading (4.10 kg total).
battery_mass_extra_kg: 0.0
# Payload mass [kg]. Source: paper text ("sized to carry a 0.5 kg payload").
payload_mass_kg: 0.5
# Payload electrical power drawn from the battery [W]. Source: paper text ("consumes 20 W").
payload_power_w: 20.0
# Drag polar CD = cd0 + k (CL - cl_min_drag)^2, eq. 1 of the paper.
# Zero-lift-ish (minimum) drag coefficient [-]. Source: eq. 1.
cd0: 0.02142
# Drag-due-to-lift factor k [-]. Source: eq. 1.
k_induced: 0.0459
# Lift coefficient of minimum drag [-]. Source: eq. 1.
cl_min_drag: 0.1536
# Maximum lift coefficient [-], only used to raise the 'stall' flag. ASSUMPTION (not in paper):
# typical clean-wing value for a low-Re UAV wing.
cl_max: 1.3
