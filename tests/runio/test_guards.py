"""A non-finite number stops the run: a clear message naming what and when, a non-zero exit
status, and the last good checkpoint left intact and loadable."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import torch

import hindsight
from hindsight.cli import STOPPED, main
from hindsight.runio.checkpoint import load_checkpoint, save_checkpoint
from hindsight.runio.guards import NonFiniteError
from hindsight.runio.integrity import digest

TINY = [
    "--num-envs", "1",
    "--set", "cycles_per_epoch=2",
    "--set", "updates_per_cycle=2",
    "--set", "eval_episodes=1",
    "--algo", "ddpg",
    "--set", "learner.hidden_sizes=[16,16]",
    "--batch-size", "32",
    "--progress", "none",
]  # fmt: skip
"""One epoch = 2 episodes of the toy envs' 10 steps = 20 env steps."""


def train_cli(capsys, *args: str) -> tuple[int, str]:
    status = main(["train", *args, *TINY])
    return status, capsys.readouterr().err


def assert_last_good_checkpoint(out: Path, epoch: int) -> None:
    data = load_checkpoint(out)
    assert data["counters"]["epoch"] == epoch
    for name, value in data["learner"]["actor"].items():
        assert torch.isfinite(value).all(), name
    policy = hindsight.load(out)  # the policy of the last good epoch still loads and acts
    action = policy.act({"observation": [0.0, 0.0], "desired_goal": [0.5, 0.5]})
    assert torch.isfinite(torch.as_tensor(action)).all()


@pytest.mark.slow
def test_a_nan_observation_from_the_env_stops_the_run(capsys, tmp_path):
    out = tmp_path / "run"
    status, err = train_cli(
        capsys, "--env", "tests.toy_envs:NanObservationEnv", "--total-steps", "100",
        "--out", str(out),
    )  # fmt: skip
    assert status == STOPPED != 0
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "non-finite observation from the env at env step 2" in err  # its 25th step
    assert "finite observations" in err  # the fix
    assert_last_good_checkpoint(out, epoch=1)


@pytest.mark.slow
def test_a_nan_from_compute_reward_stops_the_run(capsys, tmp_path):
    out = tmp_path / "run"
    status, err = train_cli(
        capsys, "--env", "tests.toy_envs:NanRewardEnv", "--total-steps", "200", "--out", str(out)
    )
    assert status == STOPPED
    assert err.count("\n") == 1
    # This env's step computes its own reward with compute_reward, so the NaN may reach the
    # rewards step returned before a sampled minibatch's.
    source = re.search(r"non-finite reward from (compute_reward|the env's step) ", err)
    assert source is not None, err
    assert "compute_reward" in err  # named either way: as the source, or in the fix
    # Calls 151+ are NaN; how many of the first 150 the start-up probes use decides the epoch,
    # so check the relation instead: the checkpoint is of the last epoch before the NaN.
    step = re.search(r"at env step (\d+)", err)
    assert step is not None, err
    nan_step = int(step.group(1))
    saved = load_checkpoint(out)["counters"]
    assert saved["epoch"] >= 1 and saved["env_steps"] < nan_step
    assert_last_good_checkpoint(out, epoch=saved["epoch"])


def test_a_huge_learning_rate_stops_the_run_before_any_checkpoint(capsys, tmp_path):
    out = tmp_path / "run"
    status, err = train_cli(
        capsys, "--env", "tests.toy_envs:PointGoalEnv", "--total-steps", "400",
        "--set", "learner.actor_lr=1e6", "--set", "learner.critic_lr=1e6", "--out", str(out),
    )  # fmt: skip
    assert status == STOPPED
    assert err.count("\n") == 1 and "non-finite critic_loss" in err
    assert "lower the learning rates" in err
    assert not (out / "checkpoint.pt").exists()  # diverged in epoch 1: nothing NaN was saved


@pytest.mark.slow
def test_a_learner_that_diverges_later_keeps_the_last_good_checkpoint(capsys, tmp_path):
    out = tmp_path / "run"
    status, _ = train_cli(capsys, "--env", "tests.toy_envs:PointGoalEnv", "--total-steps", "20",
                          "--out", str(out))  # fmt: skip
    assert status == 0
    # The optimisers' learning rates travel in the checkpoint: raise them to 1e6 there.
    data = torch.load(out / "checkpoint.pt", weights_only=True)
    for optim in ("actor_optim", "critic_optim"):
        for group in data["learner"][optim]["param_groups"]:
            group["lr"] = 1e6
    data["digest"] = digest(data)  # an edit, not damage
    torch.save(data, out / "checkpoint.pt")
    status, err = train_cli(capsys, "--resume", str(out), "--total-steps", "400")
    assert status == STOPPED
    assert err.count("\n") == 1 and "non-finite" in err and "lower the learning rates" in err
    assert_last_good_checkpoint(out, epoch=1)


def test_a_checkpoint_with_non_finite_weights_is_never_written(tmp_path):
    path = tmp_path / "checkpoint.pt"
    save_checkpoint(path, {"learner": {"w": torch.ones(3)}, "counters": {"epoch": 1}})
    with pytest.raises(NonFiniteError, match="learner.w"):
        save_checkpoint(path, {"learner": {"w": torch.tensor([1.0, float("nan")])}})
    assert load_checkpoint(path)["counters"]["epoch"] == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["checkpoint.pt"]
