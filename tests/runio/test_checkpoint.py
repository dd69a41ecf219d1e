"""Checkpoints: exact resume, atomic writes, clear errors for broken files."""

from __future__ import annotations

import os
from typing import Any

import numpy as np
import pytest
import torch

from hindsight.config import ReplayConfig, TrainConfig
from hindsight.runio.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from hindsight.runio.integrity import digest
from hindsight.training.runs import resume, train

TINY: dict[str, Any] = dict(
    env_id="FetchReach-v4",
    algo="ddpg",
    seed=5,
    num_envs=2,
    cycles_per_epoch=2,
    updates_per_cycle=5,
    eval_episodes=2,
    save_storage=True,
    progress="none",
)


@pytest.mark.slow
@pytest.mark.parametrize(
    "replay",
    [ReplayConfig(), ReplayConfig(prioritized=True)],
    ids=["uniform", "prioritized"],  # prioritized: the priorities are checkpointed too
)
def test_a_resumed_run_continues_bit_for_bit_like_an_uninterrupted_one(tmp_path, replay):
    whole = train(TrainConfig(**TINY, replay=replay, total_steps=600, out=str(tmp_path / "whole")))
    train(TrainConfig(**TINY, replay=replay, total_steps=400, out=str(tmp_path / "split")))
    resumed = resume(tmp_path / "split", {"total_steps": 600})
    a = load_checkpoint(tmp_path / "whole")
    b = load_checkpoint(tmp_path / "split")
    for part in ("actor", "critic", "actor_target", "critic_target"):
        for key, value in a["learner"][part].items():
            assert torch.equal(value, b["learner"][part][key]), (part, key)
    assert torch.equal(
        a["learner"]["normalizer"]["obs"]["sum"], b["learner"]["normalizer"]["obs"]["sum"]
    )
    drop = ("wall_seconds", "time_collect", "time_sample", "time_update", "time_eval")
    rows_a = [{k: v for k, v in r.items() if k not in drop} for r in whole.history]
    rows_b = [{k: v for k, v in r.items() if k not in drop} for r in resumed.history]
    assert rows_a[-1] == rows_b[-1]
    progress = (tmp_path / "split" / "progress.csv").read_text().splitlines()
    assert len(progress) == 1 + 3  # header + one row per epoch, none repeated


@pytest.mark.slow
def test_resume_rolls_back_rows_logged_after_the_last_checkpoint(tmp_path):
    out = tmp_path / "run"
    train(TrainConfig(**TINY, total_steps=400, out=str(out)))
    csv_path = out / "progress.csv"
    lines = csv_path.read_text().splitlines()
    # A crash after logging epoch 3 but before its checkpoint: the row exists, the save not.
    ghost = lines[-1].split(",")
    ghost[0], ghost[2] = "600", "3"  # env_steps, epoch
    csv_path.write_text("\n".join([*lines, ",".join(ghost)]) + "\n")
    resume(out, {"total_steps": 600})
    rows = [line.split(",") for line in csv_path.read_text().splitlines()[1:]]
    assert [r[2] for r in rows] == ["1", "2", "3"]
    assert rows[-1][3:] != ghost[3:]  # the ghost row was replaced by the real epoch 3


def test_a_crash_during_save_leaves_the_previous_checkpoint_intact(tmp_path, monkeypatch):
    path = tmp_path / "checkpoint.pt"
    save_checkpoint(path, {"counters": {"epoch": 1}})

    def crash(obj, f, *args, **kwargs):
        f.write(b"half a checkpoint")
        raise KeyboardInterrupt("power cut")

    monkeypatch.setattr(torch, "save", crash)
    with pytest.raises(KeyboardInterrupt):
        save_checkpoint(path, {"counters": {"epoch": 2}})
    monkeypatch.undo()
    assert load_checkpoint(path)["counters"]["epoch"] == 1
    assert os.listdir(tmp_path) == ["checkpoint.pt"]  # no temp file left behind


