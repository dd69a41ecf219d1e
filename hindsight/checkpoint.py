"""Checkpoints: atomic files that load with `weights_only=True` and fail with a clear reason,
and the state of a run that goes into them (`run_payload`) and comes back (`restore_run`)."""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch

from hindsight import rundir
from hindsight.config import TrainConfig, with_overrides
from hindsight.envs.state import generator_states, restore_generator_states
from hindsight.guards import check_finite_state
from hindsight.rundir import TEMP_SUFFIX, crash_point
from hindsight.seeding import derive_seed
from hindsight.types import GoalEnvInfo

if TYPE_CHECKING:  # acting from a checkpoint (policy.py) needs no builders
    from hindsight.parts import Parts

FORMAT = "hindsight-checkpoint"
VERSION = 2
"""2: exploration state has its own entry (DQN's epsilon clock left the learner)."""
CHECKPOINT_NAME = "checkpoint.pt"


@dataclass
class Counters:
    """How far a run has come; saved with every checkpoint."""

    env_steps: int = 0
    epoch: int = 0
    updates: int = 0
    wall_seconds: float = 0.0
    """Wall seconds spent before the latest checkpoint (a resumed run's clock starts here)."""
    seeded: bool = False
    """Whether the training envs have had their first, seeded reset."""
    update_credit: float = 0.0
    """Updates owed by the replay ratio but not yet made (the fraction below one)."""


def run_payload(config: TrainConfig, parts: Parts, counters: Counters) -> dict[str, Any]:
    """Everything a resume needs: weights, optimisers, normaliser, exploration, counters,
    every generator, and (with `save_storage`) the replay storage."""
    payload: dict[str, Any] = {
        "config": json.loads(config.to_json()),
        "env_info": env_info_dict(parts.env_info),
        "learner": parts.learner.state_dict(),
        "exploration": parts.exploration.state_dict(),
        "counters": asdict(counters),
        "rng": {
            "numpy": parts.rng.bit_generator.state,
            "torch": torch.get_rng_state(),
            "envs": generator_states(parts.envs),
            "eval_envs": generator_states(parts.eval_envs),
        },
    }
    if parts.sample_reward is not None:
        payload["sample_reward"] = parts.sample_reward.state_dict()
    payload["termination"] = parts.termination.state_dict()
    if config.save_storage:
        payload["storage"] = parts.storage.state_dict()
        payload["sampler"] = parts.sampler.state_dict()
    return payload


def save_run(out: Path, config: TrainConfig, parts: Parts, counters: Counters) -> Path:
    """OUT/checkpoint.pt (atomic), plus a numbered copy every `checkpoint_every` epochs."""
    payload = run_payload(config, parts, counters)
    every, epoch = config.checkpoint_every, counters.epoch
    numbered = out / "checkpoints" / f"epoch_{epoch:04d}.pt"
    keep = every and epoch % every == 0
    return save_checkpoints(out / CHECKPOINT_NAME, payload, numbered if keep else None)


def restore_run(data: dict[str, Any], parts: Parts, config: TrainConfig) -> Counters:
    """Put a checkpoint's state back into freshly built `parts`; returns its counters. Data
    without generator states (what ranks other than 0 get) reseeds from the epoch instead."""
    parts.learner.load_state_dict(data["learner"])
    parts.exploration.load_state_dict(data["exploration"])
    counters = Counters(**data["counters"])
    rank = parts.reducer.rank
    rng = data.get("rng", {})
    stream = f"resume{counters.epoch}"
    if "numpy" in rng:
        parts.rng.bit_generator.state = rng["numpy"]
        torch.set_rng_state(rng["torch"])
    else:  # a rank other than 0: fresh streams, not a replay of this rank's first epochs
        parts.rng = np.random.default_rng(derive_seed(config.seed, rank, stream))
        torch.manual_seed(derive_seed(config.seed, rank, "torch" + stream))
    for envs, key in ((parts.envs, "envs"), (parts.eval_envs, "eval_envs")):
        if not rng.get(key) or not restore_generator_states(envs, rng[key]):
            # Envs in subprocesses can't be reached: reseed them from the epoch instead.
            envs.reset(seed=derive_seed(config.seed, rank, stream))
    if "sample_reward" in data and parts.sample_reward is not None:
        parts.sample_reward.load_state_dict(data["sample_reward"])
    parts.termination.load_state_dict(data.get("termination", {}))
    if "storage" in data:
        parts.storage.load_state_dict(data["storage"])
        parts.sampler.load_state_dict(data.get("sampler", {}))
    return counters


