# Held-out bench mission (issue 13): a climb to 400 m for a high survey, then a descent and
# level flight until the reserve. Not one of the paper's missions; timings are choices.
name: climb400
initial_altitude_m: 0.0
segments:
  - {name: climb 2 m/s,       airspeed_mps: 14.0, climb_rate_mps: 2.0, until_altitude_m: 150}
  - {name: climb 1 m/s,       airspeed_mps: 14.0, climb_rate_mps: 1.0, until_altitude_m: 400}
  - {name: survey at 400 m,   airspeed_mps: 14.0, climb_rate_mps: 0.0, duration_s: 900}
  - {name: descent to 100 m,  airspeed_mps: 14.0, climb_rate_mps: -1.0, until_altitude_m: 100}
  - {name: loiter,            airspeed_mps: 13.0, climb_rate_mps: 0.0, duration_s: 600}
  - {name: transit back,      airspeed_mps: 16.0, climb_rate_mps: 0.0, duration_s: 900}
