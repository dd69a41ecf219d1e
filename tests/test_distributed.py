"""Two ranks on loopback with gloo: one policy kept identical by all-reduce."""

from __future__ import annotations

import copy
import csv
import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, cast

import numpy as np
import pytest
import torch
from torch.distributed.elastic.utils.distributed import get_free_port

from hindsight.algos.ddpg import DDPG
from hindsight.algos.factory import build_learner
from hindsight.config import TrainConfig, replace
from hindsight.distributed import launch, spawn
from hindsight.training.defaults import step_accounting
from hindsight.training.parts import build_parts
from hindsight.training.train import Trainer
from hindsight.types import LocalReducer, Reducer, Run

TINY = {
    "env_id": "FetchReach-v4",
    "num_envs": 1,
    "batch_size": 32,
    "buffer_size": 5_000,
    "eval_episodes": 1,
    "algo": "ddpg",
    "learner.hidden_sizes": [16, 16],
}


def _flat(state: Any, prefix: str = "") -> dict[str, np.ndarray]:
    """Nested learner state -> {dotted path: array}, for exact comparison across ranks."""
    if isinstance(state, dict):
        return {k: v for key, s in state.items() for k, v in _flat(s, f"{prefix}{key}.").items()}
    if isinstance(state, (list, tuple)):
        return {k: v for i, s in enumerate(state) for k, v in _flat(s, f"{prefix}{i}.").items()}
    if isinstance(state, torch.Tensor):
        return {prefix: state.detach().cpu().numpy().copy()}
    return {prefix: np.asarray(state)}


def _two_rank_training(out: Path, *, reducer: Reducer) -> None:
    """Runs on each rank: a real Trainer, a gradient check on a fixed batch, a few updates."""
    config = replace(TrainConfig(), {**TINY, "out": str(out / "run")})
    trainer = Trainer(config, build_parts(config, reducer))
    parts = trainer.parts
    learner = cast(DDPG, parts.learner)  # TINY's algo
    initial = _flat(learner.state_dict())
    trainer.collect()

    # Fixed batch of this rank's own data; the same weights on both ranks (broadcast).
    batch = parts.sampler.sample(parts.storage, 32, np.random.default_rng(7))
    alone = cast(DDPG, build_learner(config, parts.env_info))  # no gradient sync
    alone.load_state_dict(learner.state_dict())
    before = copy.deepcopy(learner.state_dict())
    alone.update(batch)
    learner.update(batch)
    critic_grads = [p.grad for p in learner.critic.parameters()]
    local_grads = [p.grad for p in alone.critic.parameters()]
    synced = {
        net: [p.grad.numpy().copy() for p in getattr(learner, net).parameters()]
        for net in ("critic", "actor")
    }

    trainer.collect()
    for _ in range(3):
        trainer.train_step()
    learner.targets.update()
    result = {
        "initial": initial,
        "final": _flat(learner.state_dict()),
        "local_grads": [g.numpy().copy() for g in local_grads if g is not None],
        "averaged_grads": [g.numpy().copy() for g in critic_grads if g is not None],
        "observations": parts.storage.observation[: parts.storage.size].copy(),
        "normalizer_count": learner.normalizer.obs.count,
        "local_samples": 2 * config.num_envs * parts.env_info.horizon,
        "env_info": parts.env_info,
        "batch": batch,
        "before_update": before,
        "synced_grads": synced,
    }
    torch.save(result, out / f"rank{reducer.rank}.pt")


@pytest.fixture(scope="module")
def ranks(tmp_path_factory: pytest.TempPathFactory) -> list[dict[str, Any]]:
    out = tmp_path_factory.mktemp("ranks")
    spawn(_two_rank_training, 2, out)
    return [torch.load(out / f"rank{r}.pt", weights_only=False) for r in (0, 1)]


@pytest.mark.slow
def test_ranks_collect_different_data(ranks):
    a, b = (r["observations"] for r in ranks)
    assert a.shape == b.shape and not np.array_equal(a, b)


@pytest.mark.slow
def test_rank_zero_networks_reach_every_rank_before_training(ranks):
    for key, value in ranks[0]["initial"].items():
        assert np.array_equal(value, ranks[1]["initial"][key]), key


@pytest.mark.slow
def test_averaged_gradient_is_the_mean_of_per_rank_gradients(ranks):
    local0, local1 = ranks[0]["local_grads"], ranks[1]["local_grads"]
    assert any(not np.array_equal(g0, g1) for g0, g1 in zip(local0, local1, strict=True))
    for r in ranks:
        for avg, g0, g1 in zip(r["averaged_grads"], local0, local1, strict=True):
            np.testing.assert_allclose(avg, (g0 + g1) / 2, rtol=1e-5, atol=1e-7)


