"""Configs and keys of the earlier shape, read in the current one.

Until this version every run carried a section per learner (`ddpg`, `dqn`, `td3`, `sac`,
`ppo`, `gcsl`, `coop`) and read only its own; now a run carries one, `learner`, the section
of its algo. A saved config.json or checkpoint of the earlier shape becomes one of the
current shape here (its algo's section kept, coop's with its DDPG and PPO inside), and an
override of the earlier kind (`ddpg.tau`) names the learner's field (`learner.tau`). Each
migration says so once per process, on stderr.
"""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Iterable
from typing import Any

from hindsight.config.build import RENAMED
from hindsight.config.checks import ConfigError
from hindsight.config.learners import LEARNERS, SECTION

EARLIER_SECTIONS = ("ddpg", "dqn", "td3", "sac", "ppo", "gcsl", "coop")
"""The learner sections every run carried in the earlier shape."""
_said: set[str] = set()


def note(text: str) -> None:
    """Print `note: text` on stderr, once per process."""
    if text not in _said:
        _said.add(text)
        print(f"note: {text}", file=sys.stderr, flush=True)


def current_shape(data: dict[str, Any]) -> dict[str, Any]:
    """`data` (a config dict) in the current shape: one of the earlier shape keeps its algo's
    section as `learner` (coop's schedule with `ddpg` and `ppo` inside) and drops the others;
    one already current is returned as it is."""
    earlier = [name for name in EARLIER_SECTIONS if isinstance(data.get(name), dict)]
    if not earlier:
        return data
    algo = data.get("algo", "auto")
    current = {k: v for k, v in data.items() if k not in EARLIER_SECTIONS}
    if algo == "coop":
        current[SECTION] = {
            **data["coop"],
            "ddpg": data.get("ddpg", {}),
            "ppo": data.get("ppo", {}),
        }
    elif algo in earlier:
        current[SECTION] = dict(data[algo])
    else:
        current[SECTION] = None
    note(
        f"a config of the earlier shape (a section per learner: {', '.join(earlier)}) is read "
        f"as one learner section, algo {algo}'s; runs save the new shape from now on"
    )
    return current


def current_keys(overrides: dict[str, Any], algo: Any) -> dict[str, Any]:
    """`overrides` with keys of the earlier learner sections (`ddpg.tau`) as the learner's
    (`learner.tau`; coop's `ddpg.tau` as `learner.ddpg.tau`). A key of a section the run's
    algo does not carry is refused, naming the key to use instead."""
    renamed: dict[str, Any] = {}
    moved = []
    for key, value in overrides.items():
        head, _, rest = key.partition(".")
        if head not in EARLIER_SECTIONS or not rest:
            renamed[key] = value
            continue
        new = _learner_key(head, rest, algo, key)
        renamed[new] = value
        moved.append(f"{key} as {new}")
    if moved:
        note(f"the learner's fields are learner.*: read {', '.join(moved)}")
    return renamed


def _learner_key(head: str, rest: str, algo: Any, key: str) -> str:
    if head == algo:
        return f"{SECTION}.{rest}"
    if algo == "coop" and head in ("ddpg", "ppo"):
        return f"{SECTION}.{head}.{rest}"
    raise ConfigError(
        f"{key} names the {head} section, but a run carries only its own learner's (algo "
        f"{algo}): set {SECTION}.{rest} for algo {head}'s field, with --algo {head}"
    )


def learner_table(algo: Any, table: Any, keys: Iterable[str]) -> dict[str, Any]:
    """The learner table that learner.* overrides `keys` go into: `table`, or algo's defaults
    where there is none yet. A key the learner does not have is refused with its fields."""
    spec = LEARNERS.get(algo) if isinstance(algo, str) else None
    if spec is None:
        raise ConfigError(
            f"{', '.join(keys)} set but algo is {algo}: learner.* are the fields of the chosen "
            f"learner; give --algo (one of {', '.join(LEARNERS)})"
        )
    if not isinstance(table, dict):
        table = dataclasses.asdict(spec.config())
    for key in keys:
        if key in RENAMED:
            continue  # refused with its replacement when the overrides are applied
        node, parts = table, key.split(".")[1:]
        for part in parts[:-1]:
            node = node.get(part) if isinstance(node, dict) else None
        if len(parts) > 0 and (not isinstance(node, dict) or parts[-1] not in node):
            fields = ", ".join(f.name for f in dataclasses.fields(spec.config))
            raise ConfigError(
                f"unknown config key {key!r}: algo {algo}'s learner has the fields {fields}"
            )
    return table
