"""Which importer reads a log (light: imports nothing heavy, so ``uav_prop --help`` stays fast).

:data:`IMPORTERS`: log file suffix -> the importer module (each has ``convert(path, out,
overwrite=, aircraft=)`` and ``main``); a folder is a PX4 ``ulog2csv`` export when its file
names say so (:func:`~.flight_csv.px4_files`).
"""
from __future__ import annotations

import os
from pathlib import Path

IMPORTERS = {".ulg": "uav_prop_model.bags.ulog", ".bin": "uav_prop_model.bags.mavlog",
             ".tlog": "uav_prop_model.bags.mavlog", ".csv": "uav_prop_model.bags.flight_csv"}
CSV_IMPORTER = IMPORTERS[".csv"]      # also a PX4 ulog2csv export folder


def importer_for(log: str | Path) -> str | None:
    """The importer module of ``log``: by its suffix, or a PX4 CSV export folder (known by
    its file names); None if neither."""
    module = IMPORTERS.get(os.path.splitext(str(log))[1].lower())
    if module is None and os.path.isdir(log):
        from .flight_csv import px4_files
        module = CSV_IMPORTER if px4_files(log) is not None else None
    return module
