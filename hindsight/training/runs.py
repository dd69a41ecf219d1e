"""Start, overwrite or continue a run: the schedule the learner's kind needs (`train.Trainer`
for off-policy learners, `onpolicy.OnPolicyTrainer` for ppo and coop), built and run.
"""

from __future__ import annotations

from pathlib import Path

from hindsight.config import TrainConfig
from hindsight.runio import rundir
from hindsight.runio.checkpoint import load_checkpoint, restore_run, resumed_config, weights_only
from hindsight.training.onpolicy import OnPolicyTrainer
from hindsight.training.parts import Parts, build_parts
from hindsight.training.train import Trainer
from hindsight.types import Reducer, Run


def make_trainer(config: TrainConfig, parts: Parts) -> Trainer:
    off_policy = parts.learner.kind == "off_policy"
    return Trainer(config, parts) if off_policy else OnPolicyTrainer(config, parts)


def train(config: TrainConfig, reducer: Reducer | None = None, overwrite: bool = False) -> Run:
    """Train with `config`; outputs go to `config.out`, which may hold no run unless
    `overwrite` (then the old run is deleted once this one's parts are built)."""
    trainer = make_trainer(config, build_parts(config, reducer))
    trainer.start = "overwrite" if overwrite else "new"
    return trainer.run()


def train_overwriting(config: TrainConfig, reducer: Reducer | None = None) -> Run:
    """`train` with `overwrite`: a plain function, so that spawned ranks can receive it."""
    return train(config, reducer, overwrite=True)


def continue_run(config: TrainConfig, reducer: Reducer | None = None) -> Run:
    """Continue the run in `config.out` from its latest checkpoint. Every rank loads rank 0's
    weights; only rank 0 takes back the saved generator states and storage (others reseed)."""
    data = load_checkpoint(config.out)
    trainer = make_trainer(config, build_parts(config, reducer))
    rundir.check_spaces(config.out, data["env_info"], trainer.parts.env_info)
    state = data if trainer.is_main else weights_only(data)
    trainer.counters = restore_run(state, trainer.parts, config)
    trainer.start, trainer.saved_row = "resume", data.get("progress")
    return trainer.run()


def resume(
    run_dir: str | Path, overrides: dict[str, object] | None = None, reducer: Reducer | None = None
) -> Run:
    """Continue a run from its latest checkpoint. With `save_storage` the result is bit for
    bit that of an uninterrupted run; without it the replay storage restarts empty."""
    return continue_run(resumed_config(run_dir, overrides), reducer)
