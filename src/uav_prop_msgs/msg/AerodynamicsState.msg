# Aerodynamic state of the airframe at the operating point (drag polar, eq. 1 of the paper).
float64 air_density_kgpm3     # air density used [kg/m^3]
float64 flight_path_angle_rad # asin(climb rate / airspeed), positive climbing [rad]
float64 cl                    # lift coefficient [-]
float64 cd                    # drag coefficient [-]
float64 lift_n                # lift [N]
float64 drag_n                # drag [N]
float64 thrust_required_n     # thrust required: drag + weight component along the path [N]
