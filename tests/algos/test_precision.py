"""bf16 autocast in the updates: losses close to fp32 on a fixed batch; state stays fp32;
bf16 only where the hardware has it."""

from __future__ import annotations

import copy
from typing import Any, cast

import numpy as np
import pytest
import torch

from hindsight.algos import common
from hindsight.algos.ddpg import DDPG
from hindsight.algos.encoder import InputEncoder
from hindsight.algos.learner import LearnerSetup
from hindsight.algos.sac import SAC
from hindsight.algos.td3 import TD3
from hindsight.cli import main
from hindsight.config import DDPGConfig, SACConfig, TD3Config, TrainConfig
from hindsight.config.checks import ConfigError
from hindsight.types import TransitionBatch
from tests.helpers import FETCH_PUSH_INFO

INFO = FETCH_PUSH_INFO
SECTIONS = {
    "ddpg": (DDPG, DDPGConfig(hidden_sizes=(64, 64))),
    "td3": (TD3, TD3Config(hidden_sizes=(64, 64), policy_delay=1)),
    "sac": (SAC, SACConfig(hidden_sizes=(64, 64))),
}


def build(algo: str, precision: str):
    cls, section = SECTIONS[algo]
    encoder = InputEncoder(INFO.obs_dim, INFO.goal_dim)
    return cls(section, LearnerSetup(INFO, encoder, (-50.0, 0.0), precision=precision))


def fixed_batch(n: int = 512) -> TransitionBatch:
    rng = np.random.default_rng(0)
    return TransitionBatch(
        observation=rng.normal(size=(n, 25)).astype(np.float32),
        goal=rng.normal(size=(n, 3)).astype(np.float32),
        action=rng.uniform(-1, 1, (n, 4)).astype(np.float32),
        reward=-(rng.random(n) < 0.7).astype(np.float32),
        next_observation=rng.normal(size=(n, 25)).astype(np.float32),
        discount=np.full(n, 0.98, np.float32),
        terminated=np.zeros(n, np.bool_),
        relabeled=np.zeros(n, np.bool_),
    )


@pytest.mark.slow
@pytest.mark.parametrize("algo", sorted(SECTIONS))
def test_bf16_losses_are_close_to_fp32_on_a_fixed_batch(algo):
    torch.manual_seed(0)
    fp32 = build(algo, "fp32")
    bf16 = build(algo, "bf16")
    bf16.load_state_dict(copy.deepcopy(fp32.state_dict()))
    batch = fixed_batch()
    differs = False
    for _ in range(3):
        torch.manual_seed(1)  # TD3's smoothing noise and SAC's samples draw the same numbers
        a = fp32.update(batch)
        torch.manual_seed(1)
        b = bf16.update(batch)
        for key in ("critic_loss", "actor_loss", "q_mean"):
            assert b[key] == pytest.approx(a[key], rel=0.05, abs=0.02), key
        differs |= a["critic_loss"] != b["critic_loss"]
    assert differs, "bf16 gave fp32's exact losses: the autocast region is not in effect"


@pytest.mark.parametrize("algo", sorted(SECTIONS))
def test_bf16_keeps_weights_and_adam_state_in_fp32(algo):
    learner = build(algo, "bf16")
    learner.update(fixed_batch(64))
    modules = [m for m in vars(learner).values() if isinstance(m, torch.nn.Module)]
    assert modules
    for module in modules:
        assert all(p.dtype == torch.float32 for p in module.parameters())
    for optim in (learner.actor_optim, learner.critic_optim):
        for slot in optim.state.values():
            assert slot["exp_avg"].dtype == slot["exp_avg_sq"].dtype == torch.float32


def test_bf16_only_where_the_hardware_has_it(monkeypatch, capsys):
    monkeypatch.setattr(common, "cpu_has_bf16", lambda: False)
    assert common.resolve_precision("bf16", "cpu") == "fp32"
    assert "using fp32" in capsys.readouterr().err
    monkeypatch.setattr(common, "cpu_has_bf16", lambda: True)
    assert common.resolve_precision("bf16", "cpu") == "bf16"
    assert common.resolve_precision("fp32", "cpu") == "fp32"


def test_auto_takes_bf16_only_on_a_cpu_with_native_bf16_and_says_nothing(monkeypatch, capsys):
    monkeypatch.setattr(common, "cpu_has_bf16", lambda: True)
    assert common.resolve_precision("auto", "cpu") == "bf16"
    monkeypatch.setattr(common, "cpu_has_bf16", lambda: False)
    assert common.resolve_precision("auto", "cpu") == "fp32"
    monkeypatch.setattr(torch.cuda, "is_bf16_supported", lambda *a, **k: True)
    assert common.resolve_precision("auto", "cuda") == "fp32"  # not measured on a GPU
    assert capsys.readouterr().err == ""


@pytest.mark.slow  # trains a run in-process
def test_a_run_granted_bf16_says_so_at_start_up(monkeypatch, capsys, tmp_path):
    monkeypatch.setattr(common, "cpu_has_bf16", lambda: True)
    argv = ["train", "--env", "tests.toy_envs:PointGoalEnv", "--env-kwargs", "{}", "--algo",
            "ddpg", "--total-steps", "100", "--set", "eval_episodes=1", "--set",
            "learner.hidden_sizes=[16,16]", "--set", "precision=bf16", "--progress", "lines",
            "--out", str(tmp_path / "run")]  # fmt: skip
    assert main(argv) == 0
    said = [line for line in capsys.readouterr().out.splitlines() if "precision bf16" in line]
    assert len(said) == 1 and "native here" in said[0], said


def test_an_unknown_precision_is_refused():
    with pytest.raises(ConfigError, match="precision"):
        TrainConfig(precision=cast(Any, "fp16"))
