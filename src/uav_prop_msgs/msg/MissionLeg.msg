# One leg of a mission plan (REP-103 SI units; NaN = not given).
# A leg ends when its ground length or its duration is flown, or, for a climb, when
# target_altitude_m is reached.
uint8 KIND_CRUISE = 0        # level (or gently climbing) flight at airspeed_mps
uint8 KIND_CLIMB = 1         # climb/descend to target_altitude_m at climb_rate_mps
uint8 KIND_LOITER = 2        # orbit for duration_s at airspeed_mps
uint8 KIND_LAND = 3          # approach and landing (ends the plan)
uint8 kind
float64 airspeed_mps          # commanded true airspeed [m/s]; NaN = the autopilot's cruise speed
float64 target_altitude_m     # altitude AMSL at the end of the leg [m]; NaN = hold altitude
float64 climb_rate_mps        # climb rate on the way to target_altitude_m [m/s]; NaN = planner default
float64 length_m              # ground distance of the leg [m]; NaN = use duration_s
float64 duration_s            # duration of the leg [s]; NaN = use length_m
float64 wind_north_mps        # wind blowing towards north on this leg [m/s]; NaN = present estimate
float64 wind_east_mps         # wind blowing towards east on this leg [m/s]; NaN = present estimate
float64 payload_power_w       # electrical power drawn by the payload on this leg, beyond the configured one [W]
float64 latitude_deg          # end waypoint latitude (WGS-84) [deg]; NaN = unknown
float64 longitude_deg         # end waypoint longitude (WGS-84) [deg]; NaN = unknown
int32 autopilot_item_index    # the autopilot's mission item this leg ends at; -1 = none
float64 turn_radius_m         # a loiter's circle radius [m]: the coordinated turn's load factor is in the power; 0 or NaN = no turn
