"""Tuned recipes, one TOML file per task; keys are TrainConfig fields (tables for nested)."""

from __future__ import annotations

import tomllib
from importlib import resources
from typing import Any


def available() -> dict[str, str]:
    """Preset name -> its one-line description."""
    out = {}
    for item in sorted(resources.files(__package__).iterdir(), key=lambda p: p.name):
        if item.name.endswith(".toml"):
            data = tomllib.loads(item.read_text())
            out[item.name[:-5]] = str(data.get("description", ""))
    return out


def load(name: str) -> dict[str, Any]:
    """The preset's config fields (without its description)."""
    names = available()
    if name not in names:
        raise ValueError(f"unknown preset {name!r}; available: {', '.join(names)}")
    data = tomllib.loads(resources.files(__package__).joinpath(f"{name}.toml").read_text())
    data.pop("description", None)
    return data
