# Forecast along the remaining plan, the way home and the best speeds (SI units; NaN = not known).
# The bounds are central prediction intervals of nominal coverage `bound_coverage`.
std_msgs/Header header
bool valid
string status_text
string plan_name                   # "" = no plan (only the way home / best speeds are filled)
int32 active_leg
float64 bound_coverage             # nominal coverage of every [lower, upper] pair below [0..1]
float64 plan_remaining_s           # time to fly the rest of the plan [s]
float64 landing_soc                # predicted SOC at the end of the plan [0..1]
float64 landing_soc_lower
float64 landing_soc_upper
float64 landing_voltage_v          # predicted terminal voltage at the end of the plan [V]
bool reserve_reached               # the plan hits the reserve SOC before its end
bool cutoff_reached                # the plan hits the cut-off voltage before its end
int32 limit_leg                    # leg where reserve/cut-off is hit; -1 = none
float64 time_to_reserve_s          # time along the plan until the reserve (or cut-off) [s]; inf = not reached
float64 time_to_reserve_lower_s
float64 time_to_reserve_upper_s
float64 home_distance_m            # ground distance to home [m]
float64 return_airspeed_mps        # airspeed of the return (best range with the wind) [m/s]
float64 return_time_s              # time to fly home from here [s]
float64 return_energy_j            # battery energy to fly home from here [J]
float64 point_of_no_return_s       # time left until turning home would land at the reserve [s]
float64 point_of_no_return_lower_s
float64 point_of_no_return_upper_s
float64 best_endurance_airspeed_mps
float64 best_endurance_s           # endurance at that airspeed, level flight [s]
float64 best_range_airspeed_mps    # with the present wind along the present track
float64 best_range_m               # range at that airspeed [m]
