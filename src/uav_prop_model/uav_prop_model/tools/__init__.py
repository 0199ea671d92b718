"""Development and operator tools: the uav_prop CLI, dashboard, flight report, log import, progress."""
