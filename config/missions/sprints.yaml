# Held-out bench mission (issue 13): cruise with repeated 22 m/s sprints (a chase / dash
# pattern): the present-power forecasts see either the cruise or the sprint, never the mix.
name: sprints
initial_altitude_m: 0.0
segments:
  - {name: climb 2 m/s,   airspeed_mps: 14.0, climb_rate_mps: 2.0, until_altitude_m: 120}
  - {name: climb 1 m/s,   airspeed_mps: 14.0, climb_rate_mps: 1.0, until_altitude_m: 200}
  - repeat: 4
    name: sprint cycle
    segments:
      - {name: cruise, airspeed_mps: 14.0, climb_rate_mps: 0.0, duration_s: 240}
      - {name: sprint, airspeed_mps: 22.0, climb_rate_mps: 0.0, duration_s: 120}
  - {name: cruise home,   airspeed_mps: 15.0, climb_rate_mps: 0.0, duration_s: 600}
