"""The battery model (ROS-free): the equivalent circuit's equations (eqs. 2-5, :mod:`.circuit`),
its parameters and the cell chemistries (:mod:`.chemistry`), the one step-and-Jacobian kernel
the simulator and both filters use (:mod:`.kernel`), the pack from its nameplate (:mod:`.pack`,
:mod:`.pack_params`) and endurance from a battery state (:mod:`.endurance`, with the
quasi-steady tables of :mod:`.discharge_table`)."""
