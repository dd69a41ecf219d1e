"""Off-policy learners over UVFA inputs. Each: a Config dataclass and a learner with
`act(observation, goal, explore, rng)` and `update(batch) -> metrics`. None of them sees HER."""

from hindsight.algos.common import Learner
from hindsight.algos.ddpg import DDPG
from hindsight.algos.dqn import DQN
from hindsight.algos.sac import SAC
from hindsight.algos.td3 import TD3

__all__ = ["DDPG", "DQN", "SAC", "TD3", "Learner"]
