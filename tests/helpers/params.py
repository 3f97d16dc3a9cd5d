"""The project's parameter files (ROS 2 layout: `node: ros__parameters: {...}`), read with
PyYAML so that the tests take their expected values from the same files as the nodes."""

from __future__ import annotations

from pathlib import Path

import yaml

PARAMS_DIR = Path(__file__).resolve().parents[2] / "params"


def section(file: str, node: str) -> dict:
    """The `ros__parameters` mapping of `node` in params/`file`."""
    with open(PARAMS_DIR / file) as f:
        doc = yaml.safe_load(f)
    return doc[node]["ros__parameters"]


def value(file: str, node: str, dotted: str):
    """One parameter, by its dotted ROS name (e.g. `mrd.bouc_wen.n`)."""
    v = section(file, node)
    for part in dotted.split("."):
        v = v[part]
    return v
