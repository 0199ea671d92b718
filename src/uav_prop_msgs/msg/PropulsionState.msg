# Every component's state at one operating point, for one flight-condition input.
# One message with sub-messages (not one topic per component) so that all components of an
# operating point share one stamp and one record: dashboards plot e.g. /propulsion/state/motor/efficiency.
std_msgs/Header header                 # stamp of the flight condition it was computed from
FlightCondition flight                 # the input used (after validation)
AerodynamicsState aero
PropellerState propeller
MotorState motor
EscState esc
BatteryCircuitState battery
float64 payload_power_w                # payload electrical load on the battery [W]
float64 overall_efficiency             # thrust power T V / battery propulsion power [-]
float64 predicted_discharge_current_a  # predicted battery current, positive discharging [A]
float64 predicted_battery_power_w      # predicted battery power [W]
bool battery_measured                  # true: ESC/motor used the measured battery voltage
bool valid                             # false: inputs invalid or stale; numbers are not to be used
string status                          # human-readable reason when not valid, or flags (e.g. saturated)
