# Docile mission of Gong & Verstraete (2015), "Docile Mission" section, Figs. 8-15.
# Format: see uav_prop_model/forecast/mission.py. Altitudes above MSL (field at sea level, ISA).
# Paper text: climb at 14 m/s at 2 m/s to 400 ft, 1 m/s to 800 ft, 0.5 m/s to 1000 ft; cruise
# 15 min to an object of interest; descend to 300 ft; orbit 5 min; return to cruise altitude
# and transit back to base.
# ASSUMPTIONS (not stated in the paper) are marked below. Resulting times: cruise reached at
# 5.1 min, descent ends 27.2 min (the paper's load-change transient "e.g. 27 minutes"),
# climb back starts 32.2 min (paper's "high power phases (at 32 min)"), total 50.0 min
# (paper: 45 min left at 5 min).
name: docile
initial_altitude_m: 0.0          # ASSUMPTION: take-off altitude = sea level; take-off run not modelled
segments:
  - {name: climb 2 m/s,   airspeed_mps: 14.0, climb_rate_mps: 2.0, until_altitude_ft: 400}
  - {name: climb 1 m/s,   airspeed_mps: 14.0, climb_rate_mps: 1.0, until_altitude_ft: 800}
  - {name: climb 0.5 m/s, airspeed_mps: 14.0, climb_rate_mps: 0.5, until_altitude_ft: 1000}
  - {name: cruise out,    airspeed_mps: 14.0, climb_rate_mps: 0.0, duration_s: 900}
  # ASSUMPTION: descent at 14 m/s and 0.5 m/s (7.1 min), matching the paper's 27-min transient.
  - {name: descent,       airspeed_mps: 14.0, climb_rate_mps: -0.5, until_altitude_ft: 300}
  # ASSUMPTION: orbit flown as straight level flight at 14 m/s (paper gives no bank angle).
  - {name: orbit,         airspeed_mps: 14.0, climb_rate_mps: 0.0, duration_s: 300}
  # ASSUMPTION: climb back with the same 2 / 1 / 0.5 m/s schedule as the initial climb.
  - {name: climb back 2 m/s,   airspeed_mps: 14.0, climb_rate_mps: 2.0, until_altitude_ft: 400}
  - {name: climb back 1 m/s,   airspeed_mps: 14.0, climb_rate_mps: 1.0, until_altitude_ft: 800}
  - {name: climb back 0.5 m/s, airspeed_mps: 14.0, climb_rate_mps: 0.5, until_altitude_ft: 1000}
  # ASSUMPTION: return cruise at 14 m/s until the mission clock reads 50 min (13.5 min);
  # landing descent not modelled (paper: "transits back to base").
  - {name: cruise back,   airspeed_mps: 14.0, climb_rate_mps: 0.0, until_time_s: 3000}
