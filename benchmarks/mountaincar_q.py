"""A DDPG run's greedy action and critic on a grid of MountainCar states, for one goal.

    python -m benchmarks.mountaincar_q RUN_DIR [--goal 0.45]

How the once-per-cycle target update was diagnosed (docs/extensions.md, OU section): a critic
whose targets moved too rarely has Q(s, a, g) near -N everywhere, N the effective number of
target updates, instead of the -60 to -100 of a swing-up that takes that many steps.
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from hindsight.algos.ddpg import DDPG
from hindsight.algos.factory import build_learner
from hindsight.config import with_overrides
from hindsight.replay.vector_reward import build_vector_reward
from hindsight.runio.checkpoint import env_info_from_dict, load_checkpoint


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run")
    parser.add_argument("--goal", type=float, default=0.45)
    opts = parser.parse_args()
    data = load_checkpoint(opts.run)
    config = with_overrides(data["config"], {})
    info = env_info_from_dict(data["env_info"])
    _, reward_dim = build_vector_reward(config.replay, info.goal_dim)
    learner = build_learner(config, info, reward_dim=reward_dim)
    if not isinstance(learner, DDPG):
        raise SystemExit(f"{opts.run} is a {config.algo} run; this probe reads a DDPG critic")
    learner.load_state_dict(data["learner"])
    pos, vel = np.meshgrid(np.linspace(-1.1, 0.4, 7), np.linspace(-0.05, 0.05, 5), indexing="ij")
    obs = np.stack([pos.ravel(), vel.ravel()], -1).astype(np.float32)
    goal = np.full((len(obs), 1), opts.goal, np.float32)
    np.set_printoptions(precision=2, suppress=True)
    print("rows: position -1.1 .. 0.4; columns: velocity -0.05 .. 0.05")
    print("greedy action:\n", learner.policy().act(obs, goal).reshape(pos.shape))
    inputs = learner.encoder.encode(obs, goal)
    with torch.no_grad():
        for a in (-1.0, 0.0, 1.0):
            action = torch.full((len(obs), 1), a)
            q = learner.critic(torch.cat([inputs, action], -1))
            print(f"Q(s, a={a:+.0f}, g={opts.goal}):\n", q.numpy().reshape(pos.shape))


if __name__ == "__main__":
    main()
