# Flight condition of the aircraft, as the autopilot provides it (REP-103 SI units).
# NaN marks a value that is not known.
std_msgs/Header header
float64 airspeed_mps        # true airspeed [m/s]
float64 climb_rate_mps      # rate of climb, positive up [m/s]
float64 altitude_m          # altitude above mean sea level (AMSL), used for ISA density [m]
float64 air_density_kgpm3   # measured air density [kg/m^3]; NaN = ISA density at altitude_m
float64 ground_speed_mps    # ground speed [m/s]; NaN = unknown (range then uses airspeed)
