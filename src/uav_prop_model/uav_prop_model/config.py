"""Finding and reading the configuration files: :func:`config_dir`, :func:`data_dir`,
:func:`read_yaml` (a YAML mapping or :class:`ConfigError`, never a yaml traceback),
:func:`shared_data` (the workspace's real flights and logs).

The parameters in them are declared and checked in :mod:`uav_prop_model.params`.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import yaml


class ConfigError(ValueError):
    """A parameter file is missing, unreadable, or holds a missing/out-of-range value."""


def read_yaml(path: str | os.PathLike) -> dict[str, Any]:
    """Read a YAML mapping, raising ConfigError (not a yaml traceback) on any problem."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read parameter file ({exc.strerror})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML ({exc})") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping of parameters at the top level")
    return data


def config_dir() -> Path:
    """Directory holding the YAML parameter files.

    Order: ``$UAV_PROP_CONFIG_DIR``; the repository's ``config/`` when running from a source
    checkout; the installed ``share/uav_prop_model/config`` (ament index) otherwise.
    """
    env = os.environ.get("UAV_PROP_CONFIG_DIR")
    if env:
        return Path(env)
    here = Path(__file__).resolve()
    for parent in here.parents:
        candidate = parent / "config"
        if (candidate / "missions").is_dir() or (candidate / "battery.yaml").exists():
            return candidate
    prefix = os.environ.get("AMENT_PREFIX_PATH", "")
    for root in prefix.split(os.pathsep):
        candidate = Path(root) / "share" / "uav_prop_model" / "config"
        if candidate.is_dir():
            return candidate
    raise ConfigError("cannot find the uav_prop config directory; set UAV_PROP_CONFIG_DIR")


def shared_data(*parts: str) -> Path:
    """A path under the workspace's shared data (``../shared/data`` beside the checkout: the
    real flights and logs the benches and tests read), found from this file upwards; the
    relative ``../shared/data/...`` when it is not there (the caller says what is missing)."""
    for parent in Path(__file__).resolve().parents:
        d = parent.parent.joinpath("shared", "data", *parts)
        if d.exists():
            return d
    return Path("../shared/data").joinpath(*parts)


def data_dir() -> Path:
    """Directory of the data files shipped inside the Python package (propeller tables)."""
    return Path(__file__).resolve().parent / "data"
