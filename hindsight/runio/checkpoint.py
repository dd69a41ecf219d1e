"""Checkpoints: atomic files that carry a digest of their contents, load with
`weights_only=True` and fail with a clear reason, and the state of a run that goes into them
(`run_payload`) and comes back (`restore_run`)."""

from __future__ import annotations

import json
import os
import tempfile
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Protocol

import gymnasium as gym
import numpy as np
import torch

from hindsight.config import TrainConfig, migrate, with_overrides
from hindsight.envs.state import generator_states, restore_generator_states
from hindsight.runio import integrity, rundir
from hindsight.runio.guards import check_finite_state
from hindsight.runio.rundir import TEMP_SUFFIX, crash_point
from hindsight.seeding import derive_seed
from hindsight.types import GoalEnvInfo, Reducer

FORMAT = "hindsight-checkpoint"
VERSION = 2
"""2: exploration state has its own entry (DQN's epsilon clock left the learner)."""
CHECKPOINT_NAME = "checkpoint.pt"


class Saved(Protocol):
    """A part whose state a checkpoint carries."""

    def state_dict(self) -> Any: ...

    def load_state_dict(self, state: Any) -> None: ...


class Parts(Protocol):
    """What a checkpoint saves of a run's parts and puts back (`training.parts.Parts`)."""

    rng: np.random.Generator
    """Replaced on resume when the checkpoint holds no state of this rank's own."""

    @property
    def env_info(self) -> GoalEnvInfo: ...
    @property
    def envs(self) -> gym.vector.VectorEnv: ...
    @property
    def eval_envs(self) -> gym.vector.VectorEnv: ...
    @property
    def reducer(self) -> Reducer: ...
    @property
    def learner(self) -> Saved: ...
    @property
    def exploration(self) -> Saved: ...
    @property
    def storage(self) -> Saved: ...
    @property
    def sampler(self) -> Saved: ...
    @property
    def sample_reward(self) -> Saved | None: ...
    @property
    def termination(self) -> Saved: ...
    @property
    def residual(self) -> Saved: ...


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
    cycle: int = 0
    """Cycles done of the epoch in progress: non-zero only in a checkpoint written when a
    signal stopped the run between two cycles."""
    epoch_train_success: list[float] = field(default_factory=list)
    """Train success rates of those cycles' episodes, for the epoch's row."""
    epoch_timings: dict[str, float] = field(default_factory=dict)
    """Seconds per phase of those cycles, for the epoch's row."""
    update_credit: float = 0.0
    """Updates owed by the replay ratio but not yet made (the fraction below one)."""


def run_payload(
    config: TrainConfig, parts: Parts, counters: Counters, row: dict[str, Any] | None = None
) -> dict[str, Any]:
    """Everything a resume needs: weights, optimisers, normaliser, exploration, counters,
    every generator, the latest progress.csv row (`row`, which a resume puts back if a power
    cut tore it), (with `save_storage`) the replay storage and, in a multi-rank run, which
    rank of how many saved it (`runio.ranks` checks that on resume)."""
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
    if row is not None:
        payload["progress"] = row
    if parts.reducer.world_size > 1:  # absent alone: single-process files stay as they were
        payload["rank"] = {"rank": parts.reducer.rank, "world_size": parts.reducer.world_size}
    if parts.sample_reward is not None:
        payload["sample_reward"] = parts.sample_reward.state_dict()
    payload["termination"] = parts.termination.state_dict()
    payload["residual"] = parts.residual.state_dict()
    if config.save_storage:
        payload["storage"] = parts.storage.state_dict()
        payload["sampler"] = parts.sampler.state_dict()
    return payload


def save_run(
    out: Path,
    config: TrainConfig,
    parts: Parts,
    counters: Counters,
    row: dict[str, Any] | None = None,
) -> Path:
    """OUT/checkpoint.pt (atomic), plus a numbered copy every `checkpoint_every` epochs (not
    for a stop mid-epoch: the copy of that epoch is written when it ends). A rank other than
    0 passes its own folder as `out` (`runio.ranks.rank_home`)."""
    payload = run_payload(config, parts, counters, row)
    every, epoch = config.checkpoint_every, counters.epoch
    numbered = out / "checkpoints" / f"epoch_{epoch:04d}.pt"
    keep = every and epoch % every == 0 and not counters.cycle
    return save_checkpoints(out / CHECKPOINT_NAME, payload, numbered if keep else None)


def restore_run(data: dict[str, Any], parts: Parts, config: TrainConfig) -> Counters:
    """Put a checkpoint's state back into freshly built `parts`; returns its counters. Data
    without generator states (what a rank gets whose own file is missing or does not fit,
    `runio.ranks.resume_state`) reseeds from the epoch instead."""
    parts.learner.load_state_dict(data["learner"])
    parts.exploration.load_state_dict(data["exploration"])
    counters = Counters(**data["counters"])
    rank = parts.reducer.rank
    rng = data.get("rng", {})
    stream = f"resume{counters.epoch}"
    if "numpy" in rng:
        parts.rng.bit_generator.state = rng["numpy"]
        torch.set_rng_state(rng["torch"])
    else:  # no state of this rank's own: fresh streams, not a replay of its first epochs
        parts.rng = np.random.default_rng(derive_seed(config.seed, rank, stream))
        torch.manual_seed(derive_seed(config.seed, rank, "torch" + stream))
    for envs, key in ((parts.envs, "envs"), (parts.eval_envs, "eval_envs")):
        if not rng.get(key) or not restore_generator_states(envs, rng[key]):
            # Envs in subprocesses can't be reached: reseed them from the epoch instead.
            envs.reset(seed=derive_seed(config.seed, rank, stream))
    if "sample_reward" in data and parts.sample_reward is not None:
        parts.sample_reward.load_state_dict(data["sample_reward"])
    parts.termination.load_state_dict(data.get("termination", {}))
    parts.residual.load_state_dict(data.get("residual", {}))
    if "storage" in data:
        parts.storage.load_state_dict(data["storage"])
        parts.sampler.load_state_dict(data.get("sampler", {}))
    return counters


