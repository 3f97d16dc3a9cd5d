"""The project's parameter files (ROS 2 layout: `node: ros__parameters: {...}`), read with
PyYAML so that the tests take their expected values from the same files as the nodes."""

from __future__ import annotations

import copy
import functools
from pathlib import Path

import yaml

PARAMS_DIR = Path(__file__).resolve().parents[2] / "params"


@functools.lru_cache(maxsize=None)
def _load(file: str, mtime_ns: int) -> dict:
    with open(PARAMS_DIR / file) as f:
        return yaml.safe_load(f)


def section(file: str, node: str) -> dict:
    """The `ros__parameters` mapping of `node` in params/`file` (a copy; the parsed file
    is cached as long as it is not modified)."""
    doc = _load(file, (PARAMS_DIR / file).stat().st_mtime_ns)
    return copy.deepcopy(doc[node]["ros__parameters"])


def value(file: str, node: str, dotted: str):
    """One parameter, by its dotted ROS name (e.g. `mrd.bouc_wen.n`)."""
    v = section(file, node)
    for part in dotted.split("."):
        v = v[part]
    return v
