"""Every goal env gymnasium-robotics registers starts, trains one short cycle and evaluates,
with success read from the source the family reports. Tiny budgets: horizon 10,
one cycle of two updates, one evaluation episode.

The mujoco-py versions (class names MujocoPy*: Fetch v1, Hand v0) cannot be built without the
mujoco_py package, which this project does not install (mujoco-py needs MuJoCo 2.1 binaries);
they are skipped with that reason, never silently. Two kinds are refused at start-up, as they
should be: Franka Kitchen (its goals are nested Dicts of task names) and AntMaze v3 Dense (it
reports no success key and its reward is shaped, so success cannot be read at all).
"""

from __future__ import annotations

import importlib.util

import gymnasium as gym
import numpy as np
import pytest

from hindsight.config import TrainConfig, replace
from hindsight.envs import EnvSpecError, make_env
from hindsight.envs.make import _register_builtin
from hindsight.seeding import derive_seed
from hindsight.training.parts import build_parts
from hindsight.training.train import Trainer

GOAL_FAMILIES = {
    "gymnasium_robotics.envs.fetch": "is_success",
    "gymnasium_robotics.envs.shadow_dexterous_hand": "is_success",
    "gymnasium_robotics.envs.maze.ant_maze_v3": "reward",  # v3 has no success key; 0/1 reward
    "gymnasium_robotics.envs.maze": "success",
    "gymnasium_robotics.envs.franka_kitchen": "refused: which this tool cannot flatten",
}
"""Entry-point packages of the goal envs (dict obs with the three keys) -> the success source
start-up must find, or the refusal it must give (first match wins)."""


def expected(env_id: str, entry: str) -> str:
    source = next(s for package, s in GOAL_FAMILIES.items() if entry.startswith(package))
    if source == "reward" and "Dense" in env_id:
        return "refused: reports neither info['is_success'] nor info['success']"
    return source


def goal_env_ids() -> list[tuple[str, str, str]]:
    _register_builtin()
    found = []
    for env_id, spec in sorted(gym.registry.items()):
        entry = spec.entry_point if isinstance(spec.entry_point, str) else ""
        if any(entry.startswith(package) for package in GOAL_FAMILIES):
            found.append((env_id, expected(env_id, entry), entry))
    return found


IDS = goal_env_ids()
MUJOCO_PY = importlib.util.find_spec("mujoco_py") is not None


def test_the_smoke_list_covers_every_goal_family():
    assert len(IDS) > 100  # 209 ids in gymnasium-robotics 1.4.2
    kinds = {source.split(":")[0] for _, source, _ in IDS}
    assert kinds == {"is_success", "success", "reward", "refused"}


@pytest.mark.slow
@pytest.mark.parametrize(("env_id", "source", "entry"), IDS, ids=[i for i, _, _ in IDS])
def test_goal_env_trains_one_cycle_and_evaluates(env_id, source, entry, tmp_path):
    if ":MujocoPy" in entry and not MUJOCO_PY:
        pytest.skip(f"{env_id} cannot be built here: it is a mujoco-py env, mujoco_py is absent")
    config = replace(
        TrainConfig(),
        {
            "env_id": env_id,
            "horizon": 10,
            "num_envs": 1,
            "total_steps": 10,
            "cycles_per_epoch": 1,
            "updates_per_cycle": 2,
            "batch_size": 8,
            "buffer_size": 100,
            "eval_episodes": 1,
            "algo": "ddpg",
            "learner.hidden_sizes": [8],
            "progress": "none",
            "out": str(tmp_path),
        },
    )
    if source.startswith("refused: "):
        message = source.removeprefix("refused: ")
        with pytest.raises(EnvSpecError, match=message.replace("[", r"\[").replace("]", r"\]")):
            build_parts(config)
        return
    trainer = Trainer(config, build_parts(config))
    assert trainer.parts.env_info.success_source == source
    # One cycle (collect, updates, target update) and an evaluation, without the epoch's
    # checkpoint and plot: those are the same code for every env and cost most of the time.
    train_success = trainer.collect().success_rate
    assert config.updates_per_cycle is not None
    metrics = [trainer.train_step() for _ in range(config.updates_per_cycle)][-1]
    assert trainer.learner is not None and trainer.learner.targets is not None
    trainer.learner.targets.update()
    stats = trainer.evaluate(1)
    assert trainer.counters.env_steps == 10 and np.isfinite(list(metrics.values())).all()
    assert stats.success.shape == (1,) and stats.success[0] in (0.0, 1.0)
    achieved, success = replayed(env_id, source, trainer)
    storage = trainer.parts.storage
    np.testing.assert_allclose(storage.achieved_goal[0, storage.length[0]], achieved, atol=1e-5)
    assert train_success == success


def replayed(env_id: str, source: str, trainer: Trainer) -> tuple[np.ndarray, float]:
    """The stored episode's actions replayed on a fresh env, seeded as the run seeded its
    vector env: (the achieved goal after the last action, success read straight from the
    env's info or, for source "reward", its 0/1 reward). Nothing of hindsight's own reading
    (FlatGoalEnv, rollout, storage) is involved, so a success read from the wrong key, step or
    reward value shows up as a mismatch."""
    env = make_env(env_id)
    env.reset(seed=derive_seed(trainer.config.seed, 0, "envs"))
    storage = trainer.parts.storage
    for action in storage.action[0, : storage.length[0]]:
        obs, reward, _, _, info = env.step(action)
    env.close()
    success = float(reward == 1.0) if source == "reward" else float(info[source])
    return np.asarray(obs["achieved_goal"], np.float32).ravel(), success
