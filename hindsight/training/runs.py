"""Start, overwrite or continue a run: the schedule the learner's kind needs (`train.Trainer`
for off-policy learners, `onpolicy.OnPolicyTrainer` for ppo and coop), built and run.
"""

from __future__ import annotations

from pathlib import Path

from hindsight.config import TrainConfig
from hindsight.runio import rundir
from hindsight.runio.checkpoint import load_checkpoint, restore_run, resumed_config
from hindsight.runio.ranks import resume_state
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
    return run_and_close(trainer)


def run_and_close(trainer: Trainer) -> Run:
    """The trainer's run; its envs closed however it ends."""
    try:
        return trainer.run()
    finally:
        trainer.parts.close()


def train_overwriting(config: TrainConfig, reducer: Reducer | None = None) -> Run:
    """`train` with `overwrite`: a plain function, so that spawned ranks can receive it."""
    return train(config, reducer, overwrite=True)


def continue_run(config: TrainConfig, reducer: Reducer | None = None) -> Run:
    """Continue the run in `config.out` from its latest checkpoint. Every rank takes back its
    own saved state (rank K from OUT/ranks/rank_K, `runio.ranks`); a rank whose file is
    missing or belongs to another moment or number of ranks resumes from rank 0's weights,
    reseeded and with an empty storage, and says so."""
    data = load_checkpoint(config.out)
    trainer = make_trainer(config, build_parts(config, reducer))
    rundir.check_spaces(config.out, data["env_info"], trainer.parts.env_info)
    rank, world_size = trainer.parts.reducer.rank, trainer.parts.reducer.world_size
    state = resume_state(trainer.out, data, rank, world_size)
    trainer.counters = restore_run(state, trainer.parts, config)
    trainer.start, trainer.saved_row = "resume", data.get("progress")
    trainer.storage_restored = "storage" in state
    del data, state  # the parts hold their state now: free the loaded files for the run
    return run_and_close(trainer)


def resume(
    run_dir: str | Path, overrides: dict[str, object] | None = None, reducer: Reducer | None = None
) -> Run:
    """Continue a run from its latest checkpoint. With `save_storage` the result is bit for
    bit that of an uninterrupted run (of every rank, resumed by as many ranks as saved it);
    without it the replay storage restarts empty."""
    return continue_run(resumed_config(run_dir, overrides), reducer)
