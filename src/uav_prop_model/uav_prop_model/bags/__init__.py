"""Bags and flight logs (ROS message types, no graph): read/write (:mod:`.io`), record and replay
against a live graph (:mod:`.record`, :mod:`.replay`), the nodes' processors run over a bag
without DDS (:mod:`.offline`), autopilot logs to bags (:mod:`.log_import`, :mod:`.ulog`,
:mod:`.mavlog`) and the suite's own example bags (:mod:`.make_bags`)."""
