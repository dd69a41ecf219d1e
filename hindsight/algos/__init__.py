"""Learners over UVFA inputs, of two kinds (`algos.kinds`): off-policy ones with
`update(batch) -> metrics` (ddpg, td3, sac, dqn, gcsl) and on-policy PPO with
`learn(episodes, reward, rng)`; each has a Config dataclass, `policy()` (its Actor) and the
capabilities it declares. None of them sees HER or replay."""

from hindsight.algos.ddpg import DDPG
from hindsight.algos.dqn import DQN
from hindsight.algos.factory import build_exploration, build_learner
from hindsight.algos.sac import SAC
from hindsight.algos.td3 import TD3

__all__ = ["DDPG", "DQN", "SAC", "TD3", "build_exploration", "build_learner"]
