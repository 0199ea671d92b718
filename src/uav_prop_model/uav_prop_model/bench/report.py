"""Markdown report of a bench run (filled in later)."""
from __future__ import annotations

from pathlib import Path


def write_markdown(doc: dict, path: Path) -> str:
    from .run import format_table

    md = "```\n" + format_table(doc["results"], doc["speed"]) + "```\n"
    path.write_text(md)
    return md