@pytest.mark.slow
def test_after_updates_ranks_hold_bit_identical_networks_and_normaliser(ranks):
    final0, final1 = ranks[0]["final"], ranks[1]["final"]
    assert final0.keys() == final1.keys()
    for key in final0:
        assert np.array_equal(final0[key], final1[key]), key
    moved = [k for k in final0 if k.startswith("actor.") and "optim" not in k]
    assert any(not np.array_equal(final0[k], ranks[0]["initial"][k]) for k in moved)


@pytest.mark.slow
def test_one_process_on_both_ranks_batches_takes_the_ranks_synced_update(ranks):
    """What lets the 8-worker FetchSlide run do 8 workers' arithmetic in one process
    (her_paper.slide_8workers): an update on the rows of every rank's batch at once computes the
    gradients that the ranks' all-reduce gives each of them, for the critic and then for the
    actor."""
    config = replace(TrainConfig(), TINY)
    one = cast(DDPG, build_learner(config, ranks[0]["env_info"]))
    one.load_state_dict(ranks[0]["before_update"])
    rows = [dataclasses.asdict(r["batch"]) for r in ranks]
    both = {
        k: None if v is None else np.concatenate([b[k] for b in rows]) for k, v in rows[0].items()
    }
    one.update(type(ranks[0]["batch"])(**both))
    for net in ("critic", "actor"):
        mine = [p.grad.numpy() for p in getattr(one, net).parameters()]
        for g, synced in zip(mine, ranks[0]["synced_grads"][net], strict=True):
            np.testing.assert_allclose(g, synced, rtol=1e-4, atol=1e-6 * np.abs(synced).max())


@pytest.mark.slow
def test_normaliser_counts_the_samples_of_both_ranks(ranks):
    for r in ranks:
        assert r["normalizer_count"] == 2 * r["local_samples"]


@pytest.mark.slow
def test_workers_two_writes_one_set_of_outputs(tmp_path):
    out = tmp_path / "run"
    budget = ["--total-steps", "200", "--num-envs", "1", "--batch-size", "32", "--set",
              "cycles_per_epoch=1", "--set", "updates_per_cycle=2", "--set", "eval_episodes=1",
              "--algo", "ddpg", "--set", "learner.hidden_sizes=[16,16]"]  # fmt: skip
    proc = subprocess.run(
        [sys.executable, "-m", "hindsight", "train", "--env", "FetchReach-v4", "--workers", "2",
         "--out", str(out), *budget],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in out.iterdir()) == [
        "checkpoint.pt", "config.json", "env.json", "learning_curve.png", "progress.csv", "ranks"
    ]  # fmt: skip
    # Rank 1 writes only its own checkpoint, for resume (tests/training/test_rank_resume.py).
    assert sorted(p.relative_to(out).as_posix() for p in (out / "ranks").rglob("*")) == [
        "ranks/rank_1", "ranks/rank_1/checkpoint.pt"
    ]  # fmt: skip
    assert json.loads((out / "config.json").read_text())["workers"] == 2
    with open(out / "progress.csv") as f:
        steps = [int(row["env_steps"]) for row in csv.DictReader(f)]
    assert steps == [100, 200]  # two ranks x one env x T = 50 per epoch, counted in total
    assert proc.stdout.count("epoch    1 ") == 1  # only rank 0 logs
    assert "effective batch 2 x 32 = 64" in proc.stdout
    assert "env steps: 100 per rank, 200 in total" in proc.stdout


