"""Building the run configuration from data: a nested dict (a saved config.json) with
dotted-key `--set` overrides, each value coerced to its field's type, and the field
docstrings that `--help` prints."""

from __future__ import annotations

import ast
import copy
import dataclasses
import inspect
import textwrap
import types
import typing
from collections.abc import Mapping
from functools import cache
from typing import Any, Literal, Union

from hindsight.config.checks import ConfigError, field_doc

RENAMED = {
    "learner.polyak": "learner.tau = 1 - polyak (the fraction moved toward the online net)",
}
"""Keys of earlier versions: an override naming one is refused with its replacement."""
_KEYS_HINT = (
    "the keys are those of a run's config.json (e.g. learner.tau, replay.n_step); check the "
    "spelling"
)


def apply_overrides(data: dict[str, Any], overrides: dict[str, Any]) -> dict[str, Any]:
    """A copy of the nested dict `data` with dotted-key overrides (`learner.tau`) set; a key
    that is not in `data` (misspelt or renamed) is refused. Nothing is validated yet, so an
    override can fix a saved value."""
    data = copy.deepcopy(data)
    for key, value in overrides.items():
        if key in RENAMED:
            raise ConfigError(f"config key {key!r} was renamed: set {RENAMED[key]}")
        node = data
        parts = key.split(".")
        for part in parts[:-1]:
            if not isinstance(node.get(part), dict):
                raise ConfigError(f"unknown config key {key!r}; {_KEYS_HINT}")
            node = node[part]
        if parts[-1] not in node:
            raise ConfigError(f"unknown config key {key!r}; {_KEYS_HINT}")
        node[parts[-1]] = value
    return data


def flatten(data: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested config sections -> dotted keys (`learner.tau`), the form `--set` and
    `apply_overrides` take; env_kwargs stays one value, being the env's own dict."""
    flat: dict[str, Any] = {}
    for key, value in data.items():
        if isinstance(value, dict) and key != "env_kwargs":
            flat.update(flatten(value, f"{prefix}{key}."))
        else:
            flat[prefix + key] = value
    return flat


def build(
    cls: type, data: dict[str, Any], prefix: str = "", sections: Mapping[str, type] | None = None
) -> Any:
    """An instance of the dataclass `cls` from the nested dict `data` (a config.json), each
    value checked against its field type; unknown keys are refused. `sections` names the
    dataclass of a field whose type depends on another (the learner's section on algo)."""
    hints = {**typing.get_type_hints(cls), **(sections or {})}
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = set(data) - names
    if unknown:
        raise ConfigError(
            f"unknown config key(s): {', '.join(prefix + u for u in sorted(unknown))}; "
            + _KEYS_HINT
        )
    kwargs: dict[str, Any] = {}
    for name, value in data.items():
        hint = hints[name]
        if value is None and name in (sections or {}):
            kwargs[name] = None
        elif dataclasses.is_dataclass(hint):
            if not isinstance(value, dict):
                raise ConfigError(
                    f"{prefix}{name} must be a table of fields, got {value!r}; e.g. "
                    f"--set {prefix}{name}.FIELD=VALUE"
                )
            kwargs[name] = build(hint, value, f"{prefix}{name}.")  # type: ignore[arg-type]
        else:
            kwargs[name] = coerce(hint, value, prefix + name)
    return cls(**kwargs)


def coerce(hint: Any, value: Any, key: str) -> Any:
    """Check `value` against the field type, accepting ints for floats and lists for tuples."""
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if origin is Literal:
        if value not in args:
            choices = ", ".join(map(str, args))
            raise ConfigError(
                f"unknown {key.removeprefix('her.')} {value!r}: choose one of {choices}"
            )
        return value
    if origin in (Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        return coerce(inner[0], value, key)
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{key} must be a list, got {value!r}; e.g. --set {key}=[256,256]")
        return tuple(coerce(args[0], v, key) for v in value)
    if origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(f'{key} must be a JSON object, got {value!r}; e.g. {{"n_bits": 8}}')
        return dict(value)
    if hint is float and isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    if hint is Any or (isinstance(hint, type) and isinstance(value, hint)):
        if hint is int and isinstance(value, bool):
            raise ConfigError(f"{key} must be an integer, got {value!r}; give a whole number")
        return value
    name = getattr(hint, "__name__", str(hint))
    raise ConfigError(f"{key} must be of type {name}, got {value!r}; give a {name} value")


def field_docs(cls: type) -> dict[str, str]:
    """The docstrings under a dataclass's fields (the string literal after each field), so
    `--help` and the docs read them from one place; a field without one takes the text its
    metadata gives (each learner's gamma: `config.fields.Discount`)."""
    return dict(_field_docs(cls))


@cache
def _field_docs(cls: type) -> tuple[tuple[str, str], ...]:
    tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    body = tree.body[0].body  # type: ignore[attr-defined]
    docs = []
    for node, following in zip(body, [*body[1:], None], strict=True):
        if not (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)):
            continue
        name = node.target.id
        if isinstance(following, ast.Expr) and isinstance(following.value, ast.Constant):
            docs.append((name, " ".join(str(following.value.value).split())))
        elif (shared := field_doc(cls, name)) is not None:
            docs.append((name, shared))
    return tuple(docs)
