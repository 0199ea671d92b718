# Internal state of the battery EKF, for diagnosis and tuning.
std_msgs/Header header
float64 qb_c                      # state: charge on Cb [C]
float64 qcp_c                     # state: charge on Ccp [C]
float64 qcs_c                     # state: charge on Cs [C]
float64[9] covariance             # 3x3 state covariance, row-major, order (qb, qcp, qcs) [C^2]
float64 capacity_ah               # usable capacity in use (adapted if adaptation is on) [Ah]
float64 resistance_scale          # internal-resistance scale in use (adapted if on) [-]
float64 measured_voltage_v        # last measured terminal voltage [V]
float64 predicted_voltage_v       # predicted terminal voltage before the update [V]
float64 innovation_v              # measured - predicted [V]
float64 innovation_std_v          # sqrt of the innovation covariance S [V]
float64 nis                       # normalised innovation squared [-]
float64 discharge_current_a       # current used for the prediction, positive discharging [A]
string current_source             # measured | model
uint64 updates                    # accepted voltage updates
uint64 rejected                   # voltage samples rejected by the Mahalanobis gate
