"""`parts`: a run's sampler is assembled from its config, one part per option; its eval envs
run the eval episodes without waste."""

from __future__ import annotations

import pytest

from hindsight.config import TrainConfig, replace
from hindsight.policy import evaluate_run
from hindsight.replay.draw import FreshDraw, PrioritisedDraw, SequenceDraw
from hindsight.replay.relabel import UniformDraw
from hindsight.replay.rewards import GoalReward
from hindsight.replay.stack import ObservationStack
from hindsight.replay.target import LambdaTarget, NStepTarget, OneStepTarget
from hindsight.replay.termination import TerminationRule
from hindsight.training.parts import build_sampler, eval_env_count
from hindsight.training.runs import train
from tests.helpers import exact_match_reward
from tests.toy_envs import CountedEnv

REWARD = GoalReward(exact_match_reward)


def sampler_of(**overrides):
    config = replace(TrainConfig(), {"algo": "ddpg", **overrides})
    return build_sampler(config, REWARD, TerminationRule(), 0.98, updates=100)


def test_the_default_run_samples_plain_her():
    sampler = sampler_of()
    assert isinstance(sampler.draw, UniformDraw) and sampler.prioritised is None
    assert sampler.goals.strategy == "future" and sampler.goals.relabel_prob == 0.8
    assert sampler.target == OneStepTarget(REWARD, 0.98, sampler.target.termination)
    assert sampler.stack is None


def test_each_replay_option_changes_one_part():
    prioritised = sampler_of(**{"replay.prioritized": True, "replay.fresh_frac": 0.25})
    draw = prioritised.draw
    assert isinstance(draw, FreshDraw) and isinstance(draw.rest, PrioritisedDraw)
    assert draw.rest is prioritised.prioritised and prioritised.prioritised.anneal_updates == 100
    assert draw.episodes == 2  # one cycle's episodes: num_envs * episodes_per_cycle
    assert isinstance(prioritised.target, OneStepTarget)
    windowed = sampler_of(**{"replay.n_step": 3, "replay.n_step_mode": "lambda"})
    assert isinstance(windowed.draw, UniformDraw) and isinstance(windowed.target, LambdaTarget)
    fixed = sampler_of(**{"replay.n_step": 3, "her.replay_k": 1.0, "her.max_ratio": 0.3})
    assert isinstance(fixed.target, NStepTarget) and fixed.goals.relabel_prob == 0.3


def test_encoder_options_change_what_is_drawn():
    stacked = sampler_of(**{"encoder.stack": 3})
    assert stacked.stack == ObservationStack(3) and isinstance(stacked.draw, UniformDraw)
    gru = sampler_of(**{"encoder.kind": "gru", "encoder.sequence_length": 4, "encoder.burn_in": 2})
    assert gru.draw == SequenceDraw(4, 2)


def test_evaluation_runs_its_episodes_in_the_fewest_rounds_with_no_episode_thrown_away():
    assert eval_env_count(8, 10) == 5  # 2 rounds of 5, where 8 envs would step 16 episodes
    assert eval_env_count(16, 80) == 16  # the 8-worker FetchSlide run: 5 rounds of 16
    assert eval_env_count(8, 3) == 3
    for num_envs in range(1, 20):
        for episodes in range(1, 120):
            envs = eval_env_count(num_envs, episodes)
            rounds = -(-episodes // envs)
            assert envs <= num_envs
            assert rounds == -(-episodes // num_envs)  # no more rounds than num_envs need
            assert envs * rounds - episodes < rounds  # under one episode wasted per round


def counted(name: str, **kwargs: object) -> TrainConfig:
    return replace(
        TrainConfig(),
        {
            "env_id": "tests.toy_envs:CountedEnv",
            "env_kwargs": {"name": name, **kwargs},
            "algo": "ddpg",
            "num_envs": 2,
            "cycles_per_epoch": 2,
            "updates_per_cycle": 2,
            "eval_episodes": 2,
            "total_steps": 80,
            "progress": "none",
        },
    )


def test_a_run_closes_every_env_it_opened_when_it_ends_or_crashes(tmp_path):
    """Envs left to interpreter exit may print tracebacks from their finalisers (pybullet)."""
    train(replace(counted("finished"), {"out": str(tmp_path / "a")}))
    assert CountedEnv.OPEN["finished"] == 0
    with pytest.raises(RuntimeError):
        train(replace(counted("crashed", after=30), {"out": str(tmp_path / "b")}))
    assert CountedEnv.OPEN["crashed"] == 0
    evaluate_run(tmp_path / "a", episodes=2, seed=0)
    assert CountedEnv.OPEN["finished"] == 0  # evaluation's probe and vector envs as well
