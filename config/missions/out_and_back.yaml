# Held-out bench mission (issue 13): out against a 6 m/s headwind, survey, back with it as a
# tailwind -- planned too long on purpose: the reserve comes on the way back, so the point of
# no return lies in the survey. Legs are ground lengths along tracks, so the wind sets their
# durations (wind triangle) and the aircraft has a position: distance home, way home, point of no return.
name: out_and_back
initial_altitude_m: 0.0
wind_north_mps: -6.0          # blowing towards the south: a headwind on the northbound leg
wind_east_mps: 1.5
segments:
  - {name: climb 2 m/s, airspeed_mps: 14.0, climb_rate_mps: 2.0, until_altitude_m: 150,
     track_deg: 0}
  - {name: outbound,    airspeed_mps: 15.0, climb_rate_mps: 0.0, length_m: 9000, track_deg: 0}
  - {name: survey leg east,  airspeed_mps: 14.0, climb_rate_mps: 0.0, length_m: 5000, track_deg: 90}
  - {name: survey leg west,  airspeed_mps: 14.0, climb_rate_mps: 0.0, length_m: 5000, track_deg: 270}
  - {name: survey leg east 2, airspeed_mps: 14.0, climb_rate_mps: 0.0, length_m: 5000, track_deg: 90}
  - {name: survey leg west 2, airspeed_mps: 14.0, climb_rate_mps: 0.0, length_m: 5000, track_deg: 270}
  - {name: inbound,     airspeed_mps: 14.0, climb_rate_mps: 0.0, length_m: 9000, track_deg: 180}
  - {name: loiter over home, airspeed_mps: 13.0, climb_rate_mps: 0.0, duration_s: 120}
