"""The battery model (ROS-free): the equivalent circuit (eqs. 2-5, :mod:`.circuit`), the one
step-and-Jacobian kernel both filters use (:mod:`.kernel`), the pack from its nameplate
(:mod:`.pack`, :mod:`.pack_params`) and endurance from a battery state (:mod:`.endurance`)."""
