# Remaining state of charge, endurance and range, with uncertainty.
uint8 STATUS_OK = 0
uint8 STATUS_INITIALIZING = 1    # waiting for a first voltage / converging
uint8 STATUS_DEGRADED = 2        # e.g. current from the model, not measured
uint8 STATUS_STALE = 3           # an input is silent beyond 2x its expected period
uint8 STATUS_INVALID = 4         # do not use
std_msgs/Header header
float64 soc                   # estimated state of charge [0..1]
float64 soc_std               # one standard deviation of soc [0..1]
float64 endurance_s           # remaining endurance to the reserve SOC at the present power [s]
float64 endurance_lower_s     # lower bound (soc - k sigma) [s]
float64 endurance_upper_s     # upper bound (soc + k sigma) [s]
float64 range_m               # remaining range = endurance x speed [m]
float64 range_lower_m         # [m]
float64 range_upper_m         # [m]
float64 speed_mps             # speed used for range (ground speed if known, else airspeed) [m/s]
float64 power_draw_w          # battery power draw used for the prediction [W]
float64 reserve_soc           # reserve state of charge where endurance is zero [0..1]
float64 bound_sigma           # k, the number of standard deviations of the bounds [-]
bool valid                    # false: do not use the numbers
uint8 status                  # one of STATUS_*
string status_text            # human-readable status / reason
string limit                  # what ends the flight in the prediction: reserve_soc | cutoff_voltage
string forecast               # load forecast behind endurance_s: plan | learnt_load | present_power
