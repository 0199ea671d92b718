# Held-out bench mission (issue 24): survey loiters with long climbs between them and a steep
# (windmilling) descent: most of the first half is climbing, so a load learnt from the power
# drawn -- climbs counted as cruise -- sits far above the loiters' level-flight power.
# Planned too long on purpose: the reserve comes in the last loiter. Timings are choices.
name: survey_climbs
initial_altitude_m: 0.0
segments:
  - {name: climb 1.5 m/s,     airspeed_mps: 14.0, climb_rate_mps: 1.5, until_altitude_m: 300}
  - {name: survey loiter 1,   airspeed_mps: 13.0, climb_rate_mps: 0.0, duration_s: 400}
  - {name: climb 1 m/s,       airspeed_mps: 14.0, climb_rate_mps: 1.0, until_altitude_m: 600}
  - {name: survey loiter 2,   airspeed_mps: 13.0, climb_rate_mps: 0.0, duration_s: 400}
  - {name: descent 3 m/s,     airspeed_mps: 15.0, climb_rate_mps: -3.0, until_altitude_m: 150}
  - {name: climb 1 m/s again, airspeed_mps: 14.0, climb_rate_mps: 1.0, until_altitude_m: 450}
  - {name: survey loiter 3,   airspeed_mps: 13.0, climb_rate_mps: 0.0, duration_s: 1200}
