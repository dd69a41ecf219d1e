"""DDPG + HER on FetchReach in your own training loop: hindsight's replay, everything else torch.

    python examples/own_loop.py [--steps 5000] [--seed 0]

The replay (`hindsight.her_replay`) stores whole episodes and samples relabeled minibatches
whose rewards come from the env's own compute_reward; the networks, the normaliser, the
exploration and the updates below are plain torch, so any of them can be swapped for yours.
Prints the success rate of deterministic test episodes at the end.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import gymnasium_robotics
import numpy as np
import torch
from torch import nn

import hindsight

gym.register_envs(gymnasium_robotics)


def mlp(inputs: int, outputs: int, out: nn.Module | None = None) -> nn.Sequential:
    layers = [nn.Linear(inputs, 256), nn.ReLU(), nn.Linear(256, 256), nn.ReLU()]
    return nn.Sequential(*layers, nn.Linear(256, outputs), *([out] if out else []))


class Normaliser:
    """Running mean and std of the network inputs (observation and goal), clipped to +-5."""

    def __init__(self, size: int) -> None:
        self.sum, self.sumsq, self.count = torch.zeros(size), torch.zeros(size), 1e-4

    def update(self, rows: np.ndarray) -> None:
        x = torch.as_tensor(rows, dtype=torch.float32)
        self.sum += x.sum(0)
        self.sumsq += (x * x).sum(0)
        self.count += x.shape[0]

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        mean = self.sum / self.count
        std = (self.sumsq / self.count - mean**2).clamp(min=1e-4).sqrt()
        return ((x - mean) / std).clamp(-5, 5)


def main(steps: int = 5000, seed: int = 0) -> float:
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    env = gym.make("FetchReach-v4")
    replay = hindsight.her_replay(env, strategy="future", k=4, capacity=1_000_000, seed=seed)
    info = replay.info
    obs_goal = info.obs_dim + info.goal_dim
    actor = mlp(obs_goal, info.action_dim, nn.Tanh())
    critic = mlp(obs_goal + info.action_dim, 1)
    actor_target, critic_target = (
        mlp(obs_goal, info.action_dim, nn.Tanh()),
        mlp(obs_goal + info.action_dim, 1),
    )
    actor_target.load_state_dict(actor.state_dict())
    critic_target.load_state_dict(critic.state_dict())
    actor_opt = torch.optim.Adam(actor.parameters(), lr=1e-3)
    critic_opt = torch.optim.Adam(critic.parameters(), lr=1e-3)
    norm = Normaliser(obs_goal)
    low, high = env.action_space.low, env.action_space.high  # type: ignore[attr-defined]
    clip_return = 1.0 / (1.0 - replay.gamma)  # rewards are -1 or 0

    def policy(obs: dict[str, np.ndarray], explore: bool) -> np.ndarray:
        flat = replay.encode(obs)
        x = torch.as_tensor(np.concatenate([flat["observation"], flat["desired_goal"]]))
        with torch.no_grad():
            u = actor(norm(x[None]))[0].numpy()
        if explore:  # baselines' exploration: Gaussian noise, and 30% uniform random actions
            u = np.clip(u + 0.2 * rng.standard_normal(u.shape), -1, 1)
            if rng.random() < 0.3:
                u = rng.uniform(-1, 1, u.shape)
        return low + (u + 1) * (high - low) / 2

    def episode(explore: bool) -> float:
        obs, _ = env.reset(seed=int(rng.integers(2**31)))
        observations, actions, infos = [obs], [], []
        for _ in range(info.horizon):
            action = policy(obs, explore)
            obs, _, terminated, truncated, step_info = env.step(action)
            observations.append(obs)
            actions.append(action)
            infos.append(step_info)
            if terminated or truncated:
                break
        if explore:
            replay.add_episode(observations, actions, infos, terminated=bool(terminated))
            flat = [replay.encode(o) for o in observations]
            norm.update(
                np.array([np.concatenate([f["observation"], f["desired_goal"]]) for f in flat])
            )
        return float(infos[-1]["is_success"])

    def update(batch: hindsight.TensorBatch) -> None:
        x = norm(torch.cat([batch.observation, batch.goal], 1))
        x_next = norm(torch.cat([batch.next_observation, batch.goal], 1))
        u = (batch.action - torch.as_tensor(low)) / torch.as_tensor(high - low) * 2 - 1
        with torch.no_grad():
            q_next = critic_target(torch.cat([x_next, actor_target(x_next)], 1))[:, 0]
            target = (batch.reward + batch.discount * q_next).clamp(-clip_return, 0.0)
        critic_loss = (critic(torch.cat([x, u.float()], 1))[:, 0] - target).pow(2).mean()
        critic_opt.zero_grad()
        critic_loss.backward()
        critic_opt.step()
        pi = actor(x)
        actor_loss = -critic(torch.cat([x, pi], 1)).mean() + (pi**2).mean()
        actor_opt.zero_grad()
        actor_loss.backward()
        actor_opt.step()

    def soft_update(tau: float = 0.05) -> None:
        for net, target in ((actor, actor_target), (critic, critic_target)):
            for p, tp in zip(net.parameters(), target.parameters(), strict=True):
                tp.data.mul_(1 - tau).add_(tau * p.data)

    while len(replay) < steps:  # a cycle: two episodes, then 40 updates and a target update
        for _ in range(2):
            episode(explore=True)
        for _ in range(40):
            update(replay.sample_torch(256))
        soft_update()
    success = float(np.mean([episode(explore=False) for _ in range(20)]))
    print(f"success rate over 20 test episodes after {len(replay)} env steps: {success:.2f}")
    return success


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=5000, help="env steps to train for")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(1)
    main(args.steps, args.seed)