def resumed_config(run_dir: str | Path, overrides: dict[str, Any] | None = None) -> TrainConfig:
    """The saved config of the run in `run_dir`, with `overrides` (e.g. total_steps) on top."""
    data = load_checkpoint(run_dir)
    saved = migrate.current_shape(data["config"])  # a run of an earlier version too
    overrides = migrate.current_keys(overrides or {}, (overrides or {}).get("algo", saved["algo"]))
    rundir.check_resume(run_dir, saved, overrides)
    counters = data["counters"]
    logged = _logged_env_steps(data)
    if logged is not None:
        rundir.check_progress(run_dir, int(counters["epoch"]), logged)
    integrity.check_no_later_work(run_dir, int(counters["epoch"]))
    return with_overrides(saved, {**overrides, "out": str(run_dir)})


def _logged_env_steps(data: dict[str, Any]) -> int | None:
    """The env steps of the checkpoint's epoch's progress row: the counters' own at an
    epoch's end; for a stop mid-epoch, those of the row it recorded (None if none)."""
    counters = data["counters"]
    if not counters.get("cycle"):
        return int(counters["env_steps"])
    row = data.get("progress")
    if not row:
        return None
    values = dict(zip(row["fields"], row["line"].split(","), strict=False))
    try:
        return int(float(values["env_steps"]))
    except (KeyError, ValueError):
        return None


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
    data[integrity.DIGEST_KEY] = integrity.digest(data)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=TEMP_SUFFIX, dir=path.parent)
    try:
        try:
            with os.fdopen(fd, "wb") as f:
                torch.save(data, f)
                f.flush()
                os.fsync(f.fileno())
        except (RuntimeError, OSError) as exc:  # torch reports a full disk as enforce fail
            raise rundir.disk_full_error(path, _nbytes(data), exc) from exc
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
        raise CheckpointError(_missing(path))
    try:
        data = _read(path)
    except Exception as exc:
        # torch's message advises weights_only=False, which would run any code in the file.
        raise CheckpointError(
            f"{path} is not a hindsight checkpoint (corrupt, cut short or from another tool: "
            f"{type(exc).__name__}) and is not loaded, for safety; {_instead(path)}"
        ) from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise CheckpointError(
            f"{path} is not a hindsight checkpoint (no '{FORMAT}' marker) and is not loaded, "
            f"for safety; {_instead(path)}"
        )
    if data.get("version") != VERSION:
        raise CheckpointError(
            f"{path} has checkpoint version {data.get('version')}; this hindsight reads "
            f"version {VERSION}"
        )
    if not integrity.intact(data):
        raise CheckpointError(
            f"{path} is damaged (its contents do not match the digest saved with them) and is "
            f"not loaded; {_instead(path)}"
        )
    return data


def _read(path: Path) -> Any:
    with warnings.catch_warnings():  # torch's advice to load unsafely is not taken here
        warnings.simplefilter("ignore")
        return torch.load(path, map_location="cpu", weights_only=True)


def newest_good_copy(run_dir: Path, but: Path | None = None) -> Path | None:
    """The newest numbered copy in RUN/checkpoints that loads and matches its digest
    (other than `but`), or None."""
    for copy in reversed(integrity.numbered_copies(run_dir).values()):
        if but is not None and copy.resolve() == but.resolve():
            continue
        try:
            data = _read(copy)
        except Exception:
            continue
        if isinstance(data, dict) and data.get("format") == FORMAT and integrity.intact(data):
            return copy
    return None


def newest_copy(run_dir: Path) -> Path | None:
    """The numbered copy of the latest epoch in RUN/checkpoints, or None."""
    copies = sorted((run_dir / "checkpoints").glob("epoch_*.pt"))
    return copies[-1] if copies else None


def _missing(path: Path) -> str:
    copy = newest_copy(path.parent)
    if copy is None:
        return (
            f"no checkpoint at {path}: train first (hindsight train --out DIR) or point to a "
            "run directory that holds checkpoint.pt"
        )
    return (
        f"no checkpoint at {path}, but its newest numbered copy is {copy}: evaluate it with "
        f"`hindsight eval {copy}`, or resume from it after `cp {copy} {path}`"
    )


def _instead(path: Path) -> str:
    run_dir = path.parent.parent if path.parent.name == "checkpoints" else path.parent
    copy = newest_good_copy(run_dir, but=path)
    if copy is None:
        return "retrain, or restore it from a copy you trust"
    return f"its newest good numbered copy is {copy} (`cp {copy} {path}` to use it), or retrain"


def _nbytes(value: Any) -> int:
    """Bytes of the tensors in a payload: about the size of its checkpoint file."""
    if torch.is_tensor(value):
        return value.element_size() * value.nelement()
    if isinstance(value, dict):
        return sum(_nbytes(v) for v in value.values())
    if isinstance(value, (list, tuple)):
        return sum(_nbytes(v) for v in value)
    return 8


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
