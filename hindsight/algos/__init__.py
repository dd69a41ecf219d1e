"""Off-policy learners over UVFA inputs. Each: a Config dataclass and a learner with
`update(batch) -> metrics` and `policy()` (its Actor). None of them sees HER or replay."""

from hindsight.algos.ddpg import DDPG
from hindsight.algos.dqn import DQN
from hindsight.algos.factory import build_exploration, build_learner
from hindsight.algos.sac import SAC
from hindsight.algos.td3 import TD3

__all__ = ["DDPG", "DQN", "SAC", "TD3", "build_exploration", "build_learner"]
