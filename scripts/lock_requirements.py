"""Print exact pins of every distribution installed in the venv (for requirements.txt).

The ROS wheels also carry legacy ``*.egg-info`` metadata under their module names
(``rclpy``, ``std_msgs``...), which are not installable from the index: only ``.dist-info``
distributions are listed.
"""
import importlib.metadata as md

rows = {f"{d.metadata['Name']}=={d.version}" for d in md.distributions()
        if str(d._path).endswith(".dist-info") and d.metadata["Name"].lower() != "pip"}
print("# Exact pins for the uav_prop venv (Python 3.12, ROS 2 Jazzy wheels). Regenerate with: make lock")
for row in sorted(rows, key=str.lower):
    print(row)
