"""The propulsion chain of Gong & Verstraete (2015), ROS-free: ISA atmosphere, drag polar and
thrust required (eq. 1), measured propeller, motor fit, ESC, and the powertrain that solves
one operating point from a flight condition and the battery state."""
