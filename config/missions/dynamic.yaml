# Dynamic mission of Gong & Verstraete (2015), "Dynamic mission" section, Figs. 16-21.
# Paper text: climb to 1000 ft as in the docile mission, cruise 5 min, descend to 500 ft, then
# descend to 200 ft for close observation and climb back to 500 ft, three times; then climb
# to 1000 ft and a rapid return cruise at 22 m/s (selected at 33 min, lasting a further 8 min).
# ASSUMPTIONS are marked. Resulting times: return cruise starts at 33.4 min, end 41.4 min.
# ASSUMPTION (issue 13, for the way home only; times and powers unchanged): ground tracks --
# out to the north, each observation pass down south / across east / back up north, the
# rapid return on 184 deg towards home (ends 1.3 km short of it: the paper gives no geometry).
name: dynamic
initial_altitude_m: 0.0
segments:
  - {name: climb 2 m/s,   airspeed_mps: 14.0, climb_rate_mps: 2.0, until_altitude_ft: 400, track_deg: 0}
  - {name: climb 1 m/s,   airspeed_mps: 14.0, climb_rate_mps: 1.0, until_altitude_ft: 800, track_deg: 0}
  - {name: climb 0.5 m/s, airspeed_mps: 14.0, climb_rate_mps: 0.5, until_altitude_ft: 1000, track_deg: 0}
  - {name: cruise,        airspeed_mps: 14.0, climb_rate_mps: 0.0, duration_s: 300, track_deg: 0}
  # ASSUMPTION: all descents at 14 m/s and 0.5 m/s (as the docile mission).
  - {name: descent to 500 ft, airspeed_mps: 14.0, climb_rate_mps: -0.5, until_altitude_ft: 500, track_deg: 0}
  - repeat: 3
    name: observation pass
    segments:
      - {name: descent to 200 ft, airspeed_mps: 14.0, climb_rate_mps: -0.5, until_altitude_ft: 200, track_deg: 180}
      # ASSUMPTION: 20 s level observation at 200 ft (paper gives none; sets return at ~33 min).
      - {name: observe,           airspeed_mps: 14.0, climb_rate_mps: 0.0, duration_s: 20, track_deg: 90}
      # ASSUMPTION: climb back to 500 ft at 1 m/s.
      - {name: climb to 500 ft,   airspeed_mps: 14.0, climb_rate_mps: 1.0, until_altitude_ft: 500, track_deg: 0}
  # ASSUMPTION: climb to 1000 ft at 1 m/s to 800 ft then 0.5 m/s (the docile schedule).
  - {name: climb 1 m/s,   airspeed_mps: 14.0, climb_rate_mps: 1.0, until_altitude_ft: 800, track_deg: 0}
  - {name: climb 0.5 m/s, airspeed_mps: 14.0, climb_rate_mps: 0.5, until_altitude_ft: 1000, track_deg: 0}
  # Paper: rapid return at 22 m/s, "a further 8 minutes".
  - {name: rapid return,  airspeed_mps: 22.0, climb_rate_mps: 0.0, duration_s: 480, track_deg: 184}
