# Position, home, wind and landed state of the aircraft (REP-103 SI units; NaN = unknown).
uint8 LANDED_UNKNOWN = 0
uint8 LANDED_ON_GROUND = 1
uint8 LANDED_IN_AIR = 2
uint8 LANDED_TAKEOFF = 3
uint8 LANDED_LANDING = 4
std_msgs/Header header
float64 latitude_deg           # WGS-84 [deg]
float64 longitude_deg          # WGS-84 [deg]
float64 altitude_m             # altitude AMSL [m]
float64 home_latitude_deg      # [deg]
float64 home_longitude_deg     # [deg]
float64 home_altitude_m        # AMSL [m]
float64 wind_north_mps         # wind blowing towards north [m/s]
float64 wind_east_mps          # wind blowing towards east [m/s]
float64 wind_std_mps           # one standard deviation of each wind component [m/s]
uint8 landed_state             # one of LANDED_*
int32 mission_current_item     # the autopilot's current mission item; -1 = none/unknown