def test_resuming_a_run_without_checkpoint_names_the_file(tmp_path):
    with pytest.raises(CheckpointError, match="no checkpoint at"):
        resume(tmp_path, {"total_steps": 10})


@pytest.mark.slow
def test_an_incompatible_checkpoint_says_why(tmp_path):
    import hindsight

    out = tmp_path / "run"
    train(TrainConfig(**TINY, total_steps=200, out=str(out)))
    data = torch.load(out / "checkpoint.pt", weights_only=True)
    data["learner"]["actor"]["0.weight"] = torch.zeros(3, 3)
    data["digest"] = digest(data)  # an edit, not damage
    torch.save(data, out / "checkpoint.pt")
    with pytest.raises(CheckpointError, match="does not match"):
        hindsight.load(out)


def test_resuming_a_finished_or_timed_out_run_reports_its_logged_success_and_why(tmp_path, capsys):
    """It printed "final eval success rate 0.000 (best 0.000)" and trained nothing."""
    import csv

    from hindsight.cli import main

    out = str(tmp_path / "run")
    line = ["--env", "tests.envs.synthetic:LineGoalEnv", "--algo", "dqn", "--progress", "none"]
    small = ["--cycles-per-epoch", "10", "--eval-episodes", "20", "--num-envs", "4"]
    assert main(["train", *line, *small, "--total-steps", "720", "--out", out]) == 0
    with open(f"{out}/progress.csv", newline="") as f:
        success = [float(r["eval_success_rate"]) for r in csv.DictReader(f)]
    assert max(success) > 0.0  # so that 0.000 could not pass for the logged figures
    capsys.readouterr()
    assert main(["train", "--resume", out]) == 0
    printed = capsys.readouterr().out
    assert "nothing trained: the run already has 720 env steps of total_steps 720" in printed
    assert f"last logged eval success rate {success[-1]:.3f} (best {max(success):.3f})" in printed
    # A time limit counts across resumes: spent, a larger budget still trains nothing.
    timed = str(tmp_path / "timed")
    args = ["--total-steps", "720", "--set", "time_limit_s=0.01", "--out", timed]
    assert main(["train", *line, *small, *args]) == 0
    capsys.readouterr()
    assert main(["train", "--resume", timed, "--total-steps", "1440"]) == 0
    printed = capsys.readouterr().out
    assert "of time_limit_s 0.01 (it counts across resumes)" in printed
    assert "--time-limit-s" in printed


def test_a_checkpoint_carries_a_digest_that_every_kind_of_value_keeps(tmp_path):
    payload = {
        "counters": {"epoch": 2, "wall_seconds": 1.5, "seeded": True, "timings": {}},
        "learner": {"w": torch.randn(4, 3), "b": torch.zeros(0), "step": torch.tensor(3)},
        "flags": torch.tensor([True, False]),
        "rng": {"numpy": np.random.default_rng(1).bit_generator.state, "keys": np.arange(5)},
        "rows": [1, (2.5, "x"), None, float("nan")],
    }
    path = save_checkpoint(tmp_path / "checkpoint.pt", payload)
    data = load_checkpoint(path)
    assert data["digest"] == digest(data)


def test_a_checkpoint_saved_without_a_digest_still_loads(tmp_path):
    path = save_checkpoint(tmp_path / "checkpoint.pt", {"counters": {"epoch": 1}})
    data = torch.load(path, weights_only=True)
    del data["digest"]  # as hindsight wrote checkpoints before digests
    torch.save(data, path)
    assert load_checkpoint(path)["counters"] == {"epoch": 1}


def test_a_changed_value_no_longer_matches_the_digest(tmp_path):
    path = save_checkpoint(tmp_path / "checkpoint.pt", {"counters": {"epoch": 1}})
    data = torch.load(path, weights_only=True)
    data["counters"]["epoch"] = 7
    torch.save(data, path)
    with pytest.raises(CheckpointError, match="is damaged"):
        load_checkpoint(path)
