# Propeller model parameters (uav_prop_model.propulsion.propeller.Propeller.from_yaml).
# APC 11x7 Thin Electric, measured UIUC Propeller Data Site Vol. 1 tables (see SOURCE.md in the
# data directory), as used by Gong & Verstraete (2015).

# UIUC-format data directory [path]: relative to the package data dir
# (uav_prop_model.config.data_dir(), i.e. uav_prop_model/data/) or absolute.
data_dir: propellers/apce_11x7

# Propeller name [text], for logs.
name: apce_11x7

# Propeller diameter D [m], allowed 0.05-2.0: 11 in = 0.2794 m.
diameter_m: 0.2794

# Lowest allowed operating speed [rev/min], allowed 100-50000: ESC idle of the Orbit 10-18
# on 3S. The solve never goes below it; a thrust request at or below the thrust at this rpm
# returns this point with regime 'windmill'.
rpm_min: 1000

# Highest allowed operating speed [rev/min], allowed 200-50000, must exceed rpm_min. Set by
# model validity, not by the motor: measured data end at 6003 rpm and their coefficients are
# held above it (APC's computed data change by ~2 % from 6000 to 9000 rpm), the paper's mission
# needs 5000-6500 rpm, and APC's thin-electric limit 150000/D[in] = 13600 rpm is well above.
# Thrust beyond T(rpm_max) is reported as saturated.
rpm_max: 9000
