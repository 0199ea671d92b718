# Remaining state of charge, endurance and range, with uncertainty.
uint8 STATUS_OK = 0
uint8 STATUS_INITIALIZING = 1    # waiting for a first voltage / converging
uint8 STATUS_DEGRADED = 2        # valid, but not as configured: e.g. current from the model, a
                                 # corrected sensor fault, a pack the model does not fit (status_text)
uint8 STATUS_STALE = 3           # the battery input is silent beyond 2x its expected period
uint8 STATUS_INVALID = 4         # do not use: no load, a rejected input, a pack fault (status_text)
std_msgs/Header header
float64 soc                   # estimated state of charge [0..1]
float64 soc_std               # one standard deviation of soc [0..1]
float64 endurance_s           # remaining endurance to the reserve SOC under the load in `forecast` [s]
float64 endurance_lower_s     # lower bound, k = bound_sigma (SOC, capacity and load sigmas) [s]
float64 endurance_upper_s     # upper bound, k = bound_sigma [s]
float64 range_m               # remaining range: ground distance until the reserve along the
                              # load forecast (the plan's legs, or the learnt load, in the wind);
                              # with no forecast endurance_s x speed_mps; NaN without a speed [m]
float64 range_lower_m         # [m]
float64 range_upper_m         # [m]
float64 speed_mps             # present speed (ground speed if known, else airspeed) [m/s]; NaN = none
float64 power_draw_w          # battery power draw used for the prediction [W]
float64 reserve_soc           # reserve state of charge where endurance is zero [0..1]
float64 bound_sigma           # k, the number of standard deviations of the bounds [-]
bool valid                    # false: do not use the numbers
uint8 status                  # one of STATUS_*
string status_text            # human-readable status / reason
string limit                  # what ends the flight in the prediction: reserve_soc | cutoff_voltage
string forecast               # load forecast behind endurance_s: plan | learnt_load | present_power
