"""The on-policy schedule of algo ppo and coop: what a round does, exact resume, refusals."""

from __future__ import annotations

from typing import cast

import pytest
import torch

from hindsight.algos.ppo import PPO
from hindsight.config import TrainConfig, replace
from hindsight.config.checks import ConfigError
from hindsight.runio.checkpoint import load_checkpoint
from hindsight.runio.plots import run_title
from hindsight.training.onpolicy import OnPolicyTrainer
from hindsight.training.parts import build_parts, cycle_line, startup_line
from hindsight.training.runs import make_trainer, resume, train

TINY = {
    "env_id": "tests.toy_envs:WidePointGoalEnv",
    "seed": 4,
    "num_envs": 2,
    "cycles_per_epoch": 3,
    "updates_per_cycle": 4,
    "eval_episodes": 2,
    "save_storage": True,
    "progress": "none",
    "ppo.hidden_sizes": [16],
    "ppo.minibatch_size": 16,
    "ppo.epochs": 2,
    "batch_size": 16,
}
COOP = {"ddpg.hidden_sizes": [16]}  # coop copies actors: PPO's mean and DDPG's of one shape


def config(out, algo: str, steps: int, **extra) -> TrainConfig:
    fields = {**TINY, **(COOP if algo == "coop" else {}), **extra}
    fields.update(algo=algo, total_steps=steps, out=str(out))
    return replace(TrainConfig(), fields)


def test_a_ppo_round_learns_from_its_own_episodes_and_a_coop_round_also_fills_the_replay(
    tmp_path,
):
    ppo = make_trainer(
        config(tmp_path / "ppo", "ppo", 60), build_parts(config(tmp_path, "ppo", 60))
    )
    assert isinstance(ppo, OnPolicyTrainer)
    success, metrics = ppo.cycle()
    assert len(success) == 1 and metrics["ppo_rollout_steps"] == 2 * 10
    assert ppo.counters.env_steps == 20 and ppo.parts.storage.size == 0  # no replay for PPO
    assert cast(PPO, ppo.parts.learner).encoder.normalizer.obs.count == 20  # the real steps' inputs
    assert ppo.counters.updates == 2 * 2  # epochs x ceil(20 / 16) minibatches

    cfg = config(tmp_path / "coop", "coop", 60, **{"coop.ddpg_act_every": 2})
    coop = make_trainer(cfg, build_parts(cfg))
    _, metrics = coop.cycle()
    assert coop.parts.storage.size == 2 and coop.counters.env_steps == 20
    assert metrics["coop_rounds"] == 1 and "critic_loss" in metrics
    coop.cycle()  # DDPG's round: PPO's 2 episodes and DDPG's own 2
    assert coop.parts.storage.size == 6 and coop.counters.env_steps == 60
    assert coop.cycle_steps == 0  # each round's steps were summed into env_steps, not kept


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["ppo", "coop"])
def test_a_resumed_run_continues_bit_for_bit_like_an_uninterrupted_one(tmp_path, algo):
    whole = train(config(tmp_path / "whole", algo, 120))
    train(config(tmp_path / "split", algo, 60))
    resumed = resume(tmp_path / "split", {"total_steps": 120})
    a, b = load_checkpoint(tmp_path / "whole"), load_checkpoint(tmp_path / "split")
    ppo_a = a["learner"]["ppo"] if algo == "coop" else a["learner"]
    ppo_b = b["learner"]["ppo"] if algo == "coop" else b["learner"]
    for part in ("net", "value"):
        for key, value in ppo_a[part].items():
            assert torch.equal(value, ppo_b[part][key]), (part, key)
    if algo == "coop":
        for key, value in a["learner"]["ddpg"]["actor"].items():
            assert torch.equal(value, b["learner"]["ddpg"]["actor"][key]), key
        assert a["learner"]["rounds"] == b["learner"]["rounds"] == 6
    drop = ("wall_seconds", "time_collect", "time_sample", "time_update", "time_eval")
    rows_a = [{k: v for k, v in r.items() if k not in drop} for r in whole.history]
    rows_b = [{k: v for k, v in r.items() if k not in drop} for r in resumed.history]
    assert rows_a[-1] == rows_b[-1]
    if algo == "coop":
        assert "eval_success_rate_ppo" in rows_b[-1]


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ({"collect_mode": "process"}, "collect_mode process is not supported with algo ppo"),
        ({"encoder.stack": 2}, "encoder.stack > 1 is not supported with algo ppo"),
        ({"reward.count_bonus": 0.1}, "reward.count_bonus is not supported with algo ppo"),
    ],
)
def test_options_the_on_policy_schedule_cannot_honour_are_refused(tmp_path, override, message):
    with pytest.raises(ConfigError, match=message):
        config(tmp_path, "ppo", 60, **override)


def test_ppo_start_up_names_its_rollout_minibatches_and_value_clip_not_a_replay_batch(tmp_path):
    cfg = config(tmp_path, "ppo", 60, **{"ppo.gamma": 0.5})
    parts = build_parts(cfg)
    cycle, start = cycle_line(cfg, parts), startup_line(cfg, parts)
    assert "20 env steps per rank per cycle" in cycle  # 2 envs x T = 10
    assert "PPO learns from each cycle's episodes (no replay, no HER)" in cycle
    assert "2 epochs of minibatches of 16 steps" in cycle
    assert "batch 16 per rank" not in cycle and "effective batch" not in cycle
    assert "PPO value-target clip [-2, 0]" in start  # -1/0 rewards, ppo.gamma 0.5
    assert "TD-target" not in start


def test_coop_start_up_names_ddpg_s_replay_batch_and_both_learners_clips(tmp_path):
    cfg = config(tmp_path, "coop", 60, **{"ppo.gamma": 0.5})
    parts = build_parts(cfg)
    cycle, start = cycle_line(cfg, parts), startup_line(cfg, parts)
    assert "effective batch 1 x 16 = 16" in cycle and "2 epochs of minibatches of 16" in cycle
    assert "DDPG TD-target clip [-10, 0]" in start  # ddpg.gamma unset: 1 - 1/T = 0.9
    assert "PPO value-target clip [-2, 0]" in start


def test_gcsl_start_up_names_no_target_clip(tmp_path):
    fields = {k: v for k, v in TINY.items() if not k.startswith("ppo.")}
    cfg = replace(TrainConfig(), {**fields, "algo": "gcsl", "out": str(tmp_path)})
    start = startup_line(cfg, build_parts(cfg))
    assert "no critic" in start and "clip" not in start


@pytest.mark.parametrize(
    ("algo", "overrides", "title"),
    [
        ("ppo", {}, "E ppo"),
        ("coop", COOP, "E coop (PPO + DDPG+HER(future))"),
        ("ddpg", {}, "E ddpg+HER(future)"),
        ("dqn", {"her.strategy": "none"}, "E dqn"),
        ("ddpg", {"her.replay_k": 0}, "E ddpg"),
    ],
)
def test_the_curve_title_says_her_only_where_the_replay_relabels(algo, overrides, title):
    cfg = replace(TrainConfig(), {"env_id": "E", "algo": algo, **overrides})
    assert run_title(cfg) == title
