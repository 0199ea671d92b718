"""The operator's commands: ``uav_prop`` (:mod:`.main`), the live dashboard (:mod:`.dash`),
``echo``, ``bringup`` and the demo (the main job: the paper's UAV through the full graph)."""
