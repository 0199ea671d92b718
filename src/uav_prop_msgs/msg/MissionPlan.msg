# The flight plan ahead, as the autopilot / mission player knows it. Published latched
# (transient local) on /uav_prop/mission_plan; republished when the plan or the active leg changes.
std_msgs/Header header         # stamp = time the plan (or its active leg) was set
string name                    # plan name (mission file stem, or "autopilot")
MissionLeg[] legs
int32 active_leg               # index into legs of the leg being flown; -1 = not started/unknown
float64 active_leg_elapsed_s   # time already flown on the active leg at header.stamp [s]; NaN = unknown
float64 reserve_soc            # reserve the plan must land with [0..1]; NaN = the estimator's reserve_soc