@pytest.mark.slow
@pytest.mark.parametrize(
    ("env", "algo"),
    [("BitFlipping-v0", "dqn"), ("tests.toy_envs:EarlyEndEnv", "sac")],
    ids=["dqn-bitflip", "sac-early-end"],
)
def test_ranks_whose_episodes_end_early_keep_one_schedule(tmp_path, env, algo):
    """Episodes that end early give the ranks rollouts of different lengths; the ranks still
    agree on the run's env steps and make the same number of updates (each an all-reduce)."""
    from benchmarks.crash import checkpoint_state
    from hindsight.runio.ranks import rank_home

    out = tmp_path / "run"
    budget = ["--total-steps", "600", "--num-envs", "2", "--set", "cycles_per_epoch=3",
              "--set", "eval_episodes=2", "--set", "learner.hidden_sizes=[16,16]"]  # fmt: skip
    proc = subprocess.run(
        [sys.executable, "-m", "hindsight", "train", "--env", env, "--algo", algo,
         "--workers", "2", "--seed", "3", "--out", str(out), *budget],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    ranks = [checkpoint_state(rank_home(out, r) / "checkpoint.pt")["counters"] for r in range(2)]
    assert ranks[0]["env_steps"] == ranks[1]["env_steps"] >= 600
    assert ranks[0]["updates"] == ranks[1]["updates"] > 0
    with open(out / "progress.csv") as f:
        rows = list(csv.DictReader(f))
    assert int(rows[-1]["env_steps"]) == ranks[0]["env_steps"]


def _fail_on_rank_one(*, reducer: Reducer) -> None:
    if reducer.rank == 1:
        raise ValueError("boom")
    reducer.mean(1.0)  # rank 0 would wait here forever for its peer


@pytest.mark.slow
def test_a_failing_rank_stops_the_others_and_names_itself():
    with pytest.raises(RuntimeError, match="rank 1 of 2 failed: ValueError: boom") as caught:
        spawn(_fail_on_rank_one, 2)
    # The failed rank's own traceback is the cause, so error.log shows where it failed.
    cause = str(caught.value.__cause__)
    assert cause.startswith("rank 1:") and "_fail_on_rank_one" in cause, cause


def _world_of(config: TrainConfig, *, reducer: Reducer) -> Run:
    seen: dict[str, float] = {
        "workers": config.workers,
        "rank": reducer.rank,
        "world_size": reducer.world_size,
    }
    return Run(Path(config.out), 0, 0.0, 0.0, [seen])


def test_under_torchrun_the_launcher_decides_the_ranks(monkeypatch, capsys):
    # What torchrun exports to each rank; a one-rank world joins at once in this process.
    torchrun_env = {"RANK": "0", "WORLD_SIZE": "1", "LOCAL_RANK": "0",
                    "MASTER_ADDR": "127.0.0.1", "MASTER_PORT": str(get_free_port())}  # fmt: skip
    for key, value in torchrun_env.items():
        monkeypatch.setenv(key, value)
    result = launch(_world_of, replace(TrainConfig(), {"workers": 3}))
    assert result is not None
    assert result.history == [{"workers": 1, "rank": 0, "world_size": 1}]
    assert "workers = 3 is ignored" in capsys.readouterr().err


def test_step_accounting_names_per_rank_total_and_effective_batch():
    line = step_accounting(2, 8, 1, 50, 1024)
    assert "400 env steps per rank per cycle, 800 in total" in line
    assert "effective batch 2 x 1024 = 2048" in line
    assert "batch" not in step_accounting(1, 8, 1, 50, None)  # on-policy PPO: no replay batch


def test_local_reducer_changes_nothing():
    stats = np.arange(3.0)
    assert LocalReducer().sum_stats(stats) is stats and LocalReducer().mean(0.25) == 0.25


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_killed_rank_is_named_with_its_signal_exit_1_and_error_log(tmp_path):
    from hindsight.runio.rundir import progress_rows
    from tests.training.test_actor_process import children, command
    from tests.training.test_rank_resume import FLAGS

    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "hindsight", "train", *FLAGS, "--workers", "2",
           "--total-steps", "100000000", "--out", str(out)]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 600
    while not progress_rows(out / "progress.csv"):  # both ranks train
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.1)
    ranks = sorted(p for p in children(proc.pid) if "spawn_main" in command(p))
    assert len(ranks) == 2, ranks
    os.kill(ranks[1], signal.SIGKILL)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 1, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert "was killed by SIGKILL" in err and "Connection reset" not in err, err
    assert f"full traceback in {out / 'error.log'}" in err and (out / "error.log").exists()


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_ctrl_c_while_the_ranks_start_is_one_line_per_stop_and_no_traceback(tmp_path):
    from tests.training.test_actor_process import children, command
    from tests.training.test_rank_resume import FLAGS

    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "hindsight", "train", *FLAGS, "--workers", "2",
           "--total-steps", "100000000", "--out", str(out)]  # fmt: skip
    proc = subprocess.Popen(
        cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    deadline = time.monotonic() + 600
    while sum("spawn_main" in command(p) for p in children(proc.pid)) < 2:  # ranks starting
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGINT)  # a terminal's Ctrl-C: the whole foreground group
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 130, err
    lines = err.splitlines()
    assert "Traceback" not in err and "[rank" not in err and len(lines) <= 2, err
    assert lines[-1].startswith("hindsight: interrupted (SIGINT)"), err
