"""Identification, ROS-free: an aircraft's uncertain power-model terms from its own flights.

``segments`` (a log's steady airborne segments, averaged to flight points with measured
power), ``fit`` (the batch fit of named terms of any power model, with a prior), ``recursive``
(the same terms refined one observation at a time, with a saveable state), ``fixed_wing``
(the drag-polar power model of a fixed-wing and its description file), ``multirotor`` (the
rotorcraft chain's terms); :func:`identification_of` picks the one of an aircraft file.
"""


def identification_of(af):
    """The identification module of the file's vehicle type (``FixedWingPower`` /
    ``MultirotorPower`` model, ``check_aircraft``, ``prior_from_aircraft``, ``term_values``,
    ``DEFAULT_FIT``, ``TERMS``)."""
    from . import fixed_wing, multirotor
    return multirotor if af.vehicle_type == "multirotor" else fixed_wing
