"""Identification, ROS-free: an aircraft's uncertain power-model terms from its own flights.

``segments`` (a log's steady airborne segments, averaged to flight points with measured
power), ``fit`` (the batch fit of named terms of any power model, with a prior), ``recursive``
(the same terms refined one observation at a time, with a saveable state), ``fixed_wing``
(the drag-polar power model of a fixed-wing and its description file).
"""
