"""Tuned recipes, one TOML file per task; keys are TrainConfig fields (tables for nested).

A preset may start from another: `extends = "fetch-push"` takes that preset's fields, and
the file's own fields replace them (a table's fields one by one), so a variant holds only its
differences. The description is each file's own.
"""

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
    """The preset's config fields (without its description), those it extends included."""
    return _resolved(name, available(), ())


def _resolved(name: str, names: dict[str, str], chain: tuple[str, ...]) -> dict[str, Any]:
    if name not in names:
        raise ValueError(f"unknown preset {name!r}; available: {', '.join(names)}")
    if name in chain:
        raise ValueError(f"presets extend each other in a circle: {' -> '.join((*chain, name))}")
    data = written(name)
    data.pop("description", None)
    base = data.pop("extends", None)
    if base is None:
        return data
    return merged(_resolved(str(base), names, (*chain, name)), data)


def written(name: str) -> dict[str, Any]:
    """What the preset's own file says: its description, what it extends, its fields."""
    return tomllib.loads(resources.files(__package__).joinpath(f"{name}.toml").read_text())


def merged(base: dict[str, Any], own: dict[str, Any]) -> dict[str, Any]:
    """`base` with `own` on top; tables merge field by field."""
    out = dict(base)
    for key, value in own.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict) and key != "env_kwargs":
            out[key] = merged(out[key], value)
        else:
            out[key] = value
    return out
