"""Endurance for the flight actually ahead (ROS-free): the plan, the way home, best speeds.

* :mod:`.wind`          -- the wind triangle (ground speed along a track).
* :mod:`.plan`          -- a mission plan as legs, from a mission YAML; progress along it.
* :mod:`.plan_forecast` -- the powertrain and the battery circuit integrated over the legs.
* :mod:`.constant_power` -- the no-plan load: constant-power discharge as a trajectory.
* :mod:`.load_forecast` -- the load learnt in flight (no plan) and the measured-power bias.
* :mod:`.uncertainty`   -- calibrated bounds of stated nominal coverage; PIT and CRPS.
* :mod:`.way_home`      -- return home with the wind triangle, the point of no return.
* :mod:`.best_speeds`   -- best-endurance and best-range airspeeds.
* :mod:`.battery_estimate` -- the pack as a filter estimates it, with its error sigmas.
* :mod:`.settings`      -- the forecast's settings, each declared once.
* :mod:`.processor`     -- all of it behind one call, what the estimator node uses.
"""
