# Propeller operating point (measured APC 11x7E tables, eqs. 12-13).
float64 rpm               # shaft speed [rev/min]
float64 advance_ratio     # J = V / (n D) [-]
float64 ct                # thrust coefficient T / (rho n^2 D^4) [-]
float64 cq                # torque coefficient Q / (rho n^2 D^5) [-]
float64 cp                # power coefficient P / (rho n^3 D^5) [-]
float64 thrust_n          # thrust delivered [N]
float64 torque_nm         # shaft torque [N m]
float64 shaft_power_w     # shaft power [W]
float64 efficiency        # propulsive efficiency T V / P [-] (0 when not producing thrust)
bool saturated            # true: thrust required beyond what the propeller gives at max rpm
string regime             # measured | rpm_extrapolated | j_extrapolated | windmill | saturated
