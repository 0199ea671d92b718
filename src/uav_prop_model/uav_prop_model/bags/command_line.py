"""The bag commands' shared command-line parts: topic remaps and the error exit.

A :class:`~.io.BagError` (or a configuration/parameter error, a missing file) ends a command
with one line on stderr and exit status 2, Ctrl-C with 130 (:func:`cli_main`).
"""
from __future__ import annotations

import sys
from typing import Callable, Iterable

from .io import BagError


REMAP_HELP = ("rename a topic, FROM:=TO (absolute names), e.g. /mavros/battery:=/battery; one "
              "per -r, repeat -r for more (as ros2's -r)")


def add_remap_argument(ap, help: str = REMAP_HELP) -> None:
    """``-r/--remap FROM:=TO`` on an argparse parser (dest ``remap``, a list): one value per
    flag, repeatable, so it never takes the positional arguments after it (``--remap a:=b BAG``
    is a remap and a bag)."""
    ap.add_argument("-r", "--remap", action="append", default=[], metavar="FROM:=TO", help=help)


def parse_remaps(items: Iterable[str] | None) -> dict[str, str]:
    """``['/a:=/b', ...]`` -> {'/a': '/b'}; names must be absolute (as in a bag)."""
    out: dict[str, str] = {}
    for item in items or []:
        if ":=" not in item:
            raise BagError(f"remap {item!r} is not of the form FROM:=TO")
        src, dst = (s.strip() for s in item.split(":=", 1))
        if not src.startswith("/") or not dst.startswith("/") or len(dst) < 2:
            raise BagError(f"remap {item!r}: both topic names must be absolute (/name)")
        out[src] = dst
    return out


def cli_main(run: Callable[[list[str] | None], int], argv: list[str] | None = None) -> int:
    """Run a CLI body; BagError/ConfigError/KeyboardInterrupt -> one line on stderr, exit 2/130."""
    from ..config import ConfigError
    from ..params import ParameterError

    try:
        return int(run(argv) or 0)
    except (BagError, ConfigError, ParameterError, FileNotFoundError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
