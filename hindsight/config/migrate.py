"""Configs and keys of the earlier shape, read in the current one.

Until this version every run carried a section per learner (`ddpg`, `dqn`, `td3`, `sac`,
`ppo`, `gcsl`, `coop`) and read only its own; now a run carries one, `learner`, the section
of its algo. A saved config.json or checkpoint of the earlier shape becomes one of the
current shape here (its algo's section kept, coop's with its DDPG and PPO inside), and an
override of the earlier kind (`ddpg.tau`) names the learner's field (`learner.tau`). The cap
on HER's share moved into the HER section (`replay.her_max_ratio` is `her.max_ratio`). Each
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
MOVED = {"replay.her_max_ratio": "her.max_ratio"}
"""Fields that moved to another section: earlier key -> current key."""
DROPPED = {("gcsl", "clip_target")}
"""(learner, field) of the earlier sections that are gone: GCSL has no TD target to clip."""
_said: set[str] = set()


def note(text: str) -> None:
    """Print `note: text` on stderr, once per process."""
    if text not in _said:
        _said.add(text)
        print(f"note: {text}", file=sys.stderr, flush=True)


def current_shape(data: dict[str, Any]) -> dict[str, Any]:
    """`data` (a config dict) in the current shape: one of the earlier shape keeps its algo's
    section as `learner` (coop's schedule with `ddpg` and `ppo` inside) and drops the others,
    and its moved fields (`MOVED`) go to their sections; one already current is returned as
    it is. One note says what was read how."""
    data, moved = _moved_fields(data)
    earlier = [name for name in EARLIER_SECTIONS if isinstance(data.get(name), dict)]
    said = [f"{old} as {MOVED[old]}" for old in moved]
    if earlier:
        data = _one_learner_section(data, earlier)
        said.insert(
            0, f"its section per learner ({', '.join(earlier)}) as algo {data.get('algo')}'s"
        )
    if said:
        note(
            f"a config of the earlier shape is read in the current one: {'; '.join(said)}; "
            "runs save the current shape from now on"
        )
    return data


def _one_learner_section(data: dict[str, Any], earlier: list[str]) -> dict[str, Any]:
    algo = data.get("algo", "auto")
    current = {k: v for k, v in data.items() if k not in EARLIER_SECTIONS}
    if algo == "coop":
        current[SECTION] = {
            **data["coop"],
            "ddpg": data.get("ddpg", {}),
            "ppo": data.get("ppo", {}),
        }
    elif algo in earlier:
        current[SECTION] = {k: v for k, v in data[algo].items() if (algo, k) not in DROPPED}
    else:
        current[SECTION] = None
    return current


def _moved_fields(data: dict[str, Any]) -> tuple[dict[str, Any], list[str]]:
    """`data` with each field of `MOVED` in its current section, and the keys moved."""
    moved = []
    for old, new in MOVED.items():
        (old_section, old_name), (new_section, new_name) = old.split("."), new.split(".")
        section = data.get(old_section)
        if isinstance(section, dict) and old_name in section:
            data = {**data, old_section: {k: v for k, v in section.items() if k != old_name}}
            target = data.get(new_section)
            if isinstance(target, dict) and new_name not in target:
                data[new_section] = {**target, new_name: section[old_name]}
            moved.append(old)
    return data, moved


def current_keys(overrides: dict[str, Any], algo: Any) -> dict[str, Any]:
    """`overrides` with keys of the earlier learner sections (`ddpg.tau`) as the learner's
    (`learner.tau`; coop's `ddpg.tau` as `learner.ddpg.tau`). A key of a section the run's
    algo does not carry is refused, naming the key to use instead."""
    renamed: dict[str, Any] = {}
    moved = []
    for key, value in overrides.items():
        if key in MOVED:
            renamed[MOVED[key]] = value
            moved.append(f"{key} as {MOVED[key]}")
            continue
        head, _, rest = key.partition(".")
        if head not in EARLIER_SECTIONS or not rest:
            renamed[key] = value
            continue
        new = _learner_key(head, rest, algo, key)
        renamed[new] = value
        moved.append(f"{key} as {new}")
    if moved:
        note(f"keys of the earlier config shape: read {', '.join(moved)}")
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