def weights_only(data: dict[str, Any]) -> dict[str, Any]:
    """A checkpoint without its generators and storage: what ranks other than 0 resume from."""
    return {k: v for k, v in data.items() if k not in ("rng", "storage", "sampler")}


def resumed_config(run_dir: str | Path, overrides: dict[str, Any] | None = None) -> TrainConfig:
    """The saved config of the run in `run_dir`, with `overrides` (e.g. total_steps) on top."""
    data = load_checkpoint(run_dir)
    rundir.check_resume(run_dir, data["config"], overrides or {})
    counters = data["counters"]
    rundir.check_progress(run_dir, int(counters["epoch"]), int(counters["env_steps"]))
    return with_overrides(data["config"], {**(overrides or {}), "out": str(run_dir)})


def env_info_dict(info: GoalEnvInfo) -> dict[str, Any]:
    return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in vars(info).items()}


def env_info_from_dict(raw: dict[str, Any]) -> GoalEnvInfo:
    fields = dict(raw)
    for key in ("action_low", "action_high"):
        fields[key] = np.asarray(fields[key], np.float32)
    if fields.get("reward_range") is not None:
        fields["reward_range"] = tuple(float(v) for v in fields["reward_range"])
    return GoalEnvInfo(**fields)


class CheckpointError(RuntimeError):
    """A checkpoint is missing, corrupt or incompatible; the message names the file."""


def save_checkpoint(path: str | Path, payload: dict[str, Any]) -> Path:
    """Write to a temp file in the same folder, fsync, then rename over `path`: a crash
    mid-save leaves the previous checkpoint intact. Non-finite weights are never saved."""
    path = Path(path)
    check_finite_state({k: v for k, v in payload.items() if k != "storage"}, f"saving {path}")
    path.parent.mkdir(parents=True, exist_ok=True)
    data = {"format": FORMAT, "version": VERSION, **_to_tensors(payload)}
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=TEMP_SUFFIX, dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            torch.save(data, f)
            f.flush()
            os.fsync(f.fileno())
        crash_point("checkpoint")
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def save_checkpoints(latest: Path, payload: dict[str, Any], numbered: Path | None) -> Path:
    """The latest checkpoint and, if `numbered`, a numbered copy. The copy is written first
    and hard-linked into place as the latest, so a kill at any moment leaves the latest
    checkpoint valid and never loses a numbered copy of an epoch the latest has reached."""
    if numbered is None:
        return save_checkpoint(latest, payload)
    save_checkpoint(numbered, payload)
    crash_point("numbered")
    fd, tmp = tempfile.mkstemp(prefix=latest.name + ".", suffix=TEMP_SUFFIX, dir=latest.parent)
    os.close(fd)
    os.unlink(tmp)
    try:
        os.link(numbered, tmp)
    except OSError:  # a filesystem without hard links: write the file a second time
        return save_checkpoint(latest, payload)
    os.replace(tmp, latest)
    return latest


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    path = Path(path)
    if path.is_dir():
        path = path / CHECKPOINT_NAME
    if not path.exists():
        raise CheckpointError(
            f"no checkpoint at {path}: train first (hindsight train --out DIR) or point to a "
            "run directory that holds checkpoint.pt"
        )
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:
        raise CheckpointError(
            f"checkpoint {path} is corrupt or not a hindsight checkpoint ({type(exc).__name__}: "
            f"{str(exc).splitlines()[0] if str(exc) else ''}); retrain or restore it from a copy"
        ) from exc
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise CheckpointError(f"{path} is not a hindsight checkpoint (no '{FORMAT}' marker)")
    if data.get("version") != VERSION:
        raise CheckpointError(
            f"{path} has checkpoint version {data.get('version')}; this hindsight reads "
            f"version {VERSION}"
        )
    return data


def _to_tensors(value: Any) -> Any:
    """numpy arrays -> tensors, so the file needs no pickled numpy objects."""
    if isinstance(value, np.ndarray):
        return torch.from_numpy(np.ascontiguousarray(value))
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, dict):
        return {k: _to_tensors(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return type(value)(_to_tensors(v) for v in value)
    return value
