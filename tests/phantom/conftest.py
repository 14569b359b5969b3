"""Shared helpers for the phantom tests: small phantom dicts and a writer for .toml/.json files."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import pytest

from bicast_sim.resources import data_path

Y_JUNCTION = {
    "name": "y-junction",
    "start": "root",
    "nodes": {"root": [0.0, 0.0], "fork": [10.0, 0.0], "up": [18.0, 6.0], "down": [18.0, -6.0]},
    "targets": {"A": "up", "B": "down"},
    "vessels": [
        {"from": "root", "to": "fork", "width_mm": 3.5},
        {"from": "fork", "to": "up", "width_mm": [3.0, 2.5], "points": [[14.0, 2.0]]},
        {"from": "fork", "to": "down", "width_mm": 3.0},
    ],
}


def straight_channel(length_mm: float = 10.0, width_mm: float = 2.0) -> dict:
    """A single straight vessel along +x from (0, 0)."""
    return {
        "name": "straight",
        "start": "a",
        "nodes": {"a": [0.0, 0.0], "b": [length_mm, 0.0]},
        "targets": {"A": "b"},
        "vessels": [{"from": "a", "to": "b", "width_mm": width_mm}],
    }


def l_channel() -> dict:
    """An L: 10 mm along +x, then 8 mm along +y (the corner is a centerline point)."""
    return {
        "name": "l-shape",
        "start": "a",
        "nodes": {"a": [0.0, 0.0], "c": [10.0, 8.0]},
        "targets": {"A": "c"},
        "vessels": [{"from": "a", "to": "c", "width_mm": 2.0, "points": [[10.0, 0.0]]}],
    }


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return (
            "{" + ", ".join(f"{json.dumps(k)} = {_toml_value(v)}" for k, v in value.items()) + "}"
        )
    raise TypeError(value)


def to_toml(data: dict) -> str:
    """Minimal TOML writer for phantom-shaped dicts (tomllib only reads)."""
    lines, tables = [], []
    for key, value in data.items():
        if isinstance(value, dict):
            tables.append(f"[{key}]")
            tables += [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in value.items()]
        elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            for item in value:
                tables.append(f"[[{key}]]")
                tables += [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in item.items()]
        else:
            lines.append(f"{key} = {_toml_value(value)}")
    return "\n".join(lines + tables) + "\n"


def write_phantom(directory: Path, data: dict, suffix: str, stem: str = "phantom") -> Path:
    path = directory / f"{stem}{suffix}"
    text = to_toml(data) if suffix == ".toml" else json.dumps(data)
    path.write_text(text, encoding="utf-8")
    return path


@pytest.fixture
def y_junction_dict() -> dict:
    return copy.deepcopy(Y_JUNCTION)


@pytest.fixture(scope="session")
def vascular_tree():
    from bicast_sim.phantom import Phantom

    return Phantom.from_file(data_path("envs", "vascular_tree.toml"))


@pytest.fixture(scope="session")
def y_junction():
    from bicast_sim.phantom import Phantom

    return Phantom.from_file(data_path("envs", "y_junction.json"))


@pytest.fixture
def write_file(tmp_path):
    """``write_file(data, suffix)`` → path of ``data`` written as ``.toml`` or ``.json``."""

    def write(data: dict, suffix: str, stem: str = "phantom") -> Path:
        return write_phantom(tmp_path, data, suffix, stem)

    return write


@pytest.fixture
def toys():
    """Factories of toy phantom dicts with analytic geometry."""

    class Toys:
        straight = staticmethod(straight_channel)
        l_shape = staticmethod(l_channel)

    return Toys
