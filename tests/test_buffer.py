"""`hindsight.her_replay`: storage and a HER sampler for your own loop, built as `train` builds
them, fed the env's own observations, sampled as numpy or torch."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch

import hindsight
from hindsight.config import TrainConfig, replace
from hindsight.envs.bitflip import BitFlippingEnv
from hindsight.envs.checks import EnvSpecError
from hindsight.envs.make import make_env
from hindsight.training.parts import build_parts


def random_episode(env: gym.Env, rng: np.random.Generator, seed: int):
    obs, _ = env.reset(seed=seed)
    observations, actions, infos = [obs], [], []
    terminated = truncated = False
    while not (terminated or truncated):
        action = env.action_space.sample()
        obs, _, terminated, truncated, info = env.step(action)
        observations.append(obs)
        actions.append(action)
        infos.append(info)
    return observations, actions, infos, bool(terminated)


@pytest.fixture(scope="module")
def reach():
    env = make_env("FetchReach-v4")
    env.action_space.seed(0)
    replay = hindsight.her_replay(env, strategy="future", k=4, capacity=10_000)
    rng = np.random.default_rng(0)
    for seed in range(4):
        replay.add_episode(*random_episode(env, rng, seed))
    return env, replay


def test_episodes_are_stored_whole_and_counted_in_transitions(reach):
    _, replay = reach
    assert len(replay) == 4 * 50 and replay.storage.size == 4
    assert replay.storage.capacity == 10_000 // 50
    assert replay.gamma == pytest.approx(0.98)  # 1 - 1/T for T = 50, as train decides


def test_a_sample_is_relabeled_with_the_envs_own_reward(reach):
    env, replay = reach
    batch = replay.sample(4096, np.random.default_rng(1))
    assert batch.observation.shape == (4096, 10) and batch.goal.shape == (4096, 3)
    assert batch.relabeled.mean() == pytest.approx(0.8, abs=0.03)  # k = 4: 4/5 relabeled
    achieved = batch.next_observation[:, :3]  # FetchReach: the gripper position is the goal
    expected = env.unwrapped.compute_reward(achieved, batch.goal, {})
    assert np.allclose(batch.reward, expected, atol=1e-6)
    assert np.all(batch.discount == np.float32(0.98))  # no step ends the episode


def test_the_torch_sample_carries_the_same_fields_as_tensors(reach):
    _, replay = reach
    numpy_batch = replay.sample(64, np.random.default_rng(2))
    tensors = replay.sample_torch(64, rng=np.random.default_rng(2))
    assert tensors.observation.dtype == torch.float32 and tensors.terminated.dtype == torch.bool
    assert torch.equal(tensors.reward, torch.as_tensor(numpy_batch.reward))
    assert torch.equal(tensors.goal, torch.as_tensor(numpy_batch.goal))


@pytest.mark.slow  # builds a whole run's parts
def test_the_replay_samples_what_trains_sampler_samples_from_the_same_storage(reach, tmp_path):
    _, replay = reach
    config = replace(TrainConfig(env_id="FetchReach-v4"), {"out": str(tmp_path)})
    parts = build_parts(config)
    parts.storage.add(replay_episodes(replay))
    ours = replay.sample(256, np.random.default_rng(3))
    trains = parts.sampler.sample(parts.storage, 256, np.random.default_rng(3))
    for name in ("observation", "goal", "action", "reward", "discount", "relabeled"):
        assert np.array_equal(getattr(ours, name), getattr(trains, name)), name


def replay_episodes(replay):
    from hindsight.types import EpisodeBatch

    s, n = replay.storage, replay.storage.size
    return EpisodeBatch(
        observation=s.observation[:n].copy(),
        achieved_goal=s.achieved_goal[:n].copy(),
        desired_goal=s.desired_goal[:n].copy(),
        action=s.action[:n].copy(),
        success=s.success[:n].copy(),
        terminated=s.terminated[:n].copy(),
        length=s.length[:n].copy(),
    )


def test_an_episode_that_ends_on_success_is_stored_with_its_length_and_terminal_step():
    env = BitFlippingEnv(n_bits=2)
    replay = hindsight.her_replay(env, strategy="final", k=1, horizon=2)
    obs, _ = next(
        (o, i)
        for o, i in map(lambda s: env.reset(seed=s), range(100))
        if (o["observation"] != o["desired_goal"]).sum() == 1
    )
    flip = int(np.flatnonzero(obs["observation"] != obs["desired_goal"])[0])
    after, _, terminated, _, info = env.step(flip)
    assert terminated  # one bit off: the flip reaches the goal
    replay.add_episode([obs, after], [[flip]], [info], terminated=True)
    assert replay.storage.length[0] == 1 and replay.storage.terminated[0, 0]
    assert replay.storage.success[0, 0] == 1.0
    assert replay.sample(8).discount.max() == 0.0  # the only transition ends the episode


def test_bad_episodes_and_envs_are_refused_with_the_reason(reach):
    env, replay = reach
    obs, _ = env.reset(seed=0)
    with pytest.raises(ValueError, match="2 actions need 3 observations"):
        replay.add_episode([obs, obs], [env.action_space.sample()] * 2)
    with pytest.raises(ValueError, match="1..50 steps"):
        replay.add_episode([obs] * 52, [env.action_space.sample()] * 51)
    with pytest.raises(EnvSpecError, match="HER needs a Dict space"):
        hindsight.her_replay(gym.make("Pendulum-v1"))
