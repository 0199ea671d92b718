"""The package's shape: folders in layers with the arrows pointing down, small modules, short
functions. A module may import from its own folder and from any folder of a lower layer, never
from a folder above it (the ROS-free core is everything below ``ros``)."""
import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "src" / "uav_prop_model" / "uav_prop_model"
# lowest first; the package's top-level modules (config, params, progress) are the base layer
LAYERS = ["", "battery", "propulsion", "identification", "filters", "forecast", "estimation", "autopilot", "ros",
          "bags", "report", "bench", "fleet", "cli"]
MAX_MODULE_LINES = 400
MAX_FUNCTION_LINES = 80


def modules():
    return sorted(p for p in PKG.rglob("*.py") if "__pycache__" not in p.parts)


def folder_of(module: str) -> str:
    """'uav_prop_model.battery.circuit' -> 'battery'; a top-level module -> ''."""
    parts = module.split(".")
    return parts[1] if len(parts) > 2 or (PKG / parts[1]).is_dir() else ""


def imported_modules(path: Path):
    rel = path.relative_to(PKG.parent).with_suffix("")
    here = list(rel.parts) if path.name == "__init__.py" else list(rel.parts[:-1])
    if path.name == "__init__.py":
        here = here[:-1] if here[-1] == "__init__" else here
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[: len(here) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.startswith("uav_prop_model"):
                if target == "uav_prop_model" or target.count(".") == 0:
                    for a in node.names:
                        yield node.lineno, f"uav_prop_model.{a.name}"
                else:
                    yield node.lineno, target
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("uav_prop_model."):
                    yield node.lineno, a.name


def test_every_folder_has_a_layer():
    folders = {p.name for p in PKG.iterdir() if p.is_dir() and p.name not in ("__pycache__", "data")}
    assert folders <= set(LAYERS), f"folders without a layer: {sorted(folders - set(LAYERS))}"


def test_imports_point_down():
    bad = []
    for path in modules():
        mod = ".".join(path.relative_to(PKG.parent).with_suffix("").parts)
        own = LAYERS.index(folder_of(mod))
        for lineno, target in imported_modules(path):
            f = folder_of(target)
            if LAYERS.index(f) > own:
                bad.append(f"{path.relative_to(PKG)}:{lineno} imports {target} "
                           f"({f or 'base'} is above {folder_of(mod) or 'base'})")
    assert not bad, "imports from a layer above:\n" + "\n".join(bad)


@pytest.mark.parametrize("limit", [MAX_MODULE_LINES])
def test_modules_are_small(limit):
    big = [f"{p.relative_to(PKG)}: {n} lines" for p in modules()
           if (n := len(p.read_text().splitlines())) > limit]
    assert not big, f"modules over {limit} lines:\n" + "\n".join(big)


def test_functions_are_short():
    long = []
    for p in modules():
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > MAX_FUNCTION_LINES:
                    long.append(f"{p.relative_to(PKG)}:{node.lineno} {node.name}: {n} lines")
    assert not long, f"functions over {MAX_FUNCTION_LINES} lines:\n" + "\n".join(long)


def test_the_readme_layout_table_matches_the_tree():
    """Every module is named in its folder's row of the layout table (docs/layout.md), and
    every module name a row gives exists."""
    import re
    section = (PKG.parents[2] / "docs" / "layout.md").read_text()
    rows = {}
    for line in section.splitlines():
        cells = line.split("|")
        folder = re.findall(r"`([a-z_]+)/`", cells[2]) if len(cells) > 3 else []
        if folder:
            rows[folder[0]] = set(re.findall(r"`([a-z_0-9]+)`", cells[3]))
    folders = {p.name for p in PKG.iterdir() if p.is_dir() and p.name in LAYERS}
    assert folders <= set(rows), f"folders without a row: {sorted(folders - set(rows))}"
    bad = []
    for folder, names in rows.items():
        mods = {p.stem for p in (PKG / folder).glob("*.py") if p.stem != "__init__"}
        bad += [f"{folder}/{m}: not in the table" for m in sorted(mods - names)]
        bad += [f"{folder}/{n}: in the table, not in the tree" for n in sorted(names - mods)]
    assert not bad, "\n".join(bad)
