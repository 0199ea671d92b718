"""The logs of a fleet: directories, globs and list files -> one entry per flight log.

A source is a directory (searched recursively), a glob pattern (``logs/**/*.ulg``), a list
file (``*.txt`` / ``*.list``: one path or glob per line, relative to the file, ``#``
comments), or one log. A log is a rosbag2 bag (a folder with ``metadata.yaml``), a file an
importer reads (``bags.importers.IMPORTERS``: ``.ulg``, ``.bin``, ``.tlog``, ``.csv`` of a
known flight format) or a PX4 ``ulog2csv`` export folder. Anything else is skipped. Names are
the log's stem, made unique with their parent folders where two logs share one.
"""
from __future__ import annotations

import glob
import os
from dataclasses import dataclass
from pathlib import Path

from ..bags.importers import importer_for

LIST_SUFFIXES = (".txt", ".list")


@dataclass(frozen=True)
class LogEntry:
    name: str                 # unique within the fleet: the output folder's name
    path: str                 # absolute
    importer: str             # importer module, or "" for a bag

    @property
    def fingerprint(self) -> str:
        """Changes when the log does (size and mtime of its files)."""
        p = Path(self.path)
        files = sorted(p.rglob("*")) if p.is_dir() else [p]
        return ";".join(f"{f.name}:{f.stat().st_size}:{int(f.stat().st_mtime)}"
                        for f in files if f.is_file())


def is_bag(path: str | Path) -> bool:
    return Path(path, "metadata.yaml").is_file()


def _is_log(path: Path) -> bool:
    if is_bag(path):
        return True
    mod = importer_for(path)
    if mod is None:
        return False
    if path.suffix.lower() == ".csv":   # a CSV only if a flight format it knows
        from ..bags.flight_csv import is_flight_csv
        return is_flight_csv(path)
    return True


def _walk(folder: Path) -> list[Path]:
    if _is_log(folder):
        return [folder]
    out = []
    for p in sorted(folder.iterdir()):
        if p.is_dir():
            out += _walk(p)
        elif _is_log(p):
            out.append(p)
    return out


def _expand(source: str, base: Path) -> list[Path]:
    path = Path(source) if os.path.isabs(source) else base / source
    if any(c in source for c in "*?["):
        return [q for p in sorted(glob.glob(str(path), recursive=True))
                for q in _expand(p, base)]
    if path.is_file() and path.suffix.lower() in LIST_SUFFIXES:
        found = []
        for line in path.read_text().splitlines():
            line = line.split("#", 1)[0].strip()
            if line:
                found += _expand(line, path.parent)
        return found
    if path.is_dir():
        return _walk(path)
    if path.is_file() and _is_log(path):
        return [path]
    if not path.exists():
        raise FileNotFoundError(f"fleet: '{source}' does not exist")
    return []


def discover(sources: list[str], base: str | Path = ".") -> list[LogEntry]:
    """Every log of ``sources`` once (module docstring), in a stable order."""
    paths, seen = [], set()
    for s in sources:
        for p in _expand(s, Path(base)):
            r = p.resolve()
            if r not in seen:
                seen.add(r)
                paths.append(r)
    names = _unique_names(paths)
    return [LogEntry(n, str(p), "" if is_bag(p) else importer_for(p)) for n, p in
            zip(names, paths)]


def _unique_names(paths: list[Path]) -> list[str]:
    depth = 1
    while True:
        names = ["_".join(p.with_suffix("").parts[-depth:]) if p.is_file() else
                 "_".join(p.parts[-depth:]) for p in paths]
        if len(set(names)) == len(names) or depth > 8:
            return names
        depth += 1
